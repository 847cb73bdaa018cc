/* The growth-rate protocol of section IV A and the exact linear rate of its
 * sine seed (docs/validation.md explains why they differ from eq. dispersion). */
#include "fil_internal.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <math.h>
#include <stdlib.h>

void fil_growth_defaults(fil_growth *g)
{
    g->delta = 0.01;
    g->M = 2000;
    g->steps = 10;
    g->dt = 1e-9;
    g->amplitude = 1e-4;
    g->kernel_domain = FIL_KERNEL_TANGENT;
}

double fil_straight_tension(double s, double omega, double force, double delta)
{
    /* eq. T0 with e.[s F1 - (1-s) F0] = F for F0 = -F e, F1 = F e */
    double c = log((1.0 + delta - s) / (s + delta));
    return force + omega * ((1.0 - s) * c + log((s + delta) / (1.0 + delta)) +
                            delta * log((1.0 - s + delta) * (s + delta) / (delta * (1.0 + delta))));
}

/* ---- the linearised operator on y = sin(k s) ---- */

typedef struct lin_ctx {
    double k, s, delta;
    enum fil_kernel_domain domain;
    gsl_integration_workspace *inner;
    int status; /* the first failure of an inner quadrature, GSL_SUCCESS if none */
} lin_ctx;

/* y on the kernel's domain: sin(k s) on [0,1], continued along the end tangents */
static double seed(const lin_ctx *c, double s)
{
    if (s < 0.0) return c->k * s;
    if (s > 1.0) return sin(c->k) + (s - 1.0) * c->k * cos(c->k);
    return sin(c->k * s);
}

/* (y(s') - y(s))/(s'-s)^2 - y'(s)/(s'-s), by its Taylor series near s' = s */
static double kernel_integrand(double sp, void *p)
{
    const lin_ctx *c = p;
    double d = sp - c->s, k = c->k;
    double y1 = k * cos(k * c->s);
    if (fabs(d) < 1e-4 && sp >= 0.0 && sp <= 1.0) {
        double y2 = -k * k * sin(k * c->s), y3 = -k * k * k * cos(k * c->s);
        double y4 = k * k * k * k * sin(k * c->s);
        return y2 / 2 + y3 * d / 6 + y4 * d * d / 24;
    }
    return (seed(c, sp) - seed(c, c->s)) / (d * d) - y1 / d;
}

/* GSL_EROUND is no failure here: the absolute tolerance 1e-12 is below the
 * rounding of integrands of size k^2, and at large k (from 11 pi at delta =
 * 0.01, 3.2 pi at others) QAG stops at the best that doubles give: of 5760
 * rates at k up to 24 pi, Omega up to 1e4 and delta from 1e-3 to 0.05, 1612
 * did so and none failed otherwise. */
static double kernel_at(lin_ctx *c, double s)
{
    c->s = s;
    gsl_function f = {kernel_integrand, c};
    double lo = c->domain == FIL_KERNEL_TANGENT ? -c->delta : 0.0;
    double hi = c->domain == FIL_KERNEL_TANGENT ? 1.0 + c->delta : 1.0;
    double pts[5];
    size_t np = 0;
    pts[np++] = lo;
    if (lo < 0.0 && s > 0.0) pts[np++] = 0.0;
    if (s > lo && s < hi) pts[np++] = s;
    if (hi > 1.0 && s < 1.0) pts[np++] = 1.0;
    pts[np++] = hi;
    double total = 0.0;
    for (size_t i = 0; i + 1 < np; i++) {
        double r, e;
        int st = gsl_integration_qag(&f, pts[i], pts[i + 1], 1e-12, 1e-10, 1000,
                                     GSL_INTEG_GAUSS31, c->inner, &r, &e);
        if (st != GSL_SUCCESS && st != GSL_EROUND && !c->status) c->status = st;
        total += r;
    }
    return total;
}

typedef struct outer_ctx {
    lin_ctx lin;
    double omega, force;
} outer_ctx;

/* sin(ks) (T* y'' + Omega K[y]) at s; the bending part is added exactly */
static double outer_integrand(double s, void *p)
{
    outer_ctx *o = p;
    double k = o->lin.k, y = sin(k * s);
    double T = fil_straight_tension(s, o->omega, o->force, o->lin.delta);
    double val = T * (-k * k * y);
    if (o->omega != 0.0) val += o->omega * kernel_at(&o->lin, s);
    return y * val;
}

/* GSL's failures come back as the status each integration returns, not
 * through its error handler: that is one per process (GSL: to be set from
 * the main thread only), so it is the program's to turn off once (fil.h),
 * not the library's to swap at each call under another thread or run. */
int fil_growth_linear(double omega, double force, double k, double delta,
                      enum fil_kernel_domain domain, double *sigma, fil_error *err)
{
    if (!(k > 0.0)) return fil_error_set(err, FIL_EINVAL, "k: %g is not > 0", k);
    outer_ctx o = {.lin = {.k = k, .delta = delta, .domain = domain}, .omega = omega, .force = force};
    o.lin.inner = gsl_integration_workspace_alloc(1000);
    gsl_integration_workspace *outer = gsl_integration_workspace_alloc(1000);
    int rc = FIL_OK;
    if (!o.lin.inner || !outer) {
        rc = fil_error_set(err, FIL_ENOMEM, "growth: out of memory");
    } else {
        gsl_function f = {outer_integrand, &o};
        double num, e;
        /* oscillatory: split the outer integral into half-wavelengths */
        int pieces = (int)ceil(k / M_PI) + 1, st = GSL_SUCCESS;
        num = 0.0;
        for (int i = 0; i < pieces && !st; i++) {
            double r;
            st = gsl_integration_qag(&f, (double)i / pieces, (double)(i + 1) / pieces, 1e-12,
                                     1e-10, 1000, GSL_INTEG_GAUSS31, outer, &r, &e);
            if (st == GSL_EROUND) st = GSL_SUCCESS; /* see kernel_at */
            num += r;
        }
        if (!st) st = o.lin.status;
        double norm = 0.5 - sin(2.0 * k) / (4.0 * k); /* int_0^1 sin^2 */
        if (st)
            rc = fil_error_set(err, FIL_ENUMERIC, "growth: the linear rate at k = %g: %s", k,
                               gsl_strerror(st));
        else
            *sigma = -k * k * k * k + num / norm;
    }
    gsl_integration_workspace_free(o.lin.inner);
    gsl_integration_workspace_free(outer);
    return rc;
}

/* 2 int_0^1 sin(k s) y ds by the trapezoid rule on the grid */
static double projection(const double *y, size_t M, double k)
{
    double acc = 0.0;
    for (size_t i = 0; i <= M; i++) {
        double w = (i == 0 || i == M) ? 0.5 : 1.0;
        acc += w * sin(k * (double)i / (double)M) * y[i];
    }
    return 2.0 * acc / (double)M;
}

int fil_growth_measure(fil_growth *g, fil_error *err)
{
    if (g->M < 16) return fil_error_set(err, FIL_EINVAL, "--M: %d is below 16", g->M);
    if (g->steps < 1) return fil_error_set(err, FIL_EINVAL, "--steps: %d is below 1", g->steps);
    fil_scene sc;
    fil_scene_defaults(&sc);
    sc.omega = g->omega;
    sc.force.force[0] = g->force;
    sc.delta = g->delta;
    sc.epsilon = g->delta;
    sc.kernel_domain = g->kernel_domain;
    fil_scene_fixed_step(&sc, g->M, g->dt);
    sc.beta = 5e6 * g->dt <= 0.05 ? 5e6 : 0.05 / g->dt; /* the paper's penalty */
    sc.tension_implicit = 0;                             /* and its explicit tension */
    sc.initial.shape = FIL_SHAPE_WAVENUMBER;
    sc.initial.k = g->k;
    sc.initial.amplitude = g->amplitude;
    const size_t n = (size_t)g->M + 1;
    double *x0 = malloc(2 * n * sizeof(double));
    if (!x0) return fil_error_set(err, FIL_ENOMEM, "growth: out of memory");
    int rc = fil_initial_shape(&sc.initial, 0, (size_t)g->M, x0, x0 + n, err);
    fil_sim sim;
    if (!rc) rc = fil_sim_init(&sim, &sc, x0, x0 + n, (size_t)g->M, err);
    if (rc) {
        free(x0);
        return rc;
    }
    /* normalised by the seed's own projection: equal to a0 only when k = n pi */
    double a0 = projection(x0 + n, (size_t)g->M, g->k);
    free(x0);
    for (int s = 0; s < g->steps && !rc; s++) rc = fil_sim_step(&sim, g->dt, err);
    if (!rc) {
        double an = projection(sim.y, (size_t)g->M, g->k);
        g->sigma_numeric = log(an / a0) / (g->steps * g->dt);
        g->sigma_analytic = fil_linear_sigma(g->k, g->omega, g->force);
        rc = fil_growth_linear(g->omega, g->force, g->k, g->delta, g->kernel_domain,
                               &g->sigma_linear, err);
    }
    fil_sim_free(&sim);
    return rc;
}
