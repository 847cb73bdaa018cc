/* The spectrum of a rest (solver/spectrum.c, docs/spectrum.md) on the
 * straight filament, free and pulled, against independent truth:
 * - without capillarity, the exact eigenvalues of the pulled free-free beam,
 *   y_t = -y'''' + F y'' with y'' = 0 and y''' = F y' at both ends (eqs.
 *   bcs0-bcs3 at linear order): lambda = -b^4 - F b^2, eq. dispersion at
 *   Omega = 0, at the roots b of the 4x4 determinant of the end conditions
 *   on cos bs, sin bs, cosh as, sinh as (a^2 = b^2 + F), found here;
 * - with it, eq. dispersion's sigma(k) at those wavenumbers, to the accuracy
 *   the linear theory has on the finite filament (docs/validation.md 1.4:
 *   its mean tension -Omega/2 against eq. T0's -0.46339 Omega at
 *   delta = 0.01, and its projection on plane waves, g_sin - g within 6 up
 *   to k = 16 pi), the unstable band where it has one and no growth below
 *   the free filament's threshold. */
#include "fil_internal.h"

#include <check.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* the free filament's threshold is its arc mode's, Omega ~ 110
 * (docs/validation.md section 5), below eq. dispersion's 144: a filament
 * below Omega_c but above 110 is not straight at rest */
#define BELOW_THRESHOLD 100.0
/* docs/validation.md 1.4: the mean of (T*(s) - F)/Omega over [0, 1] at
 * delta = 0.01 (closed form), and the bound of the plane-wave projection */
#define MEAN_TENSION (-0.46338728)
#define PROJECTION 6.0

/* The end conditions on the modes even and odd about s = 1/2 (t = s - 1/2:
 * cos bt + cosh at and sin bt + sinh at, a^2 = b^2 + F), each a 2x2
 * determinant at t = 1/2 divided by a b cosh(a/2). At F = 0 they are the
 * free-free beam's tan(b/2) = -tanh(b/2) and tan(b/2) = tanh(b/2). */
static double beam_det(double b, double F, int odd)
{
    double a = sqrt(b * b + F), c = cos(0.5 * b), s = sin(0.5 * b), th = tanh(0.5 * a);
    return odd ? a * a * a * th * c - b * b * b * s : b * b * b * c * th + a * a * a * s;
}

/* The first `count` roots b > 0 of either, in increasing order, by
 * scanning and bisection. */
static void beam_roots(double F, int count, double *roots)
{
    int found = 0;
    const double step = 0.01;
    for (double lo = step; found < count; lo += step) {
        for (int odd = 0; odd < 2 && found < count; odd++) {
            double a = lo, b = lo + step, fa = beam_det(a, F, odd);
            if ((fa < 0) == (beam_det(b, F, odd) < 0)) continue;
            for (int it = 0; it < 100; it++) {
                double mid = 0.5 * (a + b), fm = beam_det(mid, F, odd);
                if ((fm < 0) == (fa < 0)) a = mid, fa = fm;
                else b = mid;
            }
            roots[found++] = 0.5 * (a + b);
        }
    }
}

/* The spectrum of the straight filament of the standard preset at M. */
static void straight_spectrum(double omega, double F, int M, fil_spectrum *sp)
{
    fil_scene sc;
    fil_scene_defaults(&sc);
    sc.omega = omega;
    sc.force.force[0] = F;
    sc.initial.shape = FIL_SHAPE_STRAIGHT;
    sc.M = M;
    const size_t n = (size_t)M + 1;
    double *x = malloc(2 * n * sizeof(double));
    ck_assert_ptr_nonnull(x);
    fil_error err = {0};
    ck_assert_int_eq(fil_initial_shape(&sc.initial, 0, (size_t)M, x, x + n, &err), FIL_OK);
    fil_sim sim;
    ck_assert_int_eq(fil_sim_init(&sim, &sc, x, x + n, (size_t)M, &err), FIL_OK);
    free(x);
    ck_assert_msg(fil_spectrum_compute(&sim, sp, &err) == FIL_OK, "%s", err.msg);
    fil_sim_free(&sim);
    /* a rest by symmetry: the stations' speeds are rounding's, against terms
     * of 1/h^4 in the rows */
    ck_assert_double_lt(sp->speed, 1e-12 * pow(M, 4));
    ck_assert_int_eq(sp->n_rigid, F == 0.0 ? 3 : 2);
    for (int r = 0; r < sp->n_rigid; r++) ck_assert_double_lt(sp->rigid[r], sp->margin);
}

/* The second-order stencils' error on a mode of wavenumbers b and, in its
 * end layers, a = sqrt(b^2 + F): the central fourth difference's symbol is
 * k^4 (1 - (k h)^2/6 + ...) */
static double grid_error(double b, double F, int M) { return 0.25 * (b * b + F) / ((double)M * M); }

/* The straight filament's transverse modes b_1, b_2, ... are the first
 * modes, in order, once the rigid ones are set aside; on grids M and 2M
 * their error falls as h^2 (the stencils' order, the end windows' included:
 * a ratio above 3), and the extrapolation (4 lambda_2M - lambda_M)/3 meets
 * the exact eigenvalue to the next order, (k h)^4 with k^2 = b^2 + F the
 * mode's largest wavenumber on the coarse grid, and RICHARDSON. */
#define RICHARDSON 1e-4
static void check_beam(double F, int M, int modes)
{
    fil_spectrum sp[2];
    straight_spectrum(0.0, F, M, &sp[0]);
    straight_spectrum(0.0, F, 2 * M, &sp[1]);
    double b[16];
    beam_roots(F, modes, b);
    for (int j = 0; j < modes; j++) {
        double exact = -b[j] * b[j] * b[j] * b[j] - F * b[j] * b[j];
        ck_assert_double_eq_tol(exact, fil_linear_sigma(b[j], 0.0, F), 1e-12 * fabs(exact));
        double e1 = fabs(sp[0].re[j] - exact), e2 = fabs(sp[1].re[j] - exact);
        double extrapolated = (4.0 * sp[1].re[j] - sp[0].re[j]) / 3.0;
        double kh2 = (b[j] * b[j] + F) / ((double)M * M), tol = RICHARDSON + kh2 * kh2;
        ck_assert_msg(e2 < e1 / 3.0 && fabs(extrapolated - exact) < tol * fabs(exact) &&
                          sp[0].im[j] == 0.0 && sp[1].im[j] == 0.0,
                      "F = %g, mode %d (b = %.4f): %g (M = %d), %g (M = %d), extrapolated %g, "
                      "exact %g", F, j + 1, b[j], sp[0].re[j], M, sp[1].re[j], 2 * M,
                      extrapolated, exact);
    }
    for (int g = 0; g < 2; g++) {
        const size_t n = sp[g].M + 1;
        for (size_t j = 0; j < sp[g].n_vectors; j++) { /* transverse: y alone */
            double ay = 0.0, ax = 0.0;
            for (size_t i = 0; i < n; i++) {
                ax += sp[g].vx[j * n + i] * sp[g].vx[j * n + i];
                ay += sp[g].vy[j * n + i] * sp[g].vy[j * n + i];
            }
            ck_assert_double_lt(ax, 1e-12 * ay);
        }
        ck_assert_double_lt(sp[g].growth, -sp[g].margin);
        fil_spectrum_free(&sp[g]);
    }
}

START_TEST(test_beam_free) { check_beam(0.0, 100, 12); }
END_TEST

START_TEST(test_beam_pulled) { check_beam(600.0, 100, 12); }
END_TEST

/* The wavenumber that carries most of a mode's y (|sum y e^{iks}| over
 * the grid, k by 0.05 up to the grid's pi M / 4). */
static double mode_wavenumber(const double *vy, int M)
{
    double best = 0.0, best_k = 0.0;
    for (double k = 0.05; k < M_PI * M / 4; k += 0.05) {
        double c = 0.0, s = 0.0;
        for (int i = 0; i <= M; i++) {
            c += vy[i] * cos(k * i / M);
            s += vy[i] * sin(k * i / M);
        }
        if (c * c + s * s > best) best = c * c + s * s, best_k = k;
    }
    return best_k;
}

/* The straight filament at Omega, F: the stable modes beyond the band
 * against eq. dispersion at the beam's wavenumbers, to the linear
 * theory's accuracy and the grid's; the leading mode's growth and
 * wavenumber against eq. dispersion's band. */
static void check_capillary(double omega, double F, int M, int from, int to)
{
    fil_spectrum sp;
    straight_spectrum(omega, F, M, &sp);
    double b[32];
    beam_roots(F, to, b);
    for (int j = from; j < to; j++) {
        double k = b[j], sigma = fil_linear_sigma(k, omega, F);
        double tol = omega * (fabs(MEAN_TENSION + 0.5) * k * k + PROJECTION) +
                     grid_error(k, F, M) * k * k * k * k;
        ck_assert_msg(fabs(sp.re[j] - sigma) < tol,
                      "Omega = %g, F = %g, mode %d (k = %.3f): %g against sigma %g (tol %g)",
                      omega, F, j + 1, k, sp.re[j], sigma, tol);
    }
    fil_linear lin;
    fil_error err = {0};
    ck_assert_int_eq(fil_linear_analyse(omega, F, &lin, &err), FIL_OK);
    if (lin.unstable) {
        double k = mode_wavenumber(sp.vy, M);
        ck_assert_msg(sp.growth > sp.margin && sp.unstable > 0, "growth %g", sp.growth);
        ck_assert_msg(k > lin.k_lo && k < lin.k_hi, "leading mode at k = %g, band (%g, %g)", k,
                      lin.k_lo, lin.k_hi);
    } else {
        ck_assert_msg(sp.growth < -sp.margin && sp.unstable == 0, "growth %g", sp.growth);
    }
    fil_spectrum_free(&sp);
}

START_TEST(test_free_below) { check_capillary(BELOW_THRESHOLD, 0.0, 100, 2, 12); }
END_TEST

START_TEST(test_free_above) { check_capillary(2000.0, 0.0, 200, 10, 16); }
END_TEST

START_TEST(test_pulled_above) { check_capillary(3200.0, 600.0, 200, 10, 16); }
END_TEST

/* The rest converged from a state off it: the straight filament below
 * the threshold (every mode decays, so the straight line is the only rest
 * nearby), bent by a cos(2 pi s) of amplitude a and shifted and turned as
 * a whole. The bend has no rigid part about the centroid, so Newton, its
 * rigid motions pinned, must take it out and nothing else: it moves the
 * stations by the bend's RMS, to a station speed at rounding's, with no
 * drift (the straight rest does not swim), and the spectrum there is the
 * straight filament's to the differences' rounding (1e-4 of the rates at
 * the step of 1e-5 h). */
START_TEST(test_rest_converged)
{
    const int M = 100;
    const size_t n = (size_t)M + 1;
    const double a = 1e-4, turn = 0.3;
    fil_spectrum sp[2];
    for (int bent = 0; bent < 2; bent++) {
        fil_scene sc;
        fil_scene_defaults(&sc);
        sc.omega = BELOW_THRESHOLD;
        sc.initial.shape = FIL_SHAPE_STRAIGHT;
        sc.M = M;
        double *x = malloc(2 * n * sizeof(double)), *y = x + n;
        ck_assert_ptr_nonnull(x);
        fil_error err = {0};
        ck_assert_int_eq(fil_initial_shape(&sc.initial, 0, (size_t)M, x, y, &err), FIL_OK);
        for (size_t i = 0; i < n; i++) {
            double s = (double)i / M, u = x[i], v = y[i] + (bent ? a * cos(2 * M_PI * s) : 0.0);
            x[i] = 0.2 + cos(turn) * u - sin(turn) * v;
            y[i] = -0.1 + sin(turn) * u + cos(turn) * v;
        }
        fil_sim sim;
        ck_assert_int_eq(fil_sim_init(&sim, &sc, x, y, (size_t)M, &err), FIL_OK);
        free(x);
        ck_assert_msg(fil_spectrum_compute(&sim, &sp[bent], &err) == FIL_OK, "%s", err.msg);
        fil_sim_free(&sim);
    }
    ck_assert_double_gt(sp[1].speed_state, 1e6 * sp[1].speed);
    ck_assert_double_lt(sp[1].speed, 1e-12 * pow(M, 4));
    /* the bend's RMS over the stations, both ends included */
    double rms = 0.0;
    for (size_t i = 0; i < n; i++) rms += pow(a * cos(2 * M_PI * (double)i / M), 2) / (double)n;
    ck_assert_double_eq_tol(sp[1].rest_distance, sqrt(rms), 1e-3 * a);
    for (int c = 0; c < 3; c++) ck_assert_double_lt(fabs(sp[1].drift[c]), 1e-6);
    for (int j = 0; j < 4; j++)
        ck_assert_double_eq_tol(sp[1].re[j], sp[0].re[j], 1e-4 * fabs(sp[0].re[j]));
    fil_spectrum_free(&sp[0]);
    fil_spectrum_free(&sp[1]);
}
END_TEST

/* The hairpin of the default grid at Omega = 2000, F = 100 with the rule,
 * at standard: it zips into a racquet by t = 1.6e-4, a slow saddle that the
 * run leaves only after 4e-3 (docs/spectrum.md). Independent truth: the
 * run itself without a stop, whose distance from the racquet (its shape at
 * 5e-4) grows exponentially before it folds, at its rate between 2e-3 and
 * 4e-3; against it the spectrum's leading rate at the run's first candidate
 * rest, within 20% (the bar). With equilibrium.spectrum the run
 * kicks the saddle along its unstable mode and, at a t_end before the next
 * rest, ends `saddle`. */
static void hairpin_run(const char *extra, double t_end, fil_result *r)
{
    char text[512];
    snprintf(text, sizeof text,
             "{\"omega\": 2000, \"force\": 100, \"initial\": {\"shape\": \"hairpin\"}, "
             "\"resolution\": \"standard\", \"contact_force\": \"rule\", \"t_end\": %g, "
             "\"output\": {\"every\": 5e-4}%s}",
             t_end, extra);
    json_error_t jerr;
    json_t *j = json_loads(text, 0, &jerr);
    ck_assert_ptr_nonnull(j);
    fil_scene sc;
    fil_error err = {0};
    ck_assert_msg(fil_scene_from_json(j, &sc, &err) == FIL_OK, "%s", err.msg);
    json_decref(j);
    ck_assert_msg(fil_run(&sc, r, NULL, NULL, &err) == FIL_OK, "%s", err.msg);
}

/* The distance of snapshot k from snapshot 1 (t = 5e-4). */
static double from_racquet(const fil_result *r, size_t k)
{
    const size_t n = r->M + 1;
    double *u = malloc(4 * n * sizeof(double));
    ck_assert_ptr_nonnull(u);
    for (size_t i = 0; i < n; i++) {
        u[i] = r->snap_xy[2 * (n + i)];
        u[n + i] = r->snap_xy[2 * (n + i) + 1];
        u[2 * n + i] = r->snap_xy[2 * (k * n + i)];
        u[3 * n + i] = r->snap_xy[2 * (k * n + i) + 1];
    }
    double d = fil_shape_distance(u, u + n, u + 2 * n, u + 3 * n, n);
    free(u);
    return d;
}

START_TEST(test_slow_saddle)
{
    fil_result run, stop;
    hairpin_run("", 4e-3, &run);
    ck_assert_uint_eq(run.n_snap, 9);
    double rate = log(from_racquet(&run, 8) / from_racquet(&run, 4)) /
                  (run.snap_t[8] - run.snap_t[4]);
    fil_result_free(&run);
    hairpin_run(", \"equilibrium\": {\"spectrum\": true}", 4e-4, &stop);
    ck_assert_msg(stop.status == FIL_RUN_SADDLE && stop.n_saddles == 1 && stop.unstable >= 1,
                  "%s (%s), %ld saddles", fil_status_name(stop.status), stop.reason,
                  stop.n_saddles);
    ck_assert_msg(fabs(stop.growth - rate) < 0.2 * rate, "growth %g, the run's %g", stop.growth,
                  rate);
    fil_result_free(&stop);
}
END_TEST

Suite *spectrum_suite(void)
{
    Suite *s = suite_create("spectrum");
    TCase *tc = tcase_create("straight");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_beam_free);
    tcase_add_test(tc, test_beam_pulled);
    tcase_add_test(tc, test_free_below);
    tcase_add_test(tc, test_free_above);
    tcase_add_test(tc, test_pulled_above);
    tcase_add_test(tc, test_rest_converged);
    suite_add_tcase(s, tc);
    TCase *rests = tcase_create("rests");
    tcase_set_timeout(rests, 120);
    tcase_add_test(rests, test_slow_saddle);
    suite_add_tcase(s, rests);
    return s;
}
