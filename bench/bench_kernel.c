/* The capillary kernel: pair interactions per second of fil_kernel_apply and
 * of the plain loop it replaced (fil_kernel_apply_direct, its oracle) at
 * M = 200 .. 4000, counted as (M+1)^2 per call; their agreement on several
 * shapes; and this core's measured limits, to say how far the kernel is from
 * them. Plain text on stdout; exit 1 if the two disagree beyond 1e-12. */
#include "bench.h"
#include "fil_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double TOLERANCE = 1e-12; /* of max |K|: fil_internal.h, tests/test_solver.c */
enum { ROUNDS = 10 };                  /* timing rounds; the best counts */
/* nominal flops of one counted interaction, the division counted as one: the
 * difference (2), |d|^2 (3), 1/|d|^2 (1), the two components (2), the sum (1) */
static const double FLOPS_PER_PAIR = 9.0;

/* ---- the machine: throughput of the core's widest fused multiply-add and
 * division, from loops of independent operations ---- */
#if defined(__AVX512F__)
#define VW 8
#elif defined(__AVX__)
#define VW 4
#else
#define VW 2
#endif
typedef double vd __attribute__((vector_size(VW * sizeof(double))));
enum { CHAINS = 12 }; /* more independent chains than latency x ports */

/* ISO C mode forbids contraction; this loop must compile to FMAs */
#pragma GCC push_options
#pragma GCC optimize("fp-contract=fast")
static double fma_lanes_per_second(void)
{
    vd a[CHAINS], b = {0}, c = {0};
    for (int k = 0; k < CHAINS; k++) a[k] = (vd){0} + 1.0 + 1e-3 * k;
    b += 0.999999;
    c += 1e-7;
    const long reps = 5000000;
    double t0 = bench_now();
    for (long r = 0; r < reps; r++) {
#pragma GCC unroll 16
        for (int k = 0; k < CHAINS; k++) a[k] = a[k] * b + c;
    }
    double t = bench_now() - t0, sink = 0;
    for (int k = 0; k < CHAINS; k++) sink += a[k][0];
    if (!(sink > 0)) fprintf(stderr, "bench_kernel: FMA loop lost its values\n");
    return (double)reps * CHAINS * VW / t;
}
#pragma GCC pop_options

static double divisions_per_second(void)
{
    vd a[CHAINS], one = {0};
    for (int k = 0; k < CHAINS; k++) a[k] = (vd){0} + 1.0 + 1e-3 * k;
    one += 1.0;
    const long reps = 500000;
    double t0 = bench_now();
    for (long r = 0; r < reps; r++) {
#pragma GCC unroll 16
        for (int k = 0; k < CHAINS; k++) a[k] = one / a[k];
    }
    double t = bench_now() - t0, sink = 0;
    for (int k = 0; k < CHAINS; k++) sink += a[k][0];
    if (!(sink > 0)) fprintf(stderr, "bench_kernel: division loop lost its values\n");
    return (double)reps * CHAINS * VW / t;
}

/* A dependent chain of 64-bit integer multiplies: 3 cycles each on Intel cores
 * since Sandy Bridge and AMD's since Zen, so 3 x their rate is the clock. */
static double clock_estimate(void)
{
    const long reps = 20000000;
    volatile unsigned long long seed = 0x9E3779B97F4A7C15ull;
    unsigned long long x = seed, m = seed | 1;
    double t0 = bench_now();
    for (long r = 0; r < reps; r++) x *= m;
    double t = bench_now() - t0;
    seed = x;
    return 3.0 * (double)reps / t;
}

/* ---- the kernel ---- */
typedef void kernel_fn(const fil_kernel *, const double *, const double *, const double *,
                       const double *, const double *, const double *, double *, double *);

typedef struct shape {
    const char *name;
    fil_initial init;
} shape;

typedef struct problem {
    size_t M;
    fil_fd fd;
    fil_kernel k;
    double *x, *y, *xs, *ys, *xss, *yss, *Kx, *Ky, *Rx, *Ry;
} problem;

static void die(const char *what, const fil_error *err)
{
    fprintf(stderr, "bench_kernel: %s%s%s\n", what, err ? ": " : "", err ? err->msg : "");
    exit(1);
}

static void problem_init(problem *p, size_t M, enum fil_kernel_domain domain)
{
    fil_error err;
    const size_t n = M + 1;
    p->M = M;
    double **arrays[] = {&p->x, &p->y, &p->xs, &p->ys, &p->xss,
                         &p->yss, &p->Kx, &p->Ky, &p->Rx, &p->Ry};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++)
        if (!(*arrays[a] = malloc(n * sizeof(double)))) die("out of memory", NULL);
    fil_fd_init(&p->fd, M);
    if (fil_kernel_init(&p->k, M, 0.01, domain, &err)) die("kernel", &err);
    /* the direct sum's speed and agreement; the tree's are bench_tree's */
    p->k.sum = FIL_KERNEL_SUM_DIRECT;
}

static void problem_free(problem *p)
{
    fil_kernel_free(&p->k);
    double *arrays[] = {p->x, p->y, p->xs, p->ys, p->xss, p->yss, p->Kx, p->Ky, p->Rx, p->Ry};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++) free(arrays[a]);
}

static void problem_shape(problem *p, const fil_initial *init)
{
    fil_error err;
    if (fil_initial_shape(init, 1, p->M, p->x, p->y, &err)) die("shape", &err);
    fil_fd_apply(&p->fd, 1, p->x, p->xs);
    fil_fd_apply(&p->fd, 1, p->y, p->ys);
    fil_fd_apply(&p->fd, 2, p->x, p->xss);
    fil_fd_apply(&p->fd, 2, p->y, p->yss);
}

static void run(kernel_fn *f, problem *p, double *Kx, double *Ky)
{
    f(&p->k, p->x, p->y, p->xs, p->ys, p->xss, p->yss, Kx, Ky);
}

/* max_i |K_i - R_i| / max_i |R_i| over both components */
static double disagreement(const problem *p)
{
    double diff = 0, size = 0;
    for (size_t i = 0; i <= p->M; i++) {
        diff = fmax(diff, fmax(fabs(p->Kx[i] - p->Rx[i]), fabs(p->Ky[i] - p->Ry[i])));
        size = fmax(size, fmax(fabs(p->Rx[i]), fabs(p->Ry[i])));
    }
    return diff / size;
}

/* bench_batch's call: part 1 the plain loop, 0 the vector kernel */
static void call(void *arg, int direct)
{
    problem *p = arg;
    run(direct ? fil_kernel_apply_direct : fil_kernel_apply, p, p->Kx, p->Ky);
}

int main(void)
{
    const size_t Ms[] = {200, 600, 2000, 4000};
    const size_t nM = sizeof Ms / sizeof Ms[0];
    shape shapes[] = {
        {"sine 0.05 sin(pi s)", {.shape = FIL_SHAPE_SINE, .mode = 1, .amplitude = 0.05}},
        {"sine 0.03 sin(7 pi s + 0.3 s)",
         {.shape = FIL_SHAPE_SINE, .mode = 7, .amplitude = 0.03, .skew = 0.3}},
        {"hairpin, gap 0.02", {.shape = FIL_SHAPE_HAIRPIN, .gap = 0.02, .fold = 0.5}},
        {"hairpin, gap 0.005, off-centre",
         {.shape = FIL_SHAPE_HAIRPIN, .gap = 0.005, .fold = 0.3}},
        {"noise, 8 modes of 0.05",
         {.shape = FIL_SHAPE_STRAIGHT, .noise = 0.05, .noise_modes = 8}},
    };
    const size_t nshapes = sizeof shapes / sizeof shapes[0];

    double fma = 0, div = 0, hz = 0;
    for (int r = 0; r < ROUNDS; r++) {
        fma = fmax(fma, fma_lanes_per_second());
        div = fmax(div, divisions_per_second());
        hz = fmax(hz, clock_estimate());
    }
    printf("machine: clock ~%.2f GHz (dependent multiplies); %d-lane double vectors;\n"
           "  multiply-add (fused where the target has FMA) %.3g lanes/s = %.1f GFLOP/s"
           " = %.2f lanes/cycle;\n"
           "  division %.3g lanes/s = %.2f lanes/cycle (%.0fx slower than an FMA)\n\n",
           hz / 1e9, VW, fma, 2 * fma / 1e9, fma / hz, div, div / hz, fma / div);

    printf("agreement of fil_kernel_apply with the plain loop, max|K - K_ref| / max|K_ref|:\n");
    printf("%6s %-32s %12s %12s\n", "M", "shape", "tangent", "unit");
    double worst = 0;
    for (size_t m = 0; m < nM; m++) {
        problem t, u;
        problem_init(&t, Ms[m], FIL_KERNEL_TANGENT);
        problem_init(&u, Ms[m], FIL_KERNEL_UNIT);
        for (size_t s = 0; s < nshapes; s++) {
            double d[2];
            problem *pp[2] = {&t, &u};
            for (int c = 0; c < 2; c++) {
                problem_shape(pp[c], &shapes[s].init);
                run(fil_kernel_apply, pp[c], pp[c]->Kx, pp[c]->Ky);
                run(fil_kernel_apply_direct, pp[c], pp[c]->Rx, pp[c]->Ry);
                d[c] = disagreement(pp[c]);
                if (!(d[c] <= worst)) worst = d[c]; /* NaN counts as the worst */
            }
            printf("%6zu %-32s %12.2e %12.2e\n", Ms[m], shapes[s].name, d[0], d[1]);
        }
        problem_free(&t);
        problem_free(&u);
    }
    printf("worst: %.2e (tolerance %.0e)\n\n", worst, TOLERANCE);

    printf("speed on the sine 0.05 sin(pi s), tangent domain; pairs = (M+1)^2 per call;\n"
           "GFLOP/s nominal at %.0f flops per pair, %% of the FMA peak above:\n",
           FLOPS_PER_PAIR);
    printf("%6s %12s %12s %12s %12s %8s %9s %8s %11s\n", "M", "direct_us", "fast_us",
           "direct_p/s", "fast_p/s", "speedup", "GFLOP/s", "%peak", "pairs/cyc");
    for (size_t m = 0; m < nM; m++) {
        problem p;
        problem_init(&p, Ms[m], FIL_KERNEL_TANGENT);
        problem_shape(&p, &shapes[0].init);
        /* the best of ROUNDS interleaved batches: other work on the machine
         * slows both alike, and the best batch is the one it spared */
        double td = INFINITY, tf = INFINITY;
        for (int r = 0; r < ROUNDS; r++) {
            td = fmin(td, bench_batch(call, &p, 1));
            tf = fmin(tf, bench_batch(call, &p, 0));
        }
        double pairs = (double)(Ms[m] + 1) * (double)(Ms[m] + 1), rate = pairs / tf;
        printf("%6zu %12.1f %12.1f %12.3g %12.3g %8.1f %9.1f %8.1f %11.2f\n", Ms[m], 1e6 * td,
               1e6 * tf, pairs / td, rate, td / tf, FLOPS_PER_PAIR * rate / 1e9,
               100 * FLOPS_PER_PAIR * rate / (2 * fma), rate / hz);
        problem_free(&p);
    }
    if (!(worst <= TOLERANCE)) {
        fprintf(stderr, "bench_kernel: fil_kernel_apply disagrees with the plain loop by %.2e\n",
                worst);
        return 1;
    }
    return 0;
}
