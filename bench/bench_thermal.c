/* The thermal checks of docs/validation.md ("Thermal noise"): a free
 * filament, capillarity and contact off, l_p = 1/kT, against the 2D
 * worm-like chain and the stiff rod's diffusion. Each number is printed
 * with its standard error from batch means (20 batches of the run after
 * its first tenth, so that the error counts the samples' correlation in
 * time) and its distance from the theory in those errors. */
#include "fil.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BATCHES 20

/* A free straight filament at kT, M, dt; 0 when it ran to t_end */
static int run(double kT, int M, double dt, double t_end, double every, fil_result *r)
{
    char text[1024];
    snprintf(text, sizeof text,
             "{\"omega\": 0, \"contact\": false, \"initial\": {\"shape\": \"straight\"}, "
             "\"kT\": %g, \"beta\": 1e8, \"resolution\": {\"tol\": 1e-6, \"M\": %d, \"dt\": %g, "
             "\"integrator\": \"implicit\"}, \"t_end\": %g, \"output\": {\"every\": %g}}",
             kT, M, dt, t_end, every);
    json_error_t jerr;
    json_t *root = json_loads(text, 0, &jerr);
    fil_scene sc;
    fil_error err = {0};
    int rc = root ? fil_scene_from_json(root, &sc, &err) : FIL_EINVAL;
    json_decref(root);
    memset(r, 0, sizeof *r);
    if (!rc) rc = fil_run(&sc, r, NULL, NULL, &err);
    if (rc) {
        fprintf(stderr, "bench_thermal: %s\n", err.msg);
        return rc;
    }
    printf("kT = %g (l_p = %g), M = %d, dt = %g, t_end = %g: %s, %ld steps, %ld refused, "
           "%.1f s\n", kT, 1.0 / kT, M, dt, t_end, fil_status_name(r->status), r->steps,
           r->steps_rejected, r->wall_s);
    if (r->status == FIL_RUN_OK) return 0;
    printf("  (%s: no statistics)\n", r->reason);
    fil_result_free(r);
    return -1;
}

/* The mean of x[0..n) and its standard error from BATCHES batch means. */
static void batch_mean(const double *x, size_t n, double *mean, double *err)
{
    double sum = 0, sum2 = 0;
    size_t per = n / BATCHES;
    for (int b = 0; b < BATCHES; b++) {
        double m = 0;
        for (size_t k = b * per; k < (b + 1) * per; k++) m += x[k];
        m /= (double)per;
        sum += m;
        sum2 += m * m;
    }
    *mean = sum / BATCHES;
    *err = sqrt(fmax(sum2 / BATCHES - *mean * *mean, 0.0) / (BATCHES - 1));
}

static void report(const char *what, const double *x, size_t n, double theory)
{
    double m, e;
    batch_mean(x, n, &m, &e);
    printf("  %-34s %.5g +- %.2g  theory %.5g  ratio %.3f  (%+.1f errors)\n", what, m, e, theory,
           m / theory, (m - theory) / e);
}

/* The stations of snapshot k. */
static const double *snapshot(const fil_result *r, size_t k) { return r->snap_xy + k * (r->M + 1) * 2; }

/* bend angles, the tangent correlation at a few separations and the end-to-end distance */
static void chain(double kT, double dt, double t_end)
{
    fil_result r;
    if (run(kT, 50, dt, t_end, 10 * dt, &r)) return;
    const size_t n = r.M + 1, k0 = r.n_snap / 10, ns = r.n_snap - k0;
    const double h = 1.0 / (double)r.M, lp = 1.0 / kT;
    double *bend = calloc(ns, sizeof(double)), *R2 = calloc(ns, sizeof(double));
    enum { NLAG = 3 };
    const int lag[NLAG] = {5, 20, 45};
    double *corr[NLAG], *phi = calloc(n, sizeof(double));
    for (int l = 0; l < NLAG; l++) corr[l] = calloc(ns, sizeof(double));
    for (size_t k = k0; k < r.n_snap; k++) {
        const double *xy = snapshot(&r, k);
        for (size_t i = 0; i + 1 < n; i++)
            phi[i] = atan2(xy[2 * i + 3] - xy[2 * i + 1], xy[2 * i + 2] - xy[2 * i]);
        double b = 0;
        for (size_t i = 0; i + 2 < n; i++) b += pow(remainder(phi[i + 1] - phi[i], 2 * M_PI), 2);
        bend[k - k0] = b / (double)(n - 2);
        for (int l = 0; l < NLAG; l++) {
            double c = 0;
            for (size_t i = 0; i + lag[l] + 1 < n; i++) c += cos(phi[i + lag[l]] - phi[i]);
            corr[l][k - k0] = c / (double)(n - 1 - lag[l]);
        }
        R2[k - k0] = pow(xy[2 * n - 2] - xy[0], 2) + pow(xy[2 * n - 1] - xy[1], 2);
    }
    report("bend angle variance", bend, ns, h / lp);
    for (int l = 0; l < NLAG; l++) {
        char what[64];
        snprintf(what, sizeof what, "tangent correlation at |s-s'| = %g", lag[l] * h);
        report(what, corr[l], ns, exp(-lag[l] * h / (2 * lp)));
    }
    report("end-to-end <R^2>", R2, ns, 4 * lp - 8 * lp * lp * (1 - exp(-1 / (2 * lp))));
    for (int l = 0; l < NLAG; l++) free(corr[l]);
    free(phi);
    free(bend);
    free(R2);
    fil_result_free(&r);
}

/* The free-free beam's first three modes' squared amplitudes, normal to the chord */
static void modes(double kT, double dt, double t_end)
{
    static const double lambda[3] = {4.730040744862704, 7.853204624095838, 10.995607838001671};
    fil_result r;
    if (run(kT, 50, dt, t_end, 10 * dt, &r)) return;
    const size_t n = r.M + 1, k0 = r.n_snap / 10, ns = r.n_snap - k0;
    const double h = 1.0 / (double)r.M;
    double *a2 = calloc(ns, sizeof(double)), *phi = calloc(n, sizeof(double));
    for (int m = 0; m < 3; m++) {
        double L = lambda[m], sg = (cosh(L) - cos(L)) / (sinh(L) - sin(L)), norm = 0;
        for (size_t i = 0; i < n; i++) {
            double s = (double)i * h, w = (i == 0 || i + 1 == n) ? 0.5 * h : h;
            phi[i] = cosh(L * s) + cos(L * s) - sg * (sinh(L * s) + sin(L * s));
            norm += w * phi[i] * phi[i];
        }
        for (size_t k = k0; k < r.n_snap; k++) {
            const double *xy = snapshot(&r, k);
            double ex = xy[2 * n - 2] - xy[0], ey = xy[2 * n - 1] - xy[1], e = hypot(ex, ey), a = 0;
            for (size_t i = 0; i < n; i++) {
                double w = (i == 0 || i + 1 == n) ? 0.5 * h : h;
                a += w * phi[i] * ((xy[2 * i + 1] - xy[1]) * ex - (xy[2 * i] - xy[0]) * ey) / e;
            }
            a2[k - k0] = a * a / norm;
        }
        char what[64];
        snprintf(what, sizeof what, "mode %d (q L = %.3f) <a^2>", m + 1, L);
        report(what, a2, ns, kT / pow(L, 4));
        printf("  %-34s %.3f\n", "  backward Euler's 1/(1 + q^4 dt/2)", 1.0 / (1.0 + 0.5 * pow(L, 4) * dt));
    }
    free(a2);
    free(phi);
    fil_result_free(&r);
}

/* The centroid's displacements along and across the principal axis and the
 * axis's turn over non-overlapping windows of two lags; the difference of the two
 * lags' mean squares is 2 D (lag2 - lag1), free of the bending modes'
 * constant share */
static void diffusion(double kT, int M, double dt, double t_end)
{
    fil_result r;
    const double every = 10 * dt;
    if (run(kT, M, dt, t_end, every, &r)) return;
    const size_t n = r.M + 1;
    const int lags[2] = {2, 20};
    double mean[2][3], err[2][3];
    for (int q = 0; q < 2; q++) {
        size_t nw = (r.n_snap - 1) / (size_t)lags[q];
        double *d[3];
        for (int c = 0; c < 3; c++) d[c] = calloc(nw, sizeof(double));
        for (size_t w = 0; w < nw; w++) {
            double c0[2] = {0, 0}, c1[2] = {0, 0}, th[2];
            for (int e = 0; e < 2; e++) {
                const double *xy = snapshot(&r, (w + (size_t)e) * (size_t)lags[q]);
                double *c = e ? c1 : c0;
                for (size_t i = 0; i < n; i++) {
                    double wt = (i == 0 || i + 1 == n) ? 0.5 : 1.0;
                    c[0] += wt * xy[2 * i] / (double)r.M;
                    c[1] += wt * xy[2 * i + 1] / (double)r.M;
                }
                /* the principal axis: the free-free modes are orthogonal
                 * to its turn, not to the chord's (mode 2 moves the ends
                 * across it, adding 9% to D_rot at M = 50) */
                double ixx = 0, iyy = 0, ixy = 0;
                for (size_t i = 0; i < n; i++) {
                    double wt = (i == 0 || i + 1 == n) ? 0.5 : 1.0;
                    double ax = xy[2 * i] - c[0], ay = xy[2 * i + 1] - c[1];
                    ixx += wt * ax * ax;
                    iyy += wt * ay * ay;
                    ixy += wt * ax * ay;
                }
                th[e] = 0.5 * atan2(2 * ixy, ixx - iyy);
            }
            double ex = cos(th[0]), ey = sin(th[0]), dx = c1[0] - c0[0], dy = c1[1] - c0[1];
            d[0][w] = pow(dx * ex + dy * ey, 2);
            d[1][w] = pow(dy * ex - dx * ey, 2);
            d[2][w] = pow(remainder(th[1] - th[0], M_PI), 2);
        }
        for (int c = 0; c < 3; c++) {
            batch_mean(d[c], nw, &mean[q][c], &err[q][c]);
            free(d[c]);
        }
    }
    static const char *what[3] = {"D_par", "D_perp", "D_rot"};
    const double theory[3] = {kT, kT, 12 * kT}, span = (lags[1] - lags[0]) * every;
    for (int c = 0; c < 3; c++) {
        double D = (mean[1][c] - mean[0][c]) / (2 * span);
        double e = hypot(err[1][c], err[0][c]) / (2 * span);
        printf("  %-34s %.5g +- %.2g  theory %.5g  ratio %.3f  (%+.1f errors)\n", what[c], D, e,
               theory[c], D / theory[c], (D - theory[c]) / e);
    }
    fil_result_free(&r);
}

int main(void)
{
    for (int s = 0; s < 2; s++) {
        double dt = s ? 4e-5 : 1e-5;
        chain(1.0, dt, 0.5);
        chain(2.0, dt, 0.5);
        modes(0.01, dt, 0.5);
        modes(0.001, dt, 0.5);
        diffusion(0.01, 50, dt, 2.0);
    }
    diffusion(0.01, 100, 1e-5, 2.0);
    diffusion(0.01, 100, 4e-5, 2.0);
    return 0;
}
