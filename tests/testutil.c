#include "testutil.h"

#include "cat.h"

#include <check.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

const char *tu_bin(const char *command)
{
    static char path[4096];
    const char *dir = getenv("FIL_BIN");
    snprintf(path, sizeof path, "%s/%s", dir ? dir : "bin", command);
    return path;
}

static char *slurp(FILE *f)
{
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    size_t got;
    while ((got = fread(buf + len, 1, cap - len - 1, f)) > 0) {
        len += got;
        if (cap - len < 2) buf = realloc(buf, cap *= 2);
    }
    buf[len] = '\0';
    return buf;
}

int tu_run(const char *cmdline, char **out, char **err)
{
    char errpath[] = "/tmp/tu_errXXXXXX";
    int fd = mkstemp(errpath);
    ck_assert_int_ge(fd, 0);
    size_t n = strlen(cmdline) + sizeof errpath + 16;
    char *full = malloc(n);
    snprintf(full, n, "%s 2>%s", cmdline, errpath);
    FILE *p = popen(full, "r");
    ck_assert_ptr_nonnull(p);
    char *text = slurp(p);
    int status = pclose(p);
    free(full);
    if (out) *out = text; else free(text);
    FILE *e = fdopen(fd, "r");
    char *etext = slurp(e);
    fclose(e);
    remove(errpath);
    if (err) *err = etext; else free(etext);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

json_t *tu_json(const char *text)
{
    json_error_t error;
    json_t *v = json_loads(text, JSON_DECODE_ANY, &error);
    ck_assert_msg(v != NULL, "not JSON (%s): %.300s", error.text, text);
    return v;
}

char *tu_tmpdir(void)
{
    const char *base = getenv("TMPDIR");
    char *path = malloc(4096);
    snprintf(path, 4096, "%s/filtestXXXXXX", base ? base : "/tmp");
    ck_assert_ptr_nonnull(mkdtemp(path));
    return path;
}

void tu_write(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    ck_assert_int_eq(fclose(f), 0);
}

void tu_write_positions_h5md(const char *path, size_t nsnap, size_t n, const double *xy,
                             const double *t)
{
    hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ck_assert_int_ge(f, 0);
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hsize_t d3[3] = {nsnap, n, 2}, d1 = nsnap;
    hid_t s3 = H5Screate_simple(3, d3, NULL);
    hid_t v = H5Dcreate2(f, "/particles/filament/position/value", H5T_IEEE_F64LE, s3, lcpl,
                         H5P_DEFAULT, H5P_DEFAULT);
    ck_assert_int_ge(H5Dwrite(v, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, xy), 0);
    H5Dclose(v);
    H5Sclose(s3);
    if (t) {
        hid_t s1 = H5Screate_simple(1, &d1, NULL);
        hid_t tm = H5Dcreate2(f, "/particles/filament/position/time", H5T_IEEE_F64LE, s1, lcpl,
                              H5P_DEFAULT, H5P_DEFAULT);
        ck_assert_int_ge(H5Dwrite(tm, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, t), 0);
        H5Dclose(tm);
        H5Sclose(s1);
    }
    H5Pclose(lcpl);
    ck_assert_int_ge(H5Fclose(f), 0);
}

void *tu_read_dataset(const char *path, const char *name, size_t *bytes)
{
    *bytes = 0;
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return NULL;
    hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    void *buf = NULL;
    if (d >= 0) {
        hid_t ft = H5Dget_type(d), t = H5Tget_native_type(ft, H5T_DIR_ASCEND), sp = H5Dget_space(d);
        size_t n = (size_t)H5Sget_simple_extent_npoints(sp) * H5Tget_size(t);
        buf = malloc(n + 1);
        if (buf && H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) >= 0) *bytes = n;
        else {
            free(buf);
            buf = NULL;
        }
        H5Sclose(sp);
        H5Tclose(t);
        H5Tclose(ft);
        H5Dclose(d);
    }
    H5Fclose(f);
    return buf;
}

char *tu_read_string_attr(const char *path, const char *obj, const char *attr)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return NULL;
    hid_t a = H5Aopen_by_name(f, obj, attr, H5P_DEFAULT, H5P_DEFAULT);
    char *text = NULL;
    if (a >= 0) {
        hid_t t = H5Aget_type(a);
        size_t n = H5Tget_size(t);
        text = calloc(n + 1, 1);
        if (text && H5Aread(a, t, text) < 0) {
            free(text);
            text = NULL;
        }
        H5Tclose(t);
        H5Aclose(a);
    }
    H5Fclose(f);
    return text;
}

const char *tu_final_class(const fil_result *r, double epsilon, int *loops)
{
    const size_t n = r->M + 1;
    const double *p = r->snap_xy + 2 * n * (r->n_snap - 1);
    double *x = malloc(2 * n * sizeof(double)), *y = x + n;
    ck_assert(x != NULL);
    for (size_t i = 0; i < n; i++) {
        x[i] = p[2 * i];
        y[i] = p[2 * i + 1];
    }
    cat_shape_opts opts;
    cat_shape_defaults(&opts, epsilon);
    cat_shape shape;
    cat_error err;
    ck_assert_int_eq(cat_classify(x, y, n, &opts, &shape, &err), 0);
    const char *name = cat_class_name(shape.cls);
    *loops = shape.loops;
    cat_shape_free(&shape);
    free(x);
    return name;
}

void tu_run_scene(const char *text, fil_result *r)
{
    json_t *root = tu_json(text);
    fil_scene sc;
    fil_error err = {0};
    ck_assert_msg(fil_scene_from_json(root, &sc, &err) == FIL_OK, "scene refused: %s", err.msg);
    json_decref(root);
    ck_assert_msg(fil_run(&sc, r, NULL, NULL, &err) == FIL_OK, "run failed: %s", err.msg);
}

double tu_closest_far_pair(const fil_result *r, double gap)
{
    const size_t n = r->M + 1;
    const size_t apart = (size_t)ceil(gap * (double)r->M);
    double closest = INFINITY;
    for (size_t k = 0; k < r->n_snap; k++) {
        const double *p = r->snap_xy + 2 * n * k;
        for (size_t i = 0; i < n; i++)
            for (size_t j = i + apart + 1; j < n; j++)
                closest = fmin(closest, hypot(p[2 * i] - p[2 * j], p[2 * i + 1] - p[2 * j + 1]));
    }
    return closest;
}
