/* Scenes and the `filament run` command: strict validation with JSON paths
 * (exit 2), the H5MD run file, no overwriting. */
#include "fil.h"
#include "testutil.h"

#include <check.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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
        {"{\"omega\": 1, \"initial\": {\"shape\": \"sine\", \"amplitude\": 0.1}, \"t_end\": 1}", "initial.mode: missing"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"sine\", \"mode\": 0, \"amplitude\": 0.1}, \"t_end\": 1}", "initial.mode: 0"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"blob\"}, \"t_end\": 1}", "initial.shape: \"blob\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\", \"k\": 3}, \"t_end\": 1}", "initial.k: unknown field"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"fine\"}", "resolution: unknown preset \"fine\""},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": {\"M\": 4, \"dt\": 1e-8}}", "resolution.M: 4"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"force\": [{\"t\": 0, \"F\": 1}, {\"t\": 0, \"F\": 2}]}", "force[1].t"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"beta\": 1e9}", "beta: "},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"output\": {\"every\": true}}", "output.every: true is not a number"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"file\", \"path\": \"/nonexistent/x.csv\"}, \"t_end\": 1}", "/nonexistent/x.csv"},
        {"{\"omega\": 1,", "scene.json:"},
        {"{\"omega\": 2e4, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"draft\"}", "resolution.M: 100 cannot resolve"},
        {"{\"omega\": 1e5, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"resolution\": \"paper\"}", "omega: 100000 folds at wavelength"},
        {"{\"omega\": 2500, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"epsilon\": 0.005, \"resolution\": \"draft\"}", "coarser than the contact radius"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"tension\": \"lazy\"}", "tension: must be"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"refine\": 17}", "refine: 17 is out of range"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_step\": 0}", "contact_step: 0 is out of range (0, 1]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"contact_step\": 2}", "contact_step: 2 is out of range (0, 1]"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"refine\": \"fine\"}", "refine: \"fine\" is not a number"},
        {"{\"omega\": 1, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1, \"epsilon\": 0.0005, \"refine\": 16}", "refine: 16 stations per epsilon = 0.0005 needs M = 32000 in contact, above 20000"},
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
    suite_add_tcase(s, tc);
    return s;
}
