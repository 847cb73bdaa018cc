/* The O(M^2) parts of a step and of a trace point, CPU time per call at
 * M = 600, 2000, 4000, 8000 in one run, on a folded and an unfolded shape:
 *   kernel    fil_kernel_apply, every step
 *   energy    fil_kernel_log_energy, every trace point; its plain loop
 *             (fil_kernel_log_energy_direct) once, for the speed-up, and
 *             their relative disagreement
 *   contact   fil_contact_find with the solver's arguments, every step in
 *             contact
 * Times are the best of ten interleaved rounds. Plain text on stdout; exit 1
 * if the energies disagree beyond 1e-12. */
#include "bench.h"
#include "fil_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static const double TOLERANCE = 1e-12; /* relative, as tests/test_solver.c */
static const double EPS = 0.01;        /* delta = epsilon, the scenes' default */
enum { ROUNDS = 10, LEGS = 10 };

static void die(const char *what, const fil_error *err)
{
    fprintf(stderr, "bench_parts: %s%s%s\n", what, err ? ": " : "", err ? err->msg : "");
    exit(1);
}

typedef struct state {
    size_t M;
    fil_kernel k;
    fil_contact *contact;
    double *x, *y, *xs, *ys, *xss, *yss, *Kx, *Ky, *dist;
    int *partner;
    double energy; /* the last fil_kernel_log_energy */
} state;

enum part { KERNEL, ENERGY, CONTACT, NPARTS };

static void call(void *arg, int which)
{
    state *p = arg;
    fil_error err;
    switch ((enum part)which) {
    case KERNEL:
        fil_kernel_apply(&p->k, p->x, p->y, p->xs, p->ys, p->xss, p->yss, p->Kx, p->Ky);
        break;
    case ENERGY: p->energy = fil_kernel_log_energy(&p->k, p->x, p->y, p->xs, p->ys); break;
    case CONTACT:
        /* sim.c's search: partners beyond FIL_CONTACT_RANGE epsilon of arc
         * length, within its CONTACT_REACH = 8 epsilon */
        if (fil_contact_find(p->contact, p->x, p->y, p->M + 1, 1.0 / (double)p->M,
                             FIL_CONTACT_RANGE * EPS, 8 * EPS, p->partner, p->dist, NULL, &err))
            die("contact", &err);
        break;
    case NPARTS: break;
    }
}

static void state_init(state *p, size_t M, int folded)
{
    fil_error err;
    const size_t n = M + 1;
    p->M = M;
    double **arrays[] = {&p->x, &p->y, &p->xs, &p->ys, &p->xss, &p->yss, &p->Kx, &p->Ky, &p->dist};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++)
        if (!(*arrays[a] = malloc(n * sizeof(double)))) die("out of memory", NULL);
    if (!(p->partner = malloc(n * sizeof(int))) || !(p->contact = fil_contact_new(n)))
        die("out of memory", NULL);
    if (folded) {
        accordion(M, LEGS, 2 * EPS, p->x, p->y);
    } else {
        fil_initial sine = {.shape = FIL_SHAPE_SINE, .mode = 1, .amplitude = 0.05};
        if (fil_initial_shape(&sine, 1, M, p->x, p->y, &err)) die("shape", &err);
    }
    bench_derivatives(M, p->x, p->y, p->xs, p->ys, p->xss, p->yss);
    if (fil_kernel_init(&p->k, M, EPS, FIL_KERNEL_TANGENT, &err)) die("kernel", &err);
}

static void state_free(state *p)
{
    fil_kernel_free(&p->k);
    fil_contact_free(p->contact);
    double *arrays[] = {p->x, p->y, p->xs, p->ys, p->xss, p->yss, p->Kx, p->Ky, p->dist};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++) free(arrays[a]);
    free(p->partner);
}

int main(void)
{
    const size_t Ms[] = {600, 2000, 4000, 8000};
    const char *shapes[] = {"sine 0.05 sin(pi s)", "accordion, 10 legs at 2 eps"};
    printf("CPU microseconds per call, best of %d rounds; delta = epsilon = %g, tangent domain;\n"
           "plain = fil_kernel_log_energy_direct (one call); diff = |fast - plain| / |plain|\n",
           ROUNDS, EPS);
    printf("%6s %-28s %10s %10s %8s %12s %8s %10s %8s %9s\n", "M", "shape", "kernel", "energy",
           "E/K", "plain", "speedup", "contact", "C/K", "diff");
    double worst = 0;
    for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++)
        for (int folded = 0; folded < 2; folded++) {
            state p;
            state_init(&p, Ms[m], folded);
            /* the best of ROUNDS interleaved batches: other work on the
             * machine slows every part alike, and the best batch is the one
             * it spared */
            double t[NPARTS];
            for (int k = 0; k < NPARTS; k++) t[k] = INFINITY;
            for (int r = 0; r < ROUNDS; r++)
                for (int k = 0; k < NPARTS; k++) t[k] = fmin(t[k], bench_batch(call, &p, k));
            double t0 = bench_now();
            double plain = fil_kernel_log_energy_direct(&p.k, p.x, p.y, p.xs, p.ys);
            double tp = bench_now() - t0, diff = fabs(p.energy - plain) / fabs(plain);
            if (!(diff <= worst)) worst = diff; /* NaN counts as the worst */
            printf("%6zu %-28s %10.1f %10.1f %8.3f %12.1f %8.1f %10.1f %8.3f %9.2e\n", Ms[m],
                   shapes[folded], 1e6 * t[KERNEL], 1e6 * t[ENERGY], t[ENERGY] / t[KERNEL],
                   1e6 * tp, tp / t[ENERGY], 1e6 * t[CONTACT], t[CONTACT] / t[KERNEL], diff);
            state_free(&p);
        }
    printf("worst energy disagreement: %.2e (tolerance %.0e)\n", worst, TOLERANCE);
    if (!(worst <= TOLERANCE)) {
        fprintf(stderr, "bench_parts: fil_kernel_log_energy disagrees with the plain loop\n");
        return 1;
    }
    return 0;
}
