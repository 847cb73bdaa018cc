/* Long filaments (issue 16; configs/long): the scenes load with the
 * long filaments' radius and Omega, and their first steps run, on grids of
 * M = 2000 where the kernel's pair sum goes to the tree (solver/tree.c). */
#include "cat.h"
#include "fil.h"
#include "testutil.h"

#include <check.h>
#include <glob.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

START_TEST(long_scenes_load_and_step)
{
    glob_t g;
    ck_assert_msg(glob("configs/long/*.json", 0, NULL, &g) == 0,
                  "no configs/long/*.json (run from the repository root)");
    ck_assert_uint_ge(g.gl_pathc, 4);
    int sines = 0, hairpins = 0, high = 0;
    for (size_t i = 0; i < g.gl_pathc; i++) {
        const char *path = g.gl_pathv[i];
        fil_scene sc;
        fil_error err = {0};
        ck_assert_msg(fil_scene_load(path, &sc, NULL, &err) == FIL_OK, "%s: %s", path, err.msg);
        ck_assert_msg(sc.delta == 2e-3 && sc.epsilon == 2e-3, "%s: delta %g, epsilon %g", path,
                      sc.delta, sc.epsilon);
        ck_assert_msg(sc.omega >= 3e4 && sc.omega <= 3e5, "%s: omega %g", path, sc.omega);
        sines += sc.initial.shape == FIL_SHAPE_SINE;
        hairpins += sc.initial.shape == FIL_SHAPE_HAIRPIN;
        high += sc.omega >= 1e5;
        /* the first steps: the implicit step's first Newton solves, the
         * forces with the tree's kernel, the energy traced */
        sc.max_steps = 3;
        fil_result r;
        ck_assert_msg(fil_run(&sc, &r, NULL, NULL, &err) == FIL_OK, "%s: %s", path, err.msg);
        ck_assert_msg(r.status == FIL_RUN_STEP_LIMIT, "%s: status %d (%s)", path, r.status,
                      r.reason);
        ck_assert_msg(isfinite(r.energy) && r.max_stretch < 1e-3, "%s: energy %g, stretch %g",
                      path, r.energy, r.max_stretch);
        fil_result_free(&r);
    }
    ck_assert(sines >= 2 && hairpins >= 1 && high >= 2);
    globfree(&g);
}
END_TEST

/* Runs the scene at path to t_end, which it reaches still changing
 * (the scene's rest stop: status evolving), with a stretch below
 * max_stretch: a stretch is the inextensible model's error, whatever the
 * grid. Returns the scene's beta. */
static double runs_through(const char *path, double t_end, double max_stretch)
{
    fil_scene sc;
    fil_error err = {0};
    ck_assert_msg(fil_scene_load(path, &sc, NULL, &err) == FIL_OK, "%s", err.msg);
    sc.t_end = t_end;
    fil_result r;
    ck_assert_msg(fil_run(&sc, &r, NULL, NULL, &err) == FIL_OK, "%s: %s", path, err.msg);
    ck_assert_msg(r.status == FIL_RUN_EVOLVING, "%s: status %s (%s)", path,
                  fil_status_name(r.status), r.reason);
    ck_assert_msg(r.max_stretch < max_stretch, "%s: stretch %g", path, r.max_stretch);
    fil_result_free(&r);
    return sc.beta;
}

/* The implicit step's penalty grows with Omega/epsilon^2 (solver/scene.c,
 * IMPLICIT_BETA_SCALE): at the 1e10 of the scenes at epsilon = 0.01 this
 * hairpin's zipped legs, folding as a ribbon, stretched by 7.7% by
 * t = 4e-7 (and tore at 5.7e-7); at the scaled 1e12, 0.43%. */
START_TEST(long_hairpin_stays_inextensible)
{
    ck_assert_double_ge(runs_through("configs/long/hairpin-1e5.json", 4e-7, 0.02), 1e12);
}
END_TEST

/* The coupled tension takes the rule's removal of a closing force, not its
 * reversal (solver/implicit.c, contact_rule): with the reversal, the row
 * of a strand bent towards a partner closer than 2 epsilon is oscillatory
 * in S, and this sine's accordion of 8 loops met its resonance at
 * t = 3.847e-6, where the step fell below its floor. */
START_TEST(long_sine_passes_its_zipped_accordion)
{
    runs_through("configs/long/sine-3e4.json", 3.9e-6, 0.01);
}
END_TEST

/* An end within reach of two strands pushes off both (solver/implicit.c,
 * second_partner). The state is configs/long/sine-3e4.json's at
 * t = 4.847e-6 (tests/data/tip-in-corner.csv, positions only), whose tip at
 * s = 0 lies 1.9 epsilon from two strands. With the search's one partner
 * the tip flipped from one strand to the other at every step, and the run
 * to 2e-8 took 3835 steps, 116 tries failing Newton, 283 s; pushing off
 * both, 1019 steps, none failing, 13 s. The rule's ends (the barrier pairs
 * every strand near). */
START_TEST(long_tip_in_a_corner_keeps_its_step)
{
    fil_result r;
    tu_run_scene("{\"omega\": 3e4, \"delta\": 2e-3,"
                 " \"initial\": {\"shape\": \"file\", \"path\": \"tests/data/tip-in-corner.csv\"},"
                 " \"resolution\": {\"tol\": 1e-5, \"M\": 2000, \"integrator\": \"implicit\"},"
                 " \"contact_force\": \"rule\", \"t_end\": 2e-8, \"output\": {\"every\": 1e-8}}",
                 &r);
    ck_assert_msg(r.status == FIL_RUN_OK, "status %s (%s)", fil_status_name(r.status), r.reason);
    ck_assert_msg(r.steps < 2000, "%ld steps", r.steps);
    ck_assert_msg(r.newton_failures < 10, "%ld Newton failures", r.newton_failures);
    ck_assert_msg(r.max_stretch < 0.02, "stretch %g", r.max_stretch);
    fil_result_free(&r);
}
END_TEST

/* The first folds of a straight filament seeded with noise (1e-6 in each of
 * the first 256 sine modes, delta = epsilon = 2e-3) sit at the fastest
 * wavenumber k_star of the linear theory (eq. dispersion, fil_linear_analyse)
 * and appear after the few e-folds of sigma* that take the noise to
 * epsilon/2: at the first snapshot whose chord deviation reaches epsilon/2
 * the wave's mean mode (cat_classify, wave_mode) was 1.04 and 0.97 of
 * k_star/pi at Omega = 3e4 and 1e5 (seed 1), at sigma* t = 5.4 and 9.2
 * (docs/validation.md section 9; 1.04-1.15 and 0.96-0.98 over three
 * seeds). At Omega = 3e5 the noise saturates before epsilon/2 and the mode
 * falls to 0.72-0.78 of k_star/pi, which this test does not cover. */
static void first_fold_at_k_star(double omega)
{
    fil_linear lin;
    ck_assert_int_eq(fil_linear_analyse(omega, 0, &lin, NULL), FIL_OK);
    const double eps = 2e-3, t_end = 12.0 / lin.sigma_star;
    char scene[512];
    snprintf(scene, sizeof scene,
             "{\"omega\": %.17g, \"delta\": %g, \"seed\": 1,"
             " \"initial\": {\"shape\": \"straight\", \"noise\": 1e-6, \"noise_modes\": 256},"
             " \"resolution\": {\"tol\": 1e-5, \"M\": 2000, \"integrator\": \"implicit\"},"
             " \"t_end\": %.17g, \"output\": {\"every\": %.17g}}",
             omega, eps, t_end, t_end / 60);
    fil_result r;
    tu_run_scene(scene, &r);
    ck_assert_msg(r.status == FIL_RUN_OK, "status %s (%s)", fil_status_name(r.status), r.reason);
    cat_shape_opts o;
    cat_shape_defaults(&o, eps);
    const size_t n = r.M + 1;
    double *x = malloc(2 * n * sizeof *x), *y = x + n;
    ck_assert_ptr_nonnull(x);
    size_t k = 0;
    cat_shape s = {0};
    for (; k < r.n_snap; k++) {
        for (size_t i = 0; i < n; i++) {
            x[i] = r.snap_xy[2 * (n * k + i)];
            y[i] = r.snap_xy[2 * (n * k + i) + 1];
        }
        ck_assert_int_eq(cat_classify(x, y, n, &o, &s, NULL), CAT_OK);
        if (s.wave_amplitude >= eps / 2) break;
        cat_shape_free(&s);
    }
    ck_assert_msg(k < r.n_snap, "Omega %g: the noise did not reach epsilon/2 by sigma* t = 12",
                  omega);
    const double mode = s.wave_mode / (lin.k_star / M_PI), e_folds = r.snap_t[k] * lin.sigma_star;
    ck_assert_msg(fabs(mode - 1) < 0.15, "Omega %g: wave_mode %.2f, %.3f of k*/pi = %.2f", omega,
                  s.wave_mode, mode, lin.k_star / M_PI);
    ck_assert_msg(e_folds > 3 && e_folds < 11, "Omega %g: epsilon/2 at sigma* t = %.2f", omega,
                  e_folds);
    cat_shape_free(&s);
    free(x);
    fil_result_free(&r);
}

START_TEST(long_first_folds_at_k_star)
{
    first_fold_at_k_star(3e4);
    first_fold_at_k_star(1e5);
}
END_TEST

Suite *long_suite(void)
{
    Suite *s = suite_create("long");
    TCase *tc = tcase_create("long");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, long_scenes_load_and_step);
    tcase_add_test(tc, long_hairpin_stays_inextensible);
    tcase_add_test(tc, long_sine_passes_its_zipped_accordion);
    tcase_add_test(tc, long_tip_in_a_corner_keeps_its_step);
    tcase_add_test(tc, long_first_folds_at_k_star);
    suite_add_tcase(s, tc);
    return s;
}
