/* Certified rests (docs/scene.md, "Rest and stability"): a detector of
 * candidate rests relative to the state's own motion, and a stability probe
 * that kicks each candidate and follows it.
 *
 * Detector. Every window of time (equilibrium.window, FIL_REST_WINDOW by
 * default: the scene's time unit here) the shape is compared with the shape
 * one window earlier (RMS distance after the best rigid superposition,
 * fil_shape_distance), which gives the shape's mean speed over each window.
 * A state relaxing exponentially at rate lambda = log(v0/v1)/dt (v0, v1 the
 * speeds of two windows dt apart) moves by v1/lambda more, so the state is a
 * candidate when that projected distance is below tol: a slow relaxation is
 * no rest, whatever its speed (Omega = 100 relaxes at rate 40 with a speed of
 * 0.6; its projected distance is the arc's own amplitude, 0.015). Of the
 * last two estimates of lambda the smaller is used: a sum of exponentials
 * slows down as its fast parts die, and the fast part alone promised rests
 * that were not there (Omega = 2000, F = 600). A growing or steadily
 * drifting state (v1 >= v0) is never a candidate, unless it moved less than
 * the noise floor tol/100 over the window: zipped contacts chatter by 1e-6
 * at any lag (Fig. 5a's accordion at standard, measured between t = 4e-4
 * and 1e-3), so the speeds of a true rest are noise.
 *
 * Probe. The candidate is kicked by a smooth random normal body force for
 * KICK_WINDOWS windows (modes cos(n pi s), n = 1..FIL_KICK_MODES, weights 1/n,
 * reproducible from the run's seed and the probe's number), through the
 * dynamics, so that the tension keeps it inextensible and the contact rule
 * holds zipped strands apart: a kick of the positions pushed strands 2
 * epsilon apart into each other and collapsed the step (Fig. 5a, t = 3.8e-4).
 * The force would move a free filament by `probe`; stiff directions take
 * less, and the kick achieved, d_kick, is measured when it ends. The run
 * follows the kicked state: beyond PROBE_ESCAPE d_kick from the rest it has
 * escaped and goes on; after the probe's time it is stable when back within
 * PROBE_RETURN d_kick, and followed for as long again while it comes closer, up
 * to PROBE_EXTEND times; moving away, or not back by then, it has escaped.
 * The probe's time is PROBE_EFOLDS times the slowest time that decides,
 * from the linear theory out of contact (probe_rate), PROBE_MIN_WINDOWS
 * windows in contact. */
#include "fil_internal.h"

#include <gsl/gsl_rng.h>
#include <gsl/gsl_randist.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define REST_NOISE 1e-2 /* the noise floor, in units of tol */
/* The kick lasts KICK_WINDOWS windows (1e-5 at the default): short beside
 * the probe, long beside a step in contact, so that the contact rule
 * regularises it like any other force. */
#define KICK_WINDOWS 0.2
/* a kick that moved the shape by less than this (in units of `kick`) is
 * judged as if it had moved it this far: the chatter of contacts is 1e-6 */
#define KICK_FLOOR 0.05
enum { PROBE_OFF, PROBE_KICKING, PROBE_FOLLOWING };
#define PROBE_ESCAPE 5.0
/* Back within this fraction of the kick: stable. A saddle's kicked state
 * first comes closer, as its stable parts die, then leaves along the unstable
 * part, of a size c d_kick (c the kick's share of it): at one half the
 * hairpin's racquet at Omega = 1500, F = 100 passed 5e-5 after its kick and
 * was certified, while run on it folds into an accordion of two loops
 * (tools/audit). Three e-foldings of the probe's time bring a stable state
 * to 0.05. */
#define PROBE_RETURN 0.1
#define PROBE_EFOLDS 3.0
#define PROBE_MIN_WINDOWS 1.0
#define PROBE_MAX 1e-2
#define PROBE_EXTEND 8
/* docs/validation.md, section 5: the free filament's arc mode grows at
 * 4.6 (Omega - 109.9) at F = 0 (measured at M = 100 and 200) */
#define FREE_ARC_SLOPE 4.6
#define FREE_ARC_OMEGA 109.9

double fil_shape_distance(const double *ax_, const double *ay_, const double *bx_,
                          const double *by_, size_t n)
{
    double ax = 0, ay = 0, bx = 0, by = 0;
    for (size_t i = 0; i < n; i++) {
        ax += ax_[i];
        ay += ay_[i];
        bx += bx_[i];
        by += by_[i];
    }
    ax /= (double)n;
    ay /= (double)n;
    bx /= (double)n;
    by /= (double)n;
    double dot = 0, cross = 0;
    for (size_t i = 0; i < n; i++) {
        double u = ax_[i] - ax, v = ay_[i] - ay, p = bx_[i] - bx, q = by_[i] - by;
        dot += u * p + v * q;
        cross += u * q - v * p;
    }
    double th = atan2(cross, dot), c = cos(th), s = sin(th), acc = 0;
    for (size_t i = 0; i < n; i++) {
        double u = ax_[i] - ax, v = ay_[i] - ay;
        double ex = c * u - s * v - (bx_[i] - bx), ey = s * u + c * v - (by_[i] - by);
        acc += ex * ex + ey * ey;
    }
    return sqrt(acc / (double)n);
}

int fil_rest_init(fil_rest *r, const fil_scene *sc, size_t M_max, fil_error *err)
{
    memset(r, 0, sizeof *r);
    r->tol = sc->equilibrium_tol;
    r->kick = sc->equilibrium_probe;
    r->omega = sc->omega;
    r->seed = sc->seed;
    r->window = sc->equilibrium_window;
    r->spectrum = sc->equilibrium_spectrum;
    r->growth = NAN;
    r->unstable = -1;
    /* zeroed: a checkpoint stores the shapes before the first probe sets them */
    r->buf = calloc(6 * (M_max + 1), sizeof(double));
    if (!r->buf) return fil_error_set(err, FIL_ENOMEM, "rest: out of memory");
    r->n_max = M_max + 1;
    return FIL_OK;
}

void fil_rest_free(fil_rest *r)
{
    free(r->buf);
    r->buf = NULL;
}

static double *win_x(fil_rest *r) { return r->buf; }
static double *win_y(fil_rest *r) { return r->buf + r->n_max; }
static double *rest_x(fil_rest *r) { return r->buf + 2 * r->n_max; }
static double *rest_y(fil_rest *r) { return r->buf + 3 * r->n_max; }

void fil_rest_restart(fil_rest *r, const fil_sim *sim)
{
    memcpy(win_x(r), sim->x, (sim->M + 1) * sizeof(double));
    memcpy(win_y(r), sim->y, (sim->M + 1) * sizeof(double));
    r->t_win = sim->t;
    r->v0 = -1.0;
    r->lambda0 = 0.0;
    r->M = sim->M;
}

int fil_rest_regrid(fil_rest *r, const fil_sim *sim, fil_error *err)
{
    if (r->probing && r->M != sim->M) {
        /* the rest shape follows the grid: the probe goes on across a remesh */
        double *tmp = r->buf + 4 * r->n_max;
        memcpy(tmp, rest_x(r), (r->M + 1) * sizeof(double));
        memcpy(tmp + r->n_max, rest_y(r), (r->M + 1) * sizeof(double));
        int rc = fil_resample(tmp, r->M, rest_x(r), sim->M, err);
        if (!rc) rc = fil_resample(tmp + r->n_max, r->M, rest_y(r), sim->M, err);
        if (rc) return rc;
    }
    fil_rest_restart(r, sim);
    return FIL_OK;
}

/* The rate a probe must resolve, out of contact: the fastest growth, or
 * when nothing grows, the slowest decay, which sets how soon a kick comes
 * back. The growth is eq. dispersion's sigma* and the free filament's arc
 * mode, 4.6 (Omega - 109.9) at F = 0 (docs/validation.md, section 5: its
 * value at Omega = 0, -506, is the free-free beam's lambda_1^4 = 500.6);
 * a pull F adds the decay F lambda_1^2 of the arc's tension (eq. dispersion's
 * F k^2 at k = lambda_1). 0 in contact: PROBE_MIN_WINDOWS. */
static double probe_rate(const fil_rest *r, double force, int in_contact)
{
    if (in_contact) return 0.0;
    double grow = 0.0, l1 = fil_beam_lambda(1);
    fil_linear lin;
    if (r->omega > 0 && fil_linear_analyse(r->omega, force, &lin, NULL) == FIL_OK && lin.unstable)
        grow = lin.sigma_star;
    double arc = FREE_ARC_SLOPE * (r->omega - FREE_ARC_OMEGA) - force * l1 * l1;
    if (arc > grow) grow = arc;
    return grow > 0.0 ? grow : -arc;
}

/* The kick: the normal body force of fil_sim's kick, phi(s) = sum_k c_k
 * cos(k pi s) with c_k ~ N(0, 1)/k, for KICK_WINDOWS windows, of a size that would move
 * a free, force-free filament by `kick` in RMS. */
static int start_kick(fil_rest *r, fil_sim *sim)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!rng) return FIL_ENOMEM;
    gsl_rng_set(rng, (unsigned long)r->seed * 1000003UL + (unsigned long)r->n_probes + 1UL);
    for (int k = 0; k < FIL_KICK_MODES; k++) sim->kick.c[k] = gsl_ran_gaussian(rng, 1.0) / (k + 1);
    gsl_rng_free(rng);
    /* int_0^1 phi^2 ds = sum_k c_k^2 / 2: the cosines are orthogonal */
    double acc = 0.0;
    for (int k = 0; k < FIL_KICK_MODES; k++) acc += 0.5 * sim->kick.c[k] * sim->kick.c[k];
    const double kick_time = KICK_WINDOWS * r->window;
    sim->kick.force = r->kick / (kick_time * sqrt(acc));
    sim->kick.until = sim->t + kick_time;
    return FIL_OK;
}

/* Records the probe that ends now. */
static void probe_end(fil_rest *r, const fil_sim *sim, int outcome, double d)
{
    r->probing = 0;
    r->last.t = r->t_kick;
    r->last.duration = sim->t - r->t_kick;
    r->last.amplitude = r->d_kick;
    r->last.distance = d;
    r->last.outcome = outcome;
    if (outcome == FIL_PROBE_ESCAPED) r->n_escapes++;
    fil_rest_restart(r, sim);
}

int fil_rest_close(fil_rest *r, const fil_sim *sim)
{
    if (!r->probing) return 0;
    double d = fil_shape_distance(rest_x(r), rest_y(r), sim->x, sim->y, sim->M + 1);
    if (r->probing == PROBE_KICKING) r->d_kick = d; /* the kick so far */
    probe_end(r, sim, FIL_PROBE_OPEN, d);
    return 1;
}

/* The spectrum at a candidate rest (docs/spectrum.md): its leading rate and
 * unstable count into r, and at a saddle the state kicked along the
 * leading unstable mode by `kick` (RMS; the mode's sign as computed) and
 * restarted there, *saddle = 1. A kick of the positions is safe here where
 * the random probe's was not: the mode is the linearised dynamics' own,
 * consistent with the constraints and the contacts to first order. */
static int spectrum_at(fil_rest *r, fil_sim *sim, const fil_scene *sc, int *saddle,
                       fil_error *err)
{
    fil_spectrum sp;
    *saddle = 0;
    int rc = fil_spectrum_compute(sim, &sp, err);
    if (rc) return rc;
    r->growth = sp.growth;
    r->unstable = sp.unstable;
    const size_t n = sim->M + 1;
    double *x = sp.unstable > 0 ? malloc(2 * n * sizeof(double)) : NULL;
    if (sp.unstable > 0 && !x) rc = fil_error_set(err, FIL_ENOMEM, "rest: out of memory");
    if (x) {
        for (size_t i = 0; i < n; i++) {
            x[i] = sim->x[i] + r->kick * sp.vx[i];
            x[n + i] = sim->y[i] + r->kick * sp.vy[i];
        }
        rc = fil_sim_restart(sim, sc, x, x + n, sim->M, err);
        free(x);
        if (!rc) {
            r->n_saddles++;
            r->at_saddle = *saddle = 1;
            fil_rest_restart(r, sim);
        }
    }
    fil_spectrum_free(&sp);
    return rc;
}

/* The candidate kicked and followed (the stability probe). */
static int start_probe(fil_rest *r, fil_sim *sim, const fil_scene *sc, int in_contact,
                       int *verdict, fil_error *err)
{
    const size_t n = sim->M + 1;
    memcpy(rest_x(r), sim->x, n * sizeof(double));
    memcpy(rest_y(r), sim->y, n * sizeof(double));
    if (start_kick(r, sim)) return fil_error_set(err, FIL_ENOMEM, "rest: out of memory");
    double rate = probe_rate(r, fil_force_at(&sc->force, sim->t), in_contact);
    r->probe_len0 = rate > 0 ? PROBE_EFOLDS / rate : 0.0;
    const double probe_min = PROBE_MIN_WINDOWS * r->window;
    if (r->probe_len0 < probe_min) r->probe_len0 = probe_min;
    if (r->probe_len0 > PROBE_MAX) r->probe_len0 = PROBE_MAX;
    r->probe_len = r->probe_len0;
    r->d_check = INFINITY;
    r->extended = 0;
    r->t_kick = sim->t;
    r->probing = PROBE_KICKING;
    r->n_probes++;
    r->M = sim->M;
    *verdict = FIL_REST_PROBING;
    return FIL_OK;
}

int fil_rest_check(fil_rest *r, fil_sim *sim, const fil_scene *sc, int in_contact,
                   int *verdict, fil_error *err)
{
    *verdict = FIL_REST_NONE;
    const size_t n = sim->M + 1;
    const double t_tol = 1e-9 * r->window;
    if (r->probing == PROBE_KICKING) {
        /* the kick as it came out: stiff directions took less than `kick` */
        if (sim->t < sim->kick.until) return FIL_OK;
        r->d_kick = fil_shape_distance(rest_x(r), rest_y(r), sim->x, sim->y, n);
        if (r->d_kick < KICK_FLOOR * r->kick) r->d_kick = KICK_FLOOR * r->kick;
        r->probing = PROBE_FOLLOWING;
        return FIL_OK;
    }
    if (r->probing == PROBE_FOLLOWING) {
        double d = fil_shape_distance(rest_x(r), rest_y(r), sim->x, sim->y, n);
        if (d > PROBE_ESCAPE * r->d_kick) {
            probe_end(r, sim, FIL_PROBE_ESCAPED, d);
            *verdict = FIL_REST_ESCAPED;
            return FIL_OK;
        }
        if (sim->t - r->t_kick < r->probe_len - t_tol) return FIL_OK;
        if (d <= PROBE_RETURN * r->d_kick) {
            probe_end(r, sim, FIL_PROBE_STABLE, d);
            *verdict = FIL_REST_STABLE;
            return FIL_OK;
        }
        /* still on its way back: followed while it comes closer */
        if (d > r->d_check || r->extended >= PROBE_EXTEND) {
            probe_end(r, sim, FIL_PROBE_ESCAPED, d);
            *verdict = FIL_REST_ESCAPED;
            return FIL_OK;
        }
        r->extended++;
        r->d_check = d;
        r->probe_len += r->probe_len0;
        return FIL_OK;
    }
    if (sim->t - r->t_win < r->window - t_tol) return FIL_OK;
    const double W = sim->t - r->t_win;
    const double D = fil_shape_distance(win_x(r), win_y(r), sim->x, sim->y, n), v = D / W;
    memcpy(win_x(r), sim->x, n * sizeof(double));
    memcpy(win_y(r), sim->y, n * sizeof(double));
    const double v0 = r->v0, W0 = r->W0, lambda0 = r->lambda0;
    r->t_win = sim->t;
    r->v0 = v;
    r->W0 = W;
    r->lambda0 = v0 > 0.0 && v > 0.0 ? log(v0 / v) / (0.5 * (W0 + W)) : 0.0;
    double lambda = r->lambda0 > 0.0 && lambda0 > 0.0 ? fmin(r->lambda0, lambda0) : 0.0;
    int still = D < REST_NOISE * r->tol || (lambda > 0.0 && v / lambda < r->tol);
    if (!still) return FIL_OK;
    r->t_rest = sim->t;
    r->at_saddle = 0;
    if (r->spectrum) {
        int saddle, rc = spectrum_at(r, sim, sc, &saddle, err);
        if (rc) return rc;
        if (saddle) {
            *verdict = FIL_REST_SADDLE;
            return FIL_OK;
        }
    }
    if (r->kick == 0.0) {
        *verdict = FIL_REST_FOUND;
        return FIL_OK;
    }
    return start_probe(r, sim, sc, in_contact, verdict, err);
}
