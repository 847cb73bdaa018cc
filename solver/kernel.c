/* The capillary kernel: the O(M^2) direct sum behind Omega K[x] (eq. filpos)
 * and the capillary energy (eq. Energy). Replaceable by a fast summation
 * without touching its callers: they see only fil_kernel_apply. */
#include "fil_internal.h"

#include <gsl/gsl_integration.h>
#include <math.h>
#include <stdlib.h>

double fil_kernel_c(double s, double delta) { return log((1.0 + delta - s) / (s + delta)); }

static double xlogx(double u) { return u > 0.0 ? u * log(u) : 0.0; }

double fil_kernel_C(double s, double delta)
{
    return -xlogx(1.0 + delta - s) - xlogx(s + delta);
}

/* int_{-delta}^{s-delta} log(s-s') ds' + int_{s+delta}^{1+delta} log(s'-s) ds' */
static double primed_log_integral(double s, double delta)
{
    double phi_d = xlogx(delta) - delta;
    return (xlogx(s + delta) - (s + delta)) + (xlogx(1.0 + delta - s) - (1.0 + delta - s)) -
           2.0 * phi_d;
}

int fil_kernel_init(fil_kernel *k, size_t M, double delta, enum fil_kernel_domain domain,
                    fil_error *err)
{
    k->M = M;
    k->h = 1.0 / (double)M;
    k->delta = delta;
    k->domain = domain;
    size_t n = M + 1;
    k->W = malloc(4 * n * sizeof(double));
    if (!k->W) return fil_error_set(err, FIL_ENOMEM, "kernel: out of memory at M = %zu", M);
    k->c = k->W + n;
    k->C = k->c + n;
    k->L = k->C + n;
    for (size_t i = 0; i < n; i++) {
        double s = (double)i * k->h, acc = 0.0;
        for (size_t j = 0; j < n; j++) {
            if (j == i) continue;
            double wj = (j == 0 || j == M) ? 0.5 * k->h : k->h;
            acc += wj / (((double)j - (double)i) * k->h);
        }
        k->W[i] = acc;
        k->c[i] = fil_kernel_c(s, delta);
        k->C[i] = fil_kernel_C(s, delta);
        k->L[i] = primed_log_integral(s, delta);
    }
    gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc(FIL_KERNEL_NQ);
    if (!t) {
        free(k->W);
        return fil_error_set(err, FIL_ENOMEM, "kernel: out of memory for the Gauss rule");
    }
    for (size_t q = 0; q < FIL_KERNEL_NQ; q++)
        gsl_integration_glfixed_point(-delta, 0.0, q, &k->q_s[q], &k->q_w[q], t);
    gsl_integration_glfixed_table_free(t);
    return FIL_OK;
}

void fil_kernel_free(fil_kernel *k)
{
    free(k->W);
    k->W = k->c = k->C = k->L = NULL;
}

/* Adds the tangent-extension parts of K at node i: the filament continued as
 * x(0) + s' x_s(0) for s' in [-delta, 0] and x(1) + (s'-1) x_s(1) beyond 1. */
static void extension_terms(const fil_kernel *k, size_t i, const double *x, const double *y,
                            const double *xs, const double *ys, double *kx, double *ky)
{
    const size_t M = k->M;
    const double si = (double)i * k->h;
    double ax = 0.0, ay = 0.0;
    for (size_t q = 0; q < FIL_KERNEL_NQ; q++) {
        double u = k->q_s[q], w = k->q_w[q]; /* u in [-delta, 0] */
        /* left: s' = u */
        double dx = x[0] + u * xs[0] - x[i], dy = y[0] + u * ys[0] - y[i];
        double inv = 1.0 / (dx * dx + dy * dy), sub = 1.0 / (u - si);
        ax += w * (dx * inv - xs[i] * sub);
        ay += w * (dy * inv - ys[i] * sub);
        /* right: s' = 1 - u */
        dx = x[M] - u * xs[M] - x[i];
        dy = y[M] - u * ys[M] - y[i];
        inv = 1.0 / (dx * dx + dy * dy);
        sub = 1.0 / (1.0 - u - si);
        ax += w * (dx * inv - xs[i] * sub);
        ay += w * (dy * inv - ys[i] * sub);
    }
    *kx += ax;
    *ky += ay;
}

void fil_kernel_apply(const fil_kernel *k, const double *restrict x, const double *restrict y,
                      const double *xs, const double *ys, const double *xss, const double *yss,
                      double *restrict Kx, double *restrict Ky)
{
    const size_t M = k->M, n = M + 1;
    const double h = k->h;
    for (size_t i = 0; i < n; i++) Kx[i] = Ky[i] = 0.0;
    /* (x_j - x_i)/|x_j - x_i|^2 is antisymmetric in (i, j): each pair once, with
     * unit weights; the half weights of the end nodes are corrected below. */
    for (size_t i = 0; i < n; i++) {
        const double xi = x[i], yi = y[i];
        double ax = 0.0, ay = 0.0;
        for (size_t j = i + 1; j < n; j++) {
            double dx = x[j] - xi, dy = y[j] - yi;
            double inv = 1.0 / (dx * dx + dy * dy);
            double fx = dx * inv, fy = dy * inv;
            ax += fx;
            ay += fy;
            Kx[j] -= fx;
            Ky[j] -= fy;
        }
        Kx[i] += ax;
        Ky[i] += ay;
    }
    for (size_t i = 0; i < n; i++) {
        double sx = h * Kx[i], sy = h * Ky[i];
        /* the end nodes carry weight h/2 */
        for (size_t e = 0; e <= M; e += M) {
            if (e == i) continue;
            double dx = x[e] - x[i], dy = y[e] - y[i];
            double inv = 1.0 / (dx * dx + dy * dy);
            sx -= 0.5 * h * dx * inv;
            sy -= 0.5 * h * dy * inv;
        }
        /* diagonal: finite part x_ss/(2|x_s|^2) - x_s (x_s.x_ss)/|x_s|^4 */
        double g2 = xs[i] * xs[i] + ys[i] * ys[i], dot = xs[i] * xss[i] + ys[i] * yss[i];
        double wi = (i == 0 || i == M) ? 0.5 * h : h;
        sx += wi * (0.5 * xss[i] / g2 - xs[i] * dot / (g2 * g2));
        sy += wi * (0.5 * yss[i] / g2 - ys[i] * dot / (g2 * g2));
        sx -= xs[i] * k->W[i];
        sy -= ys[i] * k->W[i];
        if (k->domain == FIL_KERNEL_TANGENT) extension_terms(k, i, x, y, xs, ys, &sx, &sy);
        Kx[i] = sx;
        Ky[i] = sy;
    }
}

double fil_kernel_log_energy(const fil_kernel *k, const double *x, const double *y,
                             const double *xs, const double *ys)
{
    /* log R = log|s'-s| + log(R/|s'-s|): the first part analytically over the
     * primed domain (k->L), the second, regular, by the kernel's quadrature. */
    const size_t M = k->M, n = M + 1;
    const double h = k->h;
    double total = 0.0;
    for (size_t i = 0; i < n; i++) {
        double wi = (i == 0 || i == M) ? 0.5 * h : h, acc = 0.0;
        for (size_t j = 0; j < n; j++) {
            double wj = (j == 0 || j == M) ? 0.5 * h : h;
            if (j == i) {
                acc += wj * 0.5 * log(xs[i] * xs[i] + ys[i] * ys[i]);
                continue;
            }
            double dx = x[j] - x[i], dy = y[j] - y[i], ds = ((double)j - (double)i) * h;
            acc += wj * 0.5 * log((dx * dx + dy * dy) / (ds * ds));
        }
        if (k->domain == FIL_KERNEL_TANGENT) {
            double si = (double)i * h;
            for (size_t q = 0; q < FIL_KERNEL_NQ; q++) {
                double u = k->q_s[q], w = k->q_w[q];
                double dx = x[0] + u * xs[0] - x[i], dy = y[0] + u * ys[0] - y[i];
                acc += w * 0.5 * log((dx * dx + dy * dy) / ((u - si) * (u - si)));
                dx = x[M] - u * xs[M] - x[i];
                dy = y[M] - u * ys[M] - y[i];
                acc += w * 0.5 * log((dx * dx + dy * dy) / ((1.0 - u - si) * (1.0 - u - si)));
            }
        }
        total += wi * (acc + k->L[i]);
    }
    return total;
}
