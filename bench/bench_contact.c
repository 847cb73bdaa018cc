/* Contact detection: time per call of fil_contact_find and of the brute force
 * on a compactly folded filament (an accordion of zipped legs at gap
 * 2 epsilon) at M = 200 .. 8000, with time/M normalised to M = 200: flat for
 * O(M), growing like M for O(M^2). Plain text on stdout. */
#include "bench.h"
#include "fil_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { LEGS = 10 };
static const double EPS = 0.01;

typedef int finder(fil_contact *, const double *, const double *, size_t, double, double, double,
                   int *, double *, double *, fil_error *);

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Seconds per call: the best of five batches of at least 50 ms each. */
static double time_call(finder *f, fil_contact *w, const double *x, const double *y, size_t n,
                        double h, int *partner, double *dist, double *min_dist)
{
    double best = INFINITY;
    for (int batch = 0; batch < 5; batch++) {
        long reps = 0;
        double t0 = now(), t;
        do {
            fil_error err;
            if (f(w, x, y, n, h, 4 * EPS, 3 * EPS, partner, dist, min_dist, &err)) {
                fprintf(stderr, "bench_contact: %s\n", err.msg);
                exit(1);
            }
            reps++;
        } while ((t = now() - t0) < 0.05);
        if (t / (double)reps < best) best = t / (double)reps;
    }
    return best;
}

int main(void)
{
    const size_t Ms[] = {200, 600, 2000, 4000, 8000};
    const size_t nM = sizeof Ms / sizeof Ms[0], maxn = 8001;
    double *x = malloc(maxn * sizeof *x), *y = malloc(maxn * sizeof *y);
    double *dist = malloc(maxn * sizeof *dist), *dist_b = malloc(maxn * sizeof *dist_b);
    int *partner = malloc(maxn * sizeof *partner), *partner_b = malloc(maxn * sizeof *partner_b);
    fil_contact *w = fil_contact_new(maxn);
    if (!x || !y || !dist || !dist_b || !partner || !partner_b || !w) {
        fprintf(stderr, "bench_contact: out of memory\n");
        return 1;
    }
    printf("contact detection: %d-leg accordion at gap 2 epsilon, epsilon = %g, "
           "exclude = 4 epsilon, radius = 3 epsilon\n", LEGS, EPS);
    printf("%6s %9s %10s %12s %10s %12s %10s %8s\n", "M", "contacts", "min_dist", "tree_us",
           "tree_t/M", "brute_us", "brute_t/M", "speedup");
    double tree0 = 0, brute0 = 0;
    for (size_t k = 0; k < nM; k++) {
        size_t M = Ms[k], n = M + 1, contacts = 0;
        double h = 1.0 / (double)M, min_dist, min_dist_b;
        accordion(M, LEGS, 2 * EPS, x, y);
        double tt = time_call(fil_contact_find, w, x, y, n, h, partner, dist, &min_dist);
        double tb = time_call(fil_contact_find_brute, NULL, x, y, n, h, partner_b, dist_b,
                              &min_dist_b);
        if (memcmp(partner, partner_b, n * sizeof *partner) ||
            memcmp(dist, dist_b, n * sizeof *dist) || min_dist != min_dist_b) {
            fprintf(stderr, "bench_contact: finders disagree at M = %zu\n", M);
            return 1;
        }
        for (size_t i = 0; i < n; i++) contacts += partner[i] >= 0;
        if (k == 0) tree0 = tt / (double)M, brute0 = tb / (double)M;
        printf("%6zu %9zu %10.6f %12.1f %10.2f %12.1f %10.2f %8.1f\n", M, contacts, min_dist,
               1e6 * tt, tt / (double)M / tree0, 1e6 * tb, tb / (double)M / brute0, tb / tt);
    }
    fil_contact_free(w);
    free(x), free(y), free(dist), free(dist_b), free(partner), free(partner_b);
    return 0;
}
