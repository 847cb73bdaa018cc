/* The rest stop and the stability probe (solver/rest.c; docs/scene.md,
 * "Rest and stability"): a row of the catalogue is `stable` only when its
 * shape has stopped relative to its own slowest motion and came back from a
 * kick. Checked against the linear theory of the finite filament (the arc
 * mode's rate 4.6 (Omega - 109.9) - F lambda_1^2, docs/validation.md
 * section 5) and against runs continued without the stop. */
#include "fil_internal.h"
#include "testutil.h"

#include <check.h>
#include <math.h>
#include <stdlib.h>

START_TEST(shape_distance_is_blind_to_rigid_motion)
{
    enum { N = 101 };
    double ax[N], ay[N], bx[N], by[N];
    const double eps = 1e-3, th = 0.7;
    double mean = 0.0, mean2 = 0.0;
    for (int i = 0; i < N; i++) {
        double s = (double)i / (N - 1), w = cos(2 * M_PI * s);
        ax[i] = s;
        ay[i] = 0.0;
        /* a wave orthogonal to translation and rotation of the line, then a
         * rigid motion: the distance is the wave's RMS about its mean */
        double u = s, v = eps * w;
        bx[i] = cos(th) * u - sin(th) * v + 3.0;
        by[i] = sin(th) * u + cos(th) * v - 2.0;
        mean += w / N;
        mean2 += w * w / N;
    }
    double d = fil_shape_distance(ax, ay, bx, by, N);
    ck_assert_msg(fabs(d - eps * sqrt(mean2 - mean * mean)) < 1e-3 * eps, "d = %g", d);
    /* the same shape moved rigidly is at distance 0 */
    for (int i = 0; i < N; i++) {
        double u = ax[i], v = 0.3 * sin(3 * u);
        ay[i] = v;
        bx[i] = cos(th) * u - sin(th) * v - 1.0;
        by[i] = sin(th) * u + cos(th) * v + 0.5;
    }
    ck_assert(fil_shape_distance(ax, ay, bx, by, N) < 1e-12);
}
END_TEST

/* A scene of Omega, F and a beam-mode seed, stopped at rest, on the IMEX
 * step at M = 100 and dt = 5e-8 without refinement (the draft preset until
 * it became the implicit step: the stop's tests keep their scenes). */
static void seeded(fil_scene *sc, double omega, double force, int mode, double amplitude,
                   double t_end)
{
    fil_scene_defaults(sc);
    fil_scene_fixed_step(sc, 100, 5e-8);
    sc->refine = 0;
    sc->omega = omega;
    sc->epsilon = sc->delta;
    sc->force.force[0] = force;
    sc->t_end = t_end;
    sc->initial.shape = FIL_SHAPE_BEAM_MODE;
    sc->initial.mode = mode;
    sc->initial.amplitude = amplitude;
    sc->equilibrium_tol = FIL_REST_TOL;
    sc->equilibrium_probe = FIL_REST_PROBE;
}

/* RMS distance of a snapshot from its best straight line: the minor
 * principal moment of its stations */
static double bend_amplitude(const fil_result *r, size_t k)
{
    const size_t n = r->M + 1;
    const double *xy = r->snap_xy + 2 * n * k;
    double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
    for (size_t i = 0; i < n; i++) {
        mx += xy[2 * i] / n;
        my += xy[2 * i + 1] / n;
    }
    for (size_t i = 0; i < n; i++) {
        double u = xy[2 * i] - mx, v = xy[2 * i + 1] - my;
        sxx += u * u / n;
        syy += v * v / n;
        sxy += u * v / n;
    }
    double tr = sxx + syy, det = sxx * syy - sxy * sxy;
    return sqrt(fmax(0.0, 0.5 * tr - sqrt(fmax(0.0, 0.25 * tr * tr - det))));
}

START_TEST(near_threshold_the_stop_waits_for_the_mode_to_grow)
{
    /* Just above the thresholds of the finite filament, where its arc mode
     * grows slowly: free at Omega = 140 (rate 138; the paper's Fig. 2a,
     * below eq. dispersion's Omega_c = 144), and pulled by F = 100 at
     * Omega = 700 (rate 449, measured; below eq. dispersion's 738). The old
     * absolute stop ended both at once as equilibria. */
    static const struct { double omega, force, t_end; } cases[] = {{140, 0, 0.01},
                                                                   {700, 100, 5e-3}};
    for (int c = 0; c < 2; c++) {
        fil_scene sc;
        seeded(&sc, cases[c].omega, cases[c].force, 1, 1e-3, cases[c].t_end);
        fil_result r;
        fil_error err;
        ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
        double grown = bend_amplitude(&r, r.n_snap - 1) / bend_amplitude(&r, 0);
        ck_assert_msg(r.status == FIL_RUN_EVOLVING,
                      "Omega %g, F %g: %s (%s) at t = %g", cases[c].omega, cases[c].force,
                      fil_status_name(r.status), r.reason, r.t);
        ck_assert_msg(grown > 2.0, "Omega %g, F %g: the arc grew by %g", cases[c].omega,
                      cases[c].force, grown);
        fil_result_free(&r);
    }
}
END_TEST

START_TEST(below_threshold_the_run_ends_stable_and_straight)
{
    /* Omega = 500, F = 100: the arc decays at 446 (below the pulled
     * filament's threshold, Omega ~ 597) and the straight state is stable */
    fil_scene sc;
    seeded(&sc, 500, 100, 1, 0.02, 0.05);
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_msg(r.status == FIL_RUN_STABLE, "%s (%s)", fil_status_name(r.status), r.reason);
    ck_assert_msg(bend_amplitude(&r, r.n_snap - 1) < 1e-3, "bent by %g at the end",
                  bend_amplitude(&r, r.n_snap - 1));
    ck_assert(r.t < sc.t_end && r.t_rest < r.t);
    /* the probe that certified it is logged, and came back */
    ck_assert_uint_eq(r.n_probe_log, (size_t)r.n_probes);
    ck_assert_int_eq(r.probe_outcome[r.n_probe_log - 1], FIL_PROBE_STABLE);
    ck_assert(r.probe_distance[r.n_probe_log - 1] <= 0.1 * r.probe_amplitude[r.n_probe_log - 1]);
    fil_result_free(&r);
}
END_TEST

START_TEST(folded_accordion_is_certified_stable)
{
    /* Fig. 5a at M = 100: the accordion zips near t = 1.3e-4 (the independent
     * reference saw its energy level off there), rests, and comes back
     * from the probe's kick */
    fil_scene sc;
    seeded(&sc, 2500, 0, 1, 0.05, 1e-3);
    sc.initial.shape = FIL_SHAPE_SINE;
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_msg(r.status == FIL_RUN_STABLE, "%s (%s)", fil_status_name(r.status), r.reason);
    ck_assert_msg(r.t_rest > 1.1e-4 && r.t_rest < 6e-4, "rest at t = %g", r.t_rest);
    ck_assert(r.energy < -2700);
    int loops;
    ck_assert_str_eq(tu_final_class(&r, sc.epsilon, &loops), "accordion");
    fil_result_free(&r);
}
END_TEST

START_TEST(the_window_is_the_rest_tests_time_unit)
{
    /* Fig. 5a at M = 100 with the default window and with one ten times
     * shorter: the same accordion certified (the rest is the state's, not
     * the window's), and in contact the probe follows the kick for a window
     * at least, so the shorter window's certificate takes less time */
    fil_result r[2];
    const double window[2] = {FIL_REST_WINDOW, 0.1 * FIL_REST_WINDOW};
    int loops[2];
    for (int k = 0; k < 2; k++) {
        fil_scene sc;
        seeded(&sc, 2500, 0, 1, 0.05, 1e-3);
        sc.initial.shape = FIL_SHAPE_SINE;
        sc.equilibrium_window = window[k];
        fil_error err;
        ck_assert_int_eq(fil_run(&sc, &r[k], NULL, NULL, &err), 0);
        ck_assert_msg(r[k].status == FIL_RUN_STABLE, "window %g: %s (%s)", window[k],
                      fil_status_name(r[k].status), r[k].reason);
        ck_assert_str_eq(tu_final_class(&r[k], sc.epsilon, &loops[k]), "accordion");
        size_t last = r[k].n_probe_log - 1;
        ck_assert_int_eq(r[k].probe_outcome[last], FIL_PROBE_STABLE);
        ck_assert_msg(r[k].probe_duration[last] >= window[k] * (1 - 1e-9),
                      "window %g: the certifying probe lasted %g", window[k],
                      r[k].probe_duration[last]);
    }
    ck_assert_int_eq(loops[0], loops[1]);
    ck_assert_msg(fabs(r[1].energy - r[0].energy) < 1e-4 * fabs(r[0].energy),
                  "energies %.8g and %.8g", r[0].energy, r[1].energy);
    ck_assert_msg(r[1].probe_duration[r[1].n_probe_log - 1] < window[0],
                  "the short window's probe lasted %g",
                  r[1].probe_duration[r[1].n_probe_log - 1]);
    fil_result_free(&r[0]);
    fil_result_free(&r[1]);
}
END_TEST

START_TEST(a_racquet_is_a_saddle_left_by_the_probe)
{
    /* The hairpin at Omega = 2000, F = 100 zips into a racquet that rests
     * for about 1.4e-3 before it folds into an accordion of two loops (run on
     * without the stop). The probe at the racquet must see it leave in a
     * time of the order of its escape, not wait, and the run must end at the
     * accordion. */
    fil_scene sc;
    seeded(&sc, 2000, 100, 1, 0, 5e-3);
    fil_preset("standard", &sc, NULL); /* the IMEX step at M = 100 tears at t = 1.06e-3, with or without the stop */
    sc.contact_barrier = 0; /* the rule's racquet (the barrier's folds into three loops) */
    sc.initial.shape = FIL_SHAPE_HAIRPIN;
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_msg(r.status == FIL_RUN_STABLE, "%s (%s)", fil_status_name(r.status), r.reason);
    ck_assert_msg(r.n_escapes >= 1, "no escape");
    ck_assert_int_eq(r.probe_outcome[0], FIL_PROBE_ESCAPED);
    ck_assert_msg(r.probe_duration[0] < 5e-4, "the racquet held the probe for %g",
                  r.probe_duration[0]);
    int loops;
    ck_assert_str_eq(tu_final_class(&r, sc.epsilon, &loops), "accordion");
    ck_assert_int_eq(loops, 2);
    fil_result_free(&r);
}
END_TEST

START_TEST(rest_skips_to_the_next_force_phase)
{
    /* a filament at rest stays at rest until the end force changes: the run
     * goes straight to the change (logged) instead of integrating stillness */
    fil_scene sc;
    fil_scene_defaults(&sc);
    sc.omega = 0;
    sc.t_end = 0.6;
    sc.equilibrium_tol = FIL_REST_TOL;
    sc.initial.shape = FIL_SHAPE_STRAIGHT;
    sc.force.n = 2;
    sc.force.t_start[0] = 0.0;
    sc.force.force[0] = 0.0;
    sc.force.t_start[1] = 0.5;
    sc.force.force[1] = 100.0;
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_msg(r.status == FIL_RUN_STABLE, "%s (%s)", fil_status_name(r.status), r.reason);
    /* a probe before the change (3 / 506, the free arc's decay) and one
     * after it (3 / 2743 with the pull), each made again when its kick did
     * not come back within a tenth; the last one certified */
    ck_assert_msg(r.n_probes >= 2 && r.n_probes <= 4, "%ld probes", r.n_probes);
    ck_assert_int_eq(r.probe_outcome[r.n_probe_log - 1], FIL_PROBE_STABLE);
    /* windows and probes are judged at the trace points, every t_end/1000 */
    ck_assert_msg(r.t > 0.5 && r.t < 0.5 + 30 * sc.t_end / 1000, "stopped at t = %g", r.t);
    ck_assert_msg(r.steps < 1500000, "%ld steps", r.steps); /* against 3e7 without the skip */
    int logged = 0;
    for (size_t i = 0; i < r.n_events; i++) logged |= fabs(r.event_t[i] - 0.5) < 1e-12;
    ck_assert(logged);
    /* pulled straight, the tension is F everywhere, to the probe's residual:
     * the last state is the kicked one come back within d_kick/10 */
    const double *T = r.snap_tension + (r.M + 1) * (r.n_snap - 1);
    for (size_t i = 0; i <= r.M; i++)
        ck_assert_msg(fabs(T[i] - 100.0) < 0.1, "T(%zu) = %.9g", i, T[i]);
    fil_result_free(&r);
}
END_TEST

START_TEST(the_stop_keeps_every_snapshot)
{
    /* the rest stop's bookkeeping must not move the snapshot schedule: a
     * run that is never at rest keeps one snapshot per interval (a trace
     * point on a snapshot time once skipped it) */
    fil_scene sc;
    seeded(&sc, 2500, 0, 1, 0.05, 1e-4);
    sc.initial.shape = FIL_SHAPE_SINE;
    sc.output_every = 1e-5;
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_msg(r.status == FIL_RUN_EVOLVING, "%s (%s)", fil_status_name(r.status), r.reason);
    ck_assert_uint_eq(r.n_snap, 11);
    /* each at the first step past its time: steps near contact are short */
    for (size_t k = 0; k < r.n_snap; k++)
        ck_assert_msg(fabs(r.snap_t[k] - 1e-5 * (double)k) < 1e-7, "snapshot %zu at %g", k,
                      r.snap_t[k]);
    fil_result_free(&r);
}
END_TEST

Suite *rest_suite(void)
{
    Suite *s = suite_create("rest");
    TCase *tc = tcase_create("rest");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, shape_distance_is_blind_to_rigid_motion);
    tcase_add_test(tc, near_threshold_the_stop_waits_for_the_mode_to_grow);
    tcase_add_test(tc, below_threshold_the_run_ends_stable_and_straight);
    tcase_add_test(tc, folded_accordion_is_certified_stable);
    tcase_add_test(tc, the_window_is_the_rest_tests_time_unit);
    tcase_add_test(tc, a_racquet_is_a_saddle_left_by_the_probe);
    tcase_add_test(tc, rest_skips_to_the_next_force_phase);
    tcase_add_test(tc, the_stop_keeps_every_snapshot);
    suite_add_tcase(s, tc);
    return s;
}
