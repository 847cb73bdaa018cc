/* Thermal noise (docs/model.md, "Thermal noise"; docs/validation.md,
 * "Thermal noise"): the counter-based generator's numbers are standard
 * normals, independent between stations, steps and replicas, and depend
 * on nothing else; a run at kT = 0 is the deterministic run; a noisy run
 * is its seed and replica, bit for bit, resumed or not; a stiff rod
 * diffuses and turns as fluctuation-dissipation with the model's drag
 * says, its long bending modes hold kT over their stiffness, and a
 * flexible chain has the worm-like chain's size. */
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

/* Capillarity drives a noisy run as it drives the deterministic one: Fig.
 * 5b's sine at Omega 2500, F 500 grows its bending energy from 0.062 to
 * 0.22 by t = 2e-5 at kT 0; at kT 1e-9 (noise far below it) within 25% of
 * that, where a capillary force folded into the noisy tension let it fall
 * to 0.024. */
#define FIG5B(kT)                                                                                \
    "{\"omega\": 2500, \"force\": 500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, "         \
    "\"amplitude\": 0.05, \"skew\": 0.01}, \"resolution\": {\"tol\": 1e-6, \"M\": 100, \"dt\": " \
    "1e-7, \"integrator\": \"implicit\"}, \"t_end\": 2e-5, \"output\": {\"every\": 1e-5}, "      \
    "\"kT\": " kT "}"

START_TEST(capillarity_folds_a_noisy_run_as_a_deterministic_one)
{
    fil_result plain = {0}, noisy = {0};
    tu_run_scene(FIG5B("0"), &plain);
    tu_run_scene(FIG5B("1e-9"), &noisy);
    ck_assert_msg(plain.energy_bending > 0.15, "deterministic: bending energy %g",
                  plain.energy_bending);
    ck_assert_msg(fabs(noisy.energy_bending / plain.energy_bending - 1.0) < 0.25,
                  "noisy bending energy %g, deterministic %g", noisy.energy_bending,
                  plain.energy_bending);
    fil_result_free(&plain);
    fil_result_free(&noisy);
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

/* A free straight filament at kT, M and dt, capillarity and contact off,
 * run to t_end with a snapshot every `every`; it must run without a refused
 * step (a refused noisy step biases the ensemble). */
static void free_filament(double kT, int M, double dt, double t_end, double every, fil_result *r)
{
    char text[512];
    snprintf(text, sizeof text,
             "{\"omega\": 0, \"contact\": false, \"initial\": {\"shape\": \"straight\"}, "
             "\"kT\": %g, \"beta\": 1e8, \"resolution\": {\"tol\": 1e-6, \"M\": %d, \"dt\": %g, "
             "\"integrator\": \"implicit\"}, \"t_end\": %g, \"output\": {\"every\": %g}}",
             kT, M, dt, t_end, every);
    memset(r, 0, sizeof *r);
    tu_run_scene(text, r);
    ck_assert_msg(r->status == FIL_RUN_OK && r->steps_rejected == 0, "%s, %ld refused",
                  fil_status_name(r->status), r->steps_rejected);
}

static double weight(size_t i, size_t n) { return (i == 0 || i + 1 == n) ? 0.5 : 1.0; }

/* The centroid (trapezoidal weights) of snapshot k, and its principal
 * axis's angle: the rigid rotation, to which the free-free bending modes
 * are orthogonal (the chord is not: mode 2 moves the ends apart across it,
 * and adds to the chord's turn over windows as long as its relaxation) */
static void centroid_axis(const fil_result *r, size_t k, double c[2], double *angle)
{
    const size_t n = r->M + 1;
    const double *xy = r->snap_xy + k * n * 2;
    c[0] = c[1] = 0.0;
    for (size_t i = 0; i < n; i++)
        for (int d = 0; d < 2; d++) c[d] += weight(i, n) * xy[2 * i + d] / (double)r->M;
    double ixx = 0, iyy = 0, ixy = 0;
    for (size_t i = 0; i < n; i++) {
        double ax = xy[2 * i] - c[0], ay = xy[2 * i + 1] - c[1];
        ixx += weight(i, n) * ax * ax;
        iyy += weight(i, n) * ay * ay;
        ixy += weight(i, n) * ax * ay;
    }
    *angle = 0.5 * atan2(2.0 * ixy, ixx - iyy);
}

/* A stiff rod (l_p = 100) diffuses along and across itself with
 * D = kT/(zeta L), zeta = 1 in eq. filpos (the model's drag is isotropic),
 * and turns with D_rot = 12 kT/(zeta L^3): the centroid's mean square
 * displacement in the frame of the principal axis at the window's start,
 * and the axis's turn, over non-overlapping windows of 2 and 20 output
 * intervals, whose difference is 2 D (20 - 2) intervals free of the
 * bending modes' constant share; each within 3 standard errors of batch
 * means. The discrete rod's own values differ from these by its
 * trapezoidal moment, 1 + 2 h^2 (8e-4 at M = 50), far below the errors. */
START_TEST(a_stiff_rod_diffuses_along_and_across_itself)
{
    const double kT = 0.01, every = 4e-4;
    fil_result r;
    free_filament(kT, 50, 4e-5, 2.0, every, &r);
    const int lags[2] = {2, 20};
    double mean[2][3], err[2][3];
    for (int q = 0; q < 2; q++) {
        size_t nw = (r.n_snap - 1) / (size_t)lags[q];
        double *d[3];
        for (int k = 0; k < 3; k++) d[k] = calloc(nw, sizeof(double));
        for (size_t w = 0; w < nw; w++) {
            double c0[2], c1[2], th0, th1;
            centroid_axis(&r, w * (size_t)lags[q], c0, &th0);
            centroid_axis(&r, (w + 1) * (size_t)lags[q], c1, &th1);
            double dx = c1[0] - c0[0], dy = c1[1] - c0[1];
            d[0][w] = pow(dx * cos(th0) + dy * sin(th0), 2);
            d[1][w] = pow(dy * cos(th0) - dx * sin(th0), 2);
            d[2][w] = pow(remainder(th1 - th0, M_PI), 2);
        }
        for (int k = 0; k < 3; k++) {
            batch_mean(d[k], nw, &mean[q][k], &err[q][k]);
            free(d[k]);
        }
    }
    static const char *const what[3] = {"D_par", "D_perp", "D_rot"};
    const double theory[3] = {kT, kT, 12.0 * kT}, span = (lags[1] - lags[0]) * every;
    for (int k = 0; k < 3; k++) {
        double D = (mean[1][k] - mean[0][k]) / (2 * span);
        double e = hypot(err[1][k], err[0][k]) / (2 * span);
        ck_assert_msg(fabs(D - theory[k]) < 3 * e, "%s = %g +- %g, theory %g", what[k], D, e,
                      theory[k]);
        ck_assert_msg(e < 0.15 * theory[k], "%s's error %g is too large to test", what[k], e);
    }
    fil_result_free(&r);
}
END_TEST

/* The free-free beam's modes 1 and 2 (q L = 4.730, 7.853) at l_p = 100,
 * M = 50, dt = 1e-5: their squared amplitudes normal to the chord against
 * kT/(B L q^4), times backward Euler's 1/(1 + q^4 dt/2) (0.998 and 0.981),
 * within 3 standard errors of batch means over the run after its first
 * tenth. Mode 3 and shorter ones are left to bench_thermal, where the
 * step's damping is larger than the errors and depends on the grid. */
START_TEST(the_bending_modes_hold_kT_over_their_stiffness)
{
    static const double lambda[2] = {4.730040744862704, 7.853204624095838};
    const double kT = 0.01, dt = 1e-5;
    fil_result r;
    free_filament(kT, 50, dt, 0.5, 10 * dt, &r);
    const size_t n = r.M + 1, k0 = r.n_snap / 10, ns = r.n_snap - k0;
    const double h = 1.0 / (double)r.M;
    double *a2 = calloc(ns, sizeof(double)), *phi = calloc(n, sizeof(double));
    for (int m = 0; m < 2; m++) {
        double L = lambda[m], sg = (cosh(L) - cos(L)) / (sinh(L) - sin(L)), norm = 0;
        for (size_t i = 0; i < n; i++) {
            double s = (double)i * h;
            phi[i] = cosh(L * s) + cos(L * s) - sg * (sinh(L * s) + sin(L * s));
            norm += weight(i, n) * h * phi[i] * phi[i];
        }
        for (size_t k = k0; k < r.n_snap; k++) {
            const double *xy = r.snap_xy + k * n * 2;
            double ex = xy[2 * n - 2] - xy[0], ey = xy[2 * n - 1] - xy[1], e = hypot(ex, ey), a = 0;
            for (size_t i = 0; i < n; i++)
                a += weight(i, n) * h * phi[i] *
                     ((xy[2 * i + 1] - xy[1]) * ex - (xy[2 * i] - xy[0]) * ey) / e;
            a2[k - k0] = a * a / norm;
        }
        double mean, err, q4 = pow(L, 4), theory = kT / q4 / (1.0 + 0.5 * q4 * dt);
        batch_mean(a2, ns, &mean, &err);
        ck_assert_msg(fabs(mean - theory) < 3 * err, "mode %d: %g +- %g, theory %g", m + 1, mean,
                      err, theory);
        ck_assert_msg(err < 0.15 * theory, "mode %d's error %g is too large to test", m + 1, err);
    }
    free(a2);
    free(phi);
    fil_result_free(&r);
}
END_TEST

/* A flexible chain (l_p = L = 1, M = 50, dt = 1e-5, to t = 0.5, some 250
 * relaxations of its longest mode): the mean square end-to-end distance
 * of the 2D worm-like chain, 4 l_p L - 8 l_p^2 (1 - exp(-L/(2 l_p))),
 * within 3 standard errors of batch means over the run after its first
 * tenth. The grid's bend angles are not tested: backward Euler damps
 * their modes (docs/validation.md, "Thermal noise"). */
START_TEST(a_flexible_chain_has_the_worm_like_chain_size)
{
    const double lp = 1.0, dt = 1e-5;
    fil_result r;
    free_filament(1.0 / lp, 50, dt, 0.5, 10 * dt, &r);
    const size_t n = r.M + 1, k0 = r.n_snap / 10, ns = r.n_snap - k0;
    double *R2 = calloc(ns, sizeof(double));
    for (size_t k = k0; k < r.n_snap; k++) {
        const double *xy = r.snap_xy + k * n * 2;
        R2[k - k0] = pow(xy[2 * n - 2] - xy[0], 2) + pow(xy[2 * n - 1] - xy[1], 2);
    }
    double mean, err, theory = 4.0 * lp - 8.0 * lp * lp * (1.0 - exp(-1.0 / (2.0 * lp)));
    batch_mean(R2, ns, &mean, &err);
    ck_assert_msg(fabs(mean - theory) < 3 * err, "<R^2> = %g +- %g, theory %g", mean, err, theory);
    ck_assert_msg(err < 0.05 * theory, "<R^2>'s error %g is too large to test", err);
    free(R2);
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
    tcase_add_test(tc, capillarity_folds_a_noisy_run_as_a_deterministic_one);
    tcase_add_test(tc, a_noisy_run_resumes_bit_for_bit);
    tcase_add_test(tc, a_stiff_rod_diffuses_along_and_across_itself);
    tcase_add_test(tc, the_bending_modes_hold_kT_over_their_stiffness);
    tcase_add_test(tc, a_flexible_chain_has_the_worm_like_chain_size);
    suite_add_tcase(s, tc);
    return s;
}
