/* Scenes and the `filament run` command: strict validation with JSON paths
 * (exit 2), the H5MD run file, no overwriting; the positions reader
 * (fil_positions.h) that initial.shape = file and `catalogue classify` share. */
#include "fil_internal.h"
#include "fil_positions.h"
#include "testutil.h"

#include <check.h>
#include <glob.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

static const char good[] =
    "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
    " \"resolution\": {\"M\": 100, \"dt\": 2e-8}, \"t_end\": 2e-6, \"output\": {\"every\": 1e-6}}";

static int run_scene(const char *dir, const char *text, char **out, char **err)
{
    char scene[4096], cmd[8192];
    snprintf(scene, sizeof scene, "%s/scene.json", dir);
    tu_write(scene, text);
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/run.h5 --json", tu_bin("filament"), scene, dir);
    return tu_run(cmd, out, err);
}

START_TEST(bad_scenes_name_the_field)
{
    static const struct { const char *text, *needle; } cases[] = {
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"colour\": 1}", "colour: unknown field"},
        {"{\"omega\": \"big\", \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1}", "omega: \"big\" is not a number"},
        {"{\"omega\": -1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1}", "omega: -1"},
        {"{\"initial\": {\"shape\": \"straight\"}, \"t_end\": 1}", "omega: missing"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"refine_bends\": 1}", "refine_bends: not true or false"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"equilibrium\": {\"spectrum\": 1}}", "equilibrium.spectrum: not true or false"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"sine\", \"amplitude\": 0.1}, \"t_end\": 1}", "initial.mode: missing"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"sine\", \"mode\": 0, \"amplitude\": 0.1}, \"t_end\": 1}", "initial.mode: 0"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"blob\"}, \"t_end\": 1}", "initial.shape: \"blob\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\", \"noise\": 1e-4, \"noise_modes\": 257}, \"t_end\": 1}", "initial.noise_modes: 257 is out of range"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\", \"k\": 3}, \"t_end\": 1}", "initial.k: unknown field"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"fine\"}", "resolution: unknown preset \"fine\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": {\"M\": 4, \"dt\": 1e-8}}", "resolution.M: 4"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"force\": [{\"t\": 0, \"F\": 1}, {\"t\": 0, \"F\": 2}]}", "force[1].t"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"beta\": 1e17}", "beta: 1e17 is out of range [0, 1e+16]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"paper\", \"beta\": 1e9}", "beta: 1e+09 with dt 1e-08 exceeds"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"output\": {\"every\": true}}", "output.every: true is not a number"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"file\", \"path\": \"/nonexistent/x.csv\"}, \"t_end\": 1}", "/nonexistent/x.csv"},
        {"{\"omega\": 1,", "scene.json:"},
        {"{\"omega\": 2e4, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"draft\"}", "resolution.M: 100 cannot resolve"},
        {"{\"omega\": 1e5, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"paper\"}", "omega: 100000 folds at wavelength"},
        {"{\"omega\": 2500, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"epsilon\": 0.005, \"resolution\": \"draft\"}", "coarser than the contact radius"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"tension\": \"lazy\"}", "tension: \"lazy\"; must be"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"resolution\": {\"tol\": 1e-6, \"M\": 50, \"dt\": 1e-5, \"integrator\": \"implicit\"}, \"kT\": -0.5}", "kT: -0.5 is out of range [0, 1e+06]"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"resolution\": {\"tol\": 1e-6, \"M\": 50, \"dt\": 1e-5, \"integrator\": \"implicit\"}, \"kT\": \"NaN\"}", "kT: \"NaN\" is not a number"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"resolution\": {\"tol\": 1e-6, \"M\": 50, \"dt\": 1e-5, \"integrator\": \"implicit\"}, \"kT\": 1, \"replica\": -1}", "replica: -1"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"resolution\": {\"tol\": 1e-6, \"M\": 50, \"dt\": 1e-5, \"integrator\": \"implicit\"}, \"replica\": 3}", "replica: 3 is a thermal trajectory's, and kT is 0"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"kT\": 0.1}", "kT: 0.1 needs the implicit step at a fixed step"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"kT\": 0.1, \"resolution\": {\"M\": 50, \"dt\": 1e-5}}", "kT: 0.1 needs the implicit step"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": {\"tol\": 1e-6, \"M\": 50, \"dt\": 1e-5, \"integrator\": \"implicit\"}, \"contact_force\": \"rule\", \"kT\": 0.1}", "kT: 0.1 with contact_force \"rule\""},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"resolution\": {\"tol\": 1e-6, \"M\": 50, \"dt\": 1e-5, \"integrator\": \"implicit\"}, \"kT\": 0.1, \"equilibrium\": {}}", "kT: 0.1 with an equilibrium object"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"tension\": 1}", "tension: not a string"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_partners\": \"all\"}", "contact_partners: \"all\"; must be \"nearest\" or \"both_sides\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"paper\", \"contact_partners\": \"both_sides\"}", "contact_partners: \"both_sides\" needs the implicit integrator (resolution paper"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact\": false, \"contact_partners\": \"both_sides\"}", "contact_partners: \"both_sides\" with contact false"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"refine\": 17}", "refine: 17 is out of range"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_step\": 0}", "contact_step: 0 is out of range (0, 1]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_step\": 2}", "contact_step: 2 is out of range (0, 1]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"refine\": \"fine\"}", "refine: \"fine\" is not a number"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"epsilon\": 0.0005, \"refine\": 16}", "refine: 16 stations per epsilon = 0.0005 needs M = 32000 in contact, above 20000"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_force\": \"spring\"}", "contact_force: \"spring\"; must be \"rule\" or \"barrier\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"paper\", \"contact_force\": \"barrier\"}", "contact_force: \"barrier\" needs the implicit integrator (resolution paper"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_force\": \"rule\", \"contact_width\": 0.3}", "contact_width: 0.3 is the barrier's width, and contact_force is \"rule\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"paper\", \"contact_width\": 0.3}", "contact_width: 0.3 is the barrier's width, and contact_force is \"rule\""},
        {"{\"omega\": 1000, \"initial\": {\"shape\": \"hairpin\", \"gap\": 0.018}, \"t_end\": 1e-4}", "initial: station 0 is 1.8 epsilon from station 200 of another strand, inside the barrier's hard core"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_force\": \"barrier\", \"contact_width\": 0}", "contact_width: 0 is out of range (0, 2]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_force\": \"barrier\", \"contact_width\": \"wide\"}", "contact_width: \"wide\" is not a number"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_force\": \"rule\", \"contact_drag\": 2}", "contact_drag: 2 is a drag between the barrier's tubes, and contact_force is \"rule\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_force\": \"barrier\", \"contact_drag\": -1}", "contact_drag: -1 is out of range [0, 1000]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"equilibrium\": {\"window\": 0}}", "equilibrium.window: 0 is out of range (0, 0.01]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"equilibrium\": {\"window\": 0.1}}", "equilibrium.window: 0.1 is out of range (0, 0.01]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"equilibrium\": {\"window\": 5e-4}}", "equilibrium.window: 0.0005 is shorter than the trace interval 0.001"},
    };
    char *dir = tu_tmpdir();
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *out, *err;
        int rc = run_scene(dir, cases[i].text, &out, &err);
        ck_assert_msg(rc == 2, "case %zu: exit %d (%s)", i, rc, err);
        ck_assert_msg(strstr(err, cases[i].needle) != NULL, "case %zu: '%s' lacks '%s'", i, err,
                      cases[i].needle);
        ck_assert_msg(strchr(err, '\n') == err + strlen(err) - 1, "case %zu: not one line: %s", i, err);
        char path[4200];
        snprintf(path, sizeof path, "%s/run.h5", dir);
        ck_assert(access(path, F_OK) != 0);
        free(out);
        free(err);
    }
    free(dir);
}
END_TEST

START_TEST(run_writes_h5md_and_never_overwrites)
{
    char *dir = tu_tmpdir(), *out, *err, path[4200];
    ck_assert_int_eq(run_scene(dir, good, &out, &err), 0);
    json_t *summary = tu_json(out);
    ck_assert_str_eq(json_string_value(json_object_get(summary, "status")), "ok");
    ck_assert_int_eq(json_integer_value(json_object_get(summary, "steps")), 100);
    ck_assert_int_eq(json_integer_value(json_object_get(summary, "steps_rejected")), 0);
    ck_assert(json_real_value(json_object_get(summary, "energy")) <
              json_real_value(json_object_get(summary, "energy_initial")));
    json_decref(summary);
    free(out);
    free(err);

    snprintf(path, sizeof path, "%s/run.h5", dir);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    ck_assert(f >= 0);
    static const char *const objects[] = {"/h5md", "/h5md/author", "/h5md/creator",
        "/particles/filament/position/step", "/particles/filament/position/time",
        "/particles/filament/position/value", "/observables/energy/value",
        "/observables/tension/value", "/observables/stretch/value", "/parameters"};
    for (size_t i = 0; i < sizeof objects / sizeof objects[0]; i++)
        ck_assert_msg(H5Lexists(f, objects[i], H5P_DEFAULT) > 0 || !strcmp(objects[i], "/h5md"),
                      "missing %s", objects[i]);
    hid_t ds = H5Dopen2(f, "/particles/filament/position/value", H5P_DEFAULT);
    hid_t sp = H5Dget_space(ds);
    hsize_t dims[3];
    ck_assert_int_eq(H5Sget_simple_extent_ndims(sp), 3);
    H5Sget_simple_extent_dims(sp, dims, NULL);
    ck_assert_int_eq(dims[0], 3); /* t = 0, 1e-6 and the final 2e-6 */
    ck_assert_int_eq(dims[1], 101);
    ck_assert_int_eq(dims[2], 2);
    H5Sclose(sp);
    H5Dclose(ds);
    ck_assert(H5Aexists_by_name(f, "/parameters", "scene", H5P_DEFAULT) > 0);
    ck_assert(H5Aexists_by_name(f, "/parameters", "omega", H5P_DEFAULT) > 0);
    H5Fclose(f);

    /* a second run to the same file is refused and leaves it as it was */
    FILE *fp = fopen(path, "rb");
    fseek(fp, 0, SEEK_END);
    long size = ftell(fp);
    fclose(fp);
    ck_assert_int_eq(run_scene(dir, good, &out, &err), 2);
    ck_assert(strstr(err, "exists") != NULL);
    free(out);
    free(err);
    fp = fopen(path, "rb");
    fseek(fp, 0, SEEK_END);
    ck_assert_int_eq(ftell(fp), size);
    fclose(fp);
    free(dir);
}
END_TEST

START_TEST(file_shape_reads_a_run_file)
{
    /* the last snapshot of one run seeds the next */
    char *dir = tu_tmpdir(), *out, *err, text[8192];
    ck_assert_int_eq(run_scene(dir, good, &out, &err), 0);
    free(out);
    free(err);
    snprintf(text, sizeof text,
             "{\"omega\": 2500, \"initial\": {\"shape\": \"file\", \"path\": \"%s/run.h5\"},"
             " \"resolution\": {\"M\": 100, \"dt\": 2e-8}, \"t_end\": 2e-7}", dir);
    char scene[4200], cmd[9000];
    snprintf(scene, sizeof scene, "%s/next.json", dir);
    tu_write(scene, text);
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/next.h5 --json", tu_bin("filament"), scene, dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    json_t *s = tu_json(out);
    ck_assert_str_eq(json_string_value(json_object_get(s, "status")), "ok");
    json_decref(s);
    free(out);
    free(err);
    free(dir);
}
END_TEST

START_TEST(classify_every_snapshot_of_a_run)
{
    char *dir = tu_tmpdir(), *out, *err, cmd[8192];
    ck_assert_int_eq(run_scene(dir, good, &out, &err), 0);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s classify %s/run.h5 --all", tu_bin("catalogue"), dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    double last = -1;
    int lines = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        json_t *o = tu_json(line);
        double t = json_real_value(json_object_get(o, "time"));
        ck_assert(t > last);
        ck_assert_ptr_nonnull(json_string_value(json_object_get(o, "class")));
        last = t;
        lines++;
        json_decref(o);
    }
    ck_assert_int_eq(lines, 3);
    ck_assert(fabs(last - 2e-6) < 1e-12);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s classify %s/run.h5 --snapshot 0", tu_bin("catalogue"), dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    json_t *first = tu_json(out);
    ck_assert(json_real_value(json_object_get(first, "time")) == 0.0);
    json_decref(first);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s classify %s/run.h5 --snapshot 3", tu_bin("catalogue"), dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert(strstr(err, "--snapshot: 3") != NULL);
    free(out);
    free(err);
    free(dir);
}
END_TEST

START_TEST(cli_bad_options_exit_2)
{
    static const struct { const char *args, *needle; } cases[] = {
        {"growth --omega abc --k 3", "--omega"},
        {"growth --omega 100", "--k"},
        {"growth --omega 100 --k 3 --M 2", "--M"},
        {"growth --bogus", "--bogus"},
        {"run", "SCENE"},
        {"frobnicate", "frobnicate"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char cmd[1024], *out, *err;
        snprintf(cmd, sizeof cmd, "%s %s", tu_bin("filament"), cases[i].args);
        ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
        ck_assert_msg(strstr(err, cases[i].needle) != NULL, "'%s': %s", cases[i].args, err);
        free(out);
        free(err);
    }
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "%s run --help", tu_bin("filament"));
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
    snprintf(cmd, sizeof cmd, "%s growth --help", tu_bin("filament"));
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
}
END_TEST

/* ---- the positions reader: one set of rules for CSV and run files ---- */

/* Reads `text` written to dir/name; returns the code, *p filled on success. */
static int read_text(const char *dir, const char *name, const char *text, long snapshot,
                     fil_positions *p, fil_error *err)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    tu_write(path, text);
    return fil_read_positions(path, snapshot, p, err);
}

START_TEST(positions_from_csv)
{
    char *dir = tu_tmpdir();
    fil_positions p;
    fil_error err = {0};
    /* a header, comments, blank lines (also blank-only and CR-only), CRLF,
     * blanks around the numbers; any snapshot index names the one shape */
    ck_assert_msg(read_text(dir, "a.csv",
                            "x, y\r\n# a comment\r\n\r\n  \t\r\n0,0\r\n 0.5 ,\t0.25 \r\n"
                            "   # indented comment\n1,-1e-3\n\n",
                            7, &p, &err) == FIL_OK, "%s", err.msg);
    ck_assert_int_eq(p.n, 3);
    ck_assert_int_eq(p.count, 1);
    ck_assert(isnan(p.time));
    ck_assert(p.x[1] == 0.5 && p.y[1] == 0.25 && p.x[2] == 1 && p.y[2] == -1e-3);
    fil_positions_free(&p);
    /* no header, no final newline */
    ck_assert_int_eq(read_text(dir, "b.csv", "0,0\n1,0\n2,1", -1, &p, &err), FIL_OK);
    ck_assert_int_eq(p.n, 3);
    ck_assert(p.y[2] == 1);
    fil_positions_free(&p);

    static const struct { const char *text, *needle; } bad[] = {
        {"x,y\n0,0\n1,0 junk\n2,0\n", "bad.csv:3: '1,0 junk' is not an x,y line"},
        {"0,0\n1,0,3\n2,0\n", "bad.csv:2: '1,0,3'"},
        {"1,2junk\n0,0\n1,0\n2,0\n", "bad.csv:1: '1,2junk'"}, /* a number: not a header */
        {"x,y\r\nu,v\r\n0,0\r\n", "bad.csv:2: 'u,v' is not"},  /* one header only; no CR shown */
        {"0,0\n1,nan\n2,0\n", "bad.csv:2: '1,nan' is not finite"},
        {"0,0\ninf,1\n2,0\n", "is not finite"},
        {"x,y\n0,0\n1,0\n", "bad.csv: 2 stations, at least 3 needed"},
        {"x,y\n# nothing\n", "bad.csv: 0 stations, at least 3 needed"},
        {"", "bad.csv: 0 stations"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        memset(&err, 0, sizeof err);
        ck_assert_msg(read_text(dir, "bad.csv", bad[i].text, -1, &p, &err) == FIL_EINVAL,
                      "case %zu accepted", i);
        ck_assert_msg(strstr(err.msg, bad[i].needle), "case %zu: '%s' lacks '%s'", i, err.msg,
                      bad[i].needle);
        ck_assert_ptr_null(p.x);
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/missing.csv", dir);
    ck_assert_int_eq(fil_read_positions(path, -1, &p, &err), FIL_EIO);
    ck_assert_ptr_nonnull(strstr(err.msg, "missing.csv: cannot open"));
    free(dir);
}
END_TEST

/* A run file of three snapshots of n stations (station i of snapshot k at
 * (i, k)), with times 0, 1e-6, 2e-6 when `times`. */
static void write_run_file(const char *path, size_t n, int times)
{
    double *xy = malloc(3 * n * 2 * sizeof *xy), t[3] = {0, 1e-6, 2e-6};
    for (size_t k = 0; k < 3; k++)
        for (size_t i = 0; i < n; i++) {
            xy[2 * (k * n + i)] = (double)i;
            xy[2 * (k * n + i) + 1] = (double)k;
        }
    tu_write_positions_h5md(path, 3, n, xy, times ? t : NULL);
    free(xy);
}

static herr_t count_prints(hid_t stack, void *data)
{
    (void)stack;
    ++*(int *)data;
    return 0;
}

START_TEST(positions_from_run_files)
{
    char *dir = tu_tmpdir(), path[4200];
    snprintf(path, sizeof path, "%s/run.h5", dir);
    write_run_file(path, 5, 1);
    /* the caller's HDF5 error printer is kept, and not called for our errors */
    int prints = 0;
    H5E_auto2_t fn0;
    void *data0;
    H5Eget_auto2(H5E_DEFAULT, &fn0, &data0);
    H5Eset_auto2(H5E_DEFAULT, count_prints, &prints);
    fil_positions p;
    fil_error err = {0};
    static const struct { long snapshot; double y, t; } ok[] = {
        {-1, 2, 2e-6}, {0, 0, 0}, {1, 1, 1e-6}, {-3, 0, 0}};
    for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++) {
        ck_assert_msg(fil_read_positions(path, ok[i].snapshot, &p, &err) == FIL_OK, "%s", err.msg);
        ck_assert_int_eq(p.n, 5);
        ck_assert_int_eq(p.count, 3);
        ck_assert(p.x[4] == 4 && p.y[4] == ok[i].y && p.time == ok[i].t);
        fil_positions_free(&p);
    }
    ck_assert_int_eq(fil_read_positions(path, 3, &p, &err), FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "--snapshot: 3 is outside the 3 snapshots"));
    ck_assert_int_eq(fil_read_positions(path, -4, &p, &err), FIL_EINVAL);
    /* no times: NaN; two stations: too few, as in a CSV */
    write_run_file(path, 5, 0);
    ck_assert_int_eq(fil_read_positions(path, -1, &p, &err), FIL_OK);
    ck_assert(isnan(p.time));
    fil_positions_free(&p);
    write_run_file(path, 2, 1);
    ck_assert_int_eq(fil_read_positions(path, -1, &p, &err), FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "run.h5: 2 stations, at least 3 needed"));
    /* an HDF5 file without positions */
    H5Fclose(H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    ck_assert_int_eq(fil_read_positions(path, -1, &p, &err), FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "/particles/filament/position/value: missing"));
    /* nor by the checkpoint's reader, which switched the printer off for good */
    char *scene_text, version[64];
    fil_checkpoint *ck;
    ck_assert_int_eq(fil_read_checkpoint(path, NULL, 0, &scene_text, version, &ck, &err),
                     FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "not a run file"));
    ck_assert_int_eq(prints, 0);
    H5E_auto2_t fn;
    void *data;
    H5Eget_auto2(H5E_DEFAULT, &fn, &data);
    ck_assert(fn == count_prints && data == &prints);
    H5Eset_auto2(H5E_DEFAULT, fn0, data0);
    free(dir);
}
END_TEST

/* Running out of memory while reading an initial shape is FIL_ENOMEM, not a
 * truncated shape: the reader runs in a child whose address space is capped a
 * few MB above its size, on a CSV whose stations need more. */
START_TEST(initial_file_out_of_memory_is_an_error)
{
#if defined(__SANITIZE_ADDRESS__)
    return; /* AddressSanitizer needs the address space it reserved */
#endif
    char *dir = tu_tmpdir();
    fil_initial init = {.shape = FIL_SHAPE_FILE};
    const char *path = init.path;
    ck_assert_int_lt(snprintf(init.path, sizeof init.path, "%s/long.csv", dir),
                     (int)sizeof init.path);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    const long lines = 1000000; /* 16 MB of stations */
    for (long i = 0; i < lines; i++) fprintf(f, "%ld,0\n", i);
    ck_assert_int_eq(fclose(f), 0);
    double x[101], y[101];
    pid_t pid = fork();
    ck_assert_int_ge(pid, 0);
    if (pid == 0) {
        long pages = 0;
        FILE *statm = fopen("/proc/self/statm", "r");
        if (!statm || fscanf(statm, "%ld", &pages) != 1) _exit(10);
        fclose(statm);
        rlim_t cap = (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE) + (4u << 20);
        struct rlimit lim = {cap, cap};
        if (setrlimit(RLIMIT_AS, &lim)) _exit(11);
        fil_error err = {0};
        int rc = fil_initial_shape(&init, 1, 100, x, y, &err);
        _exit(rc == FIL_ENOMEM && strstr(err.msg, "out of memory") ? 0 : 20 + rc);
    }
    int status;
    ck_assert_int_eq(waitpid(pid, &status, 0), pid);
    ck_assert_msg(WIFEXITED(status) && WEXITSTATUS(status) == 0, "child: %d", status);
    /* without the cap the same file is a shape */
    fil_error err = {0};
    ck_assert_msg(fil_initial_shape(&init, 1, 100, x, y, &err) == FIL_OK, "%s", err.msg);
    ck_assert(fabs(x[100] - 1) < 1e-12 && y[100] == 0);
    unlink(path);
    free(dir);
}
END_TEST

/* The paper's scenes (configs/paper, run by make figures and make bench)
 * load, and name themselves when they do not. */
START_TEST(paper_scenes_load)
{
    glob_t g;
    ck_assert_msg(glob("configs/paper/*.json", 0, NULL, &g) == 0,
                  "no configs/paper/*.json (run from the repository root)");
    for (size_t i = 0; i < g.gl_pathc; i++) {
        fil_scene sc;
        fil_error err = {0};
        ck_assert_msg(fil_scene_load(g.gl_pathv[i], &sc, NULL, &err) == FIL_OK, "%s: %s",
                      g.gl_pathv[i], err.msg);
        ck_assert(sc.omega > 0 && sc.t_end > 0);
    }
    globfree(&g);
    char *dir = tu_tmpdir(), path[4200];
    snprintf(path, sizeof path, "%s/broken.json", dir);
    tu_write(path, "{\"omega\": 1,");
    fil_scene sc;
    fil_error err = {0};
    ck_assert_int_eq(fil_scene_load(path, &sc, NULL, &err), FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "broken.json:"));
    /* a bad field: the path, then the field */
    snprintf(path, sizeof path, "%s/bad.json", dir);
    tu_write(path, "{\"omega\": -1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1}");
    char *text = (char *)"unchanged";
    ck_assert_int_eq(fil_scene_load(path, &sc, &text, &err), FIL_EINVAL);
    ck_assert_ptr_null(text);
    ck_assert_msg(strstr(err.msg, "bad.json: omega") != NULL, "%s", err.msg);
    /* the text a run file keeps: sorted keys, compact, every digit */
    snprintf(path, sizeof path, "%s/good.json", dir);
    tu_write(path, "{\"t_end\": 0.1, \"initial\": {\"shape\": \"straight\"}, \"omega\": 1}");
    ck_assert_int_eq(fil_scene_load(path, &sc, &text, &err), FIL_OK);
    ck_assert_str_eq(text, "{\"initial\":{\"shape\":\"straight\"},\"omega\":1,"
                           "\"t_end\":0.10000000000000001}");
    free(text);
    free(dir);
}
END_TEST

/* The contact model follows the integrator unless the scene names it
 * (docs/scene.md): the barrier with the implicit step, appendix A's rule
 * with the IMEX step, which cannot take the barrier. */
START_TEST(the_contact_model_follows_the_integrator)
{
    static const struct {
        const char *resolution, *force;
        int barrier;
    } cases[] = {
        {"\"draft\"", "", 1},
        {"\"standard\"", "", 1},
        {"\"paper\"", "", 0},
        {"{\"tol\": 1e-5, \"integrator\": \"implicit\"}", "", 1},
        {"{\"tol\": 1e-5}", "", 0},
        {"{\"M\": 100, \"dt\": 1e-7}", "", 0},
        {"\"standard\"", ", \"contact_force\": \"rule\"", 0},
        {"\"draft\"", ", \"contact_force\": \"barrier\"", 1},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char text[512];
        snprintf(text, sizeof text, "{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, "
                 "\"t_end\": 1, \"resolution\": %s%s}", cases[i].resolution, cases[i].force);
        json_error_t jerr;
        json_t *root = json_loads(text, 0, &jerr);
        ck_assert_msg(root, "case %zu: %s", i, jerr.text);
        fil_scene sc;
        fil_error err = {0};
        ck_assert_msg(fil_scene_from_json(root, &sc, &err) == FIL_OK, "case %zu: %s", i, err.msg);
        ck_assert_msg(sc.contact_barrier == cases[i].barrier, "case %zu (%s): barrier %d", i, text,
                      sc.contact_barrier);
        json_decref(root);
    }
    fil_scene sc;
    fil_scene_defaults(&sc);
    ck_assert_int_eq(sc.contact_barrier, 1);
    fil_scene_fixed_step(&sc, 100, 1e-7);
    ck_assert_int_eq(sc.contact_barrier, 0);
    ck_assert_int_eq(fil_preset("draft", &sc, NULL), FIL_OK);
    ck_assert_int_eq(sc.contact_barrier, 1);
}
END_TEST

Suite *scene_suite(void)
{
    Suite *s = suite_create("scene");
    TCase *tc = tcase_create("scene");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, bad_scenes_name_the_field);
    tcase_add_test(tc, run_writes_h5md_and_never_overwrites);
    tcase_add_test(tc, file_shape_reads_a_run_file);
    tcase_add_test(tc, cli_bad_options_exit_2);
    tcase_add_test(tc, classify_every_snapshot_of_a_run);
    tcase_add_test(tc, paper_scenes_load);
    tcase_add_test(tc, the_contact_model_follows_the_integrator);
    suite_add_tcase(s, tc);
    TCase *pos = tcase_create("positions");
    tcase_add_test(pos, positions_from_csv);
    tcase_add_test(pos, positions_from_run_files);
    tcase_add_test(pos, initial_file_out_of_memory_is_an_error);
    suite_add_tcase(s, pos);
    return s;
}
