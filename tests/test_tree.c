/* The fast summation of the capillary kernel (solver/tree.c): the tree
 * against the direct sum on unfolded and folded shapes above the crossover,
 * the automatic choice, and a broken state handled as the direct sum
 * handles it (docs/performance.md, "A fast summation"). */
#include "fil_internal.h"
#include "testutil.h"
/* the folded state of the benchmarks: bench_tree measures the crossover on
 * the same accordion */
#include "../bench/bench.h"

#include <check.h>
#include <math.h>
#include <stdlib.h>

enum shape { SINE, NOISE, ACCORDION, HAIRPIN, N_SHAPES };
static const char *shape_names[] = {"sine 0.05 sin(pi s)", "noise, 8 modes of 0.05",
                                    "accordion, 10 legs at 2 eps", "hairpin, gap 4 eps"};
static const double EPS = 2e-3; /* the long filaments' delta = epsilon */

typedef struct problem {
    size_t M;
    double *a, *x, *y, *xs, *ys, *xss, *yss, *Kx, *Ky, *Rx, *Ry;
    fil_kernel k;
} problem;

static void problem_make(problem *p, enum shape shape, size_t M, enum fil_kernel_domain domain)
{
    const size_t n = M + 1;
    p->M = M;
    p->a = malloc(10 * n * sizeof *p->a);
    ck_assert_ptr_nonnull(p->a);
    double **arrays[] = {&p->x, &p->y, &p->xs, &p->ys, &p->xss, &p->yss, &p->Kx, &p->Ky, &p->Rx, &p->Ry};
    for (size_t i = 0; i < 10; i++) *arrays[i] = p->a + i * n;
    fil_error err;
    if (shape == ACCORDION) {
        accordion(M, 10, 2 * EPS, p->x, p->y);
    } else {
        fil_initial in[] = {
            {.shape = FIL_SHAPE_SINE, .mode = 1, .amplitude = 0.05},
            {.shape = FIL_SHAPE_STRAIGHT, .noise = 0.05, .noise_modes = 8},
            {0},
            {.shape = FIL_SHAPE_HAIRPIN, .gap = 4 * EPS, .fold = 0.4},
        };
        ck_assert_int_eq(fil_initial_shape(&in[shape], 1, M, p->x, p->y, &err), FIL_OK);
    }
    bench_derivatives(M, p->x, p->y, p->xs, p->ys, p->xss, p->yss);
    ck_assert_int_eq(fil_kernel_init(&p->k, M, EPS, domain, &err), FIL_OK);
}

static void problem_free(problem *p)
{
    fil_kernel_free(&p->k);
    free(p->a);
}

static void apply(problem *p, enum fil_kernel_sum sum, double *Kx, double *Ky)
{
    p->k.sum = sum;
    fil_kernel_apply(&p->k, p->x, p->y, p->xs, p->ys, p->xss, p->yss, Kx, Ky);
}

/* max |K_tree - K_direct| / max |K_direct|; NaN counts as infinite */
static double disagreement(const problem *p)
{
    double diff = 0, size = 0;
    for (size_t i = 0; i <= p->M; i++) {
        double d = fmax(fabs(p->Kx[i] - p->Rx[i]), fabs(p->Ky[i] - p->Ry[i]));
        diff = isnan(d) ? INFINITY : fmax(diff, d);
        size = fmax(size, fmax(fabs(p->Rx[i]), fabs(p->Ry[i])));
    }
    ck_assert(size > 0);
    return diff / size;
}

/* 1e-12 of max |K| on every shape in both domains, at M above the
 * crossover (M + 1 odd, 2001, and not a multiple of the vector width, 3001
 * and 4002: the tail blocks). Measured at most 6.9e-14 (the sine at M =
 * 4001; 2e-15 to 6e-15 on the others), so the bound leaves a factor 14 for
 * another compiler's rounding; the tree's design target (solver/tree.c),
 * 1e-10, passed trees 1000 times worse. A tree that drops or misplaces a
 * far-field term, or expansions of too low an order (P = 16: 1.5e-9 on the
 * sine at M = 2000, measured), fail here. */
START_TEST(tree_matches_direct_sum)
{
    static const size_t Ms[] = {2000, 3000, 4001};
    static const enum fil_kernel_domain domains[] = {FIL_KERNEL_TANGENT, FIL_KERNEL_UNIT};
    for (int sh = 0; sh < N_SHAPES; sh++)
        for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++)
            for (int d = 0; d < 2; d++) {
                problem p;
                problem_make(&p, (enum shape)sh, Ms[m], domains[d]);
                ck_assert_ptr_nonnull(p.k.tree);
                apply(&p, FIL_KERNEL_SUM_DIRECT, p.Rx, p.Ry);
                ck_assert(!fil_kernel_used_tree(&p.k));
                apply(&p, FIL_KERNEL_SUM_TREE, p.Kx, p.Ky);
                ck_assert(fil_kernel_used_tree(&p.k));
                /* the expansions did part of the work: the near field is
                 * not the whole sum (it is 54% of the pairs on the accordion
                 * at M = 2000) */
                double near, far, expanded;
                fil_tree_counts(p.k.tree, &near, &far, &expanded);
                const double n = (double)(Ms[m] + 1);
                ck_assert_msg(far > 0 && near < 0.3 * n * n, "%s, M = %zu: near %g, M2L %g",
                              shape_names[sh], Ms[m], near, far);
                double e = disagreement(&p);
                ck_assert_msg(e <= 1e-12, "%s, M = %zu, %s domain: %.2e of max |K|",
                              shape_names[sh], Ms[m], d ? "unit" : "tangent", e);
                problem_free(&p);
            }
}
END_TEST

/* The choice follows the plan's cost model, not a clock, so it is the same
 * on every machine: the tree for an unfolded filament at M = 8000 and for
 * the accordion at 8000, the direct sum for the accordion at 1200 (its near
 * field alone is then a third of the pairs), no tree at all below
 * FIL_TREE_MIN_POINTS, and the same K either way. */
START_TEST(automatic_choice)
{
    static const struct { enum shape shape; size_t M; int tree; } cases[] = {
        {SINE, 8000, 1}, {ACCORDION, 8000, 1}, {ACCORDION, 1200, 0}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        problem p;
        problem_make(&p, cases[c].shape, cases[c].M, FIL_KERNEL_TANGENT);
        apply(&p, FIL_KERNEL_SUM_AUTO, p.Kx, p.Ky);
        ck_assert_msg(fil_kernel_used_tree(&p.k) == cases[c].tree, "%s at M = %zu",
                      shape_names[cases[c].shape], cases[c].M);
        apply(&p, FIL_KERNEL_SUM_DIRECT, p.Rx, p.Ry);
        ck_assert(disagreement(&p) <= 1e-12);
        problem_free(&p);
    }
    problem p;
    problem_make(&p, SINE, FIL_TREE_MIN_POINTS - 2, FIL_KERNEL_TANGENT);
    ck_assert_ptr_null(p.k.tree);
    apply(&p, FIL_KERNEL_SUM_TREE, p.Kx, p.Ky);
    ck_assert(!fil_kernel_used_tree(&p.k));
    problem_free(&p);
}
END_TEST

/* A NaN position gives NaN where the direct sum gives it, and two stations
 * on one point give the direct sum's non-finite values: the tree neither
 * hides a broken state nor loops on it. */
START_TEST(broken_state_as_direct_sum)
{
    problem p;
    problem_make(&p, HAIRPIN, 3000, FIL_KERNEL_TANGENT);
    p.x[1234] = NAN;
    apply(&p, FIL_KERNEL_SUM_TREE, p.Kx, p.Ky);
    apply(&p, FIL_KERNEL_SUM_DIRECT, p.Rx, p.Ry);
    size_t nan_tree = 0, nan_direct = 0;
    for (size_t i = 0; i <= p.M; i++) {
        nan_tree += !isfinite(p.Kx[i]) || !isfinite(p.Ky[i]);
        nan_direct += !isfinite(p.Rx[i]) || !isfinite(p.Ry[i]);
    }
    ck_assert_uint_eq(nan_tree, p.M + 1);
    ck_assert_uint_eq(nan_direct, p.M + 1);
    problem_free(&p);
    /* two stations on one point: R = 0 in their pair */
    problem_make(&p, ACCORDION, 3000, FIL_KERNEL_TANGENT);
    p.x[1500] = p.x[1800];
    p.y[1500] = p.y[1800];
    apply(&p, FIL_KERNEL_SUM_TREE, p.Kx, p.Ky);
    apply(&p, FIL_KERNEL_SUM_DIRECT, p.Rx, p.Ry);
    size_t bad = 0;
    for (size_t i = 0; i <= p.M; i++) {
        int tree_bad = !isfinite(p.Kx[i]) || !isfinite(p.Ky[i]);
        int direct_bad = !isfinite(p.Rx[i]) || !isfinite(p.Ry[i]);
        ck_assert_msg(tree_bad == direct_bad, "station %zu: tree %g, direct %g", i, p.Kx[i], p.Rx[i]);
        bad += direct_bad;
    }
    ck_assert_msg(bad > 0, "two stations on one point gave finite sums everywhere");
    problem_free(&p);
}
END_TEST

/* The solver's forces take the tree where the kernel chooses it: the
 * explicit force of eq. filpos (the tension solved from K's derivative
 * too, sim.c) at M = 3000 on the hairpin and the sine, with the tree and
 * with the direct sum, agree within 1e-11 of their largest component
 * (measured: 5.8e-14 and 4.7e-14). */
START_TEST(solver_forces_through_the_tree)
{
    for (int sh = 0; sh < 2; sh++) {
        problem p;
        problem_make(&p, sh ? HAIRPIN : SINE, 3000, FIL_KERNEL_TANGENT);
        fil_scene sc;
        fil_scene_defaults(&sc);
        sc.omega = 3e4;
        sc.delta = sc.epsilon = EPS;
        fil_sim sim;
        fil_error err;
        ck_assert_int_eq(fil_sim_init(&sim, &sc, p.x, p.y, p.M, &err), FIL_OK);
        double diff = 0, size = 0;
        for (int sum = 0; sum < 2; sum++) {
            sim.kernel.sum = sum ? FIL_KERNEL_SUM_TREE : FIL_KERNEL_SUM_DIRECT;
            fil_sim_forces(&sim, sim.x, sim.y, 0.0, sum ? p.Kx : p.Rx, sum ? p.Ky : p.Ry);
            ck_assert(fil_kernel_used_tree(&sim.kernel) == sum);
        }
        for (size_t i = 0; i <= p.M; i++) {
            diff = fmax(diff, fmax(fabs(p.Kx[i] - p.Rx[i]), fabs(p.Ky[i] - p.Ry[i])));
            size = fmax(size, fmax(fabs(p.Rx[i]), fabs(p.Ry[i])));
        }
        ck_assert_msg(size > 0 && diff <= 1e-11 * size, "%s: %.2e of max |N|",
                      shape_names[sh ? HAIRPIN : SINE], diff / size);
        fil_sim_free(&sim);
        problem_free(&p);
    }
}
END_TEST

Suite *tree_suite(void)
{
    Suite *s = suite_create("tree");
    TCase *tc = tcase_create("tree");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, tree_matches_direct_sum);
    tcase_add_test(tc, automatic_choice);
    tcase_add_test(tc, broken_state_as_direct_sum);
    tcase_add_test(tc, solver_forces_through_the_tree);
    suite_add_tcase(s, tc);
    return s;
}
