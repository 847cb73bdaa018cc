/* The implicit time step (resolution.integrator = "implicit"; docs/model.md,
 * "Implicit steps"): bending, tension and the near-contact rule at the new
 * time level, solved together by Newton's method; only the capillary kernel
 * Omega K (and the probe's kick) is explicit and extrapolated. The unknowns
 * are the positions and S = T + Omega C at every station, interleaved
 * z = (x_0, y_0, S_0, x_1, ...), and the equations are those of the IMEX
 * step with everything but K taken at t_{n+1}:
 *   rows 3i, 3i+1, 2 <= i <= M-2:  a0 x_i - b_i = -x_ssss + G_i + Delta_i,
 *       G = S_s x_s + (S - Omega C) x_ss + Omega K* (the non-bending force),
 *       Delta_i = -q_i max((G_i + P_i).nu_i, 0) nu_i (appendix A's rule,
 *       on every force but bending, the strand's share P of the ends'
 *       push included; q and nu from the positions at t_{n+1} and the
 *       partner found at t_n; for q > 1 the reversal's part, (q - 1)
 *       times the closing force, is taken with the predictor's tension:
 *       contact_rule; with "contact_partners": "both_sides" the same
 *       towards the nearest station on the other side, added; with
 *       "contact_force": "barrier" Delta = 0, and P holds the barrier's
 *       force -grad E as well, barrier_force and barrier.c);
 *   rows of stations 0, 1, M-1, M: eqs. bcs0-bcs1 (as in imex.c);
 *   rows 3i+2: eq. filten in S with x_s.Delta_s of the rule's removal (sim.c), its
 *       tension terms by the product rule (tension_rows), and
 *       S(0), S(1) from T(0) = -F0.x_s(0), T(1) = F1.x_s(1).
 * The tension is then the multiplier that keeps the new state inextensible
 * (to the penalty), and neither the tension time 1/|T|^2 nor the contact
 * rate bounds the step: the error control does (run.c).
 *
 * The Jacobian is banded (two stations each side, six at the ends) plus the
 * pairs in contact, which couple stations far apart in s and the two
 * components. It is formed by finite differences with the columns grouped so
 * that no two in a group touch the same row (Curtis, Powell and Reid), about
 * 30 residuals per Jacobian, and factorised by KLU (SuiteSparse), whose
 * symbolic analysis is kept while the pairs do not change. Jacobian and
 * pattern are kept across steps while Newton contracts. */
#include "fil_internal.h"

#include <klu.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Newton: converged when the error left in the positions (the update, and
 * beyond the first iteration the update times rate/(1 - rate)) is below
 * NEWTON_TOL times the step's error tolerance (RMS over stations); at most
 * NEWTON_MAX iterations on one Jacobian and NEWTON_REFORM Jacobians formed
 * in the step, else the step is refused and the run loop shortens it.
 * Looser tests were measured and not kept. Fig. 5a at standard
 * to t = 2e-3: 26335 iterations and 6.6 s at 1e-3, 19396 and 6.0 s at 1e-2,
 * 17731 and 5.7 s at 3e-2, 17312 and 5.5 s at 1e-1, the energy within 4e-3
 * of -2729.800 at all four. But the test leaves the tension to follow the
 * positions: at 1e-1 the first three steps of configs/long/hairpin-3e4.json
 * stretched by 1.6e-3 against 7e-5. At 3e-2 the default grid's hairpin at
 * Omega = 3000, F = 100 (an end inside a bend, docs/model.md) diverged at
 * t = 2.04e-3. At 1e-2 the default sweep took 2m01s against 1m46s (its
 * time is its longest runs'). */
#define NEWTON_TOL 1e-3
#define NEWTON_MAX 12
/* Rows of station i depend on stations i-2..i+2 in the interior and on
 * stations 0..5 (M-5..M) near the ends, where the stencils of x_sss and
 * x_ssss are one-sided windows of 5 and 6 points. */
#define BAND 2
#define END_WINDOW 6
/* The pattern holds, for a station with a partner, the PARTNER_WINDOW
 * stations each side of the partner, so that it stays exact while the
 * partner slides by PARTNER_WINDOW - CLOSEST_REACH along the other strand
 * (the closest point reads CLOSEST_REACH stations each side of it). It is brought up to
 * date only when a Jacobian is formed: between two, a partner that slid
 * further, or a new pair, leaves entries missing from the kept Jacobian, and
 * Newton, which contracts more slowly then, forms a new one. Rebuilding it
 * (and forming a Jacobian) in every step whose partners had moved did so at
 * two thirds of the steps of Fig. 5a's folding: 24.3 s to t = 4e-4 against
 * 5.9 s, energy equal to 1e-6. With the stale pattern allowed, the window is
 * narrow: at 2 (one partner per station) Fig. 5a to t = 2e-3 took 10.3 s,
 * at 3 (and up to three partners per station, which the per-step rebuild
 * needed) 40.5 s, the same 4e3 steps; at 1 the closest point left the
 * window at the first slide and the step collapsed at t = 1.9e-4. The
 * partner on the other side ("contact_partners": "both_sides", other_of)
 * is not in the rule's pattern (the barrier's holds it, docs/model.md):
 * with its window too, Fig. 5a's LU factors held
 * 2.5 times the entries (224 000 against 88 000 on average) and the run to
 * t = 2e-3 took 7.9 s against 3.4 s, for the same energy to 1e-7 and 289
 * Jacobians against 292. The barrier's pieces reach further (barrier.c, 8
 * stations each side of the partner at h = epsilon/4 and the default
 * width), but where the nearest point of a segment is a vertex its term
 * cancels that vertex's, so its rows hardly depend on the piece's far
 * stations: on Fig. 5a at standard with the certified stop, windows of 2,
 * 4 and 8 took 3.7 s, 5.2 s and 14.2 s, with 5, 5 and 6 Newton failures. */
#define PARTNER_WINDOW 2
#define CLOSEST_REACH 1
/* With the barrier the pattern holds BARRIER_WINDOW stations each side of
 * each partner (and one more for the neighbours' tension rows), narrower
 * than the rule's: a pattern that misses a partner that slid is made up for
 * by newton_krylov, which sees every coupling, and the narrower factors
 * cost less (docs/model.md, "Implicit steps": 0.88 of the time at 2 on the
 * three scenes measured there). */
#define BARRIER_WINDOW 1
/* Modified Newton: the factorised Jacobian is kept across iterations and
 * steps while a0 = (1+2w)/((1+w) dt) stays within A0_DRIFT of the one it
 * was formed with, for at most REUSE_STEPS steps, and while Newton either
 * contracts by NEWTON_RATE per iteration or, contracting more slowly, is
 * predicted to converge within NEWTON_MAX iterations at the rate it shows
 * (Hairer and Wanner's test for their Radau IIA code). A new Jacobian costs
 * 30 to 50 iterations (its residuals and KLU's factorisation), and in
 * contact a kept one is mostly slow for a stale pattern, not a wrong one:
 * at M = 4000 in configs/long/straight-1e5.json's accordion 607 of 609
 * Jacobians were formed for a contraction slower than 0.3 (0.49 on
 * average), each on a pattern rebuilt because partners had moved (by two
 * stations, or to the strand on the other side). Reforming at any rate
 * above 0.3 instead: that run from its state at t = 1.6e-6 reached
 * 5.17e-8 later in 80 s against 8.66e-8, the default sweep's runs took
 * 1.19 times the CPU time (180.6 s against 151.3 s; the same classes and
 * energies within 1.1e-4, but its sine 1 at Omega = 2000, certified with
 * the rate test, was still moving at t_end with the prediction, its
 * energy within 1.2e-6), Fig. 5a at standard to t = 2e-3 6.9 s against
 * 6.2 s (413 Jacobians against 352, energy -2729.79987 against
 * -2729.80069); the stress grid (docs/validation.md section 8) stable
 * 24, evolving 3, diverged 1, time_limit 8 against 25, 3, 2, 6. At
 * NEWTON_MAX = 20 the same run got to 1.09e-7, but the default grid's
 * hairpin at Omega = 3000, F = 100 crawled on slow chords to its step
 * floor at t = 2.08e-3. The budget of NEWTON_MAX is a Jacobian's: with
 * one budget for the whole step a chord found slow near its end was
 * re-formed with no iterations left, and the stress grid's sine 5 at
 * Omega = 2.5e4 refused 596 steps for Newton (11 before the prediction)
 * and ran into its wall limit of 300 s at t = 3.7e-3; with a budget for
 * each Jacobian it refuses 7 and is certified at 1.87e-3, as before
 * (1.97e-3), Fig. 5a and the Omega = 1e5 accordion as with one budget. */
#define NEWTON_RATE 0.3
#define NEWTON_DIVERGE 0.9
#define NEWTON_REFORM 4
#define X_STEP 1e-5
#define ROOT_EPS 1.4901161193847656e-08 /* sqrt(DBL_EPSILON), the step in S */
/* Each tension row's penalty is at least BETA_BEND times its bending source
 * |4 x_ss.x_ssss + 3|x_sss|^2| at the predictor (held through the step, so
 * that Newton's rows stay fixed functions). The row's discretisation error
 * is a fraction (k h)^2 of its largest terms, and at a sharp bend the
 * largest are the bending source and the tension that balances it: the
 * stretch the row leaves is that error over beta, so a penalty scaled with
 * the source bounds it by (k h)^2/BETA_BEND whatever the bend. Measured
 * (docs/model.md, "Implicit steps"): a curvature peak of k epsilon = 2 at
 * Omega = 2.5e4, epsilon = 4e-3, M = 2000 lengthened its chords by 1.8%
 * within 1.6e-11 under the flat beta = 6.25e10, by 8e-4 with the scaled one
 * (tests/test_implicit.c; at Omega = 1e5, epsilon = 2e-3, M = 4000 1.8%
 * against 1e-4); the
 * Omega = 1e5 accordion of configs/long/straight-1e5.json, from its state
 * at t = 1.6e-6 with both sides, ended 7.49e-8 later where a nested apex's
 * source of 4e13 met a penalty term of 1e11 and the apex shortened by 20%,
 * and reached 1.37e-7, 1.84e-7 and 9.9e-8 in 80 s at BETA_BEND = 10, 30 and
 * 300 (stretch at most 3.7%, 3.2%, 2.9%); at 30 it also passed with the
 * step held short (the trace interval's 1e-10; tol 1e-6), where a flat
 * 1e15 ended at the apex. The default grid: the same classes and statuses,
 * energies within 6.4e-5; Fig. 5a at standard to t = 2e-3: -2729.7938
 * against -2729.8007, 8440 steps against 8451. */
#define BETA_BEND 30.0
#define A0_DRIFT 0.3
#define REUSE_STEPS 50
/* Where the kept Jacobian's chord is slow or overshoots, the step's
 * updates are found instead by GMRES on the Jacobian at the iterate,
 * left-preconditioned by the kept factors, its products by one forward
 * difference of the residual each (newton_krylov): an inexact Newton
 * (Knoll and Keyes' Jacobian-free Newton-Krylov) whose iteration costs a
 * residual and a triangular solve, against a Jacobian's 3 ncolor residuals
 * and a factorisation, and which sees the couplings a stale pattern
 * misses. A new Jacobian is formed only when KRYLOV_MAX iterations leave
 * more than KRYLOV_TOL of the chord's length (docs/model.md, "Implicit
 * steps"). */
#define KRYLOV_MAX 10
#define KRYLOV_TOL 0.1

struct fil_implicit {
    size_t n, nz;                /* stations, unknowns 3n */
    double *z, *R, *R0, *dz, *zp; /* iterate, residual, base residual, update, perturbed */
    double *X, *Y, *S;           /* unpacked iterate */
    double *Ex, *Ey, *Exs, *Eys; /* extrapolated explicit force and its s-derivative */
    double *Dx, *Dy;             /* the rule's correction Delta */
    double *b;                   /* BDF history part of the right-hand side, 2n */
    double *Ux, *Uy;             /* the part of Delta the tension takes (contact_rule) */
    double *Sp, *Sps;            /* the predictor's S and S_s, for the rule's reversal */
    double *beta_row;            /* each tension row's penalty this step (step_setup) */
    double *Px, *Py;             /* the ends' contact, as a force density on the other strand;
                                    with the barrier, its force density */
    double *gx, *gy;             /* the barrier's energy gradient, per station */
    double *Xw, *Yw, *dX, *dY;   /* the barrier's step bound: scratch, and the update */
    double *share;               /* an end's reaction: each station's share (fil_spread_shares) */
    double tip_f[2][2];          /* the contact force on each end (a point force, eqs. bcs1) */
    /* Jacobian in compressed columns */
    int *Ap, *Ai, nnz, cap;
    double *Ax;
    int *color, ncolor;          /* colour of each station's columns */
    int *by_colour, *colour_start; /* the stations of colour c: by_colour[colour_start[c]..
                                      colour_start[c + 1]); colour_start has 2(n + 1) */
    int *pattern_partner;        /* the partner the pattern holds for each station, -1 for none;
                                    then, with the barrier, each one's partner on the other
                                    side (2n) */
    int have_pattern;
    int krylov;                  /* this step's updates by GMRES on the kept factors (newton_krylov) */
    double *V, *H;               /* its basis (KRYLOV_MAX + 1 vectors), and its Hessenberg
                                    matrix, rotations and right-hand side */
    int second[2];               /* each end's partner on another strand this step, -1: none */
    int pattern_second[2];       /* the second partner the pattern holds for each end */
    int *rev_start, *rev;        /* stations whose pattern partner window holds station k:
                                    rev[rev_start[k] .. rev_start[k+1]-1] */
    int *mark, *list;
    double a0_J;                 /* a0 of the factorised Jacobian; 0: none */
    long steps_J;                /* steps since it was formed */
    klu_common common;
    klu_symbolic *sym;
    klu_numeric *num;
    /* the step being solved */
    double a0, F, tol;
    long newton_iterations, jacobians;
};

static void *xcalloc(size_t n, size_t size) { return calloc(n ? n : 1, size); }

int fil_implicit_new(fil_sim *sim, fil_error *err)
{
    const size_t n = sim->M + 1, nz = 3 * n;
    struct fil_implicit *w = calloc(1, sizeof *w);
    if (!w) return fil_error_set(err, FIL_ENOMEM, "implicit: out of memory");
    w->n = n;
    w->nz = nz;
    w->z = xcalloc(5 * nz + 25 * n, sizeof(double));
    w->color = xcalloc(n, sizeof(int));
    w->by_colour = xcalloc(n, sizeof(int));
    w->colour_start = xcalloc(2 * (n + 1), sizeof(int));
    w->pattern_partner = xcalloc(2 * n, sizeof(int));
    w->mark = xcalloc(n, sizeof(int));
    w->list = xcalloc(n, sizeof(int));
    w->rev_start = xcalloc(n + 1, sizeof(int));
    w->rev = xcalloc((2 * PARTNER_WINDOW + 1) * 2 * n, sizeof(int));
    w->Ap = xcalloc(nz + 1, sizeof(int));
    w->V = xcalloc((KRYLOV_MAX + 1) * nz, sizeof(double));
    w->H = xcalloc((KRYLOV_MAX + 1) * (KRYLOV_MAX + 3), sizeof(double));
    if (!w->V || !w->H ||
        !w->z || !w->color || !w->by_colour || !w->colour_start || !w->pattern_partner || !w->mark || !w->list || !w->Ap ||
        !w->rev_start || !w->rev) {
        sim->imp = w;
        fil_implicit_free(sim);
        return fil_error_set(err, FIL_ENOMEM, "implicit: out of memory at M = %zu", sim->M);
    }
    double *p = w->z;
    w->R = p += nz;
    w->R0 = p += nz;
    w->dz = p += nz;
    w->zp = p += nz;
    w->X = p += nz;
    w->Y = p += n;
    w->S = p += n;
    w->Ex = p += n;
    w->Ey = p += n;
    w->Exs = p += n;
    w->Eys = p += n;
    w->Dx = p += n;
    w->Dy = p += n;
    w->b = p += n; /* 2n */
    w->Px = p += 2 * n;
    w->Py = p += n;
    w->Ux = p += n;
    w->Uy = p += n;
    w->Sp = p += n;
    w->Sps = p += n;
    w->beta_row = p += n;
    w->gx = p += n;
    w->gy = p += n;
    w->Xw = p += n;
    w->Yw = p += n;
    w->dX = p += n;
    w->dY = p += n;
    w->share = p += n;
    for (size_t i = 0; i < 2 * n; i++) w->pattern_partner[i] = -1;
    w->second[0] = w->second[1] = w->pattern_second[0] = w->pattern_second[1] = -1;
    klu_defaults(&w->common);
    sim->imp = w;
    return FIL_OK;
}

void fil_implicit_free(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    if (!w) return;
    if (w->num) klu_free_numeric(&w->num, &w->common);
    if (w->sym) klu_free_symbolic(&w->sym, &w->common);
    free(w->z);
    free(w->V);
    free(w->H);
    free(w->color);
    free(w->by_colour);
    free(w->colour_start);
    free(w->pattern_partner);
    free(w->mark);
    free(w->list);
    free(w->rev_start);
    free(w->rev);
    free(w->Ap);
    free(w->Ai);
    free(w->Ax);
    free(w);
    sim->imp = NULL;
}

/* The station nearest to station i on the other strand, as the last search
 * found it within its reach (8 epsilon), or -1. The rule acts on stations
 * 2..M-2 (sim.c, contact_geometry), and its closest point reads the
 * CLOSEST_REACH stations each side of the partner, which therefore lies
 * within 2 + CLOSEST_REACH .. M-2-CLOSEST_REACH (closest_point). The
 * partners of a search that was skipped since (sim.c, contact_possible: no
 * pair within 4 epsilon, and nothing moved enough to make one) are kept:
 * the rule is zero beyond 4 epsilon (taper), so they change nothing, and
 * the state does not depend on whether the search ran. */
/* an end's partner: the closest point reads CLOSEST_REACH stations each side */
static int end_partner(long j, long M)
{
    return (int)(j < CLOSEST_REACH ? CLOSEST_REACH : j > M - CLOSEST_REACH ? M - CLOSEST_REACH : j);
}

/* a station's partner, within the stations the rule's closest point may read */
static int strand_partner(int j, int M)
{
    const int last = M - 2 - CLOSEST_REACH;
    return j < 2 + CLOSEST_REACH ? 2 + CLOSEST_REACH : j > last ? last : j;
}

static int partner_of(const fil_sim *sim, size_t i)
{
    const int M = (int)sim->M, j = sim->partner[i];
    if (j < 0 || sim->contact_barrier) return j; /* the barrier pairs every station */
    if (i == 0 || i == sim->M) /* an end sees the whole other strand, its tip too */
        return end_partner(j, M);
    if (i < 2 || i + 2 > sim->M) return -1;
    return strand_partner(j, M);
}

/* Station i's partner on the other side of it from its partner (a strand
 * between two others), clamped as partner_of's, or -1. */
static int other_of(const fil_sim *sim, size_t i)
{
    const int j = sim->partner_other[i];
    if (sim->contact_barrier) return sim->partner[i] >= 0 ? j : -1;
    if (j < 0 || i < 2 || i + 2 > sim->M || partner_of(sim, i) < 0) return -1;
    return strand_partner(j, (int)sim->M);
}

/* Station i's closest point on the other strand (appendix A: x(s*), a point
 * of the curve): the nearest point of the parabola through the partner j
 * and its two neighbours (on strands smooth at the scale h < d, the closest
 * point lies within a cell of the nearest station). Measured choices:
 * - The nearest station itself, the IMEX step's rule, turns nu by about h/d
 *   (0.1 rad at M = 400, d = 2 epsilon) each time the partner changes; at
 *   folded rest that jump made the step chatter: the error control held it
 *   near 9e-9 (Fig. 5a, t = 4e-4).
 * - The nearest point of the two segments at j jumps from one segment to
 *   the other for a station on the inner side of their corner: Newton's
 *   tension at such a station flipped by 1 to 4 between two values and
 *   never contracted, and the step stayed near 1e-9 (the default grid's
 *   Omega = 3000, F = 600, sine 1 at t = 6.6e-4). On the parabola nu turns
 *   smoothly.
 * - As in the IMEX step (sim.c, contact_geometry), the other strand ends at
 *   stations 2 and M-2, the last that forces move: a station held off the
 *   tip, which the end conditions place as the straight continuation of the
 *   strand and which therefore does not yield, was pushed ever harder as
 *   the tip rotated into it, and the step collapsed (Fig. 5a at tol 1e-6
 *   with the rest stop, the tip at 1.57 epsilon from station 380 at
 *   t = 1.97e-4, in 3 of 4 runs).
 * The parameter u in [-1, 1] (CLOSEST_REACH = 1 cell each side of c = j) takes CLOSEST_ITERATIONS
 * Newton iterations from the chord's projection: a fixed count keeps d and
 * nu smooth functions of the positions. Returns d, and nu. */
#define CLOSEST_ITERATIONS 4
#define COUPLE_LO 0.8
#define COUPLE_HI 1.2
/* comparisons, and sqrt of the squared distance below, rather than libm's
 * fmin, fmax and hypot, which are calls: in bench_parts at M = 4000 these
 * were 6% of the step, closest_point itself 10% */
static double clamp(double u, double lo, double hi)
{
    u = u > lo ? u : lo;
    return u < hi ? u : hi;
}
static double closest_point(const double *X, const double *Y, size_t i, int c, double gap,
                            double *nx, double *ny, double *u_at)
{
    /* the point must itself be gap stations or more from i along the arc,
     * as the search's partners are (4 epsilon): the parabola reaches a cell
     * closer than the partner, and there, on the same strand, the rule
     * acted along it (a pull of F = 1e4 at M = 100 tore at its 34th step) */
    double lo = -1.0, hi = 1.0;
    const double from = (double)i + gap - c, to = (double)i - gap - c;
    if (c > (int)i) lo = from > lo ? from : lo;
    else hi = to < hi ? to : hi;
    const double ax = X[c] - X[i], ay = Y[c] - Y[i];
    const double bx = 0.5 * (X[c + 1] - X[c - 1]), by = 0.5 * (Y[c + 1] - Y[c - 1]);
    const double cx = 0.5 * (X[c + 1] - 2.0 * X[c] + X[c - 1]),
                 cy = 0.5 * (Y[c + 1] - 2.0 * Y[c] + Y[c - 1]);
    const double b2 = bx * bx + by * by;
    double u = b2 > 0.0 ? -(ax * bx + ay * by) / b2 : 0.0;
    u = clamp(u, lo, hi);
    for (int k = 0; k < CLOSEST_ITERATIONS; k++) {
        double rx = ax + u * (bx + u * cx), ry = ay + u * (by + u * cy);
        double tx = bx + 2.0 * u * cx, ty = by + 2.0 * u * cy;
        double f1 = rx * tx + ry * ty, f2 = tx * tx + ty * ty + 2.0 * (rx * cx + ry * cy);
        if (!(f2 > 0.0)) break;
        u = clamp(u - f1 / f2, lo, hi);
    }
    double dx = ax + u * (bx + u * cx), dy = ay + u * (by + u * cy), d = sqrt(dx * dx + dy * dy);
    *u_at = u;
    *nx = d > 0.0 ? dx / d : 0.0;
    *ny = d > 0.0 ? dy / d : 0.0;
    return d;
}

/* The rule's reach: its factor q = (2 epsilon/d)^p is taken down smoothly
 * to 0 between TAPER_FROM and FIL_CONTACT_RANGE epsilon, where it is below
 * 7.7e-3 (p = 12), so that a pair neither switches the rule on with a jump
 * (the factor at 4 epsilon is 2.4e-4 of a closing force that can be 1e4)
 * nor acts further out: there the nearest station 4 epsilon away in arc
 * length is on the same strand (a straight filament's partners are at
 * 4 epsilon + h), and the rule, acting along the strand, stretched a
 * straight filament under Omega = 500, F = 100 by 4e-7 and tore a pull of
 * F = 1e4 at its 34th step. */
#define TAPER_FROM 3.0
static double taper(double r)
{
    if (r <= TAPER_FROM) return 1.0;
    if (r >= FIL_CONTACT_RANGE) return 0.0;
    double u = (FIL_CONTACT_RANGE - r) / (FIL_CONTACT_RANGE - TAPER_FROM);
    return u * u * (3.0 - 2.0 * u);
}

/* The contact of an end: a point force in the end conditions (eqs. bcs0-bcs1
 * take it beside the end force), not appendix A's rule, which acts on a
 * force density and has none to act on at an end. The tip pushes off the
 * nearest point of the other strand, found as for the rule, with
 * ((2 epsilon/d)^6 - 1)^2 B/epsilon^2 inside 2 epsilon (zero and flat at
 * 2 epsilon, where the rule's stations rest; the bending force of a bend of
 * the filament's own radius at 1.7 epsilon), and the strand takes the
 * opposite force, spread over a radius each side of the point (a station
 * of an end region passes its share to that end's point force). */
#define TIP_POWER 6
static double tip_push(double d, double eps)
{
    if (!(d > 0.0) || d >= 2.0 * eps) return 0.0;
    double u = fil_contact_power(2.0 * eps / d, TIP_POWER) - 1.0;
    return u * u / (eps * eps);
}

static double spread_weight(double x)
{
    double v = 1.0 - x * x;
    return v > 0.0 ? v * v : 0.0;
}

int fil_spread_shares(double at, double width, size_t M, long *lo, double *share)
{
    long a = (long)ceil(at - width), b = (long)floor(at + width);
    if (a < 0) a = 0;
    if (b > (long)M) b = (long)M;
    /* normalised over the stations that exist: near an end the shares the
     * grid has no station for go to the ones it has, so that the strand
     * takes the whole reaction (a third of it was lost where the weights
     * ran past station M) */
    double sum = 0.0;
    for (long k = a; k <= b; k++) sum += spread_weight(((double)k - at) / width);
    int n = 0;
    for (long k = a; k <= b; k++) share[n++] = spread_weight(((double)k - at) / width) / sum;
    *lo = a;
    return n;
}

/* the half-width of the strand's share, in stations: a radius */
static double tip_spread(const fil_sim *sim) { return fmax(1.5, sim->epsilon / sim->h); }

/* An end can lie within reach of two strands at once (a tip in the corner
 * of a fold), where the search's one partner, the nearest station, is not
 * enough: in configs/long/sine-3e4.json at t = 4.85e-6 a tip 1.9 epsilon from
 * two strands had its partner flip from one to the other at every step, its
 * push and the end's tension with it (-2.3e4 and 1e3), and the step stood
 * at 1e-11 with a Newton failure every ten steps. Each end therefore also
 * pushes off the nearest station of another strand within SECOND_REACH
 * epsilon (the push acts inside 2 epsilon; the margin keeps a strand that
 * closes during the step), one whose distance along the arc from the first
 * partner is above the rule's range, so that it is not the first partner's
 * own strand (which is at least 4 epsilon away there when straight). Found
 * from the positions at t_n, as the search's partners are. */
#define SECOND_REACH 2.5
static int second_partner(const fil_sim *sim, size_t t)
{
    const int first = partner_of(sim, t);
    if (first < 0 || sim->contact_barrier) return -1; /* the barrier pairs every strand near */
    const long M = (long)sim->M, apart = (long)ceil(FIL_CONTACT_RANGE * sim->epsilon / sim->h);
    const double *x = sim->x, *y = sim->y;
    double best_d2 = SECOND_REACH * SECOND_REACH * sim->epsilon * sim->epsilon;
    long best = -1;
    for (long j = 0; j <= M; j++) {
        if (labs(j - (long)t) < apart || labs(j - first) <= apart) continue;
        double dx = x[j] - x[t], dy = y[j] - y[t], d2 = dx * dx + dy * dy;
        if (d2 < best_d2) {
            best_d2 = d2;
            best = j;
        }
    }
    return best < 0 ? -1 : end_partner(best, M);
}

static void tip_contact(fil_sim *sim, const double *X, const double *Y)
{
    struct fil_implicit *w = sim->imp;
    const size_t M = sim->M, n = M + 1;
    const double eps = sim->epsilon, h = sim->h;
    memset(w->Px, 0, 2 * n * sizeof(double)); /* Px, Py */
    memset(w->tip_f, 0, sizeof w->tip_f);
    if (sim->kT > 0.0) { /* the step's random force (thermal.c); the end stations' in noisy_ends */
        memcpy(w->Px + 2, sim->thermal_x + 2, (n - 4) * sizeof(double));
        memcpy(w->Py + 2, sim->thermal_y + 2, (n - 4) * sizeof(double));
    }
    if (sim->contact_barrier) return; /* the barrier holds the ends too (barrier_force) */
    for (int e = 0; e < 2; e++) {
        size_t t = e ? M : 0;
        for (int which = 0; which < 2; which++) {
            int c = which ? w->second[e] : partner_of(sim, t);
            if (c < 0) continue;
            double nx, ny, u, d = closest_point(X, Y, t, c, FIL_CONTACT_RANGE * eps / h, &nx, &ny, &u);
            double f = tip_push(d, eps);
            if (f == 0.0) continue;
            w->tip_f[e][0] -= f * nx;
            w->tip_f[e][1] -= f * ny;
            /* the opposite force, spread over a radius each side of the point
             * (s* = c + u stations) with the weight (1 - x^2)^2 */
            long lo;
            int count = fil_spread_shares((double)c + u, tip_spread(sim), M, &lo, w->share);
            for (long k = lo; k < lo + count; k++) {
                double fx = w->share[k - lo] * f * nx, fy = w->share[k - lo] * f * ny;
                if (k < 2 || k + 2 > (long)M) {
                    int end = k < 2 ? 0 : 1;
                    w->tip_f[end][0] += fx;
                    w->tip_f[end][1] += fy;
                } else {
                    w->Px[k] += fx / h;
                    w->Py[k] += fy / h;
                }
            }
        }
    }
}

/* The rule of station i towards partner j on the force G + P, added to
 * Delta and to the part of it the tension takes. */
static void rule_towards(fil_sim *sim, size_t i, int j, const double *Gx, const double *Gy)
{
    struct fil_implicit *w = sim->imp;
    const double h = sim->h, omega = sim->omega, eps = sim->epsilon, *C = sim->kernel.C;
    const double *X = w->X, *Y = w->Y;
    double nx, ny, u, d = closest_point(X, Y, i, j, FIL_CONTACT_RANGE * eps / h, &nx, &ny, &u);
    if (!(d > 0.0)) return;
    double g = (Gx[i] + w->Px[i]) * nx + (Gy[i] + w->Py[i]) * ny;
    double q = fil_contact_power(2.0 * eps / d, sim->p) * taper(d / eps);
    /* The rule is the removal of the closing force, min(q, 1) g+, and,
     * closer than 2 epsilon, its reversal (q - 1) g+. The reversal's g
     * takes the predictor's tension (extrapolated to t_{n+1}, as the
     * kernel is) with the new positions: with the new tension in it the
     * step's equations carry a reversed and amplified tension force
     * along the normal, (1 - q) S k, which the penalty couples back into
     * S as the unstable S_ss + (q - 1) k^2 S (the tension row below).
     * In configs/long/sine-3e4.json's zipped accordion (t = 3.95e-6,
     * q = 8 to 13, strands at 1.6 epsilon) the Jacobian's condition
     * estimate was 1e18 to 1e21, Newton's S correction exceeded S, and
     * Newton failed at any step (damped by Deuflhard's monotonicity
     * test, its correction grew even at lambda = 1/16, a Jacobian formed
     * at each base point): the step fell to 1e-12 while the error
     * estimate stood at 1e-3 to 5e-2 of the tolerance. Lagged, the run
     * went on from t = 3.951e-6 to 4.71e-6 in 40 s of wall time, with
     * 13 Newton failures, against 3.99e-6 and 127 (docs/model.md). */
    double removal = g > 0.0 ? fmin(q, 1.0) * g : 0.0, reversal = 0.0;
    if (q > 1.0) {
        double al = w->Sp[i] - omega * C[i];
        double gl = (w->Sps[i] * sim->xs[i] + al * sim->xss[i] + w->Ex[i] + w->Px[i]) * nx +
                    (w->Sps[i] * sim->ys[i] + al * sim->yss[i] + w->Ey[i] + w->Py[i]) * ny;
        if (gl > 0.0) reversal = (q - 1.0) * gl;
    }
    if (removal == 0.0 && reversal == 0.0) return;
    w->Dx[i] -= (removal + reversal) * nx;
    w->Dy[i] -= (removal + reversal) * ny;
    double k2 = sim->xss[i] * sim->xss[i] + sim->yss[i] * sim->yss[i];
    /* as tension_couples (sim.c), a tight bend (k epsilon > 1) keeps the
     * plain tension, but with a weight that falls from 1 to 0 between
     * (k epsilon)^2 = 0.8 and 1.2: the switch made the new state jump
     * when a zipping bend crossed it, the error estimate stayed near 1
     * at any step and the step collapsed (Fig. 5a at tol 1e-6 with the
     * rest stop, t = 1.98e-4) */
    double couples = fmin(1.0, fmax(0.0, (COUPLE_HI - k2 * eps * eps) / (COUPLE_HI - COUPLE_LO)));
    /* The tension takes the removal, not the reversal. Along a strand
     * bent towards its partner (x_ss.nu = k) a coupled reversal makes
     * the row S_ss - (1 - q) k^2 S + ...: elliptic for q <= 1,
     * oscillatory beyond, and singular where (q - 1) k^2 l^2 reaches
     * pi^2 over a zipped length l. configs/long/sine-3e4.json met it at
     * t = 3.847e-6 (its accordion's strands at 1.8 epsilon, q = 3.5;
     * the IMEX step's coupled tension there went to -1.2e8 over 25
     * stations) and the step fell below its floor; uncoupled, it ran to
     * 4.67e-6 in 400 s with the stretch below 0.8% (the reversal's work
     * on the stretch is left to the penalty), and Fig. 5a at standard
     * to t = 2e-3 moved by 5e-7 in energy (8314 steps against 8391). */
    w->Ux[i] -= couples * removal * nx;
    w->Uy[i] -= couples * removal * ny;
}

/* The barrier's force -grad E (barrier.c, "contact_force": "barrier") and
 * the lubrication's at the step's velocities (contact_drag): on
 * stations 2..M-2 a force density in P, which the tension rows see as they
 * see the ends' push; on the stations the end conditions place (0, 1 and
 * M-1, M) a point force on that end, beside the end force. Returns 0, or -1
 * when a pair is inside the core. */
static int barrier_force(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    const size_t M = sim->M, n = M + 1;
    const double h = sim->h;
    memset(w->gx, 0, n * sizeof(double));
    memset(w->gy, 0, n * sizeof(double));
    double E = fil_barrier_energy(&sim->barrier, w->X, w->Y, M, h, sim->partner,
                                  sim->partner_other, w->gx, w->gy);
    if (!isfinite(E)) return -1;
    if (sim->barrier.drag > 0.0) { /* the step's velocities, a0 x - b, in the bound's scratch */
        for (size_t k = 0; k <= M; k++) {
            w->Xw[k] = w->a0 * w->X[k] - w->b[k];
            w->Yw[k] = w->a0 * w->Y[k] - w->b[n + k];
        }
        fil_barrier_drag(&sim->barrier, w->X, w->Y, w->Xw, w->Yw, M, h, sim->partner,
                         sim->partner_other, w->gx, w->gy);
    }
    for (size_t k = 0; k <= M; k++) {
        if (w->gx[k] == 0.0 && w->gy[k] == 0.0) continue;
        if (k < 2 || k + 2 > M) {
            int e = k < 2 ? 0 : 1;
            w->tip_f[e][0] -= w->gx[k];
            w->tip_f[e][1] -= w->gy[k];
        } else {
            w->Px[k] -= w->gx[k] / h;
            w->Py[k] -= w->gy[k] / h;
        }
    }
    return 0;
}

/* The non-bending force G = S_s x_s + (S - Omega C) x_ss + Omega K* at the
 * unpacked iterate, into (Gx, Gy), and appendix A's correction Delta where
 * the rule closes on G + P (tip_contact first: the ends' push is a
 * non-bending force too, docs/model.md), with the weight it enters the
 * tension by. With "contact_partners": "both_sides" a station's rule is
 * also taken towards its partner on the other side (other_of), the two
 * added, each on G + P: a strand between two others is then held by the
 * one it is pressed towards, whichever is nearer, and its force is
 * continuous as it passes the middle, where the nearest alone switches
 * from one strand to the other (docs/model.md, "A strand between two
 * others"). With the barrier, P takes its force instead and Delta is 0.
 * Returns -1 when the barrier finds strands inside the core, else 0. */
static int contact_rule(fil_sim *sim, double *Gx, double *Gy)
{
    struct fil_implicit *w = sim->imp;
    const size_t M = sim->M, n = M + 1;
    const double omega = sim->omega, *C = sim->kernel.C, *S = w->S;
    for (size_t i = 0; i < n; i++) {
        double a = S[i] - omega * C[i];
        Gx[i] = sim->Ss[i] * sim->xs[i] + a * sim->xss[i] + w->Ex[i];
        Gy[i] = sim->Ss[i] * sim->ys[i] + a * sim->yss[i] + w->Ey[i];
        w->Dx[i] = w->Dy[i] = 0.0;
        w->Ux[i] = w->Uy[i] = 0.0;
    }
    if (sim->contact_barrier) return barrier_force(sim);
    for (size_t i = 2; i + 2 <= M; i++) { /* the ends' contact: tip_contact */
        int j = partner_of(sim, i), o = other_of(sim, i);
        if (j >= 0) rule_towards(sim, i, j, Gx, Gy);
        if (o >= 0) rule_towards(sim, i, o, Gx, Gy);
    }
    return 0;
}

/* eq. filten's bending terms 4 x_ss.x_ssss + 3|x_sss|^2 at station i, from
 * the derivatives fil_sim_derivatives last computed */
static double bending_source(const fil_sim *sim, size_t i)
{
    return 4.0 * (sim->xss[i] * sim->xssss[i] + sim->yss[i] * sim->yssss[i]) +
           3.0 * (sim->xsss[i] * sim->xsss[i] + sim->ysss[i] * sim->ysss[i]);
}

/* eq. filten in S (sim.c) at stations 1..M-1, rows scaled by h^2 */
static void tension_rows(fil_sim *sim, double *R)
{
    const struct fil_implicit *w = sim->imp;
    const size_t M = sim->M;
    const double h = sim->h, ih2 = 1.0 / (h * h), omega = sim->omega;
    const double *C = sim->kernel.C, *S = w->S;
    for (size_t i = 1; i < M; i++) {
        const double beta = w->beta_row[i];
        double k2 = sim->xss[i] * sim->xss[i] + sim->yss[i] * sim->yss[i];
        double bend = bending_source(sim, i);
        double g2 = sim->xs[i] * sim->xs[i] + sim->ys[i] * sim->ys[i];
        /* The penalty's target is the central difference's |x_s|^2 on a
         * curve parametrised by arc length, (sin(k h)/(k h))^2 = 1 -
         * (k h)^2/3 + O(h^4), not 1: a seed's bends (k h = 0.27 on a sine of
         * mode 2 and amplitude 0.2 at M = 100, |x_s|^2 = 0.977 there), held
         * to 1 at beta = 1e10, drew a tension of 1e8 and the first Newton
         * step failed at any step size. */
        double target = 1.0 - k2 * h * h / 3.0;
        double rhs = -bend + beta * (target - g2) -
                     (sim->xs[i] * w->Exs[i] + sim->ys[i] * w->Eys[i]);
        /* x_s.(S_s x_s + (S - Omega C) x_ss)_s by the product rule alone,
         * S_ss g2 + (2 S_s - Omega C_s) x_s.x_ss + (S - Omega C) x_s.x_sss,
         * not reduced by |x_s| = 1 to S_ss - k^2 (S - Omega C) as eq. filten
         * is: the discrete state is unit only to the penalty, and the terms
         * the identity drops, S_s (g2)_s and (S/2) (g2)_ss, are a diffusion
         * of the stretch with coefficient S, backward under compression.
         * With them the long hairpins of configs/long, compressed to
         * T = -1e5 and more as their zipped legs fold, stretch less: at
         * Omega = 3e4 at most 1.5% to t = 2.9e-6 against 2.4%; at 1e5 the
         * run tears (stretch 0.2) at t = 5.7e-7 against 3.4e-7. Fig. 5a at
         * standard to t = 2e-3: the energy changed by 2e-7 (docs/model.md,
         * "Implicit steps"). */
        double Cs = 0.5 * (C[i + 1] - C[i - 1]) / h;
        double xs_xss = sim->xs[i] * sim->xss[i] + sim->ys[i] * sim->yss[i];
        double xs_xsss = sim->xs[i] * sim->xsss[i] + sim->ys[i] * sim->ysss[i];
        double lhs = g2 * ih2 * (S[i - 1] - 2.0 * S[i] + S[i + 1]) +
                     (2.0 * sim->Ss[i] - omega * Cs) * xs_xss + (S[i] - omega * C[i]) * xs_xsss;
        for (int side = -1; side <= 1; side += 2) {
            size_t j = i + side;
            lhs += side * (sim->xs[i] * w->Ux[j] + sim->ys[i] * w->Uy[j]) / (2.0 * h);
        }
        lhs += (sim->xs[i] * (w->Px[i + 1] - w->Px[i - 1]) +
                sim->ys[i] * (w->Py[i + 1] - w->Py[i - 1])) / (2.0 * h);
        R[3 * i + 2] = h * h * (lhs - rhs);
    }
}

/* z into the unpacked X, Y, S, and the positions' derivatives into sim */
static void unpack(fil_sim *sim, const double *z)
{
    struct fil_implicit *w = sim->imp;
    for (size_t i = 0; i <= sim->M; i++) {
        w->X[i] = z[3 * i];
        w->Y[i] = z[3 * i + 1];
        w->S[i] = z[3 * i + 2];
    }
    fil_sim_derivatives(sim, w->X, w->Y);
}

/* A noisy run's force balance (docs/model.md, "Thermal noise"). For the
 * fluctuation-dissipation theorem to hold on the grid, the forces must be
 * the gradients of what their rows impose, and every station must carry
 * drag and noise; so in noisy runs:
 * - the tension's force is (S x_s)_s as the central difference of S x_s,
 *   the transpose of the stretch's central differences that the penalty
 *   holds (the compact S_ss, x_ss form is not), so that the stiff penalty
 *   pulls a stretched state back along its normal space; the capillary
 *   -Omega C x_ss stays apart, as in the deterministic G: inside the
 *   difference, (Omega C x_s)_s also pushes -Omega C' along the tangent,
 *   which the tension takes up as Omega C, cancelling the capillary
 *   compression that folds the filament (at Omega 2500 a sine's bending
 *   energy fell 10 times in 2e-5 where the deterministic run's rose 3.5
 *   times);
 * - the stations 0, 1 (M-1, M) that the end conditions place hand their
 *   rows, drag times velocity less force, to the stations 2, 3, 4 that
 *   place them, by the map's transpose (virtual work), and their bending
 *   force is that of the energy (h/2) sum_{j=1}^{M-1} |x_ss,j|^2, which
 *   the central x_ssss of stations 2..M-2 already is.
 * Measured against the one-sided rows alone: the bending modes were 1.4
 * times kT/(B L q^4) at M = 50, D_par 2.2 times kT/(zeta L), D_rot 1.7 times
 * (docs/validation.md section 11). The motion rows hold the central
 * tension on entry; the end stations' rows are added here. */
static void noisy_tension(const fil_sim *sim, double *Gx, double *Gy)
{
    const struct fil_implicit *w = sim->imp;
    const size_t M = sim->M;
    const double ih = 0.5 / sim->h, *C = sim->kernel.C, *S = w->S;
    double *tx = w->Xw, *ty = w->Yw; /* T x_s, in the barrier bound's scratch */
    for (size_t j = 0; j <= M; j++) {
        tx[j] = S[j] * sim->xs[j];
        ty[j] = S[j] * sim->ys[j];
    }
    for (size_t i = 1; i < M; i++) {
        Gx[i] = ih * (tx[i + 1] - tx[i - 1]) - sim->omega * C[i] * sim->xss[i] + w->Ex[i];
        Gy[i] = ih * (ty[i + 1] - ty[i - 1]) - sim->omega * C[i] * sim->yss[i] + w->Ey[i];
    }
    /* at the ends half a cell's forward difference: the force sums to the
     * end tensions' */
    Gx[0] = ih * (tx[1] - tx[0]) + 0.5 * w->Ex[0];
    Gy[0] = ih * (ty[1] - ty[0]) + 0.5 * w->Ey[0];
    Gx[M] = ih * (tx[M] - tx[M - 1]) + 0.5 * w->Ex[M];
    Gy[M] = ih * (ty[M] - ty[M - 1]) + 0.5 * w->Ey[M];
}

static void noisy_ends(const fil_sim *sim, const double *Gx, const double *Gy, double *R)
{
    const struct fil_implicit *w = sim->imp;
    const size_t M = sim->M, n = M + 1;
    const double ih2 = 1.0 / (sim->h * sim->h), a0 = w->a0;
    double E[2][3];
    fil_thermal_slaving(&sim->fd, E);
    for (int end = 0; end < 2; end++) {
        for (size_t e = 0; e < 2; e++) { /* station e from this end, its neighbours in, in2 */
            size_t j = end ? M - e : e, in = end ? M - e - 1 : e + 1, in2 = end ? M - e - 2 : e + 2;
            const double wt = e ? 1.0 : 0.5;
            /* the energy's bending force per h: -x_ss,1/h^2 at station 0,
             * (2 x_ss,1 - x_ss,2)/h^2 at station 1 */
            double bx = e ? ih2 * (2.0 * sim->xss[in] - sim->xss[in2]) : -ih2 * sim->xss[in];
            double by = e ? ih2 * (2.0 * sim->yss[in] - sim->yss[in2]) : -ih2 * sim->yss[in];
            double rx = wt * (a0 * w->X[j] - w->b[j]) - Gx[j] - bx - sim->thermal_x[j];
            double ry = wt * (a0 * w->Y[j] - w->b[n + j]) - Gy[j] - by - sim->thermal_y[j];
            for (size_t k = 0; k < 3; k++) {
                size_t i = end ? M - 2 - k : 2 + k;
                R[3 * i] += E[e][k] * rx;
                R[3 * i + 1] += E[e][k] * ry;
            }
        }
    }
}

/* The residual of the step's equations at z. */
static void residual(fil_sim *sim, const double *z, double *R)
{
    struct fil_implicit *w = sim->imp;
    const size_t M = sim->M, n = M + 1;
    const double omega = sim->omega, *C = sim->kernel.C;
    double *X = w->X, *Y = w->Y, *S = w->S;
    unpack(sim, z);
    fil_fd_apply(&sim->fd, 1, S, sim->Ss);
    double *Gx = sim->bx, *Gy = sim->by; /* free: the candidate is in w->z */
    tip_contact(sim, X, Y);
    if (contact_rule(sim, Gx, Gy)) { /* strands inside the core: no state */
        for (size_t j = 0; j < w->nz; j++) R[j] = NAN;
        return;
    }
    const double a0 = w->a0;
    if (sim->kT > 0.0) noisy_tension(sim, Gx, Gy);
    for (size_t i = 2; i + 2 <= M; i++) {
        R[3 * i] = a0 * X[i] - w->b[i] + sim->xssss[i] - Gx[i] - w->Dx[i] - w->Px[i];
        R[3 * i + 1] = a0 * Y[i] - w->b[n + i] + sim->yssss[i] - Gy[i] - w->Dy[i] - w->Py[i];
    }
    if (sim->kT > 0.0) noisy_ends(sim, Gx, Gy, R);
    /* eqs. bcs0-bcs1 with the tangent of the new state; the force on each
     * end is the end force and its contact */
    double end_f[2][2];
    for (int e = 0; e < 2; e++)
        for (int c = 0; c < 2; c++) end_f[e][c] = w->F * sim->end_dir[e][c] + w->tip_f[e][c];
    const double s2 = fil_end_row_scale(sim, 2, a0), s3 = fil_end_row_scale(sim, 3, a0);
    double b0[2], b1[2];
    fil_end_normal(sim->xs[0], sim->ys[0], end_f[0], 1.0, b0);
    fil_end_normal(sim->xs[M], sim->ys[M], end_f[1], 1.0, b1);
    R[0] = s2 * sim->xss[0];
    R[1] = s2 * sim->yss[0];
    R[3] = s3 * (sim->xsss[0] - b0[0]);
    R[4] = s3 * (sim->ysss[0] - b0[1]);
    R[3 * (M - 1)] = s3 * (sim->xsss[M] + b1[0]);
    R[3 * (M - 1) + 1] = s3 * (sim->ysss[M] + b1[1]);
    R[3 * M] = s2 * sim->xss[M];
    R[3 * M + 1] = s2 * sim->yss[M];
    tension_rows(sim, R);
    R[2] = S[0] - omega * C[0] + end_f[0][0] * sim->xs[0] + end_f[0][1] * sim->ys[0];
    R[3 * M + 2] = S[M] - omega * C[M] - end_f[1][0] * sim->xs[M] - end_f[1][1] * sim->ys[M];
}

/* whether the pattern holds station i's partner j's closest-point stations
 * (side 0: the nearest, 1: the other side's, held for the barrier only) */
static int covered(const struct fil_implicit *w, size_t i, int side, int j)
{
    int p = w->pattern_partner[side * w->n + i];
    return p >= 0 && abs(j - p) <= PARTNER_WINDOW - CLOSEST_REACH;
}

/* The stations whose rows station k's unknowns enter: k-BAND..k+BAND, the end
 * windows, the stations whose rule takes k as the partner and their
 * neighbours (their Delta is in the neighbours' tension rows), with the
 * barrier the window of k's own partner and one more each side (the
 * reaction's rows and their neighbours' tension rows), and for an
 * end with a partner p (the search's or its second, second_partner), when k
 * is that end or in p's window, the stations the end's push on the other
 * strand is spread on and one more each side (their force rows and their
 * neighbours' tension rows) and, for a second partner, the end's own rows
 * (the reverse lists hold them for the first). Runs BODY with `touched` set
 * to each, possibly more than once. */
#define FOR_TOUCHED(sim, k, BODY)                                                          \
    do {                                                                                   \
        const long M_ = (long)(sim)->M, k_ = (long)(k);                                    \
        long lo_ = k_ - BAND < 0 ? 0 : k_ - BAND, hi_ = k_ + BAND > M_ ? M_ : k_ + BAND;   \
        if (k_ < END_WINDOW) lo_ = 0;                                                      \
        if (k_ < END_WINDOW && hi_ < END_WINDOW - 1) hi_ = END_WINDOW - 1;                 \
        if (k_ > M_ - END_WINDOW) hi_ = M_;                                                \
        if (k_ > M_ - END_WINDOW && lo_ > M_ - END_WINDOW + 1) lo_ = M_ - END_WINDOW + 1;  \
        for (long i_ = lo_; i_ <= hi_; i_++) {                                             \
            long touched = i_;                                                             \
            BODY;                                                                          \
        }                                                                                  \
        const struct fil_implicit *w_ = (sim)->imp;                                        \
        for (int s_ = 0; (sim)->contact_barrier && s_ < 2; s_++) {                         \
            long p_ = w_->pattern_partner[(size_t)s_ * w_->n + (size_t)k_];                 \
            if (p_ < 0) continue;                                                          \
            long a_ = p_ - BARRIER_WINDOW - 1, b_ = p_ + BARRIER_WINDOW + 1;                 \
            for (long i_ = a_ < 0 ? 0 : a_; i_ <= b_ && i_ <= M_; i_++) {                  \
                long touched = i_;                                                         \
                BODY;                                                                      \
            }                                                                              \
        }                                                                                  \
        for (int r_ = w_->rev_start[k_]; r_ < w_->rev_start[k_ + 1]; r_++) {               \
            long j_ = w_->rev[r_];                                                         \
            for (long i_ = j_ > 0 ? j_ - 1 : 0; i_ <= j_ + 1 && i_ <= M_; i_++) {          \
                long touched = i_;                                                         \
                BODY;                                                                      \
            }                                                                              \
        }                                                                                  \
        for (int e_ = 0; e_ < 4 && !(sim)->contact_barrier; e_++) {                         \
            long t_ = e_ % 2 ? M_ : 0;                                                     \
            long p_ = e_ < 2 ? w_->pattern_partner[t_] : w_->pattern_second[e_ % 2];       \
            if (p_ < 0 || (k_ != t_ && labs(k_ - p_) > PARTNER_WINDOW)) continue;          \
            long r_ = PARTNER_WINDOW + 1 + (long)ceil(tip_spread(sim));                  \
            long a_ = p_ - r_, b_ = p_ + r_;                                               \
            for (long i_ = a_ < 0 ? 0 : a_; i_ <= b_ && i_ <= M_; i_++) {                  \
                long touched = i_;                                                         \
                BODY;                                                                      \
            }                                                                              \
            for (long i_ = t_ ? t_ - 1 : 0; e_ >= 2 && i_ <= t_ + 1 && i_ <= M_; i_++) {   \
                long touched = i_;                                                         \
                BODY;                                                                      \
            }                                                                              \
        }                                                                                  \
    } while (0)

/* The reverse lists: the stations j whose pattern partners' windows (of
 * window stations each side) hold station k, rev[rev_start[k] ..
 * rev_start[k+1]-1]. */
static void reverse_lists(struct fil_implicit *w, int window)
{
    const size_t n = w->n;
    memset(w->rev_start, 0, (n + 1) * sizeof(int));
    for (size_t q = 0; q < 2 * n; q++) {
        int p = w->pattern_partner[q];
        if (p < 0) continue;
        for (int k = p - window; k <= p + window; k++)
            if (k >= 0 && k < (int)n) w->rev_start[k + 1]++;
    }
    for (size_t k = 0; k < n; k++) w->rev_start[k + 1] += w->rev_start[k];
    for (size_t k = 0; k < n; k++) w->mark[k] = w->rev_start[k];
    for (size_t q = 0; q < 2 * n; q++) {
        int p = w->pattern_partner[q];
        if (p < 0) continue;
        for (int k = p - window; k <= p + window; k++)
            if (k >= 0 && k < (int)n) w->rev[w->mark[k]++] = (int)(q % n);
    }
}

/* Colours: greedy, a station takes the first colour none of whose stations
 * touches a row it touches (a bit set per row station, up to 64 colours,
 * then one colour each). FIL_ENOMEM or FIL_OK. */
/* Every row's colours in use gets one 64-bit word more. */
static int widen(unsigned long long **used, unsigned long long **busy, size_t n, size_t words)
{
    unsigned long long *wider = calloc(n * (words + 1), sizeof *wider);
    unsigned long long *b = realloc(*busy, (words + 1) * sizeof *b);
    if (b) *busy = b;
    if (!wider || !b) {
        free(wider);
        return 0;
    }
    for (size_t r = 0; r < n; r++) memcpy(wider + r * (words + 1), *used + r * words, words * sizeof *wider);
    free(*used);
    *used = wider;
    return 1;
}

static int colour_columns(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    const size_t n = w->n;
    /* each row's colours in use, in words of 64 bits, a word more when a
     * column finds all of them busy (three strands in contact: a colour
     * of its own past 64, as before, made the differences O(n^2)) */
    size_t words = 1;
    unsigned long long *used = calloc(n, sizeof *used), *busy = calloc(1, sizeof *busy);
    int ok = used && busy;
    w->ncolor = 0;
    for (size_t k = 0; ok && k < n; k++) {
        memset(busy, 0, words * sizeof *busy);
        FOR_TOUCHED(sim, k, for (size_t q = 0; q < words; q++) busy[q] |= used[touched * words + q]);
        size_t c = 0;
        while (c < 64 * words && (busy[c / 64] >> (c % 64) & 1ull)) c++;
        if (c == 64 * words && !(ok = widen(&used, &busy, n, words++))) break;
        w->color[k] = (int)c;
        FOR_TOUCHED(sim, k, used[touched * words + c / 64] |= 1ull << (c % 64));
        if ((int)c + 1 > w->ncolor) w->ncolor = (int)c + 1;
    }
    free(used);
    free(busy);
    if (!ok) return FIL_ENOMEM;
    /* the stations of each colour in order, for the differences */
    int *start = w->colour_start, *next = w->colour_start + n + 1;
    memset(start, 0, ((size_t)w->ncolor + 1) * sizeof(int));
    for (size_t k = 0; k < n; k++) start[w->color[k] + 1]++;
    for (int c = 0; c < w->ncolor; c++) start[c + 1] += start[c];
    memcpy(next, start, (size_t)w->ncolor * sizeof(int));
    for (size_t k = 0; k < n; k++) w->by_colour[next[w->color[k]]++] = (int)k;
    return FIL_OK;
}

/* The stations a station's rows depend on, as the transpose of FOR_TOUCHED:
 * built as lists per column station, for the partners pattern_partner holds
 * (a restored checkpoint builds the pattern it had), and its colours and
 * symbolic analysis. */
static int pattern_from_partners(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    const size_t n = w->n;
    reverse_lists(w, sim->contact_barrier ? BARRIER_WINDOW : PARTNER_WINDOW);
    /* columns: for station k, each of its 3 unknowns has rows 3i..3i+2 for
     * every touched station i (deduplicated with a mark) */
    int nnz = 0;
    for (size_t i = 0; i < n; i++) w->mark[i] = -1;
    for (size_t k = 0; k < n; k++) {
        int cnt = 0, stamp = (int)k;
        FOR_TOUCHED(sim, k, if (w->mark[touched] != stamp) { w->mark[touched] = stamp; cnt++; });
        nnz += 3 * 3 * cnt;
    }
    if (nnz > w->cap) {
        int *Ai = realloc(w->Ai, (size_t)nnz * sizeof(int));
        if (!Ai) return FIL_ENOMEM;
        w->Ai = Ai;
        double *Ax = realloc(w->Ax, (size_t)nnz * sizeof(double));
        if (!Ax) return FIL_ENOMEM;
        w->Ax = Ax;
        w->cap = nnz;
    }
    int pos = 0;
    for (size_t i = 0; i < n; i++) w->mark[i] = -1;
    for (size_t k = 0; k < n; k++) {
        /* the touched stations in ascending order: the band, then the
         * contact rows, sorted by insertion (a handful) */
        int *list = w->list, cnt = 0, stamp = (int)k;
        FOR_TOUCHED(sim, k, if (w->mark[touched] != stamp) {
            w->mark[touched] = stamp;
            int at = cnt++;
            while (at > 0 && list[at - 1] > touched) { list[at] = list[at - 1]; at--; }
            list[at] = (int)touched;
        });
        for (int c = 0; c < 3; c++) {
            w->Ap[3 * k + c] = pos;
            for (int t = 0; t < cnt; t++)
                for (int r = 0; r < 3; r++) w->Ai[pos++] = 3 * list[t] + r;
        }
    }
    w->Ap[3 * n] = pos;
    w->nnz = pos;
    if (colour_columns(sim)) return FIL_ENOMEM;
    w->have_pattern = 1;
    if (w->num) klu_free_numeric(&w->num, &w->common);
    if (w->sym) klu_free_symbolic(&w->sym, &w->common);
    w->sym = klu_analyze((int)w->nz, w->Ap, w->Ai, &w->common);
    return w->sym ? FIL_OK : FIL_ENUMERIC;
}

static int second_covered(const struct fil_implicit *w, int e)
{
    int j = w->second[e], p = w->pattern_second[e];
    return j < 0 || (p >= 0 && abs(j - p) <= PARTNER_WINDOW - CLOSEST_REACH);
}

/* The pattern brought up to date with the current partners. */
static int build_pattern(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    for (size_t i = 0; i < w->n; i++) {
        int j = partner_of(sim, i), o = sim->contact_barrier ? other_of(sim, i) : -1;
        if (j >= 0 && !covered(w, i, 0, j)) w->pattern_partner[i] = j;
        if (o >= 0 && !covered(w, i, 1, o)) w->pattern_partner[w->n + i] = o;
    }
    for (int e = 0; e < 2; e++)
        if (!second_covered(w, e)) w->pattern_second[e] = w->second[e];
    return pattern_from_partners(sim);
}

static int pattern_current(const fil_sim *sim)
{
    const struct fil_implicit *w = sim->imp;
    if (!w->have_pattern) return 0;
    for (size_t i = 0; i < w->n; i++) {
        int j = partner_of(sim, i), o = sim->contact_barrier ? other_of(sim, i) : -1;
        if ((j >= 0 && !covered(w, i, 0, j)) || (o >= 0 && !covered(w, i, 1, o))) return 0;
    }
    return second_covered(w, 0) && second_covered(w, 1);
}

/* The scale of the tension unknowns at the iterate: at least 1. */
static double tension_scale(const struct fil_implicit *w)
{
    double S_scale = 1.0;
    for (size_t i = 0; i < w->n; i++) S_scale = fmax(S_scale, fabs(w->z[3 * i + 2]));
    return S_scale;
}

/* J = dR/dz at w->z (R0 = R(z) given) by grouped forward differences, on
 * the pattern of the current partners. */
static int jacobian(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    if (!pattern_current(sim)) {
        int rc = build_pattern(sim);
        if (rc) return rc;
    }
    const double S_scale = tension_scale(w);
    /* The residual is linear in S but quadratic in the curvature terms of
     * eq. filten (4 x_ss.x_ssss + 3 |x_sss|^2): a forward difference of
     * step e in x errs by about e/h^2 relatively, 2e-3 at the usual
     * sqrt(eps) and M = 400, which the coupled tension in contact (a gain
     * near -1, sim.c) amplified into a Newton contraction of only 0.5.
     * X_STEP h^2 keeps that error at 1e-5, well above rounding. */
    const double x_step = X_STEP * sim->h * sim->h;
    memcpy(w->zp, w->z, w->nz * sizeof(double));
    for (int col = 0; col < w->ncolor; col++) {
        const int *first = w->by_colour + w->colour_start[col];
        const int *last = w->by_colour + w->colour_start[col + 1];
        for (int c = 0; c < 3; c++) {
            for (const int *q = first; q < last; q++) {
                const size_t k = (size_t)*q;
                double *v = &w->zp[3 * k + c];
                double e = c == 2 ? ROOT_EPS * fmax(fabs(*v), S_scale) : x_step;
                *v += e;
                w->dz[3 * k + c] = *v - w->z[3 * k + c]; /* the step actually taken */
            }
            residual(sim, w->zp, w->R);
            for (const int *q = first; q < last; q++) {
                const size_t j = 3 * (size_t)*q + c;
                double e = w->dz[j];
                for (int p = w->Ap[j]; p < w->Ap[j + 1]; p++)
                    w->Ax[p] = (w->R[w->Ai[p]] - w->R0[w->Ai[p]]) / e;
                w->zp[j] = w->z[j];
            }
        }
    }
    w->jacobians++;
    w->krylov = 0;
    w->a0_J = w->a0;
    w->steps_J = 0;
    if (w->num) klu_free_numeric(&w->num, &w->common);
    w->num = klu_factor(w->Ap, w->Ai, w->Ax, w->sym, &w->common);
    return w->num ? FIL_OK : FIL_ENUMERIC;
}

/* The inner product of the Krylov norms, the tension weighted by wS =
 * 1/S_scale: positions are of order the length, the tension of order
 * S_scale. */
static double krylov_dot(const double *a, const double *b, size_t nz, double wS)
{
    double pos = 0.0, ten = 0.0;
    for (size_t j = 0; j < nz; j += 3) {
        pos += a[j] * b[j] + a[j + 1] * b[j + 1];
        ten += a[j + 2] * b[j + 2];
    }
    return pos + wS * wS * ten;
}

/* GMRES on P^-1 J(z) dz = P^-1 (-R(z)), P the kept factors, J(z) v by
 * a forward difference of the residual along v (steps as jacobian()'s):
 * on entry w->R0 is R(z) and w->dz the chord P^-1 (-R); on success w->dz
 * is the update, on failure (KRYLOV_MAX iterations, or a product that
 * is not finite) w->dz is the chord again. Returns 1 on success. */
static int newton_krylov(fil_sim *sim, double S_scale)
{
    struct fil_implicit *w = sim->imp;
    const size_t nz = w->nz, m = KRYLOV_MAX;
    const double wS = 1.0 / S_scale, x_step = X_STEP * sim->h * sim->h;
    double *H = w->H, *cs = H + (m + 1) * m, *sn = cs + m + 1, *g = sn + m + 1;
    double beta = sqrt(krylov_dot(w->dz, w->dz, nz, wS));
    if (!(beta > 0.0) || !isfinite(beta)) return 0;
    for (size_t j = 0; j < nz; j++) w->V[j] = w->dz[j] / beta;
    memset(g, 0, (m + 1) * sizeof *g);
    g[0] = beta;
    size_t k = 0;
    int done = 0;
    while (k < m && !done) {
        double *v = w->V + k * nz, *t = w->V + (k + 1) * nz;
        double big_x = 0.0, big_S = 0.0;
        for (size_t j = 0; j < nz; j++) {
            if (j % 3 == 2) big_S = fmax(big_S, fabs(v[j]));
            else big_x = fmax(big_x, fabs(v[j]));
        }
        double e = fmin(big_x > 0.0 ? x_step / big_x : INFINITY,
                        big_S > 0.0 ? ROOT_EPS * S_scale / big_S : INFINITY);
        for (size_t j = 0; j < nz; j++) w->zp[j] = w->z[j] + e * v[j];
        residual(sim, w->zp, w->R);
        for (size_t j = 0; j < nz; j++) t[j] = (w->R[j] - w->R0[j]) / e;
        if (!klu_solve(w->sym, w->num, (int)nz, 1, t, &w->common)) return 0;
        double *h = H + k; /* column k, stride m */
        for (size_t i = 0; i <= k; i++) { /* modified Gram-Schmidt */
            double hik = krylov_dot(t, w->V + i * nz, nz, wS);
            h[i * m] = hik;
            for (size_t j = 0; j < nz; j++) t[j] -= hik * w->V[i * nz + j];
        }
        double hn = sqrt(krylov_dot(t, t, nz, wS));
        if (!isfinite(hn)) return 0;
        for (size_t i = 0; i < k; i++) { /* the earlier rotations */
            double a = h[i * m], b = h[(i + 1) * m];
            h[i * m] = cs[i] * a + sn[i] * b;
            h[(i + 1) * m] = -sn[i] * a + cs[i] * b;
        }
        double r = hypot(h[k * m], hn);
        cs[k] = r > 0.0 ? h[k * m] / r : 1.0;
        sn[k] = r > 0.0 ? hn / r : 0.0;
        h[k * m] = r;
        g[k + 1] = -sn[k] * g[k];
        g[k] *= cs[k];
        k++;
        done = fabs(g[k]) <= KRYLOV_TOL * beta || hn == 0.0;
        if (!done && hn > 0.0)
            for (size_t j = 0; j < nz; j++) t[j] /= hn;
    }
    if (!done) return 0;
    for (size_t i = k; i-- > 0;) { /* back substitution: the coefficients into g */
        for (size_t q = i + 1; q < k; q++) g[i] -= H[i * m + q] * g[q];
        g[i] /= H[i * m + i];
    }
    memset(w->dz, 0, nz * sizeof(double));
    for (size_t i = 0; i < k; i++)
        for (size_t j = 0; j < nz; j++) w->dz[j] += g[i] * w->V[i * nz + j];
    return 1;
}

/* How far along the update dz (interleaved as z) from the positions (X, Y)
 * Newton may go with the barrier: FIL_BARRIER_CCD_KEEP of the way to the
 * first contact of two strands' cores, or 1 (barrier.c). No iterate then
 * has strands inside each other, where the barrier has no value, and none
 * passes through a strand between two iterates. */
static double barrier_bound(fil_sim *sim, const double *X, const double *Y, const double *dz)
{
    struct fil_implicit *w = sim->imp;
    for (size_t i = 0; i < w->n; i++) {
        w->dX[i] = dz[3 * i];
        w->dY[i] = dz[3 * i + 1];
    }
    return fil_barrier_step_bound(&sim->barrier, X, Y, w->dX, w->dY, sim->M, sim->partner,
                                  sim->partner_other, w->Xw, w->Yw);
}

/* Each tension row's penalty, from the derivatives fil_sim_derivatives last
 * computed (BETA_BEND). */
static void row_penalties(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    for (size_t i = 0; i <= sim->M; i++)
        w->beta_row[i] = fmax(sim->beta, BETA_BEND * fabs(bending_source(sim, i)));
}

/* The step's BDF2 coefficients (variable step, ratio w = dt/dt_prev), the
 * explicit force extrapolated to t_{n+1}, the history part of the
 * right-hand side, and the predictor (x and S extrapolated) in w->z. */
static void step_setup(fil_sim *sim, double dt, double tol)
{
    struct fil_implicit *w = sim->imp;
    const size_t n = sim->M + 1;
    double a0, c1, c2, e1, e2, w_ = 0.0;
    if (sim->history == 0 || sim->kT > 0.0) { /* a noisy run's steps are backward Euler */
        a0 = c1 = 1.0 / dt;
        c2 = 0.0;
        e1 = 1.0;
        e2 = 0.0;
    } else {
        w_ = dt / sim->dt_prev;
        a0 = (1.0 + 2.0 * w_) / ((1.0 + w_) * dt);
        c1 = (1.0 + w_) / dt;
        c2 = -w_ * w_ / ((1.0 + w_) * dt);
        e1 = 1.0 + w_;
        e2 = -w_;
    }
    w->a0 = a0;
    w->F = fil_force_at(&sim->force, sim->t + dt);
    w->second[0] = second_partner(sim, 0);
    w->second[1] = second_partner(sim, sim->M);
    w->tol = tol;
    for (size_t i = 0; i < n; i++) {
        w->Ex[i] = e1 * sim->Nx[i] + e2 * sim->Nxo[i];
        w->Ey[i] = e1 * sim->Ny[i] + e2 * sim->Nyo[i];
        w->b[i] = c1 * sim->x[i] + c2 * sim->xo[i];
        w->b[n + i] = c1 * sim->y[i] + c2 * sim->yo[i];
    }
    fil_fd_apply(&sim->fd, 1, w->Ex, w->Exs);
    fil_fd_apply(&sim->fd, 1, w->Ey, w->Eys);
    if (sim->kT > 0.0) fil_thermal_force(sim, dt);
    for (size_t i = 0; i < n; i++) {
        w->z[3 * i] = (1.0 + w_) * sim->x[i] - w_ * sim->xo[i];
        w->z[3 * i + 1] = (1.0 + w_) * sim->y[i] - w_ * sim->yo[i];
        w->z[3 * i + 2] = w->Sp[i] = (1.0 + w_) * sim->S[i] - w_ * sim->So[i];
    }
    fil_fd_apply(&sim->fd, 1, w->Sp, w->Sps);
    if (sim->contact_barrier) { /* a predictor inside the core: back along the way from x^n */
        for (size_t i = 0; i < n; i++) {
            w->dz[3 * i] = w->z[3 * i] - sim->x[i];
            w->dz[3 * i + 1] = w->z[3 * i + 1] - sim->y[i];
        }
        double a = barrier_bound(sim, sim->x, sim->y, w->dz);
        for (size_t i = 0; a < 1.0 && i < n; i++) {
            w->z[3 * i] = sim->x[i] + a * w->dz[3 * i];
            w->z[3 * i + 1] = sim->y[i] + a * w->dz[3 * i + 1];
        }
    }
    unpack(sim, w->z);
    row_penalties(sim);
}

/* A Jacobian formed at the iterate w->z. A factorisation that fails (a
 * singular Jacobian) is FIL_ENUMERIC without a message: the step's Newton
 * has failed, and a shorter step is tried, as SUNDIALS treats a failed
 * linear setup (the default grid's Omega = 3000, F = 100 sine with the
 * barrier ended on it at t = 8.78e-5). */
static int jacobian_here(fil_sim *sim, fil_error *err)
{
    struct fil_implicit *w = sim->imp;
    residual(sim, w->z, w->R0);
    int rc = jacobian(sim);
    if (rc == FIL_ENUMERIC && w->sym) return rc;
    return rc ? fil_error_set(err, rc, "implicit: the Jacobian failed at t = %g", sim->t) : FIL_OK;
}

/* The step is refused and the next try forms a new Jacobian. */
static int newton_failed(struct fil_implicit *w)
{
    w->a0_J = 0.0;
    return FIL_OK;
}

int fil_implicit_solve(fil_sim *sim, double dt, double tol, int *converged, fil_error *err)
{
    *converged = 0;
    struct fil_implicit *w = sim->imp;
    const size_t n = sim->M + 1;
    step_setup(sim, dt, tol);
    int fresh = 0, rc; /* Jacobians formed in this step */
    /* a noisy step moves every station at random: the last step's Jacobian
     * is stale, and its chord diverged at one step in ten */
    if (w->a0_J == 0.0 || fabs(w->a0 / w->a0_J - 1.0) > A0_DRIFT || w->steps_J >= REUSE_STEPS || sim->kT > 0.0) {
        if ((rc = jacobian_here(sim, err))) return rc == FIL_ENUMERIC ? newton_failed(w) : rc;
        fresh = 1;
    }
    double prev = INFINITY;
    w->krylov = 0;
    for (int its_J = 1;; its_J++) { /* its_J: iterations on the Jacobian in hand */
        residual(sim, w->z, w->R0);
        for (size_t j = 0; j < w->nz; j++) w->dz[j] = -w->R0[j];
        if (!klu_solve(w->sym, w->num, (int)w->nz, 1, w->dz, &w->common))
            return fil_error_set(err, FIL_ENUMERIC, "implicit: KLU solve failed");
        if (w->krylov && !newton_krylov(sim, tension_scale(w))) {
            if (fresh >= NEWTON_REFORM) break;
            if ((rc = jacobian_here(sim, err))) return rc == FIL_ENUMERIC ? newton_failed(w) : rc;
            fresh++;
            prev = INFINITY;
            its_J = 0;
            continue;
        }
        double cap = 1.0;
        if (sim->contact_barrier) {
            for (size_t i = 0; i < n; i++) { /* the iterate's positions (gx, gy are free) */
                w->gx[i] = w->z[3 * i];
                w->gy[i] = w->z[3 * i + 1];
            }
            cap = barrier_bound(sim, w->gx, w->gy, w->dz);
            if (cap < 1.0)
                for (size_t j = 0; j < w->nz; j++) w->dz[j] *= cap;
        }
        double acc = 0.0;
        for (size_t j = 0; j < w->nz; j++) {
            w->z[j] += w->dz[j];
            if (j % 3 != 2) acc += w->dz[j] * w->dz[j];
        }
        w->newton_iterations++;
        double upd = sqrt(acc / (double)n), rate = upd / prev;
        int first = prev == INFINITY;
        /* the error left after this update, for a contraction by rate */
        double left = first ? upd : upd * rate / (1.0 - fmin(rate, 0.9));
        if (isfinite(upd) && cap == 1.0 && left <= NEWTON_TOL * tol) {
            for (size_t i = 0; i < n; i++) {
                sim->bx[i] = w->z[3 * i];
                sim->by[i] = w->z[3 * i + 1];
            }
            w->steps_J++;
            *converged = 1;
            return FIL_OK;
        }
        if (!isfinite(upd) || (!first && rate > NEWTON_DIVERGE)) {
            /* With the barrier a chord formed before the strands closed in
             * misses the barrier's stiffness and overshoots: back to the
             * iterate before the update, and on with GMRES there, or, when
             * it overshot too, a Jacobian formed there */
            if (!(sim->contact_barrier || sim->kT > 0.0) || !isfinite(upd) ||
                fresh >= NEWTON_REFORM)
                break;
            for (size_t j = 0; j < w->nz; j++) w->z[j] -= w->dz[j];
            prev = INFINITY;
            its_J = 0;
            if (!w->krylov) {
                w->krylov = 1;
                continue;
            }
            if ((rc = jacobian_here(sim, err))) return rc == FIL_ENUMERIC ? newton_failed(w) : rc;
            fresh++;
            continue;
        }
        if (its_J >= NEWTON_MAX ||
            (!first && rate > NEWTON_RATE &&
             upd * pow(rate, NEWTON_MAX - its_J) / (1.0 - rate) > NEWTON_TOL * tol)) {
            /* a chord that contracts too slowly (the Jacobian of the
             * contact rule changes fast with the gap, or its pattern
             * misses a partner that moved): with the barrier on with GMRES
             * on the kept factors, else (or when GMRES is slow too) a
             * Jacobian formed at this iterate */
            prev = INFINITY;
            its_J = 0;
            if (sim->contact_barrier && !w->krylov) {
                w->krylov = 1;
                continue;
            }
            if (fresh >= NEWTON_REFORM) break;
            if ((rc = jacobian_here(sim, err))) return rc == FIL_ENUMERIC ? newton_failed(w) : rc;
            fresh++;
            continue;
        }
        prev = upd;
    }
    return newton_failed(w);
}

void fil_implicit_rest_setup(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    const size_t n = sim->M + 1;
    w->a0 = 0.0; /* no time derivative: the motion rows are the forces alone */
    memset(w->b, 0, 2 * n * sizeof(double));
    w->F = fil_force_at(&sim->force, sim->t);
    w->second[0] = second_partner(sim, 0);
    w->second[1] = second_partner(sim, sim->M);
    memcpy(w->Sp, sim->S, n * sizeof(double));
    fil_fd_apply(&sim->fd, 1, w->Sp, w->Sps);
    fil_sim_derivatives(sim, sim->x, sim->y);
    row_penalties(sim);
}

void fil_implicit_rest_residual(fil_sim *sim, const double *z, double *R)
{
    struct fil_implicit *w = sim->imp;
    const size_t n = sim->M + 1;
    unpack(sim, z);
    if (sim->omega != 0.0) {
        fil_kernel_apply(&sim->kernel, w->X, w->Y, sim->xs, sim->ys, sim->xss, sim->yss, w->Ex,
                         w->Ey);
        for (size_t i = 0; i < n; i++) {
            w->Ex[i] *= sim->omega;
            w->Ey[i] *= sim->omega;
        }
    } else {
        memset(w->Ex, 0, n * sizeof(double));
        memset(w->Ey, 0, n * sizeof(double));
    }
    fil_fd_apply(&sim->fd, 1, w->Ex, w->Exs);
    fil_fd_apply(&sim->fd, 1, w->Ey, w->Eys);
    residual(sim, z, R);
}

void fil_implicit_commit(fil_sim *sim)
{
    struct fil_implicit *w = sim->imp;
    const size_t n = sim->M + 1;
    /* fil_sim_forces solved the tension of the new state from eq. filten
     * with K at t_{n+1}; Newton's S, with K*, is the one the step used */
    for (size_t i = 0; i < n; i++) sim->S[i] = w->z[3 * i + 2];
    fil_implicit_explicit_part(sim);
}

void fil_implicit_explicit_part(fil_sim *sim)
{
    const size_t n = sim->M + 1;
    const double omega = sim->omega, *C = sim->kernel.C;
    const int kicking = sim->t < sim->kick.until && sim->kick.force != 0.0;
    for (size_t i = 0; i < n; i++) {
        sim->T[i] = sim->S[i] - omega * C[i];
        sim->Nx[i] = omega != 0.0 ? omega * sim->Kx[i] : 0.0;
        sim->Ny[i] = omega != 0.0 ? omega * sim->Ky[i] : 0.0;
        if (kicking) {
            sim->Nx[i] += sim->kick_fx[i];
            sim->Ny[i] += sim->kick_fy[i];
        }
    }
}

void fil_implicit_stats(const fil_sim *sim, long *iterations, long *jacobians)
{
    const struct fil_implicit *w = sim->imp;
    *iterations = w ? w->newton_iterations : 0;
    *jacobians = w ? w->jacobians : 0;
}

void fil_implicit_kept_state(fil_sim *sim, fil_implicit_kept *k)
{
    struct fil_implicit *w = sim->imp;
    k->n = w->n;
    k->pattern_partner = w->pattern_partner;
    k->pattern_other = w->pattern_partner + w->n;
    k->pattern_second = w->pattern_second;
    k->have_pattern = &w->have_pattern;
    k->a0_J = &w->a0_J;
    k->steps_J = &w->steps_J;
    k->newton_iterations = &w->newton_iterations;
    k->jacobians = &w->jacobians;
    k->Ax = w->Ax;
    k->nnz = (size_t)w->nnz;
}

int fil_implicit_restore_pattern(fil_sim *sim, fil_error *err)
{
    struct fil_implicit *w = sim->imp;
    /* the partners index the pattern's lists: a file's are checked first */
    for (size_t q = 0; q < 2 * w->n; q++)
        if (w->pattern_partner[q] < -1 || w->pattern_partner[q] >= (int)w->n)
            return fil_error_set(err, FIL_EINVAL, "implicit: station %zu's pattern partner %d is "
                                 "off the grid of %zu stations", q % w->n, w->pattern_partner[q],
                                 w->n);
    for (int e = 0; e < 2; e++)
        if (w->pattern_second[e] < -1 || w->pattern_second[e] >= (int)w->n)
            return fil_error_set(err, FIL_EINVAL, "implicit: end %d's second pattern partner %d "
                                 "is off the grid of %zu stations", e, w->pattern_second[e], w->n);
    if (!w->have_pattern) return FIL_OK;
    int rc = pattern_from_partners(sim);
    return rc ? fil_error_set(err, rc, "implicit: the restored pattern failed") : FIL_OK;
}

int fil_implicit_refactor(fil_sim *sim, fil_error *err)
{
    struct fil_implicit *w = sim->imp;
    if (!w->have_pattern) {
        if (w->a0_J == 0.0) return FIL_OK;
        return fil_error_set(err, FIL_EINVAL, "implicit: a kept Jacobian without a pattern");
    }
    w->num = klu_factor(w->Ap, w->Ai, w->Ax, w->sym, &w->common);
    return w->num ? FIL_OK : fil_error_set(err, FIL_ENUMERIC, "implicit: the restored Jacobian "
                                           "failed to factorise");
}

int fil_implicit_colours(const fil_sim *sim) { return sim->imp->ncolor; }

double fil_implicit_pattern_leak(fil_sim *sim, double dt, double tol, size_t *row, size_t *col)
{
    struct fil_implicit *w = sim->imp;
    const size_t nz = w->nz;
    step_setup(sim, dt, tol);
    if (!pattern_current(sim) && build_pattern(sim)) return NAN;
    double *R0 = malloc(nz * sizeof *R0), *in = calloc(nz, sizeof *in), *out = calloc(nz, sizeof *out);
    size_t *out_col = calloc(nz, sizeof *out_col);
    char *held = calloc(nz, 1);
    if (!R0 || !in || !out || !out_col || !held) {
        free(R0), free(in), free(out), free(out_col), free(held);
        return NAN;
    }
    residual(sim, w->z, R0);
    const double x_step = X_STEP * sim->h * sim->h;
    for (size_t j = 0; j < nz; j++) {
        for (int p = w->Ap[j]; p < w->Ap[j + 1]; p++) held[w->Ai[p]] = 1;
        memcpy(w->zp, w->z, nz * sizeof(double));
        double e = j % 3 == 2 ? ROOT_EPS * fmax(fabs(w->z[j]), 1.0) : x_step;
        w->zp[j] += e;
        residual(sim, w->zp, w->R);
        for (size_t r = 0; r < nz; r++) {
            double d = fabs(w->R[r] - R0[r]) / e;
            if (held[r]) in[r] = fmax(in[r], d);
            else if (d > out[r]) out[r] = d, out_col[r] = j;
        }
        for (int p = w->Ap[j]; p < w->Ap[j + 1]; p++) held[w->Ai[p]] = 0;
    }
    double worst = 0.0;
    for (size_t r = 0; r < nz; r++)
        if (in[r] > 0.0 && out[r] / in[r] > worst) {
            worst = out[r] / in[r];
            *row = r;
            *col = out_col[r];
        }
    free(R0), free(in), free(out), free(out_col), free(held);
    return worst;
}
