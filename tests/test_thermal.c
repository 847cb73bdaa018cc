/* Thermal noise (docs/model.md, "Thermal noise"; docs/validation.md,
 * "Thermal noise"): the counter-based generator's numbers are standard
 * normals, independent between stations, steps and replicas, and depend
 * on nothing else; a run at kT = 0 is the deterministic run; a noisy run
 * is its seed and replica, bit for bit, resumed or not; a stiff rod
 * diffuses as fluctuation-dissipation with the model's drag says. */
#include "fil_internal.h"
#include "testutil.h"

#include <check.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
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

/* The mean of x[0..n) and its standard error from 20 batch means. */
static void batch_mean(const double *x, size_t n, double *mean, double *err)
{
    enum { B = 20 };
    double sum = 0, sum2 = 0;
    size_t per = n / B;
    for (int b = 0; b < B; b++) {
        double m = 0;
        for (size_t k = b * per; k < (b + 1) * per; k++) m += x[k] / (double)per;
        sum += m;
        sum2 += m * m;
    }
    *mean = sum / B;
    *err = sqrt(fmax(sum2 / B - *mean * *mean, 0.0) / (B - 1));
}

/* A stiff rod (l_p = 100) diffuses along and across itself with
 * D = kT/(zeta L), zeta = 1 in eq. filpos: the centroid's mean square
 * displacement in the frame of the chord at the window's start, over
 * non-overlapping windows of 2 and 20 output intervals, whose difference
 * is 2 D (20 - 2) intervals free of the bending modes' constant share;
 * each within 3 standard errors of batch means. M = 100: at M = 50 D_par
 * is 2.2 times too large (docs/validation.md, "Thermal noise"). */
START_TEST(a_stiff_rod_diffuses_along_and_across_itself)
{
    const double kT = 0.01, every = 4e-4;
    fil_result r = {0};
    tu_run_scene("{\"omega\": 0, \"contact\": false, \"initial\": {\"shape\": \"straight\"}, "
                 "\"kT\": 0.01, \"beta\": 1e8, \"resolution\": {\"tol\": 1e-6, \"M\": 100, "
                 "\"dt\": 4e-5, \"integrator\": \"implicit\"}, \"t_end\": 2, "
                 "\"output\": {\"every\": 4e-4}}", &r);
    ck_assert_msg(r.status == FIL_RUN_OK && r.steps_rejected == 0, "%s, %ld refused",
                  fil_status_name(r.status), r.steps_rejected);
    const size_t n = r.M + 1;
    const int lags[2] = {2, 20};
    double mean[2][2], err[2][2];
    for (int q = 0; q < 2; q++) {
        size_t nw = (r.n_snap - 1) / (size_t)lags[q];
        double *d[2] = {calloc(nw, sizeof(double)), calloc(nw, sizeof(double))};
        for (size_t w = 0; w < nw; w++) {
            double c[2][2] = {{0, 0}, {0, 0}}, th = 0;
            for (int e = 0; e < 2; e++) {
                const double *xy = r.snap_xy + (w + (size_t)e) * (size_t)lags[q] * n * 2;
                for (size_t i = 0; i < n; i++)
                    for (int k = 0; k < 2; k++)
                        c[e][k] += ((i == 0 || i + 1 == n) ? 0.5 : 1.0) * xy[2 * i + k] / (double)r.M;
                if (e == 0) th = atan2(xy[2 * n - 1] - xy[1], xy[2 * n - 2] - xy[0]);
            }
            double dx = c[1][0] - c[0][0], dy = c[1][1] - c[0][1];
            d[0][w] = pow(dx * cos(th) + dy * sin(th), 2);
            d[1][w] = pow(dy * cos(th) - dx * sin(th), 2);
        }
        for (int k = 0; k < 2; k++) {
            batch_mean(d[k], nw, &mean[q][k], &err[q][k]);
            free(d[k]);
        }
    }
    static const char *const what[2] = {"D_par", "D_perp"};
    const double span = (lags[1] - lags[0]) * every;
    for (int k = 0; k < 2; k++) {
        double D = (mean[1][k] - mean[0][k]) / (2 * span);
        double e = hypot(err[1][k], err[0][k]) / (2 * span);
        ck_assert_msg(fabs(D - kT) < 3 * e, "%s = %g +- %g, theory %g", what[k], D, e, kT);
        ck_assert_msg(e < 0.25 * kT, "%s's error %g is too large to test", what[k], e);
    }
    fil_result_free(&r);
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
    tcase_add_test(tc, a_stiff_rod_diffuses_along_and_across_itself);
    suite_add_tcase(s, tc);
    return s;
}
