/* A full time step and its parts at M = 200, 600, 2000 on the buckling sine
 * (Omega = 2500, y = 0.05 sin(pi s), F = 0), each part timed from the outside
 * on the simulation's own state, so the solver's hot path carries no timers:
 *   step      fil_sim_step (the implicit solve, then the forces at the new state)
 *   kernel    fil_kernel_apply
 *   tension   fil_sim_forces - kernel: derivatives, the tension equation (its
 *             tridiagonal solve, dgtsv, also shown alone), the contact check,
 *             assembly
 *   implicit  dgbtrs on the step's band LU, plus dgbtrf of a band matrix of the
 *             same shape when the scene refactorises every step (implicit
 *             tension); otherwise the LU is made only when dt changes
 *   rest      step - fil_sim_forces - implicit: right-hand sides, end rows,
 *             history
 * Times are CPU time, the best of ten interleaved rounds. Plain text on stdout. */
#include "bench.h"
#include "fil_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { KL = 3, KU = 3, LDAB = 2 * KL + KU + 1 }; /* imex.c's band storage */

static void die(const char *what, const fil_error *err)
{
    fprintf(stderr, "bench_step: %s%s%s\n", what, err ? ": " : "", err ? err->msg : "");
    exit(1);
}

typedef struct parts {
    fil_sim *sim;
    double dt;
    double *Nx, *Ny, *b, *sub, *mid, *sup, *rhs, *band;
    int *ipiv;
} parts;

enum part { STEP, FORCES, KERNEL, DGTSV, DGBTRS, DGBTRF, NPARTS };

static void call(void *arg, int which)
{
    parts *p = arg;
    fil_sim *sim = p->sim;
    const size_t M = sim->M, n = M + 1;
    fil_error err;
    switch ((enum part)which) {
    case STEP:
        if (fil_sim_step(sim, p->dt, &err)) die("step", &err);
        break;
    case FORCES: fil_sim_forces(sim, sim->x, sim->y, sim->t, p->Nx, p->Ny); break;
    case KERNEL:
        fil_kernel_apply(&sim->kernel, sim->x, sim->y, sim->xs, sim->ys, sim->xss, sim->yss,
                         p->Nx, p->Ny);
        break;
    case DGTSV: {
        /* the tension equation's system: S_ss - |x_ss|^2 S on the interior */
        const size_t m = M - 1;
        const double ih2 = 1.0 / (sim->h * sim->h);
        for (size_t k = 0; k < m; k++) {
            p->mid[k] = -2 * ih2 - sim->diag[k + 1];
            p->sub[k] = p->sup[k] = ih2;
            p->rhs[k] = sim->S[k + 1];
        }
        LAPACKE_dgtsv(LAPACK_COL_MAJOR, (lapack_int)m, 1, p->sub, p->mid, p->sup, p->rhs,
                      (lapack_int)m);
        break;
    }
    case DGBTRS:
        memcpy(p->b, sim->x, n * sizeof(double));
        memcpy(p->b + n, sim->y, n * sizeof(double));
        if (LAPACKE_dgbtrs(LAPACK_COL_MAJOR, 'N', (lapack_int)n, KL, KU, 2, sim->ab, LDAB,
                           sim->ipiv, p->b, (lapack_int)n))
            die("dgbtrs failed", NULL);
        break;
    case DGBTRF: {
        /* 1/dt + D^4 on the interior: the step's shape, and its cost, since
         * elimination on a band does the same work whatever the entries */
        const double ih4 = 1.0 / pow(sim->h, 4), d[] = {ih4, -4 * ih4, 6 * ih4, -4 * ih4, ih4};
        memset(p->band, 0, LDAB * n * sizeof(double));
        for (size_t i = 0; i < n; i++)
            for (int o = -2; o <= 2; o++) {
                size_t j = i + (size_t)o;
                if (j >= n) continue; /* wraps below 0 */
                p->band[(KL + KU + i - j) + j * LDAB] = d[o + 2] + (o ? 0 : 1 / p->dt);
            }
        if (LAPACKE_dgbtrf(LAPACK_COL_MAJOR, (lapack_int)n, (lapack_int)n, KL, KU, p->band, LDAB,
                           p->ipiv))
            die("dgbtrf failed", NULL);
        break;
    }
    case NPARTS: break;
    }
}

int main(void)
{
    const size_t Ms[] = {200, 600, 2000};
    const double dts[] = {1e-8, 1e-8, 1e-9}; /* the paper's step; the growth protocol's at 2000 */
    printf("time per step, buckling sine: Omega = 2500, F = 0, y = 0.05 sin(pi s), "
           "delta = epsilon = 0.01\n");
    printf("CPU microseconds per call (%% of the step); tension = forces - kernel, of which\n"
           "dgtsv; implicit = dgbtrs (+ dgbtrf where the LU is made every step, LU = each);\n"
           "rest = step - forces - implicit\n");
    printf("%6s %7s %8s %15s %15s %8s %15s %4s %15s %8s\n", "M", "dt", "step", "kernel", "tension",
           "dgtsv", "implicit", "LU", "rest", "steps/s");
    for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++) {
        const size_t M = Ms[m], n = M + 1;
        fil_scene sc;
        fil_error err;
        fil_scene_defaults(&sc);
        sc.omega = 2500;
        sc.initial.shape = FIL_SHAPE_SINE;
        sc.initial.mode = 1;
        sc.initial.amplitude = 0.05;
        fil_scene_fixed_step(&sc, (int)M, dts[m]);
        sc.beta = fmin(5e6, 0.05 / sc.dt);
        sc.epsilon = sc.delta;
        double *xy = malloc(2 * n * sizeof(double));
        if (!xy) die("out of memory", NULL);
        if (fil_initial_shape(&sc.initial, sc.seed, M, xy, xy + n, &err)) die("shape", &err);
        fil_sim sim;
        if (fil_sim_init(&sim, &sc, xy, xy + n, M, &err)) die("init", &err);
        parts p = {.sim = &sim, .dt = sc.dt};
        double **arrays[] = {&p.Nx, &p.Ny, &p.sub, &p.mid, &p.sup, &p.rhs};
        for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++)
            if (!(*arrays[a] = malloc(n * sizeof(double)))) die("out of memory", NULL);
        p.b = malloc(2 * n * sizeof(double));
        p.band = malloc(LDAB * n * sizeof(double));
        p.ipiv = malloc(n * sizeof(int));
        if (!p.b || !p.band || !p.ipiv) die("out of memory", NULL);
        /* past the first two steps, whose changing BDF coefficients refactorise */
        for (int k = 0; k < 3; k++) call(&p, STEP);
        /* the best of ten interleaved rounds, so that other work on the
         * machine, which slows every part alike, spares the split */
        double t[NPARTS];
        for (int k = 0; k < NPARTS; k++) t[k] = INFINITY;
        for (int r = 0; r < 10; r++)
            for (int k = 0; k < NPARTS; k++) t[k] = fmin(t[k], bench_batch(call, &p, k));
        if (!isfinite(sim.x[M / 2] + sim.y[M / 2])) die("the scene diverged", NULL);
        double step = t[STEP], tension = t[FORCES] - t[KERNEL];
        double implicit = t[DGBTRS] + (sim.tension_implicit ? t[DGBTRF] : 0);
        double rest = step - t[FORCES] - implicit;
        printf("%6zu %7.0e %8.1f %8.1f (%4.1f%%) %8.1f (%4.1f%%) %8.1f %8.1f (%4.1f%%) %4s "
               "%8.1f (%4.1f%%) %8.0f\n",
               M, sc.dt, 1e6 * step, 1e6 * t[KERNEL], 100 * t[KERNEL] / step, 1e6 * tension,
               100 * tension / step, 1e6 * t[DGTSV], 1e6 * implicit, 100 * implicit / step,
               sim.tension_implicit ? "each" : "once", 1e6 * rest, 100 * rest / step, 1 / step);
        for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++) free(*arrays[a]);
        free(p.b);
        free(p.band);
        free(p.ipiv);
        fil_sim_free(&sim);
        free(xy);
    }
    return 0;
}
