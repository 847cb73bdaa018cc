/* Stability at the extremes (docs/validation.md, "Tested envelope"): every
 * scene either runs stably (finite, bounded stretch, energy down) or is
 * refused up front with a message naming the field. */
#include "fil.h"

#include <check.h>
#include <jansson.h>
#include <math.h>
#include <string.h>

/* Parses and runs `text`; returns the parse code (FIL_EINVAL when refused). */
static int run_text(const char *text, fil_result *r, fil_error *err)
{
    json_error_t jerr;
    json_t *root = json_loads(text, 0, &jerr);
    ck_assert_msg(root != NULL, "bad test JSON: %s", jerr.text);
    fil_scene sc;
    int rc = fil_scene_from_json(root, &sc, err);
    json_decref(root);
    if (rc) return rc;
    ck_assert_int_eq(fil_run(&sc, r, NULL, NULL, err), 0);
    return FIL_OK;
}

static void assert_stable(const fil_result *r, double max_stretch, const char *what)
{
    ck_assert_msg(r->status == FIL_RUN_OK || r->status == FIL_RUN_STABLE ||
                      r->status == FIL_RUN_EVOLVING,
                  "%s: %s (%s)",
                  what, fil_status_name(r->status), r->reason);
    ck_assert_msg(isfinite(r->energy) && r->energy <= r->energy_initial + 1e-9 * fabs(r->energy_initial),
                  "%s: energy %g from %g", what, r->energy, r->energy_initial);
    ck_assert_msg(r->max_stretch < max_stretch, "%s: stretch %g", what, r->max_stretch);
    const double *last = r->snap_xy + 2 * (r->M + 1) * (r->n_snap - 1);
    for (size_t i = 0; i < 2 * (r->M + 1); i++) ck_assert(isfinite(last[i]));
}

START_TEST(runs_stably_at_the_extremes)
{
    static const struct { const char *what, *scene; double stretch; } cases[] = {
        {"Omega = 0, t = 1 (1e5 steps)",
         "{\"omega\": 0, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
         " \"resolution\": {\"M\": 100, \"dt\": 1e-5}, \"t_end\": 1}", 1e-4},
        {"Omega = 1e4 to its folded equilibrium",
         "{\"omega\": 1e4, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.01},"
         " \"resolution\": \"standard\", \"t_end\": 1e-4, \"equilibrium\": {}}", 0.2},
        {"F = 1e4",
         "{\"omega\": 0, \"force\": 1e4, \"initial\": {\"shape\": \"sine\", \"mode\": 3,"
         " \"amplitude\": 0.05}, \"resolution\": \"standard\", \"t_end\": 2e-5}", 0.1},
        {"F = 1e4 with Omega = 2500",
         "{\"omega\": 2500, \"force\": 1e4, \"initial\": {\"shape\": \"sine\", \"mode\": 3,"
         " \"amplitude\": 0.05}, \"resolution\": \"standard\", \"t_end\": 2e-5}", 0.1},
        {"delta = 1e-4 (epsilon 0.01) folding",
         "{\"omega\": 2500, \"delta\": 1e-4, \"epsilon\": 0.01, \"initial\": {\"shape\": \"sine\","
         " \"mode\": 1, \"amplitude\": 0.05}, \"resolution\": \"draft\", \"t_end\": 3e-4,"
         " \"equilibrium\": {}}", 0.2},
        {"M = 50, Omega = 0",
         "{\"omega\": 0, \"initial\": {\"shape\": \"beam_mode\", \"mode\": 2, \"amplitude\": 0.05},"
         " \"resolution\": {\"M\": 50, \"dt\": 1e-6}, \"t_end\": 1e-3}", 1e-2 /* (kappa h)^2/6 */},
        {"a hairpin of gap 0.05 (tore at its first step before the tension cap)",
         "{\"omega\": 0, \"initial\": {\"shape\": \"hairpin\", \"gap\": 0.05},"
         " \"resolution\": \"standard\", \"t_end\": 2e-5}", 0.05},
        {"a hairpin of gap 0.04 zipping at Omega = 3500",
         "{\"omega\": 3500, \"initial\": {\"shape\": \"hairpin\", \"gap\": 0.04},"
         " \"resolution\": \"standard\", \"t_end\": 5e-5}", 0.05},
        /* issue "steps limited by accuracy": pulls of 1e4 on hairpins and on
         * a folded accordion hold at the standard preset (the implicit
         * step; measured stretch 2.2%, 2.2%, 1.6%) */
        {"F = 1e4 on a hairpin at Omega = 1e4",
         "{\"omega\": 1e4, \"force\": 1e4, \"initial\": {\"shape\": \"hairpin\"},"
         " \"resolution\": \"standard\", \"t_end\": 1e-4}", 0.05},
        {"F = 1e4 on a hairpin at Omega = 0",
         "{\"omega\": 0, \"force\": 1e4, \"initial\": {\"shape\": \"hairpin\"},"
         " \"resolution\": \"standard\", \"t_end\": 1e-4}", 0.05},
        {"F = 1e4 from t = 5e-5 on the accordion of Omega = 1e4",
         "{\"omega\": 1e4, \"force\": [{\"t\": 0, \"F\": 0}, {\"t\": 5e-5, \"F\": 1e4}],"
         " \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.01},"
         " \"resolution\": \"standard\", \"t_end\": 1e-4}", 0.05},
        {"M = 4000, Omega = 2500",
         "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
         " \"resolution\": {\"M\": 4000, \"dt\": 1e-8}, \"t_end\": 1e-7}", 1e-4},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        fil_result r;
        fil_error err = {0};
        ck_assert_msg(run_text(cases[i].scene, &r, &err) == FIL_OK, "%s refused: %s",
                      cases[i].what, err.msg);
        assert_stable(&r, cases[i].stretch, cases[i].what);
        fil_result_free(&r);
    }
}
END_TEST

START_TEST(refuses_what_it_cannot_hold)
{
    static const struct { const char *scene, *needle; } cases[] = {
        {"{\"omega\": 1e5, \"initial\": {\"shape\": \"straight\"}, \"resolution\": \"paper\", \"t_end\": 1}",
         "omega: 100000 folds at wavelength"},
        {"{\"omega\": 2500, \"delta\": 1e-4, \"initial\": {\"shape\": \"straight\"}, \"resolution\": \"standard\", \"t_end\": 1}",
         "coarser than the contact radius"},
        {"{\"omega\": 2500, \"initial\": {\"shape\": \"straight\"}, \"resolution\": {\"M\": 50, \"dt\": 1e-8}, \"t_end\": 1}",
         "cannot resolve the unstable band"},
        {"{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"resolution\": {\"M\": 100, \"dt\": 1e-5}, \"beta\": 1e6, \"t_end\": 1}",
         "beta"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        fil_result r;
        fil_error err = {0};
        ck_assert_int_eq(run_text(cases[i].scene, &r, &err), FIL_EINVAL);
        ck_assert_msg(strstr(err.msg, cases[i].needle) != NULL, "'%s' lacks '%s'", err.msg,
                      cases[i].needle);
    }
}
END_TEST

Suite *extremes_suite(void)
{
    Suite *s = suite_create("extremes");
    TCase *tc = tcase_create("extremes");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, runs_stably_at_the_extremes);
    tcase_add_test(tc, refuses_what_it_cannot_hold);
    suite_add_tcase(s, tc);
    return s;
}
