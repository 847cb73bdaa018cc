/* Shape descriptors and the classifier: analytic values, every archetype
 * under noise, rigid motions, reversal and resolution, shapes built here
 * independently of the library (sine graphs, a coil, stacked folds), bad
 * input, and the classify command on CSV and H5MD files. */
#include "cat.h"
#include "testutil.h"

#include <check.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* ------------------------------------------------------------ helpers */

static uint64_t rng_state = 88172645463325252u;

static double uniform(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}

/* Noise of amplitude `noise` on each coordinate, then a random rotation and
 * translation, then (when `reverse`) the stations in the opposite order. */
static void perturb(double *x, double *y, size_t n, double noise, int reverse)
{
    double a = 2 * PI * uniform(), c = cos(a), s = sin(a);
    double tx = 10 * (uniform() - 0.5), ty = 10 * (uniform() - 0.5);
    for (size_t i = 0; i < n; i++) {
        double px = x[i] + noise * (2 * uniform() - 1), py = y[i] + noise * (2 * uniform() - 1);
        x[i] = c * px - s * py + tx;
        y[i] = s * px + c * py + ty;
    }
    for (size_t i = 0; reverse && i < n / 2; i++) {
        double t = x[i];
        x[i] = x[n - 1 - i];
        x[n - 1 - i] = t;
        t = y[i];
        y[i] = y[n - 1 - i];
        y[n - 1 - i] = t;
    }
}

/* n stations uniform in arc length along a dense polyline (px, py) of m points. */
static void resample(const double *px, const double *py, size_t m, size_t n, double *x, double *y)
{
    double *s = malloc(m * sizeof *s);
    s[0] = 0;
    for (size_t k = 1; k < m; k++) s[k] = s[k - 1] + hypot(px[k] - px[k - 1], py[k] - py[k - 1]);
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        double t = s[m - 1] * (double)i / (double)(n - 1);
        while (k + 2 < m && s[k + 1] < t) k++;
        double u = (t - s[k]) / (s[k + 1] - s[k]);
        x[i] = px[k] + u * (px[k + 1] - px[k]);
        y[i] = py[k] + u * (py[k + 1] - py[k]);
    }
    free(s);
}

#define DENSE 40000

/* y = a sin(k pi x) on [0, 1]. */
static void sine(double a, int k, size_t n, double *x, double *y)
{
    double *px = malloc(DENSE * sizeof *px), *py = malloc(DENSE * sizeof *py);
    for (size_t j = 0; j < DENSE; j++) {
        px[j] = (double)j / (DENSE - 1);
        py[j] = a * sin(k * PI * px[j]);
    }
    resample(px, py, DENSE, n, x, y);
    free(px);
    free(py);
}

/* A straight tail into an Archimedean spiral of radius r0 shrinking by `gap`
 * per turn, over 2 pi + overlap: the end runs alongside the start. */
static void coil(size_t n, double *x, double *y)
{
    double r0 = 0.12, gap = 0.02, overlap = 1.5, tail = 0.08;
    double *px = malloc(DENSE * sizeof *px), *py = malloc(DENSE * sizeof *py);
    size_t nt = DENSE / 10;
    for (size_t j = 0; j < nt; j++) { /* the tail, tangent to the spiral's start (r0, 0) */
        px[j] = r0;
        py[j] = -tail * (1 - (double)j / nt);
    }
    for (size_t j = nt; j < DENSE; j++) {
        double phi = (2 * PI + overlap) * (double)(j - nt) / (double)(DENSE - 1 - nt);
        double r = r0 - gap * phi / (2 * PI);
        px[j] = r * cos(phi);
        py[j] = r * sin(phi);
    }
    resample(px, py, DENSE, n, x, y);
    free(px);
    free(py);
}

/* `folds` tight folds: strands of length h side by side at distance gap,
 * joined by half-circles at alternate ends (an accordion). */
static void stacked(int folds, double gap, double h, size_t n, double *x, double *y)
{
    size_t per = DENSE / (size_t)(2 * folds + 1), m = 0;
    double *px = malloc((DENSE + 1) * sizeof *px), *py = malloc((DENSE + 1) * sizeof *py);
    for (int k = 0; k <= folds; k++) {
        int up = k % 2 == 0;
        for (size_t j = 0; j < per; j++) { /* strand k */
            double u = (double)j / per;
            px[m] = k * gap;
            py[m++] = up ? u * h : h - u * h;
        }
        if (k == folds) break;
        for (size_t j = 0; j < per; j++) { /* the fold to strand k + 1 */
            double a = PI * (double)j / per, cx = (k + 0.5) * gap;
            px[m] = cx - gap / 2 * cos(a);
            py[m++] = up ? h + gap / 2 * sin(a) : -gap / 2 * sin(a);
        }
    }
    px[m] = folds * gap;
    py[m++] = folds % 2 ? 0 : h;
    resample(px, py, m, n, x, y);
    free(px);
    free(py);
}

static cat_shape classify_ok(const double *x, const double *y, size_t n)
{
    cat_shape s;
    cat_error err = {0};
    int rc = cat_classify(x, y, n, NULL, &s, &err);
    ck_assert_msg(rc == CAT_OK, "classify failed: %s", err.msg);
    return s;
}

/* --------------------------------------------------------- descriptors */

START_TEST(test_circle_curvature)
{
    size_t n = 200;
    double R = 0.2, x[200], y[200], kappa[200];
    for (size_t i = 0; i < n; i++) { /* 1.5 turns' worth of arc is not needed: half a circle */
        double a = PI * (double)i / (double)(n - 1);
        x[i] = R * cos(a);
        y[i] = R * sin(a);
    }
    ck_assert_int_eq(cat_curvature(x, y, n, kappa, NULL), CAT_OK);
    for (size_t i = 0; i < n; i++) ck_assert_double_eq_tol(kappa[i], 1 / R, 1e-9);
    /* The other way round, the sign flips. */
    perturb(x, y, n, 0, 1);
    ck_assert_int_eq(cat_curvature(x, y, n, kappa, NULL), CAT_OK);
    for (size_t i = 0; i < n; i++) ck_assert_double_eq_tol(kappa[i], -1 / R, 1e-9);
}
END_TEST

START_TEST(test_line_descriptors)
{
    size_t ns[] = {3, 50, 1000};
    for (size_t t = 0; t < 3; t++) {
        size_t n = ns[t];
        double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
        for (size_t i = 0; i < n; i++) {
            x[i] = (double)i / (double)(n - 1);
            y[i] = 0;
        }
        perturb(x, y, n, 0, 0);
        cat_shape s = classify_ok(x, y, n);
        ck_assert_double_eq_tol(s.gyration_radius, 1 / sqrt(12.0), 1e-12);
        ck_assert_double_eq_tol(s.length, 1, 1e-12);
        ck_assert_double_eq_tol(s.end_to_end, 1, 1e-12);
        ck_assert_double_eq_tol(s.aspect, 0, 1e-6);
        ck_assert_double_eq_tol(s.turning, 0, 1e-9);
        ck_assert_double_eq_tol(s.max_curvature, 0, 1e-6);
        ck_assert_int_eq(s.cls, CAT_STRAIGHT);
        ck_assert_int_eq(s.contacts, 0);
        cat_shape_free(&s);
        free(x);
        free(y);
    }
}
END_TEST

START_TEST(test_arc_descriptors)
{
    double phis[] = {0.5, 1.6, 2.2};
    for (int t = 0; t < 3; t++) {
        size_t n = 301;
        double phi = phis[t], R = 1 / phi, x[301], y[301];
        for (size_t i = 0; i < n; i++) {
            double a = phi * (double)i / (double)(n - 1);
            x[i] = R * sin(a);
            y[i] = R * (1 - cos(a));
        }
        cat_shape s = classify_ok(x, y, n);
        ck_assert_double_eq_tol(s.turning, phi, 1e-9);
        ck_assert_double_eq_tol(s.total_curvature, phi, 1e-9);
        ck_assert_double_eq_tol(s.end_to_end, 2 * R * sin(phi / 2), 1e-12);
        ck_assert_double_eq_tol(s.max_curvature, phi, 1e-6);
        ck_assert_int_eq(s.cls, CAT_ARC);
        ck_assert_int_eq(s.bends, 1);
        ck_assert_int_eq(s.inflections, 0);
        cat_shape_free(&s);
        perturb(x, y, n, 0, 1); /* reversed: the turn changes sign */
        s = classify_ok(x, y, n);
        ck_assert_double_eq_tol(s.turning, -phi, 1e-9);
        cat_shape_free(&s);
    }
}
END_TEST

/* ---------------------------------------------------------- archetypes */

static const struct {
    enum cat_class cls;
    int loops, folds;
} expected[] = {
    {CAT_STRAIGHT, 0, 0}, {CAT_ARC, 0, 0},     {CAT_WAVY, 0, 0},  {CAT_HAIRPIN, 0, 1},
    {CAT_NEEDLE, 0, 1},   {CAT_RACQUET, 1, 1}, {CAT_LOOP, 1, 1},  {CAT_ACCORDION, 0, 4},
};

/* Each archetype at three resolutions, both directions, three random rigid
 * motions with noise of 1e-5 (a thousandth of the radius). */
START_TEST(test_archetypes_invariant)
{
    size_t ns[] = {100, 400, 1600};
    for (size_t c = 0; c < sizeof expected / sizeof expected[0]; c++)
        for (int r = 0; r < 3; r++)
            for (int rev = 0; rev < 2; rev++)
                for (int trial = 0; trial < 3; trial++) {
                    double *x, *y;
                    ck_assert_int_eq(cat_archetype(expected[c].cls, ns[r], &x, &y, NULL), CAT_OK);
                    perturb(x, y, ns[r], 1e-5, rev);
                    cat_shape s = classify_ok(x, y, ns[r]);
                    ck_assert_msg(s.cls == expected[c].cls && s.loops == expected[c].loops &&
                                      s.folds == expected[c].folds,
                                  "%s at N = %zu%s: got %s, %d loops, %d folds",
                                  cat_class_name(expected[c].cls), ns[r], rev ? " reversed" : "",
                                  cat_class_name(s.cls), s.loops, s.folds);
                    cat_shape_free(&s);
                    free(x);
                    free(y);
                }
}
END_TEST

START_TEST(test_archetype_bands)
{
    double *x, *y;
    ck_assert_int_eq(cat_archetype(CAT_NEEDLE, 800, &x, &y, NULL), CAT_OK);
    cat_shape s = classify_ok(x, y, 800);
    ck_assert_int_eq(s.nbands, 1);
    ck_assert_int_eq(s.bands[0].parallel, 0);
    ck_assert_double_eq_tol(s.bands[0].gap, 0.02, 1e-3);        /* legs at 2 epsilon */
    ck_assert_double_lt(s.bands[0].alignment, -0.99);
    ck_assert_double_gt(s.bands[0].length, 0.4);                 /* zipped over most of it */
    ck_assert_double_lt(s.bands[0].eye, 0.12);                   /* a small eye */
    ck_assert_double_lt(s.bands[0].a0, 0.01);
    ck_assert_double_gt(s.bands[0].b1, 0.99);
    cat_shape_free(&s);
    free(x);
    free(y);
    ck_assert_int_eq(cat_archetype(CAT_RACQUET, 800, &x, &y, NULL), CAT_OK);
    s = classify_ok(x, y, 800);
    ck_assert_int_eq(s.nbands, 1);
    ck_assert_double_gt(s.bands[0].eye, 0.25); /* the head */
    ck_assert_int_eq(s.bands[0].loop, 1);
    ck_assert_double_eq_tol(s.turning, -PI, 1e-6);
    cat_shape_free(&s);
    free(x);
    free(y);
    ck_assert_int_eq(cat_archetype(CAT_OTHER, 100, &x, &y, NULL), CAT_EINVAL);
}
END_TEST

START_TEST(test_sine_modes)
{
    size_t ns[] = {100, 400, 1600};
    for (int k = 1; k <= 6; k++)
        for (int r = 0; r < 3; r++) {
            double *x = malloc(ns[r] * sizeof *x), *y = malloc(ns[r] * sizeof *y);
            sine(0.05, k, ns[r], x, y);
            perturb(x, y, ns[r], 1e-5, r == 1);
            cat_shape s = classify_ok(x, y, ns[r]);
            ck_assert_msg(s.cls == (k == 1 ? CAT_ARC : CAT_WAVY),
                          "mode %d at N = %zu: %s", k, ns[r], cat_class_name(s.cls));
            ck_assert_int_eq(s.bends, k);
            ck_assert_int_eq(s.inflections, k - 1);
            ck_assert_int_eq(s.folds, 0);
            ck_assert_int_eq(s.contacts, 0);
            cat_shape_free(&s);
            free(x);
            free(y);
        }
    /* A growth-stage seed is straight: its tangent never turns by 0.25 rad. */
    double x[400], y[400];
    sine(1e-3, 7, 400, x, y);
    cat_shape s = classify_ok(x, y, 400);
    ck_assert_int_eq(s.cls, CAT_STRAIGHT);
    cat_shape_free(&s);
}
END_TEST

/* The transverse wave of small graphs y = sum a_j sin(k_j pi x) (arc length
 * and x agree to (a k pi)^2/4 < 1e-3): the power-weighted mean mode
 * sum k_j a_j^2 / sum a_j^2 and the largest deviation from the chord, under
 * rigid motions, reversal and resolution, at the long filaments' epsilon. */
static void wave_graph(const double *a, const int *k, int terms, size_t n, double *x, double *y)
{
    double *px = malloc(DENSE * sizeof *px), *py = malloc(DENSE * sizeof *py);
    for (size_t j = 0; j < DENSE; j++) {
        px[j] = (double)j / (DENSE - 1);
        py[j] = 0;
        for (int t = 0; t < terms; t++) py[j] += a[t] * sin(k[t] * PI * px[j]);
    }
    resample(px, py, DENSE, n, x, y);
    free(px);
    free(py);
}

START_TEST(test_wave_mode)
{
    cat_shape_opts o;
    cat_shape_defaults(&o, 2e-3); /* 2000 resampled intervals: modes up to 500 */
    const struct { double a[2]; int k[2]; int terms; double mode; } cases[] = {
        {{1e-4, 0}, {1, 0}, 1, 1},
        {{1e-4, 0}, {27, 0}, 1, 27},
        {{2e-6, 0}, {157, 0}, 1, 157},
        {{1e-4, 5e-5}, {20, 40}, 2, (20 * 1e-8 + 40 * 2.5e-9) / (1e-8 + 2.5e-9)},
    };
    size_t ns[] = {1001, 4001};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++)
        for (int r = 0; r < 2; r++) {
            double *x = malloc(ns[r] * sizeof *x), *y = malloc(ns[r] * sizeof *y);
            wave_graph(cases[c].a, cases[c].k, cases[c].terms, ns[r], x, y);
            double peak = 0;
            for (size_t i = 0; i < ns[r]; i++) peak = fmax(peak, fabs(y[i]));
            perturb(x, y, ns[r], 0, r == 1);
            cat_shape s;
            ck_assert_int_eq(cat_classify(x, y, ns[r], &o, &s, NULL), CAT_OK);
            ck_assert_msg(fabs(s.wave_mode - cases[c].mode) < 2e-3 * cases[c].mode,
                          "case %zu, N = %zu: wave_mode %.6f, expected %.6f", c, ns[r],
                          s.wave_mode, cases[c].mode);
            ck_assert_msg(fabs(s.wave_amplitude - peak) < 0.01 * peak,
                          "case %zu, N = %zu: wave_amplitude %g, expected %g", c, ns[r],
                          s.wave_amplitude, peak);
            cat_shape_free(&s);
            free(x);
            free(y);
        }
    /* a closed circle has no chord: no wave */
    double x[401], y[401];
    for (int i = 0; i <= 400; i++) {
        x[i] = cos(2 * PI * (i % 400) / 400) / (2 * PI);
        y[i] = sin(2 * PI * (i % 400) / 400) / (2 * PI);
    }
    cat_shape s = classify_ok(x, y, 401);
    ck_assert(isnan(s.wave_mode) && isnan(s.wave_amplitude));
    cat_shape_free(&s);
}
END_TEST

START_TEST(test_coil_is_loop)
{
    size_t ns[] = {100, 400, 1600};
    for (int r = 0; r < 3; r++)
        for (int rev = 0; rev < 2; rev++) {
            double *x = malloc(ns[r] * sizeof *x), *y = malloc(ns[r] * sizeof *y);
            coil(ns[r], x, y);
            perturb(x, y, ns[r], 1e-5, rev);
            cat_shape s = classify_ok(x, y, ns[r]);
            ck_assert_msg(s.cls == CAT_LOOP, "coil at N = %zu: %s", ns[r], cat_class_name(s.cls));
            ck_assert_int_eq(s.loops, 1);
            ck_assert_int_eq(s.folds, 0);
            ck_assert_int_eq(s.nbands, 1);
            ck_assert_int_eq(s.bands[0].parallel, 1);
            ck_assert_int_eq(s.crossings, 0);
            cat_shape_free(&s);
            free(x);
            free(y);
        }
}
END_TEST

START_TEST(test_stacked_folds)
{
    int folds[] = {1, 2, 3, 6};
    for (int f = 0; f < 4; f++)
        for (int r = 0; r < 2; r++) {
            size_t n = r ? 1600 : 400;
            double h = (1 - folds[f] * PI * 0.01) / (folds[f] + 1);
            double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
            stacked(folds[f], 0.02, h, n, x, y);
            perturb(x, y, n, 1e-5, r);
            cat_shape s = classify_ok(x, y, n);
            ck_assert_msg(s.cls == (folds[f] == 1 ? CAT_NEEDLE : CAT_ACCORDION),
                          "%d folds: %s", folds[f], cat_class_name(s.cls));
            ck_assert_int_eq(s.folds, folds[f]);
            ck_assert_int_eq(s.loops, 0);
            ck_assert_int_eq(s.contacts, folds[f]);
            cat_shape_free(&s);
            free(x);
            free(y);
        }
    /* The same strands 0.2 apart never touch: one open fold is a hairpin,
     * several make a wavy (unzipped) shape. */
    double x[800], y[800];
    stacked(1, 0.2, 0.4, 800, x, y);
    cat_shape s = classify_ok(x, y, 800);
    ck_assert_int_eq(s.cls, CAT_HAIRPIN);
    ck_assert_int_eq(s.folds, 1);
    cat_shape_free(&s);
    stacked(3, 0.2, 0.2, 800, x, y);
    s = classify_ok(x, y, 800);
    ck_assert_int_eq(s.cls, CAT_WAVY);
    ck_assert_int_eq(s.folds, 3);
    cat_shape_free(&s);
}
END_TEST

/* A ribbon (a hairpin whose two strands are zipped 2 epsilon apart)
 * folded into `legs` legs of the ribbon stacked 4 epsilon apart, at
 * epsilon = 0.01: strand A runs the ribbon's legs out, turns in a
 * half-circle of radius epsilon at the far end (the hairpin's tip) and
 * strand B runs them back. Ribbon leg k has its midline at
 * y = 4 epsilon k + epsilon; at each of the ribbon's turns the two strands
 * make concentric half-circles (radius epsilon inside, 3 epsilon outside)
 * about (end, 4 epsilon k + 3 epsilon). The inner strand of each ribbon
 * turn faces itself across it: a fold of a strand already zipped to the
 * other, the cascade's second generation. */
static void folded_ribbon(int legs, size_t n, double *x, double *y)
{
    const double e = 0.01;
    const double L = (1.0 - 4.0 * PI * e * (legs - 1) - PI * e) / (2.0 * legs);
    size_t per = DENSE / (size_t)(4 * legs), m = 0;
    double *px = malloc(2 * DENSE * sizeof *px), *py = malloc(2 * DENSE * sizeof *py);
    /* strand s (0: A, 1: B) on ribbon leg k: its offset from the midline,
     * -e on leg 0 for A, alternating with k; B the opposite */
    for (int s = 0; s < 2; s++)
        for (int q = 0; q < legs; q++) {
            int k = s ? legs - 1 - q : q, right = (k % 2 == 0) != (s == 1);
            double off = ((k % 2) ? e : -e) * (s ? -1.0 : 1.0), yk = 4 * e * k + e + off;
            for (size_t j = 0; j < per; j++) { /* the leg */
                double u = (double)j / per * L;
                px[m] = (k % 2 == 0) == right ? (right ? u : L - u) : (right ? u : L - u);
                py[m++] = yk;
            }
            int last = s ? q == legs - 1 : q == legs - 1;
            if (s == 0 && last) { /* the hairpin's tip: to B on the same ribbon leg */
                double cx = right ? L : 0.0, cy = 4 * e * k + e;
                for (size_t j = 0; j < per; j++) {
                    double a = PI * (double)j / per;
                    px[m] = cx + (right ? 1.0 : -1.0) * e * sin(a);
                    py[m++] = cy + (off < 0 ? -1.0 : 1.0) * e * cos(a);
                }
                continue;
            }
            if (s == 1 && last) break;
            /* the ribbon's turn to the next leg (k + 1 out, k - 1 back) */
            int next = s ? k - 1 : k + 1, lo = k < next ? k : next;
            double cx = right ? L : 0.0, cy = 4 * e * lo + 3 * e, r = fabs(yk - cy);
            double sgn = yk < cy ? -1.0 : 1.0; /* which side of the centre the strand starts */
            for (size_t j = 0; j < per; j++) {
                double a = PI * (double)j / per;
                px[m] = cx + (right ? 1.0 : -1.0) * r * sin(a);
                py[m++] = cy + sgn * r * cos(a);
            }
        }
    px[m] = px[m - 1] + (px[m - 1] - px[m - 2]);
    py[m] = py[m - 1] + (py[m - 1] - py[m - 2]);
    m++;
    resample(px, py, m, n, x, y);
    free(px);
    free(py);
}

/* Folds of folds (docs/shapes.md): the ribbon is one fold of the first
 * generation; each of its own turns adds a fold of the second (the inner
 * strand across the turn), nested in one side of the ribbon's band. A plain
 * accordion's folds are all of the first, however many. */
START_TEST(test_folds_of_folds)
{
    for (int legs = 1; legs <= 4; legs++)
        for (int r = 0; r < 2; r++) {
            size_t n = r ? 3000 : 1500;
            double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
            folded_ribbon(legs, n, x, y);
            perturb(x, y, n, 1e-5, r);
            cat_shape s = classify_ok(x, y, n);
            ck_assert_int_eq(s.crossings, 0);
            ck_assert_msg(s.folds == legs, "%d legs: %d folds", legs, s.folds);
            ck_assert_msg(s.generations == (legs > 1 ? 2 : 1), "%d legs: %d generations", legs,
                          s.generations);
            int first = 0, second = 0;
            for (size_t k = 0; k < s.nbands; k++) {
                first += s.bands[k].generation == 1;
                second += s.bands[k].generation == 2;
            }
            ck_assert_msg(first == 1 && second == legs - 1, "%d legs: %d and %d", legs, first,
                          second);
            cat_shape_free(&s);
            free(x);
            free(y);
        }
    double x[1600], y[1600];
    stacked(6, 0.02, (1 - 6 * PI * 0.01) / 7, 1600, x, y);
    cat_shape s = classify_ok(x, y, 1600);
    ck_assert_int_eq(s.generations, 1);
    for (size_t k = 0; k < s.nbands; k++) ck_assert_int_eq(s.bands[k].generation, 1);
    cat_shape_free(&s);
}
END_TEST

START_TEST(test_crossing_is_other)
{
    /* A figure of eight made with one crossing: the contact model forbids it. */
    size_t n = 800;
    double x[800], y[800];
    for (size_t i = 0; i < n; i++) {
        double t = 2 * PI * (0.05 + 0.9 * (double)i / (double)(n - 1));
        x[i] = 0.15 * cos(t); /* through the origin at t = pi/2 and 3 pi/2 */
        y[i] = 0.15 * sin(t) * cos(t);
    }
    cat_shape s = classify_ok(x, y, n);
    ck_assert_int_eq(s.crossings, 1);
    ck_assert_int_eq(s.cls, CAT_OTHER);
    cat_shape_free(&s);
}
END_TEST

/* A path that doubles back over itself and then runs on (found by the run
 * file's fuzz target, as a CSV of positions): its contact runs join bands
 * out of order, and the union of two bands hung the earlier root under the
 * later, so that a run met its band's root before the band had a slot and
 * was added to whatever band the uninitialised slot named. Its bands must
 * be those of the reversed path, mirrored. */
START_TEST(test_bands_of_runs_joined_out_of_order)
{
    static const double xy[][2] = {
        {0, 0},
        {0.02564102564102564, 0},
        {0.05128205128205128, 0},
        {0.076923076923076927, 0},
        {0.10256410256415260, 0},
        {0.12820512820512819, 0},
        {0.15384615384615385, 0},
        {0.17948717948717949, 0},
        {0.20512820512820512, 0},
        {0.22956069548629437, 0.0063028384804892038},
        {0.24543369740010346, 0.02588095791889879},
        {0.24800840313656972, 0.051211025842916452},
        {0.24800840313656972, 0.076852051483942113},
        {0.23663817924160163, 0.098042365819842492},
        {0.21533802415064732, 0.1119809612086775},
        {0.20169310758656722, 0.13345963024362326},
        {0.19817738814100791, 0.15866194538199019},
        {0.20542322359403051, 0.18305487140863086},
        {0.256410256415260, 0},
        {0.12820512820512819, 0},
        {0.15384615384615385, 0},
        {0.17948717948717949, 0},
        {0.20512820512820512, 0},
        {0.22956069548629437, 0.0063028384804892038},
        {0.24543369740010346, 0.02588095791889879},
        {0.24800840313656972, 0.051211025842916452},
        {0.24800840313656972, 0.076852051483942113},
        {0.23663817924160163, 0.098042365819842492},
        {0.21533802415064732, 0.1119809612086775},
        {0.433, 7.5784263327804052e-18},
        {0.33652962678595999, 1.3271877741114546e-17},
        {0.36217065242698565, 1.8965329149448686e-17},
        {0.38781167806801131, 2.4658780557782827e-17},
        {0.41345270370903697, 3.0352231966116967e-17},
        {0.43909372935006263, 3.6045683374451108e-17},
        {0.46473475499108818, 4.1739134782785224e-17},
        {0.49037578063211384, 4.7432586191119364e-17},
        {0.51601680627313951, 5.3126037599453505e-17},
    };
    const size_t n = sizeof xy / sizeof xy[0];
    double x[64], y[64], rx[64], ry[64];
    for (size_t i = 0; i < n; i++) {
        x[i] = rx[n - 1 - i] = xy[i][0];
        y[i] = ry[n - 1 - i] = xy[i][1];
    }
    cat_shape f = classify_ok(x, y, n), r = classify_ok(rx, ry, n);
    ck_assert_uint_eq(f.nbands, r.nbands);
    const double L = f.length;
    for (size_t k = 0; k < f.nbands; k++) {
        const cat_band *a = &f.bands[k];
        int found = 0;
        for (size_t j = 0; j < r.nbands && !found; j++) {
            const cat_band *b = &r.bands[j];
            found = fabs(a->a0 - (L - b->b1)) < 1e-9 && fabs(a->a1 - (L - b->b0)) < 1e-9 &&
                    fabs(a->b0 - (L - b->a1)) < 1e-9 && fabs(a->b1 - (L - b->a0)) < 1e-9;
        }
        ck_assert_msg(found, "band %zu [%g, %g] [%g, %g] is no mirrored band of the reversed path",
                      k, a->a0, a->a1, a->b0, a->b1);
    }
    cat_shape_free(&f);
    cat_shape_free(&r);
}
END_TEST

/* A shape whose length is hundreds of contact distances is refused at
 * once: resampled at its fixed spacing it took 23 s of pair search. */
START_TEST(test_too_long_for_its_contact_is_refused)
{
    double x[200], y[200];
    for (size_t i = 0; i < 200; i++) {
        x[i] = 240.0 * (double)i / 199.0;
        y[i] = 0;
    }
    cat_shape s;
    cat_error err = {0};
    double t0 = base_now_s();
    ck_assert_int_eq(cat_classify(x, y, 200, NULL, &s, &err), CAT_EINVAL);
    ck_assert_msg(strstr(err.msg, "contact: 0.03 is too small for a filament of length 240"), "%s",
                  err.msg);
    ck_assert_double_lt(base_now_s() - t0, 1.0);
}
END_TEST

START_TEST(test_bad_input)
{
    double x[4] = {0, 1, 2, 3}, y[4] = {0, 0, NAN, 0};
    cat_shape s;
    cat_error err = {0};
    ck_assert_int_eq(cat_classify(x, y, 2, NULL, &s, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "at least 3"));
    ck_assert_int_eq(cat_classify(x, y, 4, NULL, &s, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "station 2"));
    y[2] = 0;
    cat_shape_opts o;
    cat_shape_defaults(&o, 0.01);
    o.eye_max = -1;
    ck_assert_int_eq(cat_classify(x, y, 4, &o, &s, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "eye_max"));
    double z[3] = {1, 1, 1};
    ck_assert_int_eq(cat_classify(z, z, 3, NULL, &s, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "zero length"));
}
END_TEST

/* ------------------------------------------------------------- command */

static char *write_archetype_csv(const char *dir, const char *name, enum cat_class c, size_t n,
                                 int header)
{
    char *path = malloc(4096);
    snprintf(path, 4096, "%s/%s", dir, name);
    double *x, *y;
    ck_assert_int_eq(cat_archetype(c, n, &x, &y, NULL), CAT_OK);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    if (header) fputs("x,y\n# a comment\n", f);
    for (size_t i = 0; i < n; i++) fprintf(f, "%.17g, %.17g\n", x[i], y[i]);
    fclose(f);
    free(x);
    free(y);
    return path;
}

START_TEST(test_cli_classify_csv)
{
    char *dir = tu_tmpdir(), cmd[8192], *out, *err;
    char *path = write_archetype_csv(dir, "racquet.csv", CAT_RACQUET, 500, 1);
    snprintf(cmd, sizeof cmd, "%s classify %s --curvature", tu_bin("catalogue"), path);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    json_t *j = tu_json(out);
    ck_assert_str_eq(json_string_value(json_object_get(j, "class")), "racquet");
    ck_assert_int_eq(json_integer_value(json_object_get(j, "loops")), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "folds")), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "contacts")), 1);
    ck_assert_int_eq(json_array_size(json_object_get(j, "curvature")), 500);
    ck_assert_int_eq(json_array_size(json_object_get(j, "bands")), 1);
    ck_assert_ptr_nonnull(json_object_get(j, "radius_of_gyration"));
    ck_assert_ptr_null(json_object_get(j, "time"));
    json_decref(j);
    free(out), free(err);

    /* A bad line names the file and the line. */
    char bad[4096];
    snprintf(bad, sizeof bad, "%s/bad.csv", dir);
    tu_write(bad, "x,y\n0,0\n0.5,0\n1,zero\n");
    snprintf(cmd, sizeof cmd, "%s classify %s", tu_bin("catalogue"), bad);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "bad.csv:4"));
    free(out), free(err);
    snprintf(cmd, sizeof cmd, "%s classify %s --epsilon -1", tu_bin("catalogue"), path);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "--epsilon"));
    free(out), free(err);
    snprintf(cmd, sizeof cmd, "%s classify %s/missing.csv", tu_bin("catalogue"), dir);
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 2);
    snprintf(cmd, sizeof cmd, "%s classify --help", tu_bin("catalogue"));
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    ck_assert_ptr_nonnull(strstr(out, "usage: catalogue classify"));
    free(out);
    free(path);
    free(dir);
}
END_TEST

/* A run file in the H5MD layout: a straight first snapshot, a needle last. */
static void write_h5md(const char *path, size_t n)
{
    double *x, *y, *xy = malloc(2 * 2 * n * sizeof *xy), t[2] = {0, 1.5e-4};
    ck_assert_int_eq(cat_archetype(CAT_NEEDLE, n, &x, &y, NULL), CAT_OK);
    for (size_t i = 0; i < n; i++) {
        xy[2 * i] = (double)i / (double)(n - 1);
        xy[2 * i + 1] = 0;
        xy[2 * (n + i)] = x[i];
        xy[2 * (n + i) + 1] = y[i];
    }
    tu_write_positions_h5md(path, 2, n, xy, t);
    free(x), free(y), free(xy);
}

START_TEST(test_cli_classify_h5md)
{
    char *dir = tu_tmpdir(), path[4096], cmd[8192], *out, *err;
    snprintf(path, sizeof path, "%s/run.h5", dir);
    write_h5md(path, 300);
    snprintf(cmd, sizeof cmd, "%s classify %s", tu_bin("catalogue"), path);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    json_t *j = tu_json(out);
    ck_assert_str_eq(json_string_value(json_object_get(j, "class")), "needle");
    ck_assert_double_eq_tol(json_real_value(json_object_get(j, "time")), 1.5e-4, 1e-18);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "n")), 300);
    json_decref(j);
    free(out), free(err);
    /* An HDF5 file without the dataset: exit 2 naming it, no HDF5 stack. */
    snprintf(path, sizeof path, "%s/empty.h5", dir);
    H5Fclose(H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    snprintf(cmd, sizeof cmd, "%s classify %s", tu_bin("catalogue"), path);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "/particles/filament/position/value"));
    ck_assert_ptr_null(strstr(err, "HDF5-DIAG"));
    free(out), free(err), free(dir);
}
END_TEST

START_TEST(test_cli_archetype)
{
    char cmd[4096], *out;
    snprintf(cmd, sizeof cmd, "%s archetype loop -n 50", tu_bin("catalogue"));
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    int lines = 0;
    for (char *p = out; *p; p++) lines += *p == '\n';
    ck_assert_int_eq(lines, 51);
    ck_assert_int_eq(strncmp(out, "x,y\n", 4), 0);
    free(out);
    snprintf(cmd, sizeof cmd, "%s archetype spiral", tu_bin("catalogue"));
    char *err;
    ck_assert_int_eq(tu_run(cmd, NULL, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "spiral"));
    free(err);
}
END_TEST

Suite *shapes_suite(void)
{
    Suite *s = suite_create("shapes");
    TCase *d = tcase_create("descriptors");
    tcase_add_test(d, test_circle_curvature);
    tcase_add_test(d, test_line_descriptors);
    tcase_add_test(d, test_arc_descriptors);
    tcase_add_test(d, test_bad_input);
    suite_add_tcase(s, d);
    TCase *c = tcase_create("classifier");
    tcase_add_test(c, test_archetypes_invariant);
    tcase_add_test(c, test_archetype_bands);
    tcase_add_test(c, test_sine_modes);
    tcase_add_test(c, test_wave_mode);
    tcase_add_test(c, test_coil_is_loop);
    tcase_add_test(c, test_stacked_folds);
    tcase_add_test(c, test_folds_of_folds);
    tcase_add_test(c, test_crossing_is_other);
    tcase_add_test(c, test_bands_of_runs_joined_out_of_order);
    tcase_add_test(c, test_too_long_for_its_contact_is_refused);
    suite_add_tcase(s, c);
    TCase *k = tcase_create("command");
    tcase_add_test(k, test_cli_classify_csv);
    tcase_add_test(k, test_cli_classify_h5md);
    tcase_add_test(k, test_cli_archetype);
    suite_add_tcase(s, k);
    return s;
}
