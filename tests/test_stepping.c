/* Time stepping: the error-controlled mode (resolution.tol) against the
 * fixed-step scheme it must converge to, its scene syntax, the run loop's
 * landing on t_end, and the grid in contact the presets refine to. */
#include "fil.h"
#include "testutil.h"

#include <check.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static int parse(const char *text, fil_scene *sc, fil_error *err)
{
    json_error_t jerr;
    json_t *root = json_loads(text, 0, &jerr);
    ck_assert_msg(root != NULL, "bad test JSON: %s", jerr.text);
    int rc = fil_scene_from_json(root, sc, err);
    json_decref(root);
    return rc;
}

/* Fig. 5a's seed before first contact (t = 5e-5) at M = 100 */
static void smooth_scene(fil_scene *sc)
{
    fil_error err;
    ck_assert_int_eq(parse("{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
                           " \"amplitude\": 0.05}, \"resolution\": {\"tol\": 1e-10, \"M\": 100},"
                           " \"t_end\": 5e-5}",
                           sc, &err),
                     FIL_OK);
}

/* RMS distance between the final stations of two runs on the same grid */
static double distance(const fil_result *a, const fil_result *b)
{
    const size_t n = a->M + 1;
    const double *p = a->snap_xy + 2 * n * (a->n_snap - 1), *q = b->snap_xy + 2 * n * (b->n_snap - 1);
    double acc = 0.0;
    for (size_t i = 0; i < 2 * n; i++) acc += (p[i] - q[i]) * (p[i] - q[i]);
    return sqrt(acc / (double)n);
}

START_TEST(error_control_converges_to_the_fixed_step_reference)
{
    /* The reference: fixed steps of 2e-9 with the penalty the error control
     * uses (beta = 0.25 over its largest step, here the physical cap
     * 1.28e-7), so that both solve the same equations. Measured errors at
     * tol = 1e-10, 1e-11, 1e-12: 2.2e-5, 4.9e-6, 1.1e-6 with 1682, 3590,
     * 7696 steps: the global error goes as tol^0.66 (2/3 for a local error
     * per step of order 3) and as (mean step)^2. */
    fil_scene sc;
    fil_error err;
    smooth_scene(&sc);
    fil_scene ref = sc;
    ref.tol = 0.0;
    ref.dt = 2e-9;
    ref.beta = 0.25 / 1.28e-7;
    fil_result rr, r[3];
    ck_assert_int_eq(fil_run(&ref, &rr, NULL, NULL, &err), FIL_OK);
    ck_assert_int_eq(rr.steps_rejected, 0);
    const double tols[3] = {1e-10, 1e-11, 1e-12};
    double e[3];
    for (int k = 0; k < 3; k++) {
        sc.tol = tols[k];
        ck_assert_int_eq(fil_run(&sc, &r[k], NULL, NULL, &err), FIL_OK);
        ck_assert_int_eq(r[k].status, FIL_RUN_OK);
        ck_assert_msg(r[k].steps_rejected * 100 < r[k].steps, "tol %g: %ld of %ld rejected",
                      tols[k], r[k].steps_rejected, r[k].steps);
        e[k] = distance(&r[k], &rr);
    }
    for (int k = 0; k < 2; k++) {
        double order_tol = log10(e[k] / e[k + 1]);
        double order_step = log(e[k] / e[k + 1]) / log((double)r[k + 1].steps / r[k].steps);
        ck_assert_msg(order_tol > 0.5 && order_tol < 0.85, "error %g -> %g: tol^%g", e[k],
                      e[k + 1], order_tol);
        ck_assert_msg(order_step > 1.6 && order_step < 2.5, "steps %ld -> %ld: order %g",
                      r[k].steps, r[k + 1].steps, order_step);
    }
    ck_assert_msg(e[2] < 3e-6, "error %g at tol 1e-12", e[2]);
    fil_result_free(&rr);
    for (int k = 0; k < 3; k++) fil_result_free(&r[k]);
}
END_TEST

START_TEST(error_control_passes_through_contact)
{
    /* Fig. 5a's first folding at M = 100: through first contact (t ~ 8e-5)
     * into the accordion. In contact the step is the contact limit's and
     * the control stands aside; it must neither collapse the step nor
     * reject often, and the fold must be the fixed step's. */
    fil_scene sc, fixed;
    fil_error err;
    ck_assert_int_eq(parse("{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
                           " \"amplitude\": 0.05}, \"resolution\": {\"tol\": 1e-9, \"M\": 100},"
                           " \"t_end\": 1.3e-4}",
                           &sc, &err),
                     FIL_OK);
    fixed = sc;
    fil_scene_fixed_step(&fixed, 100, 5e-8);
    fixed.refine = 0;
    fil_result r, rf;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), FIL_OK);
    ck_assert_int_eq(fil_run(&fixed, &rf, NULL, NULL, &err), FIL_OK);
    ck_assert_msg(r.status == FIL_RUN_OK, "%s: %s", fil_status_name(r.status), r.reason);
    ck_assert_msg(r.steps_rejected * 100 < r.steps, "%ld of %ld rejected", r.steps_rejected,
                  r.steps);
    ck_assert_msg(r.steps < 2 * rf.steps, "%ld steps against the fixed step's %ld", r.steps, rf.steps);
    ck_assert_msg(fabs(r.energy - rf.energy) < 0.01 * fabs(rf.energy), "energy %g, fixed step %g",
                  r.energy, rf.energy);
    fil_result_free(&r);
    fil_result_free(&rf);
}
END_TEST

START_TEST(fixed_steps_land_on_t_end)
{
    /* 7500 steps of 8e-9 add up to 6e-5 less 9e-18: the last step must take
     * the rounding in, not leave it to a step of 1e-17 (whose penalty,
     * beta = 0.25/dt, wrecked the final tension and energy) */
    fil_scene sc;
    fil_error err;
    ck_assert_int_eq(parse("{\"omega\": 0, \"initial\": {\"shape\": \"sine\", \"mode\": 2,"
                           " \"amplitude\": 0.05}, \"resolution\": {\"M\": 100, \"dt\": 8e-9},"
                           " \"t_end\": 6e-5}",
                           &sc, &err),
                     FIL_OK);
    fil_result r;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), FIL_OK);
    ck_assert_int_eq(r.steps, 7500);
    ck_assert(r.t == 6e-5);
    ck_assert_msg(r.energy < r.energy_initial, "energy %g from %g", r.energy, r.energy_initial);
    ck_assert(r.trace_dt[r.n_trace - 1] > 0.5 * 8e-9);
    fil_result_free(&r);
}
END_TEST

START_TEST(tolerance_scenes)
{
    fil_scene sc;
    fil_error err;
    const char *base = "{\"omega\": 2500, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1e-4,";
    char text[512];
    snprintf(text, sizeof text, "%s \"resolution\": {\"tol\": 1e-8}}", base);
    ck_assert_int_eq(parse(text, &sc, &err), FIL_OK);
    ck_assert_int_eq(sc.M, 200);
    ck_assert(sc.tol == 1e-8);
    ck_assert_str_eq(sc.preset, "tol 1e-08");
    ck_assert(sc.tension_implicit);
    snprintf(text, sizeof text, "%s \"resolution\": {\"tol\": 1e-8, \"M\": 300, \"dt\": 5e-8}}", base);
    ck_assert_int_eq(parse(text, &sc, &err), FIL_OK);
    ck_assert_int_eq(sc.M, 300);
    ck_assert(sc.dt == 5e-8 && sc.beta * sc.dt == 0.25);
    ck_assert_int_eq(parse("{\"omega\": 0, \"initial\": {\"shape\": \"straight\"}, \"t_end\": 1,"
                           " \"resolution\": \"standard\"}", &sc, &err), FIL_OK);
    ck_assert(sc.tol == 1e-5 && sc.integrator == FIL_INTEGRATOR_IMPLICIT);
    ck_assert_str_eq(sc.preset, "standard");
    ck_assert(sc.beta == 1e10); /* the implicit step's own: 40 Omega/epsilon^2 is below */
    /* a scene may set the implicit step's penalty */
    ck_assert_int_eq(parse("{\"omega\": 1e5, \"delta\": 2e-3, \"initial\": {\"shape\": \"straight\"},"
                           " \"t_end\": 1, \"resolution\": {\"tol\": 1e-5, \"M\": 2000, \"integrator\": \"implicit\"}, \"beta\": 1e15}", &sc, &err),
                     FIL_OK);
    ck_assert(sc.beta == 1e15);
    ck_assert_int_eq(parse("{\"omega\": 1e5, \"delta\": 2e-3, \"initial\": {\"shape\": \"straight\"},"
                           " \"t_end\": 1, \"resolution\": {\"tol\": 1e-5, \"M\": 2000, \"integrator\": \"implicit\"}}", &sc, &err),
                     FIL_OK);
    ck_assert(sc.beta == 40.0 * 1e5 / (2e-3 * 2e-3));
    static const struct { const char *resolution, *extra, *needle; } bad[] = {
        {"{\"tol\": 0}", "", "resolution.tol: 0 is out of range"},
        {"{\"tol\": 0.5}", "", "resolution.tol: 0.5 is out of range"},
        {"{\"tol\": \"tight\"}", "", "resolution.tol: \"tight\" is not a number"},
        {"{\"tol\": 1e-8, \"steps\": 3}", "", "resolution.steps: unknown field"},
        {"{\"tol\": 1e-8, \"M\": 8}", "", "resolution.M: 8 is out of range"},
        {"{\"tol\": 1e-8}", ", \"beta\": 1e6", "beta: not with an error tolerance and the IMEX step (resolution tol 1e-08"},
        {"{\"M\": 200}", "", "resolution.dt: missing"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(text, sizeof text, "%s \"resolution\": %s%s}", base, bad[i].resolution, bad[i].extra);
        ck_assert_int_eq(parse(text, &sc, &err), FIL_EINVAL);
        ck_assert_msg(strstr(err.msg, bad[i].needle) != NULL, "'%s' lacks '%s'", err.msg,
                      bad[i].needle);
    }
}
END_TEST

START_TEST(the_standard_grid_in_contact_is_converged)
{
    /* Fig. 5a's scene to t = 1e-3 at the standard preset (the implicit
     * step), refined in contact to h = epsilon/refine: at refine = 3, 4 (the
     * preset) and 6 (the paper's h) the same accordion of six loops, the
     * energy converging as h falls (measured: -2726.11, -2729.79, -2732.44;
     * the paper's scheme at M = 600: -2734.54 at t = 2e-3). The IMEX step at
     * refine 3 kept another state, 3% lower (docs/validation.md, section 4):
     * its rule took the nearest station for the closest point. Appendix A's
     * rule; the barrier's limits are docs/validation.md section 10's. */
    const double refine[] = {3, 4, 6};
    double energy[3];
    for (int k = 0; k < 3; k++) {
        fil_scene sc;
        fil_error err;
        ck_assert_int_eq(parse("{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
                               " \"amplitude\": 0.05}, \"resolution\": \"standard\", \"t_end\": 1e-3,"
                               " \"contact_force\": \"rule\"}",
                               &sc, &err),
                         FIL_OK);
        sc.refine = refine[k];
        fil_result r;
        ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
        ck_assert_msg(r.status == FIL_RUN_OK, "refine %g: %s", refine[k], r.reason);
        ck_assert_uint_eq(r.M, (size_t)(100 * refine[k]));
        energy[k] = r.energy;
        int loops;
        ck_assert_str_eq(tu_final_class(&r, sc.epsilon, &loops), "accordion");
        ck_assert_msg(loops == 6, "refine %g: %d loops", refine[k], loops);
        fil_result_free(&r);
    }
    ck_assert_msg(fabs(energy[1] / energy[2] - 1) < 1.5e-3 &&
                      fabs(energy[0] - energy[2]) > 1.5 * fabs(energy[1] - energy[2]),
                  "energies at refine 3, 4, 6: %.2f %.2f %.2f", energy[0], energy[1], energy[2]);
}
END_TEST

Suite *stepping_suite(void)
{
    Suite *s = suite_create("stepping");
    TCase *tc = tcase_create("stepping");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, error_control_converges_to_the_fixed_step_reference);
    tcase_add_test(tc, error_control_passes_through_contact);
    tcase_add_test(tc, fixed_steps_land_on_t_end);
    tcase_add_test(tc, tolerance_scenes);
    tcase_add_test(tc, the_standard_grid_in_contact_is_converged);
    suite_add_tcase(s, tc);
    return s;
}
