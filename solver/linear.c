/* linear.c: linear stability of the straight filament (paper, sec. IV and
 * appendix B). See docs/linear.md for the derivations and the measurements.
 *
 *   g(k)     = 2[1 - cos k + gamma_E + log k - k Si(k) - Ci(k)]
 *            = 2 int_0^1 (1-u) (cos ku - 1)/u^2 du
 *            = 2 sum_{n>=1} (-1)^n k^{2n} / ((2n)! (2n-1) (2n))
 *   sigma(k) = -k^4 + k^2 (Omega - 2F)/2 + Omega g(k)
 *
 * Two auxiliary functions, both positive for k > 0, carry the cancellations
 * of the small-k regime analytically:
 *   p(k) = k^2/2 + g(k)   = sum_{n>=2} ...  ~ k^4/144
 *   q(k) = k^4/144 - p(k) = -sum_{n>=3} ... ~ k^6/10800
 * so that sigma = (Omega - 144) p - F k^2 - 144 q, and sigma > 0 exactly when
 * Omega > Omega*(k) = (k^2 + F) k^2 / p = 144 + e(k), e = (F k^2 + 144 q)/p.
 * Omega_c(F) = min_k Omega*(k); at F = 0 the infimum 144 is approached as
 * k -> 0+ and never reached. */
#include "fil.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_math.h>
#include <gsl/gsl_min.h>
#include <gsl/gsl_roots.h>
#include <gsl/gsl_sf_expint.h>
#include <float.h>
#include <math.h>

/* the free-free beam's modes (sigma = -lambda^4 without capillarity or
 * tension): the initial beam shapes and the rest test's slowest rate */
double fil_beam_lambda(int n)
{
    /* cos(l) cosh(l) = 1 as cos(l) - 1/cosh(l) = 0, the root near (n + 1/2) pi */
    double lo = (n + 0.5) * M_PI - 0.4, hi = (n + 0.5) * M_PI + 0.4;
    for (int it = 0; it < 200; it++) {
        double mid = 0.5 * (lo + hi);
        double flo = cos(lo) - 1.0 / cosh(lo), fmid = cos(mid) - 1.0 / cosh(mid);
        if ((flo < 0) == (fmid < 0)) lo = mid; else hi = mid;
    }
    return 0.5 * (lo + hi);
}

/* Below these k the series are used, above them the closed form. Measured
 * against a __float128 evaluation of the series (docs/linear.md): g's closed
 * form loses ~7.6 eps / k^2 for k < 1 and is within 3 eps above k = 4, where
 * the series is within 3.5 eps; p = k^2/2 + g loses more in the closed form
 * (11 eps at k = 4) and its series is within 4.4 eps up to k = 7. */
#define G_SERIES_BELOW 4.0
#define P_SERIES_BELOW 7.0

#define MAX_ITER 200

/* sum_{n >= n0} 2 (-1)^n k^{2(n-n0)} / ((2n)! (2n-1) (2n)): the series of g,
 * p, q (n0 = 1, 2, 3) divided by their leading power k^{2 n0}, so that no
 * power of a tiny k underflows. */
static double series_scaled(double k, int n0)
{
    double k2 = k * k, t = 1.0; /* t = (-1)^n k^{2(n-n0)} / (2n)! */
    for (int n = 1; n <= n0; n++) t *= -1.0 / ((2.0 * n - 1) * (2.0 * n));
    double sum = 2.0 * t / ((2.0 * n0 - 1) * (2.0 * n0));
    for (int n = n0 + 1; n < 200; n++) {
        double m = 2.0 * n;
        t *= -k2 / ((m - 1) * m);
        double term = 2.0 * t / ((m - 1) * m);
        sum += term;
        if (fabs(term) <= 0.25 * DBL_EPSILON * fabs(sum)) break;
    }
    return sum;
}

/* The closed form, with 1 - cos k = 2 sin^2(k/2). Above ASYMPTOTIC_ABOVE the
 * large-k form -pi k + 2(log k + gamma_E + 1), whose error -2 cos k / k^2 is
 * below 1e-18 relative there (GSL's Ci is wrong beyond k ~ 1e19). */
#define ASYMPTOTIC_ABOVE 1e6
static double g_closed(double k)
{
    if (k >= ASYMPTOTIC_ABOVE) return -M_PI * k + 2.0 * (log(k) + M_EULER + 1.0);
    double s = sin(0.5 * k);
    return 2.0 * (2.0 * s * s + M_EULER + log(k) - k * gsl_sf_Si(k) - gsl_sf_Ci(k));
}

double fil_linear_g(double k)
{
    if (!(k >= 0)) return NAN;
    if (k == 0) return 0.0;
    if (isinf(k)) return -INFINITY;
    return k < G_SERIES_BELOW ? k * k * series_scaled(k, 1) : g_closed(k);
}

static double lin_p(double k)
{
    if (k == 0) return 0.0;
    double k2 = k * k;
    return k < P_SERIES_BELOW ? k2 * k2 * series_scaled(k, 2) : 0.5 * k2 + g_closed(k);
}

static double lin_q(double k)
{
    if (k == 0) return 0.0;
    double k2 = k * k;
    return k < P_SERIES_BELOW ? -k2 * k2 * k2 * series_scaled(k, 3) : k2 * k2 / 144.0 - lin_p(k);
}

/* Largest Omega and F accepted by omega_c and analyse: sigma* ~ Omega^2/16
 * and k^4 at the band edge would overflow not far beyond. */
#define LINEAR_MAX 1e150

static int bad(double x) { return !isfinite(x) || x < 0; }

/* sigma = (Omega - 144) p - F k^2 - 144 q: the same function as eq.
 * dispersion, without its cancellations at small k and near Omega = 144. */
static double sigma_of(double k, double omega, double force)
{
    return (omega - 144.0) * lin_p(k) - force * k * k - 144.0 * lin_q(k);
}

double fil_linear_sigma(double k, double omega, double force)
{
    if (!(k >= 0) || bad(omega) || bad(force)) return NAN;
    if (isinf(k)) return -INFINITY;
    return sigma_of(k, omega, force);
}

double fil_linear_k_star_estimate(double omega, double force)
{
    if (bad(omega) || bad(force)) return NAN;
    return omega > 2.0 * force ? 0.5 * sqrt(omega - 2.0 * force) : 0.0;
}

double fil_linear_k_max_estimate(double omega, double force)
{
    return M_SQRT2 * fil_linear_k_star_estimate(omega, force);
}

/* ------------------------------------------------ Omega*(k) and its minimum */

struct params { double omega, force; };

/* e(k) = Omega*(k) - 144 = (F k^2 + 144 q) / p, as a function of x = log k. */
static double excess_logk(double x, void *vp)
{
    const struct params *pp = vp;
    double k = exp(x), k2 = k * k;
    if (k < P_SERIES_BELOW)
        return (pp->force / k2 - 144.0 * k2 * series_scaled(k, 3)) / series_scaled(k, 2);
    return (k2 + pp->force) / (0.5 + g_closed(k) / k2) - 144.0; /* no overflow */
}

/* Omega - Omega*(k) at k = e^x: its sign is the sign of sigma. */
static double margin_logk(double x, void *vp)
{
    const struct params *pp = vp;
    return (pp->omega - 144.0) - excess_logk(x, vp);
}

static double neg_sigma(double k, void *vp)
{
    const struct params *pp = vp;
    return -sigma_of(k, pp->omega, pp->force);
}

/* Brent minimisation of f on (a, b) from m, with f(m) < f(a), f(m) < f(b)
 * checked by the caller (GSL's handler would abort otherwise). */
static int minimise(gsl_function *f, double a, double m, double b, double tol_abs,
                    double *xmin, double *fmin)
{
    gsl_min_fminimizer *s = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
    if (!s) return FIL_ENOMEM;
    int status = gsl_min_fminimizer_set(s, f, m, a, b);
    for (int it = 0; status == GSL_SUCCESS && it < MAX_ITER; it++) {
        status = gsl_min_fminimizer_iterate(s);
        if (status != GSL_SUCCESS) break;
        if (gsl_min_test_interval(gsl_min_fminimizer_x_lower(s), gsl_min_fminimizer_x_upper(s),
                                  tol_abs, 1e-12) == GSL_SUCCESS)
            break;
    }
    /* Not converging to a very tight interval is fine: the value at the
     * best point is what is used, and it is flat there. */
    *xmin = gsl_min_fminimizer_x_minimum(s);
    *fmin = gsl_min_fminimizer_f_minimum(s);
    gsl_min_fminimizer_free(s);
    return status == GSL_SUCCESS ? FIL_OK : FIL_ENUMERIC;
}

/* Root of f in (a, b), f(a) and f(b) of opposite signs (checked by the caller). */
static int root(gsl_function *f, double a, double b, double *x)
{
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s) return FIL_ENOMEM;
    int status = gsl_root_fsolver_set(s, f, a, b);
    for (int it = 0; status == GSL_SUCCESS && it < MAX_ITER; it++) {
        status = gsl_root_fsolver_iterate(s);
        if (status != GSL_SUCCESS) break;
        if (gsl_root_test_interval(gsl_root_fsolver_x_lower(s), gsl_root_fsolver_x_upper(s),
                                   1e-14, 1e-14) == GSL_SUCCESS)
            break;
    }
    *x = gsl_root_fsolver_root(s);
    gsl_root_fsolver_free(s);
    return status == GSL_SUCCESS ? FIL_OK : FIL_ENUMERIC;
}

/* Omega_c(F) and the marginal wavenumber k_c (0 at F = 0). The minimum of
 * e(log k) is bracketed on a log grid around the two asymptotic estimates
 * k_c ~ (75 F)^{1/4} (small F) and k_c ~ (pi F)^{1/3} (large F); the grid
 * is widened while its minimum sits on an end. */
static int omega_c_at(double force, double *omega_c, double *k_c, fil_error *err)
{
    if (bad(force) || force > LINEAR_MAX)
        return fil_error_set(err, FIL_EINVAL, "force = %g: must be finite, >= 0 and <= %g", force,
                             LINEAR_MAX);
    if (force == 0) {
        *omega_c = 144.0;
        *k_c = 0.0;
        return FIL_OK;
    }
    struct params pp = {0.0, force};
    gsl_function f = {excess_logk, &pp};
    double k1 = pow(75.0 * force, 0.25), k2 = cbrt(M_PI * force);
    double lo = log(fmin(k1, k2)) - 3.0, hi = log(fmax(k1, k2)) + 3.0;
    enum { N = 120 };
    double x[N], e[N];
    for (int attempt = 0; attempt < 20; attempt++) {
        int imin = 0;
        for (int i = 0; i < N; i++) {
            x[i] = lo + (hi - lo) * i / (N - 1);
            e[i] = f.function(x[i], &pp);
            if (!isfinite(e[i]))
                return fil_error_set(err, FIL_ENUMERIC,
                                     "force = %g: Omega*(k) not finite at k = %g", force,
                                     exp(x[i]));
            if (e[i] < e[imin]) imin = i;
        }
        if (imin == 0) { lo -= 5.0; continue; }
        if (imin == N - 1) { hi += 5.0; continue; }
        double xm, em;
        if (!(e[imin] < e[imin - 1] && e[imin] < e[imin + 1])) {
            xm = x[imin]; /* flat to rounding: the grid value is the minimum */
            em = e[imin];
        } else if (minimise(&f, x[imin - 1], x[imin], x[imin + 1], 1e-10, &xm, &em) != FIL_OK) {
            return fil_error_set(err, FIL_ENUMERIC, "force = %g: minimising Omega*(k) failed",
                                 force);
        }
        *omega_c = 144.0 + em;
        *k_c = exp(xm);
        return FIL_OK;
    }
    return fil_error_set(err, FIL_ENUMERIC, "force = %g: no minimum of Omega*(k) found", force);
}

int fil_linear_omega_c(double force, double *omega_c, fil_error *err)
{
    double k_c;
    return omega_c_at(force, omega_c, &k_c, err);
}

/* Edge of the band beyond `x_in` (where margin > 0) in direction `dir` (+1 or
 * -1) in log k: step by factors of 2 until the margin is negative, then Brent. */
static int band_edge(struct params *pp, double x_in, int dir, double *k_edge, fil_error *err)
{
    gsl_function f = {margin_logk, pp};
    double x_out = x_in;
    for (int i = 0;; i++) {
        if (i == 2000)
            return fil_error_set(err, FIL_ENUMERIC, "omega = %g, force = %g: band edge not bracketed",
                                 pp->omega, pp->force);
        x_out += dir * M_LN2;
        if (margin_logk(x_out, pp) < 0) break;
        x_in = x_out;
    }
    double x;
    int rc = dir > 0 ? root(&f, x_in, x_out, &x) : root(&f, x_out, x_in, &x);
    if (rc != FIL_OK)
        return fil_error_set(err, rc, "omega = %g, force = %g: band edge root failed", pp->omega,
                             pp->force);
    *k_edge = exp(x);
    return FIL_OK;
}

int fil_linear_analyse(double omega, double force, fil_linear *out, fil_error *err)
{
    if (bad(omega) || omega > LINEAR_MAX)
        return fil_error_set(err, FIL_EINVAL, "omega = %g: must be finite, >= 0 and <= %g", omega,
                             LINEAR_MAX);
    double omega_c, k_c;
    int rc = omega_c_at(force, &omega_c, &k_c, err);
    if (rc != FIL_OK) return rc;
    *out = (fil_linear){omega, force, omega_c, 0, NAN, NAN, NAN, NAN};
    if (!(omega > omega_c)) return FIL_OK;

    struct params pp = {omega, force};
    /* A point inside the band: k_c for F > 0; at F = 0, e(k) ~ 144 k^2/75,
     * so k^2 = 75 (Omega - 144) / 288 has half the margin (halved until so). */
    double k_in = force > 0 ? k_c : fmin(1.0, sqrt(75.0 * (omega - 144.0) / 288.0));
    for (int i = 0; !(margin_logk(log(k_in), &pp) > 0); i++) {
        if (force > 0 || i == 100) return FIL_OK; /* marginal to rounding: stable */
        k_in *= 0.5;
    }
    out->unstable = 1;
    if (force > 0) {
        rc = band_edge(&pp, log(k_in), -1, &out->k_lo, err);
        if (rc != FIL_OK) return rc;
    } else {
        out->k_lo = 0.0;
    }
    rc = band_edge(&pp, log(k_in), +1, &out->k_hi, err);
    if (rc != FIL_OK) return rc;

    /* k*: the largest sigma on a grid over the band, then Brent. */
    enum { N = 64 };
    double a = out->k_lo, b = out->k_hi, h = (b - a) / N;
    int jmax = 1;
    double smax = -neg_sigma(a + h, &pp);
    for (int j = 2; j < N; j++) {
        double s = -neg_sigma(a + j * h, &pp);
        if (s > smax) { smax = s; jmax = j; }
    }
    double km = a + jmax * h, kl = a + (jmax - 1) * h, kr = a + (jmax + 1) * h;
    double kbest = km, fbest = -smax;
    gsl_function f = {neg_sigma, &pp};
    if (-smax < neg_sigma(kl, &pp) && -smax < neg_sigma(kr, &pp)) {
        if (minimise(&f, kl, km, kr, 0.0, &kbest, &fbest) != FIL_OK)
            return fil_error_set(err, FIL_ENUMERIC, "omega = %g, force = %g: maximising sigma failed",
                                 omega, force);
    }
    out->k_star = kbest;
    out->sigma_star = -fbest;
    return FIL_OK;
}
