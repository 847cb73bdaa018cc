/* Grid refinement near contact (solver/remesh.c, solver/run.c): the
 * resampling's order and arc length against an exactly parametrised curve,
 * the state carried to a new grid, and a run that refines when its legs zip
 * and coarsens back when they are pulled apart; the paper preset through
 * contact; the tension and the end forces under the contact rule. */
#include "fil_internal.h"
#include "testutil.h"

#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* 0.05 sin(3 pi x/l), sampled at exact uniform arc length by the initial
 * shapes (x_ss = 0 at its ends, like the free filament's) */
static void sine3(size_t M, double *x, double *y)
{
    fil_initial in = {.shape = FIL_SHAPE_SINE, .mode = 3, .amplitude = 0.05};
    fil_error err;
    ck_assert_int_eq(fil_initial_shape(&in, 0, M, x, y, &err), 0);
}

static double polygon_length(const double *x, const double *y, size_t M)
{
    double L = 0.0;
    for (size_t i = 0; i < M; i++) L += hypot(x[i + 1] - x[i], y[i + 1] - y[i]);
    return L;
}

START_TEST(resampling_is_fourth_order_and_keeps_arc_length)
{
    enum { FINE = 1600 };
    static double tx[FINE + 1], ty[FINE + 1], rx[FINE + 1], ry[FINE + 1];
    sine3(FINE, tx, ty);
    const size_t coarse[] = {50, 100, 200};
    double e[3];
    for (int c = 0; c < 3; c++) {
        size_t M = coarse[c];
        double *x = malloc(2 * (M + 1) * sizeof(double)), *y = x + M + 1;
        sine3(M, x, y);
        fil_error err;
        ck_assert_int_eq(fil_resample(x, M, rx, FINE, &err), 0);
        ck_assert_int_eq(fil_resample(y, M, ry, FINE, &err), 0);
        e[c] = 0.0;
        for (size_t j = 0; j <= FINE; j++) e[c] = fmax(e[c], hypot(rx[j] - tx[j], ry[j] - ty[j]));
        /* the curve's length is the filament's, 1, to the interpolation error */
        ck_assert_msg(fabs(polygon_length(rx, ry, FINE) - polygon_length(tx, ty, FINE)) < 1e-6,
                      "M = %zu: length %.9f against %.9f", M, polygon_length(rx, ry, FINE),
                      polygon_length(tx, ty, FINE));
        free(x);
    }
    for (int c = 0; c < 2; c++) {
        double order = log2(e[c] / e[c + 1]);
        ck_assert_msg(order > 3.5, "order %.2f between M = %zu and %zu (errors %g, %g)", order,
                      coarse[c], coarse[c + 1], e[c], e[c + 1]);
    }
    ck_assert(e[2] < 1e-7);
}
END_TEST

/* Fig. 5a's scene (Omega = 2500, F = 0, 0.05 sin(pi s)) at a preset */
static void fig5a_scene(fil_scene *sc, const char *preset, double t_end)
{
    fil_scene_defaults(sc);
    fil_error err;
    ck_assert_int_eq(fil_preset(preset, sc, &err), 0);
    sc->omega = 2500;
    sc->epsilon = sc->delta;
    sc->initial.shape = FIL_SHAPE_SINE;
    sc->initial.mode = 1;
    sc->initial.amplitude = 0.05;
    sc->t_end = t_end;
}

START_TEST(remeshing_carries_the_state)
{
    fil_scene sc;
    fig5a_scene(&sc, "standard", 1.0);
    fil_scene_fixed_step(&sc, 200, 2e-8); /* the IMEX step's state is remeshed */
    const size_t M = 200;
    double *xy = malloc(2 * (M + 1) * sizeof(double));
    fil_error err;
    ck_assert_int_eq(fil_initial_shape(&sc.initial, 0, M, xy, xy + M + 1, &err), 0);
    fil_sim sim;
    ck_assert_int_eq(fil_sim_init(&sim, &sc, xy, xy + M + 1, M, &err), 0);
    sim.beta = sc.beta;
    for (int k = 0; k < 20; k++) ck_assert_int_eq(fil_sim_step(&sim, sc.dt, &err), 0);
    /* the pulling direction of a bent filament is not its current chord */
    sim.e[0] = cos(0.3);
    sim.e[1] = sin(0.3);
    double t = sim.t, *old = malloc(2 * (M + 1) * sizeof(double));
    for (size_t i = 0; i <= M; i++) {
        old[i] = sim.x[i];
        old[M + 1 + i] = sim.y[i];
    }
    ck_assert_int_eq(fil_sim_remesh(&sim, &sc, 300, &err), 0);
    ck_assert_uint_eq(sim.M, 300);
    ck_assert(sim.t == t && sim.step == 20 && sim.history == 0);
    ck_assert(sim.e[0] == cos(0.3) && sim.e[1] == sin(0.3));
    /* s = 2k/200 = 3k/300: the spline passes through the old stations */
    for (size_t k = 0; 2 * k <= M; k++) {
        ck_assert(fabs(sim.x[3 * k] - old[2 * k]) < 1e-14);
        ck_assert(fabs(sim.y[3 * k] - old[M + 1 + 2 * k]) < 1e-14);
    }
    /* it goes on stepping (backward Euler first), inextensible as before */
    for (int k = 0; k < 20; k++) ck_assert_int_eq(fil_sim_step(&sim, sc.dt, &err), 0);
    ck_assert(fil_sim_stretch(&sim) < 1e-3);
    /* and back to the old grid, to the interpolation error of a smooth shape */
    ck_assert_int_eq(fil_sim_remesh(&sim, &sc, M, &err), 0);
    ck_assert_uint_eq(sim.M, M);
    fil_sim_free(&sim);
    free(old);
    free(xy);
}
END_TEST

START_TEST(run_refines_in_contact_and_coarsens_back)
{
    /* A hairpin zips (Omega = 1000) and is pulled apart by F = 3000 from
     * t = 4e-5: the grid goes to h = epsilon/4 when the legs come within
     * 3 epsilon and back to M = 200 once they have parted. */
    fil_scene sc;
    fil_scene_defaults(&sc);
    sc.omega = 1000;
    sc.epsilon = sc.delta;
    sc.initial.shape = FIL_SHAPE_HAIRPIN;
    sc.force.n = 2;
    sc.force.t_start[0] = 0.0;
    sc.force.force[0] = 0.0;
    sc.force.t_start[1] = 4e-5;
    sc.force.force[1] = 3000.0;
    sc.t_end = 2e-4;
    sc.output_every = 1e-5;
    ck_assert_int_eq(fil_scene_contact_M(&sc), 400);
    ck_assert_int_eq(fil_scene_finest_M(&sc), 400); /* refine_bends is off by default */
    sc.refine_bends = 1;
    ck_assert_int_eq(fil_scene_finest_M(&sc), 800);
    sc.refine_bends = 0;
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_int_eq(r.status, FIL_RUN_OK);
    double t_refined = -1, t_coarsened = -1;
    for (size_t i = 0; i < r.n_events; i++) {
        if (r.event_M[i] == 400 && t_refined < 0) t_refined = r.event_t[i];
        if (r.event_M[i] == 200 && t_refined >= 0 && t_coarsened < 0) t_coarsened = r.event_t[i];
    }
    ck_assert_msg(t_refined > 0 && t_refined < 4e-5, "refined at t = %g", t_refined);
    ck_assert_msg(t_coarsened > 4e-5, "coarsened at t = %g", t_coarsened);
    /* every snapshot is on the finest grid; the first is the initial hairpin,
     * resampled through its stations */
    ck_assert_uint_eq(r.M, 400);
    double x0[201], y0[201];
    ck_assert_int_eq(fil_initial_shape(&sc.initial, 0, 200, x0, y0, &err), 0);
    for (size_t k = 0; k <= 200; k++) {
        ck_assert(fabs(r.snap_xy[2 * 2 * k] - x0[k]) < 1e-13);
        ck_assert(fabs(r.snap_xy[2 * 2 * k + 1] - y0[k]) < 1e-13);
    }
    /* pulled out straight, and never torn */
    const double *last = r.snap_xy + 2 * 401 * (r.n_snap - 1);
    ck_assert(hypot(last[800] - last[0], last[801] - last[1]) > 0.95);
    ck_assert(r.max_stretch < 0.1);
    fil_result_free(&r);
}
END_TEST

/* A hairpin of gap g at epsilon = 0.01 has a tip of radius g/2: k epsilon
 * = 2 epsilon/g, 1.11 at g = 0.018 and 0.83 at g = 0.024, both in contact
 * (legs closer than 3 epsilon). The tighter tip takes the finest grid,
 * twice the grid in contact, at the first step and gives it back once the
 * tip has opened below 0.7/epsilon; the looser one never needs it, nor
 * does the tighter one with refine_bends off. Appendix A's rule: the
 * barrier's hard core (2 epsilon) refuses legs that start 1.8 epsilon
 * apart. */
static long finest_used(double gap, int refine_bends, double *t_back)
{
    fil_result r;
    char scene[512];
    snprintf(scene, sizeof scene,
             "{\"omega\": 1000, \"initial\": {\"shape\": \"hairpin\", \"gap\": %g},"
             " \"resolution\": {\"M\": 400, \"tol\": 1e-5, \"integrator\": \"implicit\"},"
             " \"contact_force\": \"rule\", \"refine_bends\": %s, \"t_end\": 2e-4,"
             " \"output\": {\"every\": 1e-5}}",
             gap, refine_bends ? "true" : "false");
    tu_run_scene(scene, &r);
    ck_assert_msg(r.status == FIL_RUN_OK, "gap %g: %s (%s)", gap, fil_status_name(r.status),
                  r.reason);
    long finest = 0;
    *t_back = -1;
    for (size_t i = 0; i < r.n_events; i++) {
        if (r.event_M[i] > finest) finest = r.event_M[i];
        if (finest == 800 && r.event_M[i] == 400 && *t_back < 0) *t_back = r.event_t[i];
    }
    fil_result_free(&r);
    return finest;
}

START_TEST(a_bend_tighter_than_the_radius_takes_the_finest_grid)
{
    double t_back;
    ck_assert_int_eq(finest_used(0.018, 1, &t_back), 800);
    ck_assert_msg(t_back > 0 && t_back < 2e-4, "the finest grid given back at %g", t_back);
    ck_assert_int_eq(finest_used(0.024, 1, &t_back), 400);
    ck_assert_int_eq(finest_used(0.018, 0, &t_back), 400);
}
END_TEST

START_TEST(paper_preset_folds_like_the_refined_standard)
{
    /* Fig. 5a's scene: the paper preset (M = 600, beta dt = 0.05 away from
     * contact) tore at t = 1.31e-4 while the penalty kept the paper's beta dt
     * in contact; with beta dt raised to 0.25 there it folds, and agrees with
     * the standard preset refined to M = 400 under the same rule */
    double energy[2];
    const char *const presets[] = {"paper", "standard"};
    for (int k = 0; k < 2; k++) {
        fil_scene sc;
        fig5a_scene(&sc, presets[k], 1.6e-4);
        sc.contact_barrier = 0;
        fil_error err;
        fil_result r;
        ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
        ck_assert_msg(r.status == FIL_RUN_OK, "%s: %s", presets[k], r.reason);
        ck_assert_uint_eq(r.M, k == 0 ? 600 : 400);
        energy[k] = r.energy;
        fil_result_free(&r);
    }
    ck_assert_msg(energy[0] < -2700 && fabs(energy[0] / energy[1] - 1) < 0.005,
                  "energy %g (paper) against %g (standard)", energy[0], energy[1]);
}
END_TEST

START_TEST(folding_in_contact_keeps_length_and_loses_energy)
{
    /* Fig. 5a's scene at the standard preset through first contact and the
     * zipping of its five lobes (to t = 1.7e-4): a gradient flow apart from
     * the regularisation, whose work is small while strands stay zipped
     * (from t = 1.8e-4 it is not: a neck opens, docs/model.md, known
     * limits). With the tension solved without the rule's correction the
     * stretch reached 5% and the energy rose by 155 here; with it, 2% and no
     * rise above the chatter (0.40 measured). */
    fil_scene sc;
    fig5a_scene(&sc, "standard", 1.7e-4);
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_int_eq(r.status, FIL_RUN_OK);
    ck_assert_msg(r.max_stretch < 0.02, "stretch %g", r.max_stretch);
    double worst = 0.0;
    for (size_t k = 1; k < r.n_trace; k++)
        worst = fmax(worst, r.trace_energy[k] - r.trace_energy[k - 1]);
    ck_assert_msg(worst < 2.0, "the energy rose by %g between trace points", worst);
    ck_assert(r.energy < -2800);
    fil_result_free(&r);
}
END_TEST

START_TEST(an_end_pulled_into_a_strand_is_held_off)
{
    /* a hairpin whose two ends sit 1.5 epsilon apart, pulled so that each end
     * force points at the other end: the rule reverses the closing part of
     * both end forces (q = (2/1.5)^12), as it does for the force along the
     * filament; pulled the other way, the end forces are left as they are */
    fil_scene sc;
    fil_scene_defaults(&sc);
    sc.contact_barrier = 0;
    sc.epsilon = sc.delta;
    sc.force.force[0] = 100.0;
    sc.initial.shape = FIL_SHAPE_HAIRPIN;
    sc.initial.gap = 1.5 * sc.epsilon;
    const size_t M = 200, n = M + 1;
    double xy[2 * 201];
    fil_error err;
    ck_assert_int_eq(fil_initial_shape(&sc.initial, 0, M, xy, xy + n, &err), 0);
    fil_sim sim;
    ck_assert_int_eq(fil_sim_init(&sim, &sc, xy, xy + n, M, &err), 0);
    /* e runs from x(0) to x(1), so F0 = -F e and F1 = F e point apart */
    ck_assert(sim.end_dir[0][1] == -sim.e[1] && sim.end_dir[1][1] == sim.e[1]);
    sim.e[1] = -sim.e[1];
    sim.contact_margin = 0.0;
    fil_sim_forces(&sim, sim.x, sim.y, 0.0, sim.Nx, sim.Ny);
    double q = pow(2.0 / 1.5, 12);
    ck_assert(fabs(sim.end_dir[0][1] - (1.0 - q)) < 1e-6 * q);  /* pointed at +y, the other end */
    ck_assert(fabs(sim.end_dir[1][1] + (1.0 - q)) < 1e-6 * q);  /* pointed at -y */
    fil_sim_free(&sim);
}
END_TEST

Suite *remesh_suite(void)
{
    Suite *s = suite_create("remesh");
    TCase *tc = tcase_create("remesh");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, resampling_is_fourth_order_and_keeps_arc_length);
    tcase_add_test(tc, remeshing_carries_the_state);
    tcase_add_test(tc, run_refines_in_contact_and_coarsens_back);
    tcase_add_test(tc, a_bend_tighter_than_the_radius_takes_the_finest_grid);
    tcase_add_test(tc, paper_preset_folds_like_the_refined_standard);
    tcase_add_test(tc, folding_in_contact_keeps_length_and_loses_energy);
    tcase_add_test(tc, an_end_pulled_into_a_strand_is_held_off);
    suite_add_tcase(s, tc);
    return s;
}
