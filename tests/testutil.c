#include "testutil.h"

#include "cat.h"

#include <check.h>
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
