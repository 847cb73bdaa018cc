/* `filament movie`: one frame per snapshot of a run file (counted with
 * ffprobe), MP4 or GIF by the extension, the contact rule, no temporary
 * files left, and bad input refused with exit 2 naming the field. */
#include "testutil.h"

#include <check.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Snapshots at 0, 2e-6, ..., 2e-5: eleven frames. */
static const char short_run[] =
    "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
    " \"resolution\": \"draft\", \"t_end\": 2e-5, \"output\": {\"every\": 2e-6}}";

static long snapshots(const char *path)
{
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    ck_assert_int_ge(f, 0);
    hid_t ds = H5Dopen2(f, "/particles/filament/position/value", H5P_DEFAULT);
    hid_t sp = H5Dget_space(ds);
    hsize_t dims[3];
    H5Sget_simple_extent_dims(sp, dims, NULL);
    H5Sclose(sp);
    H5Dclose(ds);
    H5Fclose(f);
    return (long)dims[0];
}

/* ffprobe's count of decoded frames and the container's duration. */
static void probe(const char *movie, long *frames, double *duration)
{
    char cmd[8192], *out;
    snprintf(cmd, sizeof cmd,
             "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
             "stream=nb_read_frames:format=duration -of json %s", movie);
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    json_t *o = tu_json(out);
    const char *n = json_string_value(
        json_object_get(json_array_get(json_object_get(o, "streams"), 0), "nb_read_frames"));
    const char *d = json_string_value(json_object_get(json_object_get(o, "format"), "duration"));
    ck_assert_msg(n && d, "ffprobe: %s", out);
    *frames = atol(n);
    *duration = atof(d);
    json_decref(o);
    free(out);
}

/* Runs `filament movie ARGS` with TMPDIR=tmp; its exit code. */
static int movie(const char *tmp, const char *args, char **out, char **err)
{
    char cmd[16384];
    snprintf(cmd, sizeof cmd, "TMPDIR=%s %s movie %s", tmp, tu_bin("filament"), args);
    return tu_run(cmd, out, err);
}

static int empty_dir(const char *dir)
{
    char cmd[4200], *out;
    snprintf(cmd, sizeof cmd, "ls -A %s", dir);
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    int empty = out[0] == '\0';
    free(out);
    return empty;
}

START_TEST(a_frame_per_snapshot)
{
    char *dir = tu_tmpdir(), *tmp = tu_tmpdir();
    char scene[1024], run[1024], mp4[1024], gif[1024], cmd[4096], args[4096], *out, *err;
    snprintf(scene, sizeof scene, "%s/scene.json", dir);
    snprintf(run, sizeof run, "%s/run.h5", dir);
    snprintf(mp4, sizeof mp4, "%s/run.mp4", dir);
    snprintf(gif, sizeof gif, "%s/run.gif", dir);
    tu_write(scene, short_run);
    snprintf(cmd, sizeof cmd, "%s run %s -o %s -q", tu_bin("filament"), scene, run);
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
    long n = snapshots(run), frames;
    ck_assert_int_eq(n, 11);
    double duration;

    snprintf(args, sizeof args, "%s -o %s --fps 5 --json", run, mp4);
    ck_assert_int_eq(movie(tmp, args, &out, &err), 0);
    json_t *o = tu_json(out);
    ck_assert_int_eq(json_integer_value(json_object_get(o, "frames")), n);
    ck_assert_int_eq(json_integer_value(json_object_get(o, "contact_frames")), 0);
    json_decref(o);
    free(out);
    free(err);
    probe(mp4, &frames, &duration);
    ck_assert_int_eq(frames, n);
    ck_assert_msg(fabs(duration - n / 5.0) < 0.05, "duration %g s", duration);
    ck_assert_msg(empty_dir(tmp), "frames left in %s", tmp);

    /* never over an existing movie without --force; with it, at 10 fps */
    struct stat before, after;
    ck_assert_int_eq(stat(mp4, &before), 0);
    snprintf(args, sizeof args, "%s -o %s", run, mp4);
    ck_assert_int_eq(movie(tmp, args, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "exists (use --force"));
    free(out);
    free(err);
    ck_assert_int_eq(stat(mp4, &after), 0);
    ck_assert_int_eq(after.st_mtime, before.st_mtime);
    snprintf(args, sizeof args, "%s -o %s --force", run, mp4);
    ck_assert_int_eq(movie(tmp, args, NULL, NULL), 0);
    probe(mp4, &frames, &duration);
    ck_assert_int_eq(frames, n);
    ck_assert_msg(fabs(duration - n / 10.0) < 0.05, "duration %g s", duration);

    snprintf(args, sizeof args, "%s -o %s --fps 4", run, gif);
    ck_assert_int_eq(movie(tmp, args, NULL, NULL), 0);
    probe(gif, &frames, &duration);
    ck_assert_int_eq(frames, n);
    ck_assert_msg(fabs(duration - n / 4.0) < 0.05, "duration %g s", duration);
    ck_assert_msg(empty_dir(tmp), "frames left in %s", tmp);
    free(tmp);
    free(dir);
}
END_TEST

/* A file with the parts of a run file a movie reads; a NULL part is left
 * out. Positions are (n, m, dim). */
struct fake {
    hsize_t n, m, dim;
    const double *xy, *t, *et, *ev, *epsilon;
    hsize_t ne;
};

static void put(hid_t f, const char *name, int rank, const hsize_t *dims, const double *v)
{
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hid_t sp = H5Screate_simple(rank, dims, NULL);
    hid_t ds = H5Dcreate2(f, name, H5T_NATIVE_DOUBLE, sp, lcpl, H5P_DEFAULT, H5P_DEFAULT);
    ck_assert_int_ge(ds, 0);
    ck_assert_int_ge(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v), 0);
    H5Dclose(ds);
    H5Sclose(sp);
    H5Pclose(lcpl);
}

static void write_fake(const char *path, const struct fake *k)
{
    hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ck_assert_int_ge(f, 0);
    hsize_t pd[3] = {k->n, k->m, k->dim};
    if (k->xy) put(f, "/particles/filament/position/value", 3, pd, k->xy);
    if (k->t) put(f, "/particles/filament/position/time", 1, pd, k->t);
    if (k->et) put(f, "/observables/energy/time", 1, &k->ne, k->et);
    if (k->ev) put(f, "/observables/energy/value", 1, &k->ne, k->ev);
    if (k->epsilon) {
        hid_t g = H5Gcreate2(f, "/parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        hid_t sp = H5Screate(H5S_SCALAR);
        hid_t a = H5Acreate2(g, "epsilon", H5T_NATIVE_DOUBLE, sp, H5P_DEFAULT, H5P_DEFAULT);
        H5Awrite(a, H5T_NATIVE_DOUBLE, k->epsilon);
        H5Aclose(a);
        H5Sclose(sp);
        H5Gclose(g);
    }
    H5Fclose(f);
}

#define M1 101

START_TEST(contact_marks_and_bad_input)
{
    char *dir = tu_tmpdir(), *tmp = tu_tmpdir();
    /* frame 0 straight; frame 1 folded in two, the legs 2 epsilon apart: in
     * contact away from the bend, where the stations are more than 4 epsilon
     * apart in arc length */
    /* xy3: positions of three coordinates, which the file holds whole */
    static double xy[2 * M1 * 2], bad_xy[2 * M1 * 2], xy3[2 * M1 * 3];
    for (int i = 0; i < M1; i++) {
        xy[2 * i] = i / 100.0;
        xy[2 * i + 1] = 0;
        double *p = xy + 2 * M1 + 2 * i;
        p[0] = i <= 50 ? i / 100.0 : (100 - i) / 100.0;
        p[1] = i <= 50 ? 0 : 0.02;
    }
    memcpy(bad_xy, xy, sizeof xy);
    bad_xy[2 * M1 + 7] = NAN;
    const double t[2] = {0, 1e-4}, et[3] = {0, 5e-5, 1e-4}, ev[3] = {-1, -2, -3}, eps = 0.01;
    const double bad_t[2] = {1e-4, 0}, zero = 0;
    const struct { struct fake k; const char *needle; } cases[] = {
        {{2, M1, 2, xy, t, et, ev, &eps, 3}, NULL},
        {{2, M1, 2, NULL, t, et, ev, &eps, 3}, "/particles/filament/position/value: missing"},
        {{2, M1, 3, xy3, t, et, ev, &eps, 3}, "/particles/filament/position/value: shape (2, 101, 3)"},
        {{2, M1, 2, xy, NULL, et, ev, &eps, 3}, "/particles/filament/position/time: missing"},
        {{2, M1, 2, xy, bad_t, et, ev, &eps, 3}, "/particles/filament/position/time[1]"},
        {{2, M1, 2, bad_xy, t, et, ev, &eps, 3}, "snapshot 1 is not finite"},
        {{2, M1, 2, xy, t, NULL, ev, &eps, 3}, "/observables/energy/time: missing"},
        {{2, M1, 2, xy, t, et, NULL, &eps, 3}, "/observables/energy/value: missing"},
        {{2, M1, 2, xy, t, et, ev, NULL, 3}, "/parameters attribute epsilon: missing"},
        {{2, M1, 2, xy, t, et, ev, &zero, 3}, "/parameters attribute epsilon: 0 is out of range (0, 0.25]"},
    };
    char path[1024], mp4[1024], args[4096], *out, *err;
    snprintf(path, sizeof path, "%s/fake.h5", dir);
    snprintf(mp4, sizeof mp4, "%s/fake.mp4", dir);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        write_fake(path, &cases[i].k);
        snprintf(args, sizeof args, "%s -o %s --force --json", path, mp4);
        int rc = movie(tmp, args, &out, &err);
        if (!cases[i].needle) {
            ck_assert_msg(rc == 0, "exit %d: %s", rc, err);
            json_t *o = tu_json(out);
            ck_assert_int_eq(json_integer_value(json_object_get(o, "frames")), 2);
            ck_assert_int_eq(json_integer_value(json_object_get(o, "contact_frames")), 1);
            json_decref(o);
        } else {
            ck_assert_msg(rc == 2, "case %zu: exit %d: %s", i, rc, err);
            ck_assert_msg(strstr(err, cases[i].needle), "case %zu: '%s' lacks '%s'", i, err,
                          cases[i].needle);
        }
        free(out);
        free(err);
    }

    /* the command line and files that are no run file */
    char text[1024], afile[1024];
    snprintf(text, sizeof text, "%s/notes.txt", dir);
    tu_write(text, "not a run\n");
    snprintf(afile, sizeof afile, "%s/afile", dir);
    tu_write(afile, "x\n");
    static const struct { const char *args, *needle; } bad[] = {
        {"", "expected one RUN.h5"},
        {"--fps 0", "--fps: 0 is out of range"},
        {"--fps 2.5", "--fps: 2.5 is not an integer"},
        {"--bogus", "--bogus"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(args, sizeof args, "%s %s -o %s/b.mp4", i ? path : "", bad[i].args, dir);
        ck_assert_int_eq(movie(tmp, args, &out, &err), 2);
        ck_assert_msg(strstr(err, bad[i].needle), "'%s': %s", args, err);
        free(out);
        free(err);
    }
    const struct { const char *run, *out, *needle; } files[] = {
        {text, "/b.mp4", "notes.txt: not an HDF5 file"},
        {"/nonexistent/run.h5", "/b.mp4", "/nonexistent/run.h5: No such file"},
        {path, "/b.avi", "the extension must be .mp4 or .gif"},
        {path, "/missing/b.mp4", "its folder"},
        {path, "/afile/b.mp4", "afile is not a folder"},
    };
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        snprintf(args, sizeof args, "%s -o %s%s", files[i].run, dir, files[i].out);
        ck_assert_int_eq(movie(tmp, args, &out, &err), 2);
        ck_assert_msg(strstr(err, files[i].needle), "'%s': %s", args, err);
        free(out);
        free(err);
    }
    snprintf(args, sizeof args, "%s/b.mp4", dir);
    ck_assert_int_eq(access(args, F_OK), -1);
    ck_assert_msg(empty_dir(tmp), "files left in %s", tmp);
    ck_assert_int_eq(movie(tmp, "--help", &out, NULL), 0);
    ck_assert_ptr_nonnull(strstr(out, "usage: filament movie"));
    free(out);
    free(tmp);
    free(dir);
}
END_TEST

Suite *movie_suite(void)
{
    Suite *s = suite_create("movie");
    TCase *tc = tcase_create("movie");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, a_frame_per_snapshot);
    tcase_add_test(tc, contact_marks_and_bad_input);
    suite_add_tcase(s, tc);
    return s;
}
