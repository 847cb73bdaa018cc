/* Ensemble statistics (analysis/stats.c, catalogue stats): Wilson score
 * intervals against the formula worked by hand, class and loop probabilities
 * of a synthetic catalogue written with the catalogue API, and the same
 * statistics from the same seeds run twice. */
#include "cat.h"
#include "testutil.h"

#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Wilson at 95 % (z = 1.959964, z^2 = 3.841459) for 3 of 10, by hand:
 * centre = (0.3 + z^2/20) / (1 + z^2/10) = 0.492073 / 1.384146 = 0.355506,
 * half = z / 1.384146 * sqrt(0.3 * 0.7 / 10 + z^2 / 400) = 1.416010 * 0.174939
 *      = 0.247716, so [0.107790, 0.603222]. For 0 of 10 the upper end is
 * z^2 / (n + z^2) = 3.841459 / 13.841459 = 0.277533. */
START_TEST(test_wilson_by_hand)
{
    cat_proportion p;
    ck_assert_int_eq(cat_wilson(3, 10, 0.95, &p, NULL), CAT_OK);
    ck_assert_double_eq_tol(p.p, 0.3, 1e-15);
    ck_assert_double_eq_tol(p.lo, 0.107790, 2e-6);
    ck_assert_double_eq_tol(p.hi, 0.603222, 2e-6);
    ck_assert_int_eq(cat_wilson(0, 10, 0.95, &p, NULL), CAT_OK);
    ck_assert(p.lo == 0);
    ck_assert_double_eq_tol(p.hi, 0.277533, 2e-6);
    ck_assert_int_eq(cat_wilson(10, 10, 0.95, &p, NULL), CAT_OK);
    ck_assert(p.hi == 1);
    ck_assert_double_eq_tol(p.lo, 1 - 0.277533, 2e-6);
    /* A higher confidence widens the interval. */
    cat_proportion q;
    ck_assert_int_eq(cat_wilson(3, 10, 0.99, &q, NULL), CAT_OK);
    ck_assert(q.lo < 0.107790 && q.hi > 0.603222);
    /* No trials: no estimate, the whole interval. */
    ck_assert_int_eq(cat_wilson(0, 0, 0.95, &p, NULL), CAT_OK);
    ck_assert(isnan(p.p) && p.lo == 0 && p.hi == 1);

    cat_error err = {0};
    ck_assert_int_eq(cat_wilson(3, 10, 1, &p, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "confidence"));
    ck_assert_int_eq(cat_wilson(3, 10, 0, &p, NULL), CAT_EINVAL);
    ck_assert_int_eq(cat_wilson(3, 10, NAN, &p, NULL), CAT_EINVAL);
    ck_assert_int_eq(cat_wilson(11, 10, 0.95, &p, NULL), CAT_EINVAL);
}
END_TEST

/* Every k of n at several n and levels: the interval lies in [0, 1] and
 * holds the estimate. */
START_TEST(test_wilson_bounds)
{
    static const double levels[] = {0.5, 0.9, 0.95, 0.999};
    for (size_t n = 1; n <= 60; n++)
        for (size_t k = 0; k <= n; k++)
            for (size_t l = 0; l < sizeof levels / sizeof levels[0]; l++) {
                cat_proportion p;
                ck_assert_int_eq(cat_wilson(k, n, levels[l], &p, NULL), CAT_OK);
                ck_assert(0 <= p.lo && p.lo <= p.p && p.p <= p.hi && p.hi <= 1);
            }
}
END_TEST

/* The synthetic ensemble: two (Omega, F) groups of 10 stable or diverged
 * seeds each, then 4 seeds of the first group that are not stable. Group
 * (1000, 0): 3 accordions of 4 loops, 5 of 5, 1 loop, 1 diverged; then 2
 * racquets of 1 loop at an unprobed rest, 1 wavy shape still evolving and 1
 * failed run. Group (2500, 300): 10 accordions of 5 loops. */
#define NSYNTHETIC 24

static void synthetic_row(int i, cat_row *r)
{
    memset(r, 0, sizeof *r);
    snprintf(r->run_id, sizeof r->run_id, "%016x", 0x5a000 + i);
    int g = i / 10 == 1, j = i < 20 ? i % 10 : i - 10;
    r->omega = g ? 2500 : 1000;
    r->force = g ? 300 : 0;
    r->delta = 0.01;
    snprintf(r->shape, sizeof r->shape, "straight");
    snprintf(r->preset, sizeof r->preset, "draft");
    r->M = 100;
    r->seed = j;
    static const char *const late_class[] = {"racquet", "racquet", "wavy", ""};
    static const char *const late_status[] = {"rest", "rest", "evolving", "failed"};
    const char *cls = i >= 20 ? late_class[i - 20] : g || j < 8 ? "accordion" : j == 8 ? "loop" : "";
    const char *status = i >= 20 ? late_status[i - 20] : *cls ? "stable" : "diverged";
    snprintf(r->class_name, sizeof r->class_name, "%s", cls);
    snprintf(r->status, sizeof r->status, "%s", status);
    r->loops = i >= 20 ? i < 22 : g ? 5 : j < 3 ? 4 : j < 8 ? 5 : j == 8;
    r->energy_final = *cls ? -2800 - j : NAN;
    r->t_rest = !strcmp(status, "stable") || !strcmp(status, "rest") ? 1e-3 : NAN;
    r->probes = !strcmp(status, "stable");
}

/* Removes a test's directory and everything in it. */
static void remove_tree(const char *dir)
{
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
}

/* The catalogue's path, in a fresh directory (*dir). */
static char *synthetic_catalogue(char **dir)
{
    char *path = malloc(4096);
    *dir = tu_tmpdir();
    snprintf(path, 4096, "%s/ensemble.h5", *dir);
    cat_catalogue *cat;
    cat_error err = {0};
    ck_assert_msg(cat_create(path, "v-test", "{}", 0, &cat, &err) == CAT_OK, "%s", err.msg);
    for (int i = 0; i < NSYNTHETIC; i++) {
        cat_run run = {0};
        synthetic_row(i, &run.row);
        ck_assert_msg(cat_append(cat, &run, &err) == CAT_OK, "%s", err.msg);
    }
    ck_assert_int_eq(cat_close(cat, &err), CAT_OK);
    return path;
}

static char *stats(const char *path, const char *args, int want_rc)
{
    char cmd[8192], *out, *err;
    snprintf(cmd, sizeof cmd, "%s stats %s %s", tu_bin("catalogue"), path, args);
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == want_rc, "%s: exit %d: %s", cmd, rc, err);
    free(err);
    return out;
}

/* Sums the "p" of every member of a probability field and checks each one's
 * interval; returns the sum of the "k". */
static json_int_t check_field(const json_t *field, json_int_t n, double *psum)
{
    const char *name;
    json_t *v;
    json_int_t ksum = 0;
    *psum = 0;
    json_object_foreach((json_t *)field, name, v) {
        double p = json_real_value(json_object_get(v, "p")),
               lo = json_real_value(json_object_get(v, "lo")),
               hi = json_real_value(json_object_get(v, "hi"));
        json_int_t k = json_integer_value(json_object_get(v, "k"));
        ck_assert_int_eq(json_integer_value(json_object_get(v, "n")), n);
        ck_assert_double_eq_tol(p, (double)k / (double)n, 1e-15);
        ck_assert_msg(0 <= lo && lo <= p && p <= hi && hi <= 1, "%s: %g not in [%g, %g]", name,
                      p, lo, hi);
        *psum += p;
        ksum += k;
    }
    return ksum;
}

/* The k of outcome `name` in a probability field. */
static json_int_t count_of(const json_t *field, const char *name)
{
    return json_integer_value(json_object_get(json_object_get(field, name), "k"));
}

START_TEST(test_synthetic_ensemble)
{
    char *dir, *path = synthetic_catalogue(&dir), *out = stats(path, "--by omega,force --json", 0);
    json_t *j = tu_json(out), *groups = json_object_get(j, "groups");
    ck_assert_double_eq(json_real_value(json_object_get(j, "confidence")), 0.95);
    /* By default the stable runs only: 9 of group (1000, 0), 10 of the other. */
    ck_assert_str_eq(json_string_value(json_object_get(j, "selection")), "stable");
    ck_assert_int_eq(json_integer_value(json_object_get(j, "runs")), NSYNTHETIC);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "rows_used")), 19);
    json_t *st = json_object_get(j, "statuses");
    static const struct { const char *name; json_int_t n; } want_st[] = {
        {"stable", 19}, {"rest", 2}, {"evolving", 1}, {"diverged", 1}, {"failed", 1}};
    ck_assert_int_eq(json_object_size(st), 5);
    const char *name;
    json_t *v;
    size_t k = 0;
    json_object_foreach(st, name, v) { /* in the catalogue's order of statuses */
        ck_assert_str_eq(name, want_st[k].name);
        ck_assert_int_eq(json_integer_value(v), want_st[k].n);
        k++;
    }
    ck_assert_int_eq(json_array_size(groups), 2);
    for (size_t g = 0; g < 2; g++) {
        json_t *grp = json_array_get(groups, g);
        double psum;
        json_int_t runs = g ? 10 : 9;
        ck_assert_int_eq(json_integer_value(json_object_get(grp, "runs")), runs);
        ck_assert_int_eq(json_array_size(json_object_get(grp, "varies")), 0);
        ck_assert_int_eq(check_field(json_object_get(grp, "class_probability"), runs, &psum),
                         runs);
        ck_assert_double_eq_tol(psum, 1, 1e-12);
        ck_assert_int_eq(check_field(json_object_get(grp, "loops_probability"), runs, &psum),
                         runs);
        ck_assert_double_eq_tol(psum, 1, 1e-12);
    }
    /* (1000, 0): 4 loops in 3 of the 9 stable runs, all of them classified. */
    json_t *g0 = json_array_get(groups, 0);
    json_t *four = json_object_get(json_object_get(g0, "loops_probability"), "4");
    cat_proportion want;
    ck_assert_int_eq(cat_wilson(3, 9, 0.95, &want, NULL), CAT_OK);
    ck_assert_double_eq_tol(json_real_value(json_object_get(four, "lo")), want.lo, 1e-15);
    ck_assert_double_eq_tol(json_real_value(json_object_get(four, "hi")), want.hi, 1e-15);
    json_t *cls = json_object_get(g0, "class_probability");
    ck_assert_int_eq(count_of(cls, "accordion"), 8);
    ck_assert_int_eq(count_of(cls, "loop"), 1);
    ck_assert_int_eq(count_of(cls, "racquet"), 0);
    ck_assert_int_eq(count_of(cls, "unclassified"), 0);
    /* Every count from the least (1) to the most (5) loops, seen or not. */
    ck_assert_int_eq(json_object_size(json_object_get(g0, "loops_probability")), 5);
    json_decref(j);
    free(out);

    /* --all adds the rests and the evolving run, never the diverged or failed. */
    out = stats(path, "--by omega,force --json --all", 0);
    j = tu_json(out);
    ck_assert_str_eq(json_string_value(json_object_get(j, "selection")), "all");
    ck_assert_int_eq(json_integer_value(json_object_get(j, "rows_used")), 22);
    g0 = json_array_get(json_object_get(j, "groups"), 0);
    ck_assert_int_eq(json_integer_value(json_object_get(g0, "runs")), 12);
    double psum;
    cls = json_object_get(g0, "class_probability");
    ck_assert_int_eq(check_field(cls, 12, &psum), 12);
    ck_assert_double_eq_tol(psum, 1, 1e-12);
    ck_assert_int_eq(count_of(cls, "accordion"), 8);
    ck_assert_int_eq(count_of(cls, "racquet"), 2);
    ck_assert_int_eq(count_of(cls, "wavy"), 1);
    ck_assert_int_eq(count_of(cls, "unclassified"), 0);
    json_t *loops = json_object_get(g0, "loops_probability");
    ck_assert_int_eq(json_object_size(loops), 6); /* 0 (wavy) to 5 */
    ck_assert_int_eq(count_of(loops, "1"), 3);
    ck_assert_int_eq(cat_wilson(3, 12, 0.95, &want, NULL), CAT_OK);
    ck_assert_double_eq_tol(json_real_value(json_object_get(json_object_get(loops, "4"), "hi")),
                            want.hi, 1e-15);
    ck_assert_int_eq(
        json_integer_value(json_object_get(json_array_get(json_object_get(j, "groups"), 1), "runs")),
        10);
    json_decref(j);
    free(out);

    /* One group over both set-ups: flagged, still summing to one. */
    out = stats(path, "--json --confidence 0.9", 0);
    j = tu_json(out);
    json_t *grp = json_array_get(json_object_get(j, "groups"), 0);
    json_t *varies = json_object_get(grp, "varies");
    ck_assert_int_eq(json_array_size(varies), 2);
    ck_assert_str_eq(json_string_value(json_array_get(varies, 0)), "omega");
    ck_assert_str_eq(json_string_value(json_array_get(varies, 1)), "force");
    ck_assert_int_eq(check_field(json_object_get(grp, "class_probability"), 19, &psum), 19);
    ck_assert_double_eq_tol(psum, 1, 1e-12);
    json_t *acc = json_object_get(json_object_get(grp, "class_probability"), "accordion");
    ck_assert_int_eq(cat_wilson(18, 19, 0.9, &want, NULL), CAT_OK);
    ck_assert_double_eq_tol(json_real_value(json_object_get(acc, "lo")), want.lo, 1e-15);
    json_decref(j);
    free(out);

    /* The table: the selection first, one row per seen outcome. */
    out = stats(path, "--by omega,force", 0);
    ck_assert_ptr_nonnull(strstr(out, "selection: stable, 19 of 24 runs (stable 19, rest 2, "
                                      "evolving 1, diverged 1, failed 1)\n"));
    ck_assert_ptr_nonnull(strstr(out, "class_probability (runs, p, 95% Wilson score interval)"));
    ck_assert_ptr_nonnull(strstr(out, "accordion         8/9      0.889"));
    ck_assert_ptr_null(strstr(out, "racquet"));
    ck_assert_ptr_null(strstr(out, "not an ensemble"));
    free(out);
    out = stats(path, "--by omega,force --all", 0);
    ck_assert_ptr_nonnull(strstr(out, "selection: all, 22 of 24 runs"));
    ck_assert_ptr_nonnull(strstr(out, "racquet           2/12     0.167"));
    free(out);
    out = stats(path, "", 0);
    ck_assert_ptr_nonnull(strstr(out, "omega, force (not an ensemble of seeds"));
    free(out);

    out = stats(path, "--confidence 1", 2);
    free(out);
    out = stats(path, "--confidence 95", 2);
    free(out);
    out = stats(path, "--all=yes", 2);
    free(out);
    free(path);
    remove_tree(dir);
    free(dir);
}
END_TEST

/* The selections on the same rows, without a file. */
START_TEST(test_selection)
{
    size_t stable = 0, shaped = 0;
    for (int i = 0; i < NSYNTHETIC; i++) {
        cat_row r;
        synthetic_row(i, &r);
        stable += (size_t)cat_row_selected(&r, CAT_SELECT_STABLE);
        shaped += (size_t)cat_row_selected(&r, CAT_SELECT_SHAPED);
    }
    ck_assert_int_eq(stable, 19);
    ck_assert_int_eq(shaped, 22);
    cat_row r;
    synthetic_row(0, &r);
    snprintf(r.status, sizeof r.status, "equilibrium"); /* legacy: an uncertified rest */
    ck_assert(!cat_row_selected(&r, CAT_SELECT_STABLE) && cat_row_selected(&r, CAT_SELECT_SHAPED));
    snprintf(r.status, sizeof r.status, "finished");
    ck_assert(!cat_row_selected(&r, CAT_SELECT_STABLE) && !cat_row_selected(&r, CAT_SELECT_SHAPED));
    for (int s = 0; s < CAT_NSTATUS; s++)
        ck_assert_int_eq(cat_status_from_name(cat_status_name(s)), s);
    ck_assert_ptr_null(cat_status_name(CAT_NSTATUS));
    ck_assert_int_eq(cat_status_from_name("finished"), -1);
}
END_TEST

/* The library on the same rows, without a file. */
START_TEST(test_ensemble_library)
{
    cat_row rows[20];
    const cat_row *ptr[20];
    for (int i = 0; i < 20; i++) {
        synthetic_row(i, &rows[i]);
        ptr[i] = &rows[i];
    }
    cat_ensemble e;
    ck_assert_int_eq(cat_ensemble_stats(ptr, 10, 0.95, &e, NULL), CAT_OK);
    ck_assert_int_eq(e.runs, 10);
    ck_assert_int_eq(e.shaped, 9);
    double sum = 0;
    for (int c = 0; c <= CAT_NCLASSES; c++) sum += e.classes[c].p;
    ck_assert_double_eq_tol(sum, 1, 1e-12);
    ck_assert_int_eq(e.classes[CAT_NCLASSES].k, 1);
    ck_assert_int_eq(e.loops_min, 1);
    ck_assert_int_eq(e.nloops, 5);
    ck_assert_int_eq(e.loops[4].k, 5); /* 5 loops */
    ck_assert_int_eq(e.loops[1].k, 0); /* 2 loops: never */
    ck_assert_int_eq(e.nvaries, 0);
    cat_ensemble_free(&e);
    ck_assert_int_eq(cat_ensemble_stats(ptr + 5, 10, 0.95, &e, NULL), CAT_OK);
    ck_assert_int_eq(e.nvaries, 2);
    cat_ensemble_free(&e);
    /* An empty group: no estimate, no loop counts. */
    ck_assert_int_eq(cat_ensemble_stats(ptr, 0, 0.95, &e, NULL), CAT_OK);
    ck_assert(isnan(e.classes[0].p));
    ck_assert_int_eq(e.nloops, 0);
    cat_ensemble_free(&e);
    ck_assert_int_eq(cat_ensemble_stats(ptr, 10, 1.5, &e, NULL), CAT_EINVAL);
}
END_TEST

/* Four noise seeds of a straight filament at Omega = 2500 (draft, with the
 * rest stop, to t = 1e-4: folded, not yet at rest), swept twice into two
 * catalogues: the statistics are the same to the last digit, energies
 * included. */
START_TEST(test_same_seeds_same_statistics)
{
    char *dir = tu_tmpdir(), cfg[4200], cmd[16384], *out[2];
    snprintf(cfg, sizeof cfg, "%s/ensemble.json", dir);
    tu_write(cfg, "{\"base\": {\"omega\": 2500, \"resolution\": \"draft\", \"t_end\": 1e-4,\n"
                  "          \"equilibrium\": {},\n"
                  "          \"initial\": {\"shape\": \"straight\", \"noise\": 0.01, "
                  "\"noise_modes\": 16}},\n"
                  " \"grid\": {\"seed\": {\"from\": 0, \"to\": 3, \"count\": 4}},\n"
                  " \"output\": \"unused.h5\"}\n");
    for (int r = 0; r < 2; r++) {
        /* Open MPI's own allocations look like leaks to a sanitizer build. */
        snprintf(cmd, sizeof cmd,
                 "cd %s && ASAN_OPTIONS=detect_leaks=0 %s -q %s -o run%d.h5 >/dev/null", dir,
                 tu_bin("sweep"), cfg, r);
        ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
        snprintf(cmd, sizeof cmd, "%s/run%d.h5", dir, r);
        out[r] = stats(cmd, "--by omega,force --json --all", 0);
    }
    ck_assert_str_eq(out[0], out[1]);
    json_t *j = tu_json(out[0]), *g = json_array_get(json_object_get(j, "groups"), 0);
    ck_assert_int_eq(json_integer_value(json_object_get(g, "runs")), 4);
    ck_assert_int_eq(json_array_size(json_object_get(g, "varies")), 0);
    double psum;
    ck_assert_int_eq(check_field(json_object_get(g, "class_probability"), 4, &psum), 4);
    ck_assert_double_eq_tol(psum, 1, 1e-12);
    json_decref(j);
    free(out[0]), free(out[1]);
    /* Without --all, the stable ones among them (whichever they are). */
    out[0] = stats(cmd, "--json", 0);
    j = tu_json(out[0]);
    json_int_t stable =
        json_integer_value(json_object_get(json_object_get(j, "statuses"), "stable"));
    ck_assert_int_eq(json_integer_value(json_object_get(j, "rows_used")), stable);
    json_decref(j);
    free(out[0]);
    remove_tree(dir);
    free(dir);
}
END_TEST

Suite *stats_suite(void)
{
    Suite *s = suite_create("stats");
    TCase *lib = tcase_create("wilson");
    tcase_add_test(lib, test_wilson_by_hand);
    tcase_add_test(lib, test_wilson_bounds);
    tcase_add_test(lib, test_ensemble_library);
    tcase_add_test(lib, test_selection);
    suite_add_tcase(s, lib);
    TCase *cli = tcase_create("cli");
    tcase_set_timeout(cli, 300); /* two sweeps of four draft runs, ~7 s each */
    tcase_add_test(cli, test_synthetic_ensemble);
    tcase_add_test(cli, test_same_seeds_same_statistics);
    suite_add_tcase(s, cli);
    return s;
}
