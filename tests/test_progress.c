/* A run you can watch: `filament run`'s progress lines when stderr is not a
 * terminal (a batch job's log), -q, the time-left estimate; and outputs
 * checked before any work, by `filament run` and `sweep`. */
#include "base.h"
#include "testutil.h"

#include <check.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* A straight-ish filament below the threshold: it rests at once, and the
 * stability probe starts at t ~ 7.6e-4 (draft, about 1.5 s to 1e-3). */
static const char probing_scene[] =
    "{\"omega\": 50, \"initial\": {\"shape\": \"sine\", \"mode\": 2, \"amplitude\": 0.02},"
    " \"resolution\": \"draft\", \"t_end\": 1e-3, \"equilibrium\": {}}";

/* Fig. 5a at the paper preset (configs/paper/fig5a-pi.json): minutes of work
 * before its first snapshot. The wall-time limit only bounds this test if
 * the checks ever come after the run. */
static const char fig5a_paper[] =
    "{\"omega\": 2500, \"force\": 0, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
    " \"amplitude\": 0.05}, \"resolution\": \"paper\", \"t_end\": 0.01,"
    " \"output\": {\"every\": 1e-4}, \"limits\": {\"wall_s\": 5}}";

static char *scene_file(const char *dir, const char *name, const char *text)
{
    char *path = malloc(4096);
    snprintf(path, 4096, "%s/%s", dir, name);
    tu_write(path, text);
    return path;
}

static int count(const char *text, const char *needle)
{
    int n = 0;
    for (const char *p = text; (p = strstr(p, needle)); p += strlen(needle)) n++;
    return n;
}

START_TEST(progress_lines_when_stderr_is_a_file)
{
    char *dir = tu_tmpdir(), *scene = scene_file(dir, "probe.json", probing_scene);
    char cmd[8192], path[4200], *out, *err;
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/run.h5 --progress-every 0.01", tu_bin("filament"),
             scene, dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    int lines = count(err, "filament run: t = ");
    ck_assert_msg(lines >= 5, "%d progress lines: %s", lines, err);
    /* every line has every field; no terminal bar in a file */
    ck_assert_int_eq(count(err, "% of 0.001), "), lines);
    ck_assert_int_eq(count(err, " steps, dt "), lines);
    ck_assert_int_eq(count(err, ", energy "), lines);
    ck_assert_int_eq(count(err, ", stretch "), lines);
    ck_assert_int_eq(count(err, " elapsed, "), lines);
    ck_assert_int_eq(count(err, "time left unknown\n"), lines); /* all within its first 5 s */
    ck_assert_msg(count(err, ", probing, ") >= 1, "no line during the probe: %s", err);
    ck_assert_ptr_null(strchr(err, '\r'));
    free(out);
    free(err);

    /* the default spacing, 10 s, is longer than the run; -q is silent */
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/run.h5 --force", tu_bin("filament"), scene, dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    ck_assert_int_eq(count(err, "filament run: t = "), 0);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/run.h5 --force -q --progress-every 0",
             tu_bin("filament"), scene, dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    ck_assert_int_eq(count(err, "filament run: t = "), 0);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/x.h5 --progress-every -1", tu_bin("filament"),
             scene, dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "--progress-every"));
    snprintf(path, sizeof path, "%s/x.h5", dir);
    ck_assert_int_eq(access(path, F_OK), -1);
    free(out);
    free(err);
    free(scene);
    free(dir);
}
END_TEST

/* Seconds in "8.5s", "42s", "3m07s", "1h05m". */
static double seconds(const char *text)
{
    double a = 0, b = 0;
    if (sscanf(text, "%lfh%lfm", &a, &b) == 2) return 3600 * a + 60 * b;
    if (sscanf(text, "%lfm%lfs", &a, &b) == 2) return 60 * a + b;
    return atof(text);
}

START_TEST(time_left_is_the_recent_rate)
{
    /* a fixed step out of contact: the rate is steady, so the estimate made
     * after 5 s of history must come close to the time the run then took */
    char *dir = tu_tmpdir();
    char *scene = scene_file(dir, "steady.json",
                             "{\"omega\": 50, \"initial\": {\"shape\": \"sine\", \"mode\": 2,"
                             " \"amplitude\": 0.02}, \"resolution\": \"draft\", \"t_end\": 6e-3}");
    char cmd[8192], *out, *err;
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/run.h5 --progress-every 0.5 --json",
             tu_bin("filament"), scene, dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    json_t *o = tu_json(out);
    double wall = json_real_value(json_object_get(o, "wall_s"));
    json_decref(o);
    int estimates = 0;
    for (const char *p = err; (p = strstr(p, " elapsed, ")); p++) {
        const char *start = p;
        while (start > err && start[-1] != ' ') start--;
        double elapsed = seconds(start);
        const char *left = p + strlen(" elapsed, ");
        if (!strncmp(left, "time left unknown", 17)) {
            ck_assert_msg(elapsed < 5.5, "no estimate after %g s: %s", elapsed, err);
            continue;
        }
        ck_assert_msg(*left == '~', "'%.40s'", left);
        double estimate = seconds(left + 1), actual = wall - elapsed;
        estimates++;
        ck_assert_msg(estimate < 2 * actual + 1 && actual < 2 * estimate + 1,
                      "at %g s: estimated %g s left, took %g s", elapsed, estimate, actual);
    }
    ck_assert_msg(wall < 6 || estimates > 0, "a run of %g s without an estimate: %s", wall, err);
    free(out);
    free(err);
    free(scene);
    free(dir);
}
END_TEST

static long file_size(const char *path)
{
    struct stat sb;
    return stat(path, &sb) ? -1 : (long)sb.st_size;
}

/* The one duration format of the run's and the sweep's progress: a tenth
 * of a second below 10 s (the default sweep's last runs take 0.1 to 0.5 s,
 * and "~2s" for 0.9 s read as twice the time left), whole seconds rounded
 * before minutes are split off. */
START_TEST(durations_read_as_people_read_them)
{
    const struct { double s; const char *text; } cases[] = {
        {0.94, "0.9s"}, {9.96, "10.0s"}, {42.4, "42s"}, {59.6, "1m00s"}, {299.7, "5m00s"},
        {7530, "2h05m"}, {2e6, "23 days"}, {-1, "?"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        char buf[32];
        base_format_duration(cases[k].s, buf, sizeof buf);
        ck_assert_msg(strcmp(buf, cases[k].text) == 0, "%g s: \"%s\", not \"%s\"", cases[k].s,
                      buf, cases[k].text);
    }
}
END_TEST

START_TEST(bad_run_output_is_refused_before_the_first_step)
{
    char *dir = tu_tmpdir(), *scene = scene_file(dir, "fig5a.json", fig5a_paper);
    char existing[4200], afile[4200];
    snprintf(existing, sizeof existing, "%s/existing.h5", dir);
    snprintf(afile, sizeof afile, "%s/afile", dir);
    tu_write(existing, "keep me\n");
    tu_write(afile, "x\n");
    static const struct { const char *out, *needle; } cases[] = {
        {"missing/run.h5", "missing/run.h5: its folder missing does not exist"},
        {"existing.h5", "existing.h5: exists (use --force"},
        {"afile/run.h5", "afile/run.h5: afile is not a folder"},
        {"./", "./: is a folder"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char cmd[8192], *out, *err;
        snprintf(cmd, sizeof cmd, "cd %s && %s run %s -o %s", dir, tu_bin("filament"), scene,
                 cases[i].out);
        double t0 = base_now_s();
        int rc = tu_run(cmd, &out, &err);
        double took = base_now_s() - t0;
        ck_assert_msg(rc == 2, "-o %s: exit %d (%s)", cases[i].out, rc, err);
        ck_assert_msg(strstr(err, cases[i].needle), "-o %s: '%s' lacks '%s'", cases[i].out, err,
                      cases[i].needle);
        ck_assert_msg(took < 1, "-o %s: refused after %.2f s", cases[i].out, took);
        free(out);
        free(err);
    }
    ck_assert_int_eq(file_size(existing), 8);
    if (geteuid() != 0) { /* root writes anywhere */
        char ro[4200], cmd[8192], *out, *err;
        snprintf(ro, sizeof ro, "%s/ro", dir);
        ck_assert_int_eq(mkdir(ro, 0555), 0);
        snprintf(cmd, sizeof cmd, "%s run %s -o %s/run.h5", tu_bin("filament"), scene, ro);
        ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
        ck_assert_ptr_nonnull(strstr(err, "is not writable"));
        free(out);
        free(err);
    }
    free(scene);
    free(dir);
}
END_TEST

START_TEST(bad_sweep_output_is_refused_before_any_run)
{
    char *dir = tu_tmpdir();
    char *cfg = scene_file(dir, "sweep.json",
                           "{\"base\": {\"omega\": 2500, \"initial\": {\"shape\": \"sine\","
                           " \"mode\": 1, \"amplitude\": 0.05}, \"resolution\": \"paper\","
                           " \"t_end\": 0.01, \"limits\": {\"wall_s\": 5}},"
                           " \"grid\": {\"omega\": [2000, 2500]}, \"output\": \"cat.h5\"}");
    char afile[4200];
    snprintf(afile, sizeof afile, "%s/afile", dir);
    tu_write(afile, "x\n");
    static const struct { const char *out, *needle; } cases[] = {
        {"afile/cat.h5", "afile is not a folder"},
        {"afile/sub/cat.h5", "afile is not a folder"},
        {".", ".: is a folder, not a catalogue"},
        {"afile", "afile: exists and is not a readable catalogue"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char cmd[8192], *out, *err;
        snprintf(cmd, sizeof cmd, "cd %s && %s %s -o %s", dir, tu_bin("sweep"), cfg, cases[i].out);
        double t0 = base_now_s();
        int rc = tu_run(cmd, &out, &err);
        double took = base_now_s() - t0;
        ck_assert_msg(rc == 2, "-o %s: exit %d (%s)", cases[i].out, rc, err);
        ck_assert_msg(strstr(err, cases[i].needle), "-o %s: '%s' lacks '%s'", cases[i].out, err,
                      cases[i].needle);
        ck_assert_msg(took < 3, "-o %s: refused after %.2f s", cases[i].out, took);
        free(out);
        free(err);
    }
    char parts[4200];
    snprintf(parts, sizeof parts, "%s/..parts", dir);
    ck_assert_int_eq(access(parts, F_OK), -1);
    free(cfg);
    free(dir);
}
END_TEST

Suite *progress_suite(void)
{
    Suite *s = suite_create("progress");
    TCase *tc = tcase_create("progress");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, progress_lines_when_stderr_is_a_file);
    tcase_add_test(tc, time_left_is_the_recent_rate);
    tcase_add_test(tc, durations_read_as_people_read_them);
    tcase_add_test(tc, bad_run_output_is_refused_before_the_first_step);
    tcase_add_test(tc, bad_sweep_output_is_refused_before_any_run);
    suite_add_tcase(s, tc);
    return s;
}
