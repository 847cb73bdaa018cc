/* Linear theory (solver/linear.c, docs/linear.md): g(k), sigma(k), Omega_c,
 * k*, the unstable band, and the `filament linear` command.
 *
 * Expected values come from the paper (Omega_c(0) = 144, Omega_c(200) = 1138,
 * k*(2500, 0) = 7.4 pi, the asymptotes of g and sigma), from asymptotic
 * expansions derived in docs/linear.md, from an independent long-double
 * evaluation of the power series of g, and from an independent GSL
 * quadrature of the double integral of appendix B. */
#include "fil.h"
#include "testutil.h"

#include <check.h>
#include <float.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_math.h>
#include <gsl/gsl_sf_expint.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The switch points documented in docs/linear.md (series below, closed form
 * above): g at k = 4, p = k^2/2 + g (used by sigma) at k = 7, large-k form at 1e6. */
#define G_SWITCH 4.0
#define P_SWITCH 7.0
#define ASYM_SWITCH 1e6

/* ------------------------------------------------------------ references */

/* g by its power series 2 sum_{n>=1} (-1)^n k^{2n} / ((2n)! (2n-1) (2n)),
 * derived from g = 2 int_0^1 (1-u)(cos ku - 1)/u^2 du, summed in long
 * double: 3 extra digits, good to ~1e-19 relative for k <= 10. */
static long double g_ref(long double k)
{
    long double k2 = k * k, t = 1.0L, sum = 0.0L;
    for (int n = 1; n < 400; n++) {
        long double m = 2.0L * n;
        t *= -k2 / ((m - 1) * m);
        long double term = 2.0L * t / ((m - 1) * m);
        sum += term;
        if (fabsl(term) < 1e-22L * fabsl(sum)) break;
    }
    return sum;
}

static long double sigma_ref(long double k, long double omega, long double force)
{
    return -k * k * k * k + 0.5L * k * k * (omega - 2 * force) + omega * g_ref(k);
}

/* Appendix B: I(k) = int_0^1 ds e^{-iks} K[e^{iks'}](s), with
 *   K[f](s) = int_0^1 {(f(s') - f(s))/(s'-s)^2 - f'(s)/(s'-s)} ds'.
 * For f = e^{iks'} and u = s' - s the integrand times e^{-iks} is
 *   (e^{iku} - 1 - iku)/u^2,
 * real part -(k^2/2) sinc^2(ku/2), imaginary part k^2 (sin x - x)/x^2 at
 * x = ku; both are smooth at u = 0 and written without cancellation there. */
struct quad { double k, s; int imag; gsl_integration_workspace *inner; };

static double integrand(double sp, void *vp)
{
    const struct quad *q = vp;
    double u = sp - q->s, k = q->k;
    if (!q->imag) {
        double x = 0.5 * k * u, sinc = x == 0 ? 1.0 : sin(x) / x;
        return -0.5 * k * k * sinc * sinc;
    }
    double x = k * u, x2 = x * x, r;
    if (fabs(x) < 0.1)
        r = x * (-1.0 / 6 + x2 * (1.0 / 120 + x2 * (-1.0 / 5040 + x2 / 362880.0)));
    else
        r = (sin(x) - x) / x2;
    return k * k * r;
}

/* K[e^{iks'}](s) e^{-iks}, real or imaginary part. */
static double inner(double s, void *vp)
{
    struct quad *q = vp;
    q->s = s;
    gsl_function f = {integrand, q};
    double v, e;
    int rc = gsl_integration_qag(&f, 0.0, 1.0, 1e-12 * q->k * q->k, 1e-11, 1000, GSL_INTEG_GAUSS41,
                                 q->inner, &v, &e);
    ck_assert_int_eq(rc, 0);
    return v;
}

static double double_integral(double k, int imag)
{
    struct quad q = {k, 0.0, imag, gsl_integration_workspace_alloc(1000)};
    gsl_integration_workspace *outer = gsl_integration_workspace_alloc(1000);
    gsl_function f = {inner, &q};
    double v, e;
    int rc = gsl_integration_qag(&f, 0.0, 1.0, 1e-11 * k * k, 1e-10, 1000, GSL_INTEG_GAUSS41, outer, &v, &e);
    ck_assert_int_eq(rc, 0);
    gsl_integration_workspace_free(outer);
    gsl_integration_workspace_free(q.inner);
    return v;
}

static double rel(double a, double b) { return fabs(a - b) / fabs(b); }

/* ------------------------------------------------------- the paper's numbers */

START_TEST(test_paper_omega_c)
{
    double oc;
    fil_error err = {0};
    ck_assert_int_eq(fil_linear_omega_c(0.0, &oc, &err), FIL_OK);
    ck_assert_double_eq_tol(oc, 144.0, 1e-12);
    ck_assert_int_eq(fil_linear_omega_c(200.0, &oc, &err), FIL_OK);
    ck_assert_msg(rel(oc, 1138.0) < 1e-3, "Omega_c(200) = %.10g, paper 1138", oc);
}
END_TEST

START_TEST(test_paper_k_star)
{
    fil_linear lin;
    ck_assert_int_eq(fil_linear_analyse(2500.0, 0.0, &lin, NULL), FIL_OK);
    ck_assert(lin.unstable);
    ck_assert_msg(rel(lin.k_star, 7.4 * M_PI) < 5e-3, "k*(2500,0) = %.10g = %.6g pi, paper 7.4 pi",
                  lin.k_star, lin.k_star / M_PI);
    /* the paper: the estimates k* ~ sqrt(Omega)/2, k_max ~ sqrt(2) k* overestimate */
    ck_assert_double_eq_tol(fil_linear_k_star_estimate(2500.0, 0.0), 25.0, 1e-14);
    ck_assert_double_eq_tol(fil_linear_k_max_estimate(2500.0, 0.0), 25.0 * M_SQRT2, 1e-13);
    ck_assert(lin.k_star < 25.0 && lin.k_hi < 25.0 * M_SQRT2);
    ck_assert_double_eq(fil_linear_k_star_estimate(100.0, 60.0), 0.0);
}
END_TEST

/* Fig. 2: Omega = 140 stable and 2000 unstable at F = 0; Fig. 3a: F = 200,
 * stable below 1138, unstable above. */
START_TEST(test_paper_stability)
{
    fil_linear lin;
    ck_assert_int_eq(fil_linear_analyse(140.0, 0.0, &lin, NULL), FIL_OK);
    ck_assert(!lin.unstable);
    ck_assert(isnan(lin.k_star) && isnan(lin.k_lo) && isnan(lin.k_hi));
    ck_assert_int_eq(fil_linear_analyse(2000.0, 0.0, &lin, NULL), FIL_OK);
    ck_assert(lin.unstable);
    ck_assert_int_eq(fil_linear_analyse(1136.0, 200.0, &lin, NULL), FIL_OK);
    ck_assert(!lin.unstable);
    ck_assert_int_eq(fil_linear_analyse(1140.0, 200.0, &lin, NULL), FIL_OK);
    ck_assert(lin.unstable);
    ck_assert(lin.k_lo > 0);
}
END_TEST

/* -------------------------------------------------------------------- g(k) */

START_TEST(test_g_domain)
{
    ck_assert_double_eq(fil_linear_g(0.0), 0.0);
    ck_assert(isnan(fil_linear_g(-1.0)));
    ck_assert(isnan(fil_linear_g(NAN)));
    ck_assert(isinf(fil_linear_g(INFINITY)) && fil_linear_g(INFINITY) < 0);
}
END_TEST

/* g ~ -k^2/2 + k^4/144; the next term is -k^6/10800, so the relative error of
 * the two-term form is k^4/5400 (1 + O(k^2)). */
START_TEST(test_g_small_k)
{
    for (double k = 0.02; k <= 0.3; k *= 1.1) {
        double g = fil_linear_g(k), two = -0.5 * k * k + k * k * k * k / 144.0;
        double ratio = rel(two, g) / (pow(k, 4) / 5400.0);
        ck_assert_msg(fabs(ratio - 1) < 0.01, "k = %g: rel. error / (k^4/5400) = %.6g", k, ratio);
    }
    for (double k = 1e-8; k < 1e-2; k *= 1.7) {
        double g = fil_linear_g(k);
        ck_assert_msg(rel(g, -0.5 * k * k) <= k * k / 72.0 * 1.01 + 4 * DBL_EPSILON,
                      "k = %g: g = %.17g", k, g);
    }
}
END_TEST

/* g ~ -pi k + 2(log k + gamma_E + 1): within 2% at k = pi (paper); the
 * expansion continues -2 cos k/k^2 - 8 sin k/k^3 + O(k^-4) (docs/linear.md). */
static double g_asym(double k) { return -M_PI * k + 2.0 * (log(k) + M_EULER + 1.0); }

START_TEST(test_g_large_k)
{
    double e = rel(g_asym(M_PI), fil_linear_g(M_PI));
    ck_assert_msg(e < 0.02, "k = pi: relative error of the asymptote %.4g", e);
    ck_assert_msg(e > 0.015, "k = pi: %.4g, the paper's 2%% is tight", e);
    for (double k = 10.0; k < 1e5; k *= 1.37) {
        double g = fil_linear_g(k);
        ck_assert_msg(fabs(g - g_asym(k)) <= 2.5 / (k * k), "k = %g: |g - asym| = %.3g", k,
                      fabs(g - g_asym(k)));
    }
    for (double k = 10.0; k < 1000.0; k *= 1.13) {
        double g = fil_linear_g(k), next = g_asym(k) - 2 * cos(k) / (k * k);
        ck_assert_msg(fabs(g - next) <= 10.0 / (k * k * k), "k = %g: |g - asym2| = %.3g", k,
                      fabs(g - next));
    }
    /* the switch to the large-k form at 1e6 is seamless */
    double a = fil_linear_g(nextafter(ASYM_SWITCH, 0)), b = fil_linear_g(ASYM_SWITCH);
    ck_assert_msg(rel(a, b) < 1e-13, "g jumps at %g: %.17g vs %.17g", ASYM_SWITCH, a, b);
}
END_TEST

START_TEST(test_g_negative)
{
    for (int i = 0; i <= 22000; i++) {
        double k = pow(10.0, -8.0 + 11.0 * i / 22000.0);
        ck_assert_msg(fil_linear_g(k) < 0, "g(%g) = %g is not negative", k, fil_linear_g(k));
    }
}
END_TEST

/* A few ulp everywhere, and no jump at the switch from series to closed form. */
START_TEST(test_g_precision)
{
    double worst = 0, kworst = 0;
    for (int i = 1; i <= 40000; i++) {
        double k = 10.0 * i / 40000.0;
        double e = rel(fil_linear_g(k), (double)g_ref(k));
        if (e > worst) { worst = e; kworst = k; }
    }
    ck_assert_msg(worst < 8 * DBL_EPSILON, "g: worst relative error %.3g eps at k = %g",
                  worst / DBL_EPSILON, kworst);
    for (int i = -50; i <= 50; i++) {
        double k = G_SWITCH * (1 + i * 1e-15);
        ck_assert_msg(rel(fil_linear_g(k), (double)g_ref(k)) < 8 * DBL_EPSILON, "g at k = %.17g", k);
    }
    double below = fil_linear_g(nextafter(G_SWITCH, 0)), at = fil_linear_g(G_SWITCH);
    ck_assert_msg(rel(below, at) < 8 * DBL_EPSILON, "g jumps at %g: %.17g vs %.17g", G_SWITCH,
                  below, at);
    /* sigma uses k^2/2 + g by its own series below 7 */
    for (int i = -50; i <= 50; i++) {
        double k = P_SWITCH * (1 + i * 1e-15);
        double s = fil_linear_sigma(k, 2500.0, 100.0), r = (double)sigma_ref(k, 2500.0L, 100.0L);
        ck_assert_msg(rel(s, r) < 1e-14, "sigma at k = %.17g: %.17g vs %.17g", k, s, r);
    }
}
END_TEST

/* Appendix B: int_0^1 e^{-iks} K[e^{iks'}](s) ds = g(k). With u = s' - s the
 * double integral is int_{-1}^{1} (1-|u|) (e^{iku} - 1 - iku)/u^2 du: the
 * imaginary part is odd in u and vanishes, the real part is g(k) exactly (not
 * only at large k). Checked here by a nested quadrature of the definition. */
START_TEST(test_g_identity_quadrature)
{
    const double ks[] = {0.5, 2.0, M_PI, 10.0, 7.4 * M_PI};
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++) {
        double k = ks[i], g = fil_linear_g(k);
        double re = double_integral(k, 0), im = double_integral(k, 1);
        ck_assert_msg(rel(re, g) < 1e-12, "k = %g: quadrature %.15g, g %.15g", k, re, g);
        ck_assert_msg(fabs(im) < 1e-12 * fabs(g), "k = %g: imaginary part %.3g", k, im);
    }
}
END_TEST

/* K is not diagonal on plane waves: at s = 1/2 the pointwise value is
 * e^{-ik/2} K[e^{iks'}](1/2) = 4(1 - cos(k/2)) - 2k Si(k/2) ~ -pi k + 4,
 * while g ~ -pi k + 2 log k + ...: g is the average over s, ends included. */
START_TEST(test_k_not_diagonal)
{
    gsl_integration_workspace *w = gsl_integration_workspace_alloc(1000);
    const double ks[] = {2.0, 10.0, 7.4 * M_PI};
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++) {
        double k = ks[i];
        struct quad q = {k, 0.0, 0, w};
        double mid = inner(0.5, &q), expect = 4 * (1 - cos(0.5 * k)) - 2 * k * gsl_sf_Si(0.5 * k);
        ck_assert_msg(rel(mid, expect) < 1e-10, "k = %g: K(1/2) = %.15g, expected %.15g", k, mid,
                      expect);
        if (k >= 10) ck_assert_msg(rel(mid, fil_linear_g(k)) > 0.05, "k = %g: K(1/2) = g?", k);
    }
    gsl_integration_workspace_free(w);
}
END_TEST

/* ---------------------------------------------------------------- sigma(k) */

/* sigma ~ -F k^2 + (Omega/144 - 1) k^4, next term -Omega k^6/10800 (the one
 * after is 1e-4 k^2 times smaller); allowance for rounding the leading terms. */
START_TEST(test_sigma_small_k)
{
    const double cases[][2] = {{2000, 0}, {2000, 10}, {100, 5}, {144, 0}, {1e4, 1e3}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double W = cases[i][0], F = cases[i][1];
        for (double k = 1e-3; k < 2e-2; k *= 1.3) {
            double s = fil_linear_sigma(k, W, F), lead = -F * k * k + (W / 144 - 1) * pow(k, 4);
            double next = -W * pow(k, 6) / 10800;
            double tol = 1e-4 * fabs(next) + 8 * DBL_EPSILON * (F * k * k + (W / 144 + 1) * pow(k, 4));
            ck_assert_msg(fabs(s - lead - next) < tol, "Omega %g F %g k %g: ratio %.6g", W, F, k,
                          (s - lead) / next);
        }
    }
}
END_TEST

/* sigma agrees with eq. dispersion written out with g. */
START_TEST(test_sigma_formula)
{
    const double ks[] = {0.7, 3.0, 5.0, 9.0, 23.0, 100.0};
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++) {
        double k = ks[i], W = 2500, F = 300;
        double direct = -pow(k, 4) + 0.5 * k * k * (W - 2 * F) + W * fil_linear_g(k);
        double scale = pow(k, 4) + 0.5 * k * k * (W + 2 * F) + W * fabs(fil_linear_g(k));
        ck_assert_msg(fabs(fil_linear_sigma(k, W, F) - direct) < 1e-14 * scale, "k = %g", k);
    }
    ck_assert_double_eq(fil_linear_sigma(0.0, 2500, 300), 0.0);
    ck_assert(isnan(fil_linear_sigma(1.0, -1.0, 0.0)));
    ck_assert(isnan(fil_linear_sigma(1.0, 1.0, NAN)));
}
END_TEST

/* Band edges are zeros of sigma, sigma > 0 inside and < 0 just outside, k*
 * is the maximum (zero slope, not exceeded on a grid). */
START_TEST(test_band)
{
    const double cases[][2] = {{2500, 0}, {2000, 0}, {150, 0}, {1139, 200}, {2500, 600},
                               {3200, 600}, {1e5, 1e4}, {144.001, 0}, {1e3, 1e-6}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double W = cases[i][0], F = cases[i][1];
        fil_linear lin;
        ck_assert_int_eq(fil_linear_analyse(W, F, &lin, NULL), FIL_OK);
        ck_assert_msg(lin.unstable, "Omega %g F %g", W, F);
        double lo = lin.k_lo, hi = lin.k_hi, ks = lin.k_star;
        double scale = pow(hi, 4) + 0.5 * hi * hi * (W + 2 * F) + W * fabs(fil_linear_g(hi));
        ck_assert(0 <= lo && lo < ks && ks < hi);
        if (F == 0) ck_assert_double_eq(lo, 0.0);
        ck_assert_msg(fabs(fil_linear_sigma(hi, W, F)) < 1e-12 * scale, "sigma(k_hi)");
        ck_assert_msg(fabs(fil_linear_sigma(lo, W, F)) < 1e-12 * scale, "sigma(k_lo)");
        ck_assert(fil_linear_sigma(hi * (1 + 1e-6), W, F) < 0);
        if (lo > 0) ck_assert(fil_linear_sigma(lo * (1 - 1e-6), W, F) < 0);
        double smax = lin.sigma_star;
        ck_assert_double_eq_tol(smax, fil_linear_sigma(ks, W, F), 1e-12 * fabs(smax));
        for (int j = 1; j < 1000; j++) {
            double k = lo + (hi - lo) * j / 1000.0, s = fil_linear_sigma(k, W, F);
            ck_assert_msg(s > 0, "Omega %g F %g: sigma(%g) = %g inside the band", W, F, k, s);
            ck_assert_msg(s <= smax * (1 + 1e-12), "sigma(%g) = %.17g > sigma* %.17g", k, s, smax);
        }
        /* Newton's step from k* by finite differences: k* is located to 1e-7 */
        double h = 1e-5 * (hi - lo), sp = fil_linear_sigma(ks + h, W, F), sm = fil_linear_sigma(ks - h, W, F);
        double step = 0.5 * h * (sp - sm) / (sp - 2 * smax + sm);
        ck_assert_msg(fabs(step) < 1e-7 * ks, "Omega %g F %g: k* off by %g", W, F, step);
    }
}
END_TEST

/* --------------------------------------------------------------- Omega_c(F) */

START_TEST(test_omega_c_definition)
{
    const double forces[] = {1e-8, 0.5, 10, 200, 600, 1e4};
    double prev = 144.0;
    for (size_t i = 0; i < sizeof forces / sizeof forces[0]; i++) {
        double F = forces[i], oc;
        ck_assert_int_eq(fil_linear_omega_c(F, &oc, NULL), FIL_OK);
        ck_assert_msg(oc > prev, "Omega_c increases with F");
        prev = oc;
        fil_linear lin;
        ck_assert_int_eq(fil_linear_analyse(oc * (1 - 1e-7), F, &lin, NULL), FIL_OK);
        ck_assert_msg(!lin.unstable, "F = %g: unstable below Omega_c = %.10g", F, oc);
        ck_assert_int_eq(fil_linear_analyse(oc * (1 + 1e-7), F, &lin, NULL), FIL_OK);
        ck_assert_msg(lin.unstable, "F = %g: stable above Omega_c = %.10g", F, oc);
        /* below Omega_c no wavenumber of a dense grid grows */
        for (int j = 0; j <= 20000; j++) {
            double k = pow(10.0, -4.0 + 7.0 * j / 20000.0);
            ck_assert(fil_linear_sigma(k, oc * (1 - 1e-7), F) < 0);
        }
    }
    /* F = 0: the marginal mode is k -> 0+, so Omega_c = 144 is not attained */
    fil_linear lin;
    ck_assert_int_eq(fil_linear_analyse(144.0, 0.0, &lin, NULL), FIL_OK);
    ck_assert(!lin.unstable);
    ck_assert_int_eq(fil_linear_analyse(144.0 * (1 + 1e-9), 0.0, &lin, NULL), FIL_OK);
    ck_assert(lin.unstable);
    ck_assert(lin.k_hi < 1e-3);
}
END_TEST

/* Omega*(k) = (k^2 + F) k^2 / (k^2/2 + g): small k gives 144 (1 + F/k^2 +
 * k^2/75), minimum 144 + 288 sqrt(F/75); large k gives 2 (k^2 + F)(1 + 2 pi/k),
 * minimum 2F + 6 (pi F)^{2/3}, with relative corrections O(sqrt F), O(F^{-1/3}). */
START_TEST(test_omega_c_asymptotes)
{
    const double small[] = {1e-300, 1e-100, 1e-24, 1e-12, 1e-8};
    for (size_t i = 0; i < sizeof small / sizeof small[0]; i++) {
        double F = small[i], oc;
        ck_assert_int_eq(fil_linear_omega_c(F, &oc, NULL), FIL_OK);
        double expect = 144.0 + 288.0 * sqrt(F / 75.0);
        ck_assert_msg(fabs(oc - expect) <= 2 * DBL_EPSILON * 144 + 1e-3 * (expect - 144),
                      "F = %g: Omega_c = %.17g, asymptote %.17g", F, oc, expect);
    }
    const double large[] = {1e9, 1e12, 1e30};
    const double tol[] = {1e-2, 1e-3, 1e-6}; /* the last: rounding of Omega_c - 2F */
    for (size_t i = 0; i < sizeof large / sizeof large[0]; i++) {
        double F = large[i], oc;
        ck_assert_int_eq(fil_linear_omega_c(F, &oc, NULL), FIL_OK);
        double ratio = (oc - 2 * F) / (6 * pow(M_PI * F, 2.0 / 3.0));
        ck_assert_msg(fabs(ratio - 1) < tol[i], "F = %g: (Omega_c - 2F)/(6 (pi F)^(2/3)) = %.8g", F, ratio);
    }
}
END_TEST

START_TEST(test_errors)
{
    double oc = 7;
    fil_error err = {0};
    fil_linear lin;
    ck_assert_int_eq(fil_linear_omega_c(-1.0, &oc, &err), FIL_EINVAL);
    ck_assert_int_eq(err.code, FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "force"));
    ck_assert_ptr_nonnull(strstr(err.msg, "-1"));
    ck_assert_int_eq(fil_linear_omega_c(NAN, &oc, &err), FIL_EINVAL);
    ck_assert_int_eq(fil_linear_omega_c(INFINITY, &oc, NULL), FIL_EINVAL);
    ck_assert_int_eq(fil_linear_analyse(-1.0, 0.0, &lin, &err), FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "omega"));
    ck_assert_int_eq(fil_linear_analyse(NAN, 0.0, &lin, &err), FIL_EINVAL);
    ck_assert_int_eq(fil_linear_analyse(INFINITY, 0.0, &lin, &err), FIL_EINVAL);
    ck_assert_int_eq(fil_linear_analyse(100.0, -3.0, &lin, &err), FIL_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "force"));
    ck_assert(isnan(fil_linear_k_star_estimate(-1.0, 0.0)));
    ck_assert(isnan(fil_linear_k_max_estimate(1.0, NAN)));
}
END_TEST

/* ------------------------------------------------------------ the command */

static json_t *run_linear(const char *args)
{
    char cmd[1024], *out, *errtext;
    snprintf(cmd, sizeof cmd, "%s linear %s", tu_bin("filament"), args);
    int rc = tu_run(cmd, &out, &errtext);
    ck_assert_msg(rc == 0, "%s: exit %d, stderr: %s", cmd, rc, errtext);
    ck_assert_msg(strchr(out, '\n') == out + strlen(out) - 1, "one line of JSON: %s", out);
    json_t *v = tu_json(out);
    free(out);
    free(errtext);
    ck_assert(json_is_object(v));
    return v;
}

static double num(json_t *obj, const char *key)
{
    json_t *v = json_object_get(obj, key);
    ck_assert_msg(json_is_number(v), "field %s is not a number", key);
    return json_number_value(v);
}

START_TEST(test_cli_unstable)
{
    json_t *v = run_linear("--omega 2500 --k 1 --k 23.25 --k 0.5");
    ck_assert_double_eq(num(v, "omega"), 2500);
    ck_assert_double_eq(num(v, "force"), 0);
    ck_assert_double_eq_tol(num(v, "omega_c"), 144.0, 1e-9);
    ck_assert(json_is_true(json_object_get(v, "unstable")));
    ck_assert(rel(num(v, "k_star"), 7.4 * M_PI) < 5e-3);
    double ks = num(v, "k_star");
    ck_assert(num(v, "sigma_star") > 0);
    ck_assert_double_eq_tol(num(v, "sigma_star"), (double)sigma_ref(ks, 2500.0L, 0.0L),
                            1e-10 * num(v, "sigma_star"));
    json_t *band = json_object_get(v, "band");
    ck_assert(json_is_array(band) && json_array_size(band) == 2);
    ck_assert_double_eq(json_number_value(json_array_get(band, 0)), 0.0);
    double hi = json_number_value(json_array_get(band, 1));
    ck_assert(hi > ks && hi < 25 * M_SQRT2);
    ck_assert(fabs((double)sigma_ref(hi, 2500.0L, 0.0L)) < 1e-9 * pow(hi, 4));
    ck_assert_double_eq_tol(num(v, "k_star_estimate"), 25.0, 1e-12);
    ck_assert_double_eq_tol(num(v, "k_max_estimate"), 25.0 * M_SQRT2, 1e-12);
    json_t *sig = json_object_get(v, "sigma");
    ck_assert(json_is_array(sig) && json_array_size(sig) == 3);
    const double kin[] = {1, 23.25, 0.5};
    for (size_t i = 0; i < 3; i++) {
        json_t *e = json_array_get(sig, i);
        ck_assert_double_eq(num(e, "k"), kin[i]);
        double expect = (double)sigma_ref(kin[i], 2500.0L, 0.0L);
        ck_assert_double_eq_tol(num(e, "sigma"), expect, 1e-12 * fabs(expect) + 1e-12);
    }
    json_decref(v);

    v = run_linear("--omega 1200 --force 200");
    ck_assert(rel(num(v, "omega_c"), 1138.0) < 1e-3);
    ck_assert(json_is_true(json_object_get(v, "unstable")));
    band = json_object_get(v, "band");
    ck_assert(json_number_value(json_array_get(band, 0)) > 0);
    ck_assert_int_eq(json_array_size(json_object_get(v, "sigma")), 0);
    json_decref(v);
}
END_TEST

START_TEST(test_cli_stable)
{
    json_t *v = run_linear("--force 200 --omega 1000 --k 10");
    ck_assert(json_is_false(json_object_get(v, "unstable")));
    ck_assert(json_is_null(json_object_get(v, "k_star")));
    ck_assert(json_is_null(json_object_get(v, "sigma_star")));
    ck_assert(json_is_null(json_object_get(v, "band")));
    ck_assert(rel(num(v, "omega_c"), 1138.0) < 1e-3);
    ck_assert_double_eq_tol(num(v, "k_star_estimate"), 0.5 * sqrt(600.0), 1e-12);
    json_t *e = json_array_get(json_object_get(v, "sigma"), 0);
    ck_assert(num(e, "sigma") < 0);
    json_decref(v);
    v = run_linear("--omega 140");
    ck_assert(json_is_false(json_object_get(v, "unstable")));
    json_decref(v);
}
END_TEST

START_TEST(test_cli_help)
{
    char cmd[1024], *out;
    snprintf(cmd, sizeof cmd, "%s linear --help", tu_bin("filament"));
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    const char *words[] = {"--omega", "--force", "--k", "--help", "omega_c", "band"};
    for (size_t i = 0; i < sizeof words / sizeof words[0]; i++)
        ck_assert_msg(strstr(out, words[i]), "--help does not mention %s", words[i]);
    free(out);
}
END_TEST

/* Bad input: exit 2, nothing on stdout, one line on stderr naming the
 * option and (when there is one) the value. */
START_TEST(test_cli_bad_input)
{
    const struct { const char *args, *option, *value; } cases[] = {
        {"--omega -1", "--omega", "-1"},
        {"--omega abc", "--omega", "abc"},
        {"--omega", "--omega", NULL},
        {"--omega 100 --force", "--force", NULL},
        {"--omega 100 --force -5", "--force", "-5"},
        {"--omega 100 --force 1e400", "--force", "1e400"},
        {"--omega nan", "--omega", "nan"},
        {"--omega 100 --k -2", "--k", "-2"},
        {"--omega 100 --k x1", "--k", "x1"},
        {"--omega 100 --bogus 3", "--bogus", NULL},
        {"--force 3", "--omega", NULL},
        {"--omega 100 stray", "stray", NULL},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char cmd[1024], *out, *errtext;
        snprintf(cmd, sizeof cmd, "%s linear %s", tu_bin("filament"), cases[i].args);
        int rc = tu_run(cmd, &out, &errtext);
        ck_assert_msg(rc == 2, "'%s': exit %d", cases[i].args, rc);
        ck_assert_msg(out[0] == '\0', "'%s': stdout %s", cases[i].args, out);
        size_t n = strlen(errtext);
        ck_assert_msg(n > 0 && strchr(errtext, '\n') == errtext + n - 1, "'%s': stderr '%s'",
                      cases[i].args, errtext);
        ck_assert_msg(strstr(errtext, cases[i].option), "'%s': '%s' does not name %s",
                      cases[i].args, errtext, cases[i].option);
        if (cases[i].value)
            ck_assert_msg(strstr(errtext, cases[i].value), "'%s': '%s' does not name %s",
                          cases[i].args, errtext, cases[i].value);
        free(out);
        free(errtext);
    }
}
END_TEST

Suite *linear_suite(void)
{
    Suite *s = suite_create("linear");
    TCase *tc = tcase_create("theory");
    tcase_add_test(tc, test_paper_omega_c);
    tcase_add_test(tc, test_paper_k_star);
    tcase_add_test(tc, test_paper_stability);
    tcase_add_test(tc, test_g_domain);
    tcase_add_test(tc, test_g_small_k);
    tcase_add_test(tc, test_g_large_k);
    tcase_add_test(tc, test_g_negative);
    tcase_add_test(tc, test_g_precision);
    tcase_add_test(tc, test_g_identity_quadrature);
    tcase_add_test(tc, test_k_not_diagonal);
    tcase_add_test(tc, test_sigma_small_k);
    tcase_add_test(tc, test_sigma_formula);
    tcase_add_test(tc, test_band);
    tcase_add_test(tc, test_omega_c_definition);
    tcase_add_test(tc, test_omega_c_asymptotes);
    tcase_add_test(tc, test_errors);
    suite_add_tcase(s, tc);
    TCase *cli = tcase_create("command");
    tcase_add_test(cli, test_cli_unstable);
    tcase_add_test(cli, test_cli_stable);
    tcase_add_test(cli, test_cli_help);
    tcase_add_test(cli, test_cli_bad_input);
    suite_add_tcase(s, cli);
    return s;
}
