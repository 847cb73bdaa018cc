/* What the benchmark programs share: their clock, their timed batches and a
 * compactly folded filament. A header, since each bench/bench_*.c is a
 * program of its own (Makefile); static inline, so a program need not use
 * all of it. */
#ifndef BENCH_H
#define BENCH_H

#include "fil_internal.h"

#include <math.h>
#include <stddef.h>
#include <time.h>

/* This thread's CPU time: the machine may be shared, and time spent
 * descheduled is not the code's. */
static inline double bench_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* One call of a program's part `part` on its state. */
typedef void bench_call(void *state, int part);

/* Seconds per call of `part` over a batch of at least 20 ms. */
static inline double bench_batch(bench_call *call, void *state, int part)
{
    long reps = 0;
    double t0 = bench_now(), t;
    do {
        call(state, part);
        reps++;
    } while ((t = bench_now() - t0) < 0.02);
    return t / (double)reps;
}

/* Unit-length accordion by its tangent angle: `legs` straight legs joined by
 * half turns of diameter `gap`, alternately counter-clockwise and clockwise,
 * so the legs stack at spacing `gap`; midpoint rule, stations exactly h apart:
 * the folded state a long run spends most of its steps in. */
static inline void accordion(size_t M, int legs, double gap, double *x, double *y)
{
    const double pi = 3.14159265358979323846;
    double h = 1.0 / (double)M, turn = pi * gap / 2;
    double leg = (1 - (legs - 1) * turn) / legs;
    x[0] = y[0] = 0;
    for (size_t i = 0; i < M; i++) {
        double s = ((double)i + 0.5) * h, period = leg + turn;
        int k = (int)(s / period);
        double u = s - k * period, theta = k % 2 ? pi : 0;
        if (u > leg && k < legs - 1) theta += (k % 2 ? -1 : 1) * (u - leg) / (gap / 2);
        x[i + 1] = x[i] + h * cos(theta);
        y[i + 1] = y[i] + h * sin(theta);
    }
}

/* The kernel's inputs x_s and x_ss of a shape on M intervals, by the
 * solver's finite differences. */
static inline void bench_derivatives(size_t M, const double *x, const double *y, double *xs,
                                     double *ys, double *xss, double *yss)
{
    fil_fd fd;
    fil_fd_init(&fd, M);
    fil_fd_apply(&fd, 1, x, xs);
    fil_fd_apply(&fd, 1, y, ys);
    fil_fd_apply(&fd, 2, x, xss);
    fil_fd_apply(&fd, 2, y, yss);
}

#endif
