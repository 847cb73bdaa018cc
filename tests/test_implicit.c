/* The implicit integrator (solver/implicit.c; docs/model.md, "Implicit
 * steps"): exact equilibria stay exact, the same semi-discrete problem as the
 * IMEX step, Newton's convergence, and the scenes whose step the explicit
 * terms bounded (issue: steps limited by accuracy). */
#include "fil_internal.h"
#include "testutil.h"

#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* eq. T0 holds along a straight filament under pull (Omega and F both on):
 * the tension the Newton step solves for is the straight state's, station by
 * station. */
START_TEST(straight_filament_keeps_eq_T0)
{
    fil_result r;
    tu_run_scene("{\"omega\": 500, \"force\": 100, \"initial\": {\"shape\": \"straight\"},"
                 " \"resolution\": {\"tol\": 1e-6, \"M\": 100, \"integrator\": \"implicit\"},"
                 " \"t_end\": 1e-4}",
                 &r);
    ck_assert_int_eq(r.status, FIL_RUN_OK);
    const size_t n = r.M + 1;
    const double *T = r.snap_tension + n * (r.n_snap - 1);
    double worst = 0.0;
    for (size_t i = 0; i < n; i++) {
        double T0 = fil_straight_tension((double)i / (double)r.M, 500, 100, 0.01);
        worst = fmax(worst, fabs(T[i] - T0) / (100 + 500));
    }
    ck_assert_msg(worst < 1e-8, "tension off eq. T0 by %g of F + Omega", worst);
    ck_assert_msg(r.max_stretch < 1e-12, "stretch %g", r.max_stretch);
    fil_result_free(&r);
}
END_TEST

/* A free beam relaxes to straight with steps that grow with the relaxation:
 * issue "steps limited by accuracy" measured 1e7 steps (175 s) to t = 0.5
 * with the IMEX step. The bending energy falls, to rounding. */
START_TEST(free_relaxation_takes_few_steps)
{
    fil_result r;
    tu_run_scene("{\"omega\": 0, \"initial\": {\"shape\": \"sine\", \"mode\": 2, \"amplitude\": 0.2},"
                 " \"resolution\": {\"tol\": 1e-6, \"M\": 100, \"integrator\": \"implicit\"},"
                 " \"t_end\": 0.5}",
                 &r);
    ck_assert_int_eq(r.status, FIL_RUN_OK);
    ck_assert_msg(r.steps < 5000, "%ld steps", r.steps);
    /* the bending energy: the total holds T (|x_s|^2 - 1) too, and the
     * seed's discrete |x_s|^2 differs from 1 by 1e-2 (implicit.c) */
    ck_assert_msg(r.energy_bending < 1e-9 && r.trace_bending[0] > 1.0, "bending energy %g from %g",
                  r.energy_bending, r.trace_bending[0]);
    for (size_t k = 1; k < r.n_trace; k++)
        ck_assert_msg(r.trace_bending[k] <= r.trace_bending[k - 1] + 1e-12,
                      "bending energy rose at t = %g", r.trace_t[k]);
    /* Newton with a Jacobian that is right converges in one or two
     * iterations a step; a wrong one contracts slowly */
    ck_assert_msg(r.newton_iterations < 3 * r.steps, "%ld iterations for %ld steps",
                  r.newton_iterations, r.steps);
    fil_result_free(&r);
}
END_TEST

/* The two strong pulls of the issue: the IMEX step tore them at steps 3 and
 * 1. The second needs the end layer of width F^-1/2 = 0.01 resolved: at
 * M = 100 it is one cell and the ends stretch by 20% (docs/model.md). */
START_TEST(strong_pulls_hold)
{
    static const char *const scenes[] = {
        "{\"omega\": 2000, \"force\": 1e4, \"initial\": {\"shape\": \"sine\", \"mode\": 2,"
        " \"amplitude\": 0.05}, \"resolution\": {\"tol\": 1e-6, \"M\": 100, \"integrator\":"
        " \"implicit\"}, \"t_end\": 1e-4}",
        "{\"omega\": 0, \"force\": 1e4, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
        " \"amplitude\": 0.3}, \"resolution\": {\"tol\": 1e-6, \"M\": 200, \"integrator\":"
        " \"implicit\"}, \"t_end\": 1e-4}",
    };
    for (size_t k = 0; k < sizeof scenes / sizeof scenes[0]; k++) {
        fil_result r;
        tu_run_scene(scenes[k], &r);
        ck_assert_msg(r.status == FIL_RUN_OK, "pull %zu: %s (%s)", k, fil_status_name(r.status),
                      r.reason);
        ck_assert_msg(r.max_stretch < 0.05, "pull %zu: stretch %g", k, r.max_stretch);
        ck_assert_msg(r.energy < r.energy_initial, "pull %zu: energy %g from %g", k, r.energy,
                      r.energy_initial);
        fil_result_free(&r);
    }
}
END_TEST

/* The implicit and the IMEX step integrate the same equations on the same
 * grid: on Fig. 5a's seed up to t = 5e-5 (growth, before contact) the
 * implicit step at tol 1e-9 and the IMEX step at dt = 1e-9, both at
 * M = 200, agree to the effect of their penalties, which differ in strength
 * and target (implicit.c). Measured: 0.14% of the deflection and 0.3% of
 * the energy's change apart, against 0.66% between the IMEX step at M = 100
 * and 200, the spatial error; the growth e^(sigma t) ~ e^3 by then
 * amplifies any change of the tension. A wrong sign or term anywhere
 * would be an O(1) difference. */
START_TEST(agrees_with_imex_before_contact)
{
    fil_result a, b;
    tu_run_scene("{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
                 " \"amplitude\": 0.05}, \"resolution\": {\"tol\": 1e-9, \"M\": 200,"
                 " \"integrator\": \"implicit\"}, \"t_end\": 5e-5}",
                 &a);
    tu_run_scene("{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
                 " \"amplitude\": 0.05}, \"resolution\": {\"M\": 200, \"dt\": 1e-9},"
                 " \"t_end\": 5e-5}",
                 &b);
    ck_assert_int_eq(a.status, FIL_RUN_OK);
    ck_assert_int_eq(b.status, FIL_RUN_OK);
    ck_assert_int_eq(a.M, b.M);
    const size_t n = a.M + 1;
    const double *pa = a.snap_xy + 2 * n * (a.n_snap - 1), *pb = b.snap_xy + 2 * n * (b.n_snap - 1);
    double d2 = 0.0, y2 = 0.0;
    for (size_t i = 0; i < n; i++) {
        d2 += pow(pa[2 * i] - pb[2 * i], 2) + pow(pa[2 * i + 1] - pb[2 * i + 1], 2);
        y2 += pow(pb[2 * i + 1] - pb[1], 2);
    }
    double rel = sqrt(d2 / y2);
    ck_assert_msg(rel < 5e-3, "shapes differ by %g of the deflection", rel);
    ck_assert_msg(fabs(a.energy - b.energy) < 1e-2 * fabs(b.energy - b.energy_initial),
                  "energies %.10g and %.10g", a.energy, b.energy);
    fil_result_free(&a);
    fil_result_free(&b);
}
END_TEST

/* Ends in contact like every other station (issue "steps limited by
 * accuracy"): two scenes of the default grid at the standard preset with
 * the certified stop. While the ends took no contact force, the sine seed
 * of mode 7 at Omega = 2000 had its free tip rotate into the strand it lies
 * along, and the step collapsed at t = 4.4e-4; the hairpin at Omega = 100
 * had its two tips meet at 1.49 epsilon, in 29 of 43 snapshots closer than
 * 1.5 epsilon. Both must reach a rest or t_end (the hairpin below
 * Omega_c still slides at t = 5e-3: its energy falls by 1e-3 in 1e-3),
 * with no pair (ends included) closer than 1.5 epsilon, the
 * regularisation's 2 epsilon less a quarter: measured 1.75 and 1.98
 * epsilon with the ends' contact (implicit.c). */
START_TEST(ends_keep_out_of_strands)
{
    static const char *const scenes[] = {
        "{\"omega\": 2000, \"initial\": {\"shape\": \"sine\", \"mode\": 7, \"amplitude\": 0.02},"
        " \"resolution\": \"standard\", \"equilibrium\": {}, \"t_end\": 5e-3,"
        " \"output\": {\"every\": 5e-5}}",
        "{\"omega\": 100, \"initial\": {\"shape\": \"hairpin\"}, \"resolution\": \"standard\","
        " \"equilibrium\": {}, \"t_end\": 5e-3, \"output\": {\"every\": 5e-5}}",
    };
    for (size_t k = 0; k < sizeof scenes / sizeof scenes[0]; k++) {
        fil_result r;
        tu_run_scene(scenes[k], &r);
        ck_assert_msg(r.status == FIL_RUN_STABLE || r.status == FIL_RUN_EVOLVING,
                      "scene %zu: %s (%s)", k, fil_status_name(r.status), r.reason);
        double closest = tu_closest_far_pair(&r, 5 * 0.01);
        ck_assert_msg(closest >= 0.015, "scene %zu: a pair came within %g epsilon", k,
                      closest / 0.01);
        ck_assert_msg(closest < 0.03, "scene %zu: no contact (%g epsilon)", k, closest / 0.01);
        fil_result_free(&r);
    }
}
END_TEST

/* Four straight legs of an accordion (eps = 0.01) joined by half-circles:
 * A at y = 0, B at y_B, C at 3.6 epsilon, D 2 epsilon above C; A and C are
 * 3.6 epsilon apart, so B is squeezed (within 2 epsilon of both when near
 * the middle), and the pull of C and D above it presses it towards C. The
 * CSV is written finely (the loader resamples by arc length). Returns the
 * leg length. */
static double squeeze_csv(const char *path, double yB)
{
    const double eps = 0.01, PI = 3.14159265358979323846;
    const double y[4] = {0.0, yB, 3.6 * eps, 5.6 * eps};
    double turns = 0.0;
    for (int k = 0; k < 3; k++) turns += PI * (y[k + 1] - y[k]) / 2.0;
    const double L = (1.0 - turns) / 4.0;
    FILE *f = fopen(path, "w");
    ck_assert(f);
    const int per_leg = 2000, per_turn = 200;
    for (int k = 0; k < 4; k++) {
        for (int q = 0; q < per_leg; q++) {
            double u = (double)q / per_leg * L;
            fprintf(f, "%.17g,%.17g\n", k % 2 ? L - u : u, y[k]);
        }
        double cx = k % 2 ? 0.0 : L, r = k < 3 ? (y[k + 1] - y[k]) / 2.0 : 0.0;
        if (k == 3) {
            fprintf(f, "%.17g,%.17g\n", cx, y[k]);
            break;
        }
        for (int q = 0; q < per_turn; q++) {
            double a = PI * (double)q / per_turn;
            fprintf(f, "%.17g,%.17g\n", cx + (k % 2 ? -1.0 : 1.0) * r * sin(a),
                    y[k] + r * (1.0 - cos(a)));
        }
    }
    fclose(f);
    return L;
}

/* The normal displacement, over a few steps, of B's station at the middle
 * of its leg, for B at y_B. */
static double squeeze_response(const char *dir, double yB, const char *partners)
{
    char csv[4200], scene[8600];
    snprintf(csv, sizeof csv, "%s/squeeze.csv", dir);
    double L = squeeze_csv(csv, yB);
    snprintf(scene, sizeof scene,
             "{\"omega\": 2500, \"initial\": {\"shape\": \"file\", \"path\": \"%s\"},"
             " \"resolution\": {\"tol\": 1e-5, \"M\": 400, \"dt\": 1e-9, \"integrator\": \"implicit\"},"
             " \"refine\": 0, \"contact_force\": \"rule\", \"contact_partners\": \"%s\","
             " \"t_end\": 1e-9}",
             csv, partners);
    fil_result r;
    tu_run_scene(scene, &r);
    ck_assert_msg(r.status == FIL_RUN_OK, "%s at y_B = %g: %s (%s)", partners, yB,
                  fil_status_name(r.status), r.reason);
    const size_t n = r.M + 1;
    const double *x0 = r.snap_xy, *x1 = r.snap_xy + 2 * n * (r.n_snap - 1);
    size_t mid = 0;
    double best = INFINITY;
    for (size_t i = 0; i < n; i++) {
        double d = hypot(x0[2 * i] - L / 2, x0[2 * i + 1] - yB);
        if (d < best) best = d, mid = i;
    }
    ck_assert(best < 0.01 * 0.5);
    double dy = x1[2 * mid + 1] - x0[2 * mid + 1];
    fil_result_free(&r);
    return dy;
}

/* A strand between two others closer than 4 epsilon ("contact_partners":
 * "both_sides", docs/model.md): B placed 0.005 epsilon below and above the
 * middle of A and C, and moved for 1e-9 (less than that, 2e-5). With the
 * nearest partner alone the rule switches with the partner: on C's side it
 * throws B back towards A, on A's side the press towards C passes, and B
 * moves the other way, a jump in the response (the chatter that held the
 * steps of the Omega = 1e5 accordions). With both sides B is thrown back
 * from C on either side, and the response changes only as the rule's factor
 * (q_C - 1) does across 0.01 epsilon, by about 7% (q = (2 epsilon/d)^12 at
 * d = 1.8 epsilon). */
START_TEST(a_strand_between_two_others_is_held_continuously)
{
    char *dir = tu_tmpdir();
    const double eps = 0.01, mid = 1.8 * eps, d = 0.005 * eps;
    double near_lo = squeeze_response(dir, mid - d, "nearest");
    double near_hi = squeeze_response(dir, mid + d, "nearest");
    double both_lo = squeeze_response(dir, mid - d, "both_sides");
    double both_hi = squeeze_response(dir, mid + d, "both_sides");
    ck_assert_msg(near_lo > 0.0 && near_hi < 0.0, "nearest: %g below the middle, %g above",
                  near_lo, near_hi);
    ck_assert_msg(both_lo < 0.0 && both_hi < 0.0, "both sides: %g below the middle, %g above",
                  both_lo, both_hi);
    ck_assert_msg(fabs(both_hi - both_lo) < 0.15 * fabs(both_hi),
                  "both sides: %g below the middle, %g above", both_lo, both_hi);
    free(dir);
}
END_TEST

/* A bend sharper than the filament's radius keeps its length (implicit.c,
 * BETA_BEND): a curvature peak k(s) = (2/epsilon) exp(-(s - 1/2)^2 /
 * (2 w^2)), w = epsilon/2, at Omega = 2.5e4, epsilon = 4e-3 (Omega
 * epsilon^2 as the long filaments' 1e5 at 2e-3), M = 2000 (h = epsilon/8),
 * relaxing for 3.2e-10. The chords of an inextensible filament stay h. With
 * the flat penalty (6.25e10 here) the peak's chords lengthened by 1.8% in
 * the first 1.6e-11, where the bending source of its tension row is 1e12
 * and the row's error a fraction (k h)^2 = 0.06 of it; with the penalty
 * scaled with that source they stay within 8e-4 of h (the resampling of the
 * seed onto the grid leaves 2.5e-3 at t = 0, which the test skips). The
 * rule: a bend of radius epsilon/2 is inside the barrier's hard core. */
START_TEST(a_sharp_bend_keeps_its_length)
{
    char *dir = tu_tmpdir(), csv[4200], scene[8600];
    snprintf(csv, sizeof csv, "%s/bend.csv", dir);
    const double eps = 4e-3, w = eps / 2.0;
    const int N = 20000;
    FILE *f = fopen(csv, "w");
    ck_assert(f);
    double x = 0.0, y = 0.0, theta = 0.0;
    fprintf(f, "%.17g,%.17g\n", x, y);
    for (int q = 0; q < N; q++) {
        /* each chord 1/N long, at the angle of its middle (the curvature
         * integrated by the midpoint rule) */
        double s = (q + 0.5) / N, u = (s - 0.5) / w, k = (2.0 / eps) * exp(-0.5 * u * u);
        double mid = theta + 0.5 / N * k;
        theta = mid + 0.5 / N * k;
        x += cos(mid) / N;
        y += sin(mid) / N;
        fprintf(f, "%.17g,%.17g\n", x, y);
    }
    fclose(f);
    snprintf(scene, sizeof scene,
             "{\"omega\": 2.5e4, \"delta\": 4e-3, \"initial\": {\"shape\": \"file\", \"path\": \"%s\"},"
             " \"resolution\": {\"tol\": 1e-5, \"M\": 2000, \"integrator\": \"implicit\"},"
             " \"contact_force\": \"rule\", \"t_end\": 3.2e-10, \"output\": {\"every\": 1.6e-11}}",
             csv);
    fil_result r;
    tu_run_scene(scene, &r);
    ck_assert_msg(r.status == FIL_RUN_OK, "%s (%s)", fil_status_name(r.status), r.reason);
    const size_t n = r.M + 1;
    double worst = 0.0, at = 0.0;
    for (size_t k = 1; k < r.n_snap; k++) {
        const double *p = r.snap_xy + 2 * n * k;
        for (size_t i = 0; i + 1 < n; i++) {
            double c = hypot(p[2 * i + 2] - p[2 * i], p[2 * i + 3] - p[2 * i + 1]) * (double)r.M;
            if (fabs(c - 1.0) > worst) worst = fabs(c - 1.0), at = r.snap_t[k];
        }
    }
    ck_assert_msg(worst < 3e-3, "a chord off h by %g at t = %g", worst, at);
    fil_result_free(&r);
    free(dir);
}
END_TEST

/* The energy law with the barrier, free and pulled (docs/model.md, "The
 * energy law"): a hairpin at F = 0 zips, and one under F = 300 is pulled
 * open; the traced energy, with the end forces' work -F0.x(0) - F1.x(1) in
 * it, never rises by more than FIL_ENERGY_RISE_TOL |E| between two trace
 * points, and nothing crosses the hard core. The pulled one takes the
 * kernel over [0, 1]: the tangent continuation beyond the ends is in the
 * force but not in the energy, and there its pulled state crept up by 0.6
 * over 2e-3 (at most 1.4e-5 |E| an interval; the rule's 1.8), 0.3 with the
 * kernel over [0, 1] (at most 6.4e-6 |E|). */
START_TEST(the_barrier_obeys_the_energy_law)
{
    static const char *const scenes[] = {
        "{\"omega\": 2000, \"force\": 0, \"initial\": {\"shape\": \"hairpin\"},"
        " \"resolution\": \"draft\", \"contact_force\": \"barrier\", \"t_end\": 2e-3,"
        " \"output\": {\"every\": 1e-4}}",
        "{\"omega\": 1500, \"force\": 300, \"initial\": {\"shape\": \"hairpin\"},"
        " \"kernel_domain\": \"unit\","
        " \"resolution\": \"draft\", \"contact_force\": \"barrier\", \"t_end\": 2e-3,"
        " \"output\": {\"every\": 1e-4}}",
    };
    for (size_t q = 0; q < sizeof scenes / sizeof *scenes; q++) {
        fil_result r;
        tu_run_scene(scenes[q], &r);
        ck_assert_msg(r.status == FIL_RUN_OK, "scene %zu: %s (%s)", q, fil_status_name(r.status),
                      r.reason);
        ck_assert_msg(r.energy < r.energy_initial, "scene %zu: %g from %g", q, r.energy,
                      r.energy_initial);
        ck_assert_msg(r.energy_checked >= 999 && r.energy_rises == 0,
                      "scene %zu: the energy rose in %ld of %ld intervals, at most by %g", q,
                      r.energy_rises, r.energy_checked, r.energy_rise_max);
        double closest = tu_closest_far_pair(&r, 4 * 0.01);
        ck_assert_msg(closest > 2.0 * 0.01, "scene %zu: two strands %.6g epsilon apart", q,
                      closest / 0.01);
        fil_result_free(&r);
    }
}
END_TEST

/* The Jacobian's pattern holds every dependence of the residual: in Fig.
 * 5a's folding at the first zipped necks (t = 1.3e-4, draft, refined to
 * M = 400 in contact), under each contact model, no unknown outside a row's
 * pattern changes that row by more than 1e-6 of the row's largest entry
 * inside it, measured by dense forward differences of every unknown
 * (fil_implicit_pattern_leak). A dependence the pattern missed would be
 * added to another column's entry by the grouped differences. */
START_TEST(the_pattern_holds_every_dependence)
{
    static const char *const models[] = {"rule", "barrier"};
    for (int m = 0; m < 2; m++) {
        char text[512];
        snprintf(text, sizeof text,
                 "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
                 " \"resolution\": \"draft\", \"contact_force\": \"%s\", \"t_end\": 1.3e-4,"
                 " \"output\": {\"every\": 1.3e-4}}",
                 models[m]);
        fil_result r;
        tu_run_scene(text, &r);
        ck_assert_msg(r.status == FIL_RUN_OK && r.M == 400, "%s: %s at M = %zu", models[m],
                      fil_status_name(r.status), r.M);
        snprintf(text, sizeof text,
                 "{\"omega\": 2500, \"initial\": {\"shape\": \"straight\"}, \"contact_force\": \"%s\","
                 " \"resolution\": {\"tol\": 1e-5, \"M\": 400, \"integrator\": \"implicit\"},"
                 " \"refine\": 0, \"t_end\": 1e-3}",
                 models[m]);
        json_error_t jerr;
        json_t *json = json_loads(text, 0, &jerr);
        fil_scene sc;
        fil_error err = {0};
        ck_assert_msg(json && fil_scene_from_json(json, &sc, &err) == FIL_OK, "%s", err.msg);
        json_decref(json);
        const size_t n = r.M + 1;
        double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
        const double *last = r.snap_xy + 2 * n * (r.n_snap - 1);
        for (size_t i = 0; i < n; i++) {
            x[i] = last[2 * i];
            y[i] = last[2 * i + 1];
        }
        fil_sim sim;
        ck_assert_msg(fil_sim_init(&sim, &sc, x, y, r.M, &err) == FIL_OK, "%s", err.msg);
        int pairs = 0;
        for (size_t i = 0; i < n; i++) pairs += sim.partner[i] >= 0;
        ck_assert_msg(pairs > 20, "%s: only %d stations have a partner", models[m], pairs);
        size_t row = 0, col = 0;
        double leak = fil_implicit_pattern_leak(&sim, 1e-7, 1e-5, &row, &col);
        ck_assert_msg(leak < 1e-6, "%s: row %zu (station %zu) depends on unknown %zu (station %zu) "
                      "outside the pattern, %g of its entries", models[m], row, row / 3, col,
                      col / 3, leak);
        fil_sim_free(&sim);
        free(x);
        free(y);
        fil_result_free(&r);
    }
}
END_TEST

/* An accordion of LEGS straight legs 2.3 epsilon apart under the barrier
 * (which pairs both sides): every inner leg lies between two others, and a
 * column's rows reach two legs each way through their partners. The
 * Jacobian's columns fall into a few dozen colours (a residual per colour
 * and unknown; 46 here, the most of any state measured: past 64 each
 * station took a colour of its own before, O(n^2) differences, and now
 * the rows' colour sets grow a word), and the pattern holds every
 * dependence. */
START_TEST(many_strands_take_few_colours)
{
    enum { M = 800, LEGS = 6 };
    const double eps = 0.01, gap = 2.3 * eps, R = 0.5 * gap, h = 1.0 / M;
    const double leg = (1.0 - (LEGS - 1) * M_PI * R) / LEGS;
    double x[M + 1], y[M + 1];
    for (size_t i = 0; i <= M; i++) { /* leg, fold, leg back, ... */
        double s = i * h;
        int q = (int)floor(s / (leg + M_PI * R));
        double u = s - q * (leg + M_PI * R), dir = q % 2 ? -1.0 : 1.0, x0 = q % 2 ? leg : 0.0;
        if (q >= LEGS) q = LEGS - 1, u = leg;
        if (u <= leg) {
            x[i] = x0 + dir * u, y[i] = q * gap;
        } else { /* the fold to the next leg, about its centre */
            double a = (u - leg) / R;
            x[i] = x0 + dir * (leg + R * sin(a)), y[i] = q * gap + R - R * cos(a);
        }
    }
    json_error_t jerr;
    json_t *json = json_loads("{\"omega\": 2500, \"initial\": {\"shape\": \"straight\"},"
                              " \"contact_force\": \"barrier\", \"refine\": 0, \"t_end\": 1e-3,"
                              " \"resolution\": {\"tol\": 1e-5, \"M\": 800, \"integrator\": \"implicit\"}}",
                              0, &jerr);
    fil_scene sc;
    fil_error err = {0};
    ck_assert_msg(json && fil_scene_from_json(json, &sc, &err) == FIL_OK, "%s", err.msg);
    json_decref(json);
    fil_sim sim;
    ck_assert_msg(fil_sim_init(&sim, &sc, x, y, M, &err) == FIL_OK, "%s", err.msg);
    int both = 0;
    for (size_t i = 0; i <= M; i++) both += sim.partner[i] >= 0 && sim.partner_other[i] >= 0;
    ck_assert_msg(both > M / 2, "only %d stations between two strands", both);
    size_t row = 0, col = 0;
    double leak = fil_implicit_pattern_leak(&sim, 1e-7, 1e-5, &row, &col);
    ck_assert_msg(leak < 1e-6, "row %zu depends on unknown %zu outside the pattern (%g)", row, col,
                  leak);
    int colours = fil_implicit_colours(&sim);
    ck_assert_msg(colours >= 5 && colours < 100, "%d colours", colours);
    fil_sim_free(&sim);
}
END_TEST

/* The barrier ("contact_force": "barrier", docs/model.md, "A contact force
 * with an energy") through a whole fold: Fig. 5a's scene at draft folds,
 * zips and is certified stable, an accordion; no two stations more than
 * 4 epsilon apart along the arc ever come inside the hard core of
 * 2 epsilon (a station and a segment cannot, by the step bound, and two
 * stations are no closer than a station and the segments at the other).
 * Its traced energy, the barrier's included, obeys the energy law as far as
 * the paper's cut-off lets it (docs/model.md, "The energy law": K + c x_s is
 * the primed integral only to O(delta log delta), the ends' share no
 * gradient of eq. Energy): with epsilon = 0.01 held, the largest rise falls
 * by about 4 as delta halves (0.070 at 0.01, 0.017 at 0.005, 0.004 at
 * 0.0025, measured), and at delta = 0.005 none passes FIL_ENERGY_RISE_TOL
 * |E|; neither the step nor the grid moves it. */
START_TEST(a_barrier_holds_the_folded_accordion)
{
    double rise[2];
    for (int q = 0; q < 2; q++) {
        char text[512];
        snprintf(text, sizeof text,
                 "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
                 " \"resolution\": \"draft\", \"contact_force\": \"barrier\","
                 " \"delta\": %g, \"epsilon\": 0.01, \"t_end\": 5e-3, \"equilibrium\": {},"
                 " \"output\": {\"every\": 5e-5}}",
                 q ? 0.005 : 0.01);
        fil_result r;
        tu_run_scene(text, &r);
        ck_assert_msg(r.status == FIL_RUN_STABLE, "delta %d: %s (%s)", q, fil_status_name(r.status),
                      r.reason);
        int loops;
        ck_assert_str_eq(tu_final_class(&r, 0.01, &loops), "accordion");
        /* docs/validation.md section 10: Fig. 5a closes 5 loops at this
         * width and 4 in the barrier's hard-core limit, the rule 6 or 7 */
        ck_assert_msg(loops == 4 || loops == 5, "delta %d: %d loops", q, loops);
        double closest = tu_closest_far_pair(&r, 4 * 0.01);
        ck_assert_msg(closest > 2.0 * 0.01, "two strands %.6g epsilon apart", closest / 0.01);
        ck_assert(r.energy_checked > 40);
        rise[q] = r.energy_rise_max;
        if (q) ck_assert_msg(r.energy_rises == 0, "delta 0.005: %ld rises of %ld, at most %g",
                             r.energy_rises, r.energy_checked, r.energy_rise_max);
        fil_result_free(&r);
    }
    ck_assert_msg(rise[1] < 0.5 * rise[0], "the largest rise %g at delta 0.005 against %g at 0.01",
                  rise[1], rise[0]);
}
END_TEST

Suite *implicit_suite(void)
{
    Suite *s = suite_create("implicit");
    TCase *tc = tcase_create("implicit");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, straight_filament_keeps_eq_T0);
    tcase_add_test(tc, free_relaxation_takes_few_steps);
    tcase_add_test(tc, strong_pulls_hold);
    tcase_add_test(tc, agrees_with_imex_before_contact);
    tcase_add_test(tc, ends_keep_out_of_strands);
    tcase_add_test(tc, a_strand_between_two_others_is_held_continuously);
    tcase_add_test(tc, a_sharp_bend_keeps_its_length);
    tcase_add_test(tc, a_barrier_holds_the_folded_accordion);
    tcase_add_test(tc, the_barrier_obeys_the_energy_law);
    tcase_add_test(tc, many_strands_take_few_colours);
    tcase_add_test(tc, the_pattern_holds_every_dependence);
    suite_add_tcase(s, tc);
    return s;
}
