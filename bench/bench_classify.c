/* The classifier at the size of a long filament: CPU time of cat_classify
 * (analysis/shape.c) on the folded accordion of the benchmarks (10 legs
 * zipped at 2 epsilon), a hairpin and a sine, at N = 2001 to 16001
 * stations, epsilon = 2e-3 (the long filaments' scenes); issue 16 asks for
 * N = 8000 within a second. Best of three; plain text on stdout; exit 1 if
 * the accordion is not classified as one or a classification fails. */
#include "bench.h"
#include "cat.h"

#include <stdio.h>
#include <stdlib.h>

static const double EPS = 2e-3;

int main(void)
{
    const size_t Ms[] = {2000, 4000, 8000, 16000};
    const char *shapes[] = {"accordion, 10 legs at 2 eps", "hairpin, gap 4 eps", "sine 0.05 sin(pi s)"};
    printf("CPU milliseconds per cat_classify, best of 3; epsilon = %g\n", EPS);
    printf("%6s %-28s %10s %-12s %6s %6s\n", "N", "shape", "ms", "class", "loops", "bands");
    int bad = 0;
    for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++)
        for (int sh = 0; sh < 3; sh++) {
            const size_t M = Ms[m], n = M + 1;
            double *x = malloc(2 * n * sizeof(double)), *y = x + n;
            fil_error ferr;
            if (!x) return 1;
            if (sh == 0) {
                accordion(M, 10, 2 * EPS, x, y);
            } else {
                fil_initial in = sh == 1 ? (fil_initial){.shape = FIL_SHAPE_HAIRPIN, .gap = 4 * EPS, .fold = 0.5}
                                         : (fil_initial){.shape = FIL_SHAPE_SINE, .mode = 1, .amplitude = 0.05};
                if (fil_initial_shape(&in, 1, M, x, y, &ferr)) return 1;
            }
            cat_shape_opts o;
            cat_shape_defaults(&o, EPS);
            cat_shape s = {0};
            cat_error err;
            double best = INFINITY;
            for (int r = 0; r < 3; r++) {
                if (r) cat_shape_free(&s);
                double t0 = bench_now();
                if (cat_classify(x, y, n, &o, &s, &err)) {
                    fprintf(stderr, "bench_classify: %s\n", err.msg);
                    return 1;
                }
                best = fmin(best, bench_now() - t0);
            }
            printf("%6zu %-28s %10.2f %-12s %6d %6zu\n", n, shapes[sh], 1e3 * best,
                   cat_class_name(s.cls), s.loops, s.nbands);
            if (sh == 0 && s.cls != CAT_ACCORDION) bad = 1;
            cat_shape_free(&s);
            free(x);
        }
    if (bad) fprintf(stderr, "bench_classify: the accordion was not classified as one\n");
    return bad;
}
