/* Initial shapes. Graph shapes y = A g(x/l), x in [0, l], are given the
 * length l that makes the arc length exactly 1 and are sampled at uniform arc
 * length, so the amplitude and the number of half-waves are as asked and the
 * filament starts inextensible (no penalty transient). */
#include "fil_internal.h"
#include "fil_positions.h"

#include <gsl/gsl_rng.h>
#include <gsl/gsl_randist.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static double beam_mode_at(double l, double s)
{
    /* phi = cosh a + cos a - sig (sinh a + sin a), sig = (cosh l - cos l)/(sinh l - sin l).
     * cosh a - sig sinh a = ((1-sig) e^a + (1+sig) e^{-a})/2 cancels for large l
     * unless 1 - sig is formed without subtraction: */
    double den = sinh(l) - sin(l);
    double sig = (cosh(l) - cos(l)) / den;
    double one_minus_sig = (cos(l) - sin(l) - exp(-l)) / den;
    double a = l * s;
    return 0.5 * (one_minus_sig * exp(a) + (1.0 + sig) * exp(-a)) + cos(a) - sig * sin(a);
}

double fil_beam_mode(int n, double s) { return beam_mode_at(fil_beam_lambda(n), s); }

/* The graph shape in the parameter u = x/l in [0,1]: g(u) and dg/du. */
typedef struct graph {
    const fil_initial *init;
    double noise[FIL_MAX_NOISE_MODES];
    int n_noise;
    double lambda; /* beam_mode */
} graph;

static void graph_eval(const graph *g, double u, double *val, double *der)
{
    const fil_initial *in = g->init;
    double v = 0.0, d = 0.0;
    switch (in->shape) {
    case FIL_SHAPE_SINE: {
        double k = in->mode * M_PI + in->skew;
        v = in->amplitude * sin(k * u);
        d = in->amplitude * k * cos(k * u);
        break;
    }
    case FIL_SHAPE_WAVENUMBER:
        v = in->amplitude * sin(in->k * u);
        d = in->amplitude * in->k * cos(in->k * u);
        break;
    case FIL_SHAPE_BEAM_MODE: {
        const double eps = 1e-6;
        v = in->amplitude * beam_mode_at(g->lambda, u);
        d = in->amplitude * (beam_mode_at(g->lambda, u + eps) - beam_mode_at(g->lambda, u - eps)) /
            (2 * eps);
        break;
    }
    default: break;
    }
    for (int m = 0; m < g->n_noise; m++) {
        double k = (m + 1) * M_PI;
        v += g->noise[m] * sin(k * u);
        d += g->noise[m] * k * cos(k * u);
    }
    *val = v;
    *der = d;
}

/* Cumulative arc length of (l u, g(u)) on a fine u grid (trapezoid). */
static double graph_length(const graph *g, double l, size_t nf, double *cum)
{
    double prev = 0.0, acc = 0.0;
    for (size_t k = 0; k <= nf; k++) {
        double u = (double)k / (double)nf, v, d;
        graph_eval(g, u, &v, &d);
        double speed = sqrt(l * l + d * d);
        if (k > 0) acc += 0.5 * (prev + speed) / (double)nf;
        if (cum) cum[k] = acc;
        prev = speed;
    }
    return acc;
}

static int graph_shape(const graph *g, size_t M, double *x, double *y, fil_error *err)
{
    const size_t nf = 64 * M;
    /* length(l) is increasing in l; length(0) = int |g'| must be below 1 */
    double lo = 0.0, hi = 1.0;
    if (graph_length(g, lo, 4096, NULL) >= 1.0)
        return fil_error_set(err, FIL_EINVAL,
                             "initial.amplitude: %g makes the curve longer than the filament",
                             g->init->amplitude);
    for (int it = 0; it < 100; it++) {
        double mid = 0.5 * (lo + hi);
        if (graph_length(g, mid, 4096, NULL) < 1.0) lo = mid; else hi = mid;
    }
    double *cum = malloc((nf + 1) * sizeof(double));
    if (!cum) return fil_error_set(err, FIL_ENOMEM, "initial shape: out of memory");
    double l = 0.5 * (lo + hi), total = graph_length(g, l, nf, cum);
    size_t k = 0;
    for (size_t i = 0; i <= M; i++) {
        double target = total * (double)i / (double)M;
        while (k + 1 < nf && cum[k + 1] < target) k++;
        double frac = (target - cum[k]) / (cum[k + 1] - cum[k]);
        double u = ((double)k + frac) / (double)nf, v, d;
        graph_eval(g, u, &v, &d);
        x[i] = l * u / total;
        y[i] = v / total;
    }
    free(cum);
    return FIL_OK;
}

/* Two legs along x at distance gap, joined by a half circle centred at arc
 * length `fold`; exact in arc length. */
static int hairpin_shape(const fil_initial *in, size_t M, double *x, double *y, fil_error *err)
{
    double r = 0.5 * in->gap, arc = M_PI * r;
    double s1 = in->fold - 0.5 * arc, s2 = in->fold + 0.5 * arc;
    if (s1 <= 0.0 || s2 >= 1.0)
        return fil_error_set(err, FIL_EINVAL,
                             "initial.gap: %g leaves no straight legs with fold %g", in->gap,
                             in->fold);
    for (size_t i = 0; i <= M; i++) {
        double s = (double)i / (double)M;
        if (s <= s1) {
            x[i] = s;
            y[i] = 0.0;
        } else if (s < s2) {
            double a = (s - s1) / r - 0.5 * M_PI;
            x[i] = s1 + r * cos(a);
            y[i] = r + r * sin(a);
        } else {
            x[i] = s1 - (s - s2);
            y[i] = in->gap;
        }
    }
    return FIL_OK;
}

/* Resamples a polyline at uniform arc length and scales it to unit length. */
static int polyline_shape(const double *px, const double *py, size_t np, size_t M, double *x,
                          double *y, fil_error *err, const char *path)
{
    double *cum = malloc(np * sizeof(double));
    if (!cum) return fil_error_set(err, FIL_ENOMEM, "initial shape: out of memory");
    cum[0] = 0.0;
    for (size_t k = 1; k < np; k++) cum[k] = cum[k - 1] + hypot(px[k] - px[k - 1], py[k] - py[k - 1]);
    double total = cum[np - 1];
    if (!(total > 0.0)) {
        free(cum);
        return fil_error_set(err, FIL_EINVAL, "initial.path: '%s' has zero length", path);
    }
    size_t k = 0;
    for (size_t i = 0; i <= M; i++) {
        double target = total * (double)i / (double)M;
        while (k + 2 < np && cum[k + 1] < target) k++;
        double seg = cum[k + 1] - cum[k], frac = seg > 0 ? (target - cum[k]) / seg : 0.0;
        x[i] = (px[k] + frac * (px[k + 1] - px[k]) - px[0]) / total;
        y[i] = (py[k] + frac * (py[k + 1] - py[k]) - py[0]) / total;
    }
    free(cum);
    return FIL_OK;
}

int fil_initial_shape(const fil_initial *init, long seed, size_t M, double *x, double *y,
                      fil_error *err)
{
    graph g = {.init = init, .n_noise = 0};
    if (init->shape == FIL_SHAPE_BEAM_MODE) g.lambda = fil_beam_lambda(init->mode);
    if (init->noise > 0.0) {
        if (init->noise_modes < 1 || init->noise_modes > FIL_MAX_NOISE_MODES)
            return fil_error_set(err, FIL_EINVAL, "initial.noise_modes: %d is not in [1, %d]",
                                 init->noise_modes, FIL_MAX_NOISE_MODES);
        gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
        if (!rng) return fil_error_set(err, FIL_ENOMEM, "initial noise: out of memory");
        gsl_rng_set(rng, (unsigned long)seed);
        g.n_noise = init->noise_modes;
        for (int m = 0; m < g.n_noise; m++)
            g.noise[m] = init->noise * gsl_ran_gaussian(rng, 1.0) / sqrt((double)g.n_noise);
        gsl_rng_free(rng);
    }
    switch (init->shape) {
    case FIL_SHAPE_STRAIGHT:
    case FIL_SHAPE_SINE:
    case FIL_SHAPE_WAVENUMBER:
    case FIL_SHAPE_BEAM_MODE:
        return graph_shape(&g, M, x, y, err);
    case FIL_SHAPE_HAIRPIN:
        return hairpin_shape(init, M, x, y, err);
    case FIL_SHAPE_FILE: {
        fil_positions p;
        int rc = fil_read_positions(init->path, -1, &p, err);
        if (rc) {
            /* an unreadable initial file is bad input, named by its field;
             * running out of memory stays what it is */
            return base_error_prefix(err, rc == FIL_ENOMEM ? FIL_ENOMEM : FIL_EINVAL,
                                     "initial.path");
        }
        rc = polyline_shape(p.x, p.y, p.n, M, x, y, err, init->path);
        fil_positions_free(&p);
        return rc;
    }
    }
    return fil_error_set(err, FIL_EINVAL, "initial.shape: unknown shape %d", (int)init->shape);
}
