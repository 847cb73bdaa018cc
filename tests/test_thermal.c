/* Thermal noise (docs/model.md, "Thermal noise"; docs/validation.md,
 * "Thermal noise"): the counter-based generator's numbers are standard
 * normals, independent between stations, steps and replicas, and depend
 * on nothing else; a run at kT = 0 is the deterministic run; a noisy run
 * is its seed and replica, bit for bit, resumed or not. */
#include "fil_internal.h"
#include "testutil.h"

#include <check.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>

/* Moments of N(0, 1) from n draws, each within 5 standard errors: mean
 * (error 1/sqrt n), second moment 1 (sqrt(2/n)), fourth 3 (sqrt(96/n)), and
 * the two normals of one draw and those of two replicas uncorrelated
 * (1/sqrt n). */
START_TEST(generator_draws_independent_standard_normals)
{
    const long steps = 400, stations = 500;
    const double n = 2.0 * steps * stations;
    double m1 = 0, m2 = 0, m4 = 0, pair = 0, cross = 0;
    for (long k = 0; k < steps; k++)
        for (long i = 0; i < stations; i++) {
            double g[2], o[2], again[2];
            fil_thermal_normals(7, 0, k, (size_t)i, g);
            fil_thermal_normals(7, 1, k, (size_t)i, o);
            fil_thermal_normals(7, 0, k, (size_t)i, again);
            ck_assert(g[0] == again[0] && g[1] == again[1]);
            for (int c = 0; c < 2; c++) {
                m1 += g[c];
                m2 += g[c] * g[c];
                m4 += g[c] * g[c] * g[c] * g[c];
                cross += g[c] * o[c];
            }
            pair += 2.0 * g[0] * g[1];
        }
    m1 /= n, m2 /= n, m4 /= n, pair /= n, cross /= n;
    ck_assert_msg(fabs(m1) < 5.0 / sqrt(n), "mean %g", m1);
    ck_assert_msg(fabs(m2 - 1.0) < 5.0 * sqrt(2.0 / n), "variance %g", m2);
    ck_assert_msg(fabs(m4 - 3.0) < 5.0 * sqrt(96.0 / n), "fourth moment %g", m4);
    ck_assert_msg(fabs(pair) < 5.0 / sqrt(n), "the pair's correlation %g", pair);
    ck_assert_msg(fabs(cross) < 5.0 / sqrt(n), "replicas' correlation %g", cross);
    /* the steps are independent too: neighbouring counters */
    double lag = 0;
    for (long k = 0; k + 1 < steps; k++) {
        double a[2], b[2];
        fil_thermal_normals(7, 0, k, 3, a);
        fil_thermal_normals(7, 0, k + 1, 3, b);
        lag += a[0] * b[0];
    }
    ck_assert_msg(fabs(lag / (steps - 1)) < 5.0 / sqrt(steps - 1.0), "lag-1 correlation %g",
                  lag / (steps - 1));
}
END_TEST

/* A free filament, capillarity and contact off, at l_p = 10 */
#define NOISY(extra)                                                                             \
    "{\"omega\": 0, \"contact\": false, \"initial\": {\"shape\": \"sine\", \"mode\": 2, "       \
    "\"amplitude\": 0.02}, \"beta\": 1e8, \"resolution\": {\"tol\": 1e-6, \"M\": 40, \"dt\": "   \
    "4e-6, \"integrator\": \"implicit\"}, \"t_end\": 4e-3, \"output\": {\"every\": 1e-3}" extra "}"

static int same_snapshots(const fil_result *a, const fil_result *b)
{
    return a->n_snap == b->n_snap && a->M == b->M &&
           !memcmp(a->snap_xy, b->snap_xy, a->n_snap * (a->M + 1) * 2 * sizeof(double));
}

START_TEST(kT_zero_is_the_deterministic_run)
{
    fil_result plain = {0}, zero = {0};
    tu_run_scene(NOISY(""), &plain);
    tu_run_scene(NOISY(", \"kT\": 0"), &zero);
    ck_assert(same_snapshots(&plain, &zero));
    ck_assert_int_eq(plain.steps, zero.steps);
    fil_result_free(&plain);
    fil_result_free(&zero);
}
END_TEST

START_TEST(a_noisy_run_is_its_seed_and_replica)
{
    fil_result a = {0}, b = {0}, other = {0}, cold = {0};
    tu_run_scene(NOISY(", \"kT\": 0.1, \"seed\": 3"), &a);
    tu_run_scene(NOISY(", \"kT\": 0.1, \"seed\": 3"), &b);
    tu_run_scene(NOISY(", \"kT\": 0.1, \"seed\": 3, \"replica\": 1"), &other);
    tu_run_scene(NOISY(""), &cold);
    ck_assert_str_eq(fil_status_name(a.status), "ok");
    ck_assert_msg(a.steps == 1000 && a.steps_rejected == 0, "steps %ld, refused %ld: the step "
                  "is fixed", a.steps, a.steps_rejected);
    ck_assert(same_snapshots(&a, &b));
    ck_assert(!same_snapshots(&a, &other));
    /* the noise moves the filament off the deterministic path by about
     * the free diffusion of a station, sqrt(2 kT t / h) = 0.18 at t_end */
    size_t last = (a.n_snap - 1) * (a.M + 1) * 2, mid = last + a.M;
    double dy = a.snap_xy[mid + 1] - cold.snap_xy[mid + 1];
    ck_assert_msg(fabs(dy) > 1e-4, "the middle station moved %g off the deterministic run", dy);
    fil_result_free(&a);
    fil_result_free(&b);
    fil_result_free(&other);
    fil_result_free(&cold);
}
END_TEST

/* Stop the run at the first trace point past half its time. */
struct halfway {
    volatile sig_atomic_t stop;
};
static void stop_halfway(const fil_progress *p, void *ctx)
{
    if (p->t >= 0.5 * p->t_end) ((struct halfway *)ctx)->stop = 1;
}

START_TEST(a_noisy_run_resumes_bit_for_bit)
{
    const char *text = NOISY(", \"kT\": 0.1, \"seed\": 5, \"replica\": 2");
    json_t *root = tu_json(text);
    fil_scene sc;
    fil_error err = {0};
    ck_assert_msg(fil_scene_from_json(root, &sc, &err) == FIL_OK, "%s", err.msg);
    json_decref(root);
    fil_result whole = {0}, first = {0}, second = {0};
    ck_assert_msg(fil_run(&sc, &whole, NULL, NULL, &err) == FIL_OK, "%s", err.msg);
    struct halfway h = {0};
    fil_run_opts opts = {0};
    opts.progress = stop_halfway;
    opts.ctx = &h;
    opts.stop = &h.stop;
    ck_assert_msg(fil_run_with(&sc, &first, &opts, &err) == FIL_OK, "%s", err.msg);
    ck_assert_str_eq(fil_status_name(first.status), "interrupted");
    ck_assert(first.checkpoint != NULL && first.t < sc.t_end);
    fil_run_opts more = {0};
    more.resume = first.checkpoint;
    ck_assert_msg(fil_run_with(&sc, &second, &more, &err) == FIL_OK, "%s", err.msg);
    ck_assert_int_eq(second.steps, whole.steps);
    size_t n = (whole.M + 1) * 2;
    ck_assert_int_eq(second.M, whole.M);
    ck_assert(!memcmp(second.snap_xy + (second.n_snap - 1) * n,
                      whole.snap_xy + (whole.n_snap - 1) * n, n * sizeof(double)));
    fil_result_free(&whole);
    fil_result_free(&first);
    fil_result_free(&second);
}
END_TEST

Suite *thermal_suite(void)
{
    Suite *s = suite_create("thermal");
    TCase *tc = tcase_create("thermal");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, generator_draws_independent_standard_normals);
    tcase_add_test(tc, kT_zero_is_the_deterministic_run);
    tcase_add_test(tc, a_noisy_run_is_its_seed_and_replica);
    tcase_add_test(tc, a_noisy_run_resumes_bit_for_bit);
    suite_add_tcase(s, tc);
    return s;
}
