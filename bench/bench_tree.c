/* The fast summation's crossover: CPU time of fil_kernel_apply with the
 * direct pair sum and with the tree (solver/tree.c), in one run, on an
 * unfolded sine, a 10-leg accordion zipped at 2 epsilon and a hairpin, at
 * M = 1000 to 8000 (delta = epsilon = 2e-3, the long filaments' scenes);
 * what the automatic choice takes; the tree's disagreement with the direct
 * sum, max |K_tree - K_direct| / max |K_direct|; and the plan's counts
 * (near-field pairs, M2L pairs, expanded stations) behind the choice's cost
 * model. Best of five interleaved rounds. Plain text on stdout; exit 1 if
 * the tree disagrees beyond 1e-10. */
#include "bench.h"
#include "fil_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static const double TOLERANCE = 1e-10; /* of max |K|, as tests/test_tree.c */
static const double EPS = 2e-3;
enum { ROUNDS = 5, LEGS = 10 };

static void die(const char *what, const fil_error *err)
{
    fprintf(stderr, "bench_tree: %s%s%s\n", what, err ? ": " : "", err ? err->msg : "");
    exit(1);
}

typedef struct state {
    size_t M;
    fil_kernel k;
    double *x, *y, *xs, *ys, *xss, *yss, *Kx, *Ky;
} state;

static void call(void *arg, int sum)
{
    state *p = arg;
    p->k.sum = (enum fil_kernel_sum)sum;
    fil_kernel_apply(&p->k, p->x, p->y, p->xs, p->ys, p->xss, p->yss, p->Kx, p->Ky);
}

static void state_init(state *p, size_t M, int shape)
{
    fil_error err;
    const size_t n = M + 1;
    p->M = M;
    double **arrays[] = {&p->x, &p->y, &p->xs, &p->ys, &p->xss, &p->yss, &p->Kx, &p->Ky};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++)
        if (!(*arrays[a] = malloc(n * sizeof(double)))) die("out of memory", NULL);
    if (shape == 1) {
        accordion(M, LEGS, 2 * EPS, p->x, p->y);
    } else {
        fil_initial sine = {.shape = FIL_SHAPE_SINE, .mode = 1, .amplitude = 0.05};
        fil_initial hairpin = {.shape = FIL_SHAPE_HAIRPIN, .gap = 4 * EPS, .fold = 0.5};
        if (fil_initial_shape(shape ? &hairpin : &sine, 1, M, p->x, p->y, &err))
            die("shape", &err);
    }
    bench_derivatives(M, p->x, p->y, p->xs, p->ys, p->xss, p->yss);
    if (fil_kernel_init(&p->k, M, EPS, FIL_KERNEL_TANGENT, &err)) die("kernel", &err);
    if (!p->k.tree) die("no tree at this M", NULL);
}

static void state_free(state *p)
{
    fil_kernel_free(&p->k);
    double *arrays[] = {p->x, p->y, p->xs, p->ys, p->xss, p->yss, p->Kx, p->Ky};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++) free(arrays[a]);
}

int main(void)
{
    const size_t Ms[] = {1200, 1600, 2000, 3000, 4000, 6000, 8000};
    const char *shapes[] = {"sine 0.05 sin(pi s)", "accordion, 10 legs at 2 eps",
                            "hairpin, gap 4 eps"};
    printf("CPU microseconds per fil_kernel_apply, best of %d rounds; delta = epsilon = %g\n",
           ROUNDS, EPS);
    printf("%6s %-28s %10s %10s %7s %5s %9s %10s %8s %9s\n", "M", "shape", "direct", "tree",
           "D/T", "auto", "diff", "near", "M2L", "expanded");
    double worst = 0;
    for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++)
        for (int shape = 0; shape < 3; shape++) {
            state p;
            state_init(&p, Ms[m], shape);
            double t[2] = {INFINITY, INFINITY};
            const int sums[2] = {FIL_KERNEL_SUM_DIRECT, FIL_KERNEL_SUM_TREE};
            for (int r = 0; r < ROUNDS; r++)
                for (int s = 0; s < 2; s++) t[s] = fmin(t[s], bench_batch(call, &p, sums[s]));
            const size_t n = Ms[m] + 1;
            double *Rx = malloc(2 * n * sizeof(double)), *Ry = Rx + n;
            if (!Rx) die("out of memory", NULL);
            call(&p, FIL_KERNEL_SUM_DIRECT);
            for (size_t i = 0; i < n; i++) Rx[i] = p.Kx[i], Ry[i] = p.Ky[i];
            call(&p, FIL_KERNEL_SUM_TREE);
            double near, far, expanded;
            fil_tree_counts(p.k.tree, &near, &far, &expanded);
            double diff = 0, size = 0;
            for (size_t i = 0; i < n; i++) {
                double d = fmax(fabs(p.Kx[i] - Rx[i]), fabs(p.Ky[i] - Ry[i]));
                diff = isnan(d) ? INFINITY : fmax(diff, d);
                size = fmax(size, fmax(fabs(Rx[i]), fabs(Ry[i])));
            }
            diff /= size;
            if (!(diff <= worst)) worst = diff;
            call(&p, FIL_KERNEL_SUM_AUTO);
            printf("%6zu %-28s %10.1f %10.1f %7.2f %5s %9.2e %10.0f %8.0f %9.0f\n", Ms[m],
                   shapes[shape], 1e6 * t[0], 1e6 * t[1], t[0] / t[1],
                   fil_kernel_used_tree(&p.k) ? "tree" : "dir", diff, near, far, expanded);
            free(Rx);
            state_free(&p);
        }
    printf("worst disagreement: %.2e of max |K| (tolerance %.0e)\n", worst, TOLERANCE);
    if (!(worst <= TOLERANCE)) {
        fprintf(stderr, "bench_tree: the tree disagrees with the direct sum\n");
        return 1;
    }
    return 0;
}
