/* Long filaments (issue 16; configs/long): the scenes load with the
 * long filaments' radius and Omega, and their first steps run, on grids of
 * M = 2000 where the kernel's pair sum goes to the tree (solver/tree.c). */
#include "fil.h"
#include "testutil.h"

#include <check.h>
#include <glob.h>
#include <math.h>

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
 * both, 1019 steps, none failing, 13 s. */
START_TEST(long_tip_in_a_corner_keeps_its_step)
{
    fil_result r;
    tu_run_scene("{\"omega\": 3e4, \"delta\": 2e-3,"
                 " \"initial\": {\"shape\": \"file\", \"path\": \"tests/data/tip-in-corner.csv\"},"
                 " \"resolution\": {\"tol\": 1e-5, \"M\": 2000, \"integrator\": \"implicit\"},"
                 " \"t_end\": 2e-8, \"output\": {\"every\": 1e-8}}",
                 &r);
    ck_assert_msg(r.status == FIL_RUN_OK, "status %s (%s)", fil_status_name(r.status), r.reason);
    ck_assert_msg(r.steps < 2000, "%ld steps", r.steps);
    ck_assert_msg(r.newton_failures < 10, "%ld Newton failures", r.newton_failures);
    ck_assert_msg(r.max_stretch < 0.02, "stretch %g", r.max_stretch);
    fil_result_free(&r);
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
    suite_add_tcase(s, tc);
    return s;
}
