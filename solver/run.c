/* The run loop: initial shape, time stepping, diagnostics, stopping rules. */
#include "fil_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A run is declared diverged when the stretch |1 - |x_s|| passes this: the
 * penalty keeps it near 1e-4 in healthy runs, so 0.2 means the scheme lost it. */
#define DIVERGED_STRETCH 0.2
/* Trace points per run at the least. */
#define TRACE_POINTS 1000

const char *fil_status_name(int status)
{
#define FIL_X(id, name) name,
    static const char *const names[FIL_NSTATUS] = {BASE_RUN_STATUSES(FIL_X)};
#undef FIL_X
    return status >= 0 && status < FIL_NSTATUS ? names[status] : "unknown";
}

/* Grows every array in `arrays` (element sizes `sizes`) to hold `need` items. */
static int grow(void **const *arrays, const size_t *sizes, size_t count, size_t *cap, size_t need)
{
    if (need <= *cap) return FIL_OK;
    size_t ncap = *cap ? 2 * *cap : 64;
    while (ncap < need) ncap *= 2;
    for (size_t a = 0; a < count; a++) {
        void *p = realloc(*arrays[a], ncap * sizes[a]);
        if (!p) return FIL_ENOMEM;
        *arrays[a] = p;
    }
    *cap = ncap;
    return FIL_OK;
}

/* u (n_snap rows of `width` values per station on the grid M) moved to the
 * grid M_new in place of the old array. */
static int regrid_rows(double **u, size_t rows, size_t width, size_t M, size_t M_new)
{
    const size_t n = M + 1, n_new = M_new + 1;
    if (rows == 0) return FIL_OK;
    double *out = malloc(rows * width * n_new * sizeof(double));
    double *col = malloc((n + n_new) * sizeof(double));
    int rc = out && col ? FIL_OK : FIL_ENOMEM;
    for (size_t k = 0; k < rows && !rc; k++)
        for (size_t c = 0; c < width && !rc; c++) {
            const double *row = *u + k * width * n;
            for (size_t i = 0; i < n; i++) col[i] = row[width * i + c];
            rc = fil_resample(col, M, col + n, M_new, NULL);
            for (size_t j = 0; j < n_new && !rc; j++) out[k * width * n_new + width * j + c] = col[n + j];
        }
    free(col);
    if (rc) {
        free(out);
        return rc;
    }
    free(*u);
    *u = out;
    return FIL_OK;
}

/* Snapshots share one grid, r->M, the finest the run has used: when the run
 * first refines, the snapshots before are resampled to the new grid once;
 * a state on a coarser grid than r->M is resampled to it. */
static int add_snapshot(fil_result *r, const fil_sim *sim)
{
    if (sim->M > r->M) {
        if (regrid_rows(&r->snap_xy, r->n_snap, 2, r->M, sim->M) ||
            regrid_rows(&r->snap_tension, r->n_snap, 1, r->M, sim->M))
            return FIL_ENOMEM;
        r->M = sim->M;
        r->cap_snap = r->n_snap;
    }
    const size_t n = r->M + 1;
    void **arrays[] = {(void **)&r->snap_step, (void **)&r->snap_t, (void **)&r->snap_xy,
                       (void **)&r->snap_tension};
    const size_t sizes[] = {sizeof(long), sizeof(double), 2 * n * sizeof(double),
                            n * sizeof(double)};
    if (grow(arrays, sizes, 4, &r->cap_snap, r->n_snap + 1)) return FIL_ENOMEM;
    size_t k = r->n_snap;
    double *xy = r->snap_xy + 2 * n * k, *T = r->snap_tension + n * k;
    if (sim->M == r->M) {
        for (size_t i = 0; i < n; i++) {
            xy[2 * i] = sim->x[i];
            xy[2 * i + 1] = sim->y[i];
        }
        memcpy(T, sim->T, n * sizeof(double));
    } else {
        double *buf = malloc(2 * n * sizeof(double));
        int rc = !buf || fil_resample(sim->x, sim->M, buf, r->M, NULL) ||
                 fil_resample(sim->y, sim->M, buf + n, r->M, NULL) ||
                 fil_resample(sim->T, sim->M, T, r->M, NULL);
        for (size_t i = 0; i < n && !rc; i++) {
            xy[2 * i] = buf[i];
            xy[2 * i + 1] = buf[n + i];
        }
        free(buf);
        if (rc) return FIL_ENOMEM;
    }
    r->snap_step[k] = sim->step;
    r->snap_t[k] = sim->t;
    r->n_snap++;
    return FIL_OK;
}

static int add_trace(fil_result *r, fil_sim *sim, double stretch, double dt)
{
    void **arrays[] = {(void **)&r->trace_step,   (void **)&r->trace_t,
                       (void **)&r->trace_energy, (void **)&r->trace_bending,
                       (void **)&r->trace_capillary, (void **)&r->trace_stretch,
                       (void **)&r->trace_dt};
    const size_t sizes[] = {sizeof(long), sizeof(double), sizeof(double), sizeof(double),
                            sizeof(double), sizeof(double), sizeof(double)};
    if (grow(arrays, sizes, 7, &r->cap_trace, r->n_trace + 1)) return FIL_ENOMEM;
    fil_energy e;
    fil_sim_energy(sim, &e);
    size_t k = r->n_trace++;
    r->trace_step[k] = sim->step;
    r->trace_t[k] = sim->t;
    r->trace_energy[k] = e.total;
    r->trace_bending[k] = e.bending;
    r->trace_capillary[k] = e.capillary;
    r->trace_stretch[k] = stretch;
    r->trace_dt[k] = dt;
    r->energy = e.total;
    r->energy_bending = e.bending;
    r->energy_capillary = e.capillary;
    r->energy_work = e.work;
    return FIL_OK;
}

void fil_result_free(fil_result *r)
{
    free(r->snap_step);
    free(r->snap_t);
    free(r->snap_xy);
    free(r->snap_tension);
    free(r->trace_step);
    free(r->trace_t);
    free(r->trace_energy);
    free(r->trace_bending);
    free(r->trace_capillary);
    free(r->trace_stretch);
    free(r->trace_dt);
    free(r->event_t);
    free(r->event_dt);
    free(r->event_M);
    free(r->probe_t);
    free(r->probe_duration);
    free(r->probe_amplitude);
    free(r->probe_distance);
    free(r->probe_outcome);
    fil_checkpoint_free(r->checkpoint);
    memset(r, 0, sizeof *r);
}

static int add_event(fil_result *r, double t, double dt, long M)
{
    void **arrays[] = {(void **)&r->event_t, (void **)&r->event_dt, (void **)&r->event_M};
    const size_t sizes[] = {sizeof(double), sizeof(double), sizeof(long)};
    if (grow(arrays, sizes, 3, &r->cap_events, r->n_events + 1)) return FIL_ENOMEM;
    r->event_t[r->n_events] = t;
    r->event_dt[r->n_events] = dt;
    r->event_M[r->n_events] = M;
    r->n_events++;
    return FIL_OK;
}

/* The start of the first force phase after t, or INFINITY. */
static double force_change_after(const fil_force_schedule *f, double t)
{
    for (int i = 0; i < f->n; i++)
        if (f->t_start[i] > t) return f->t_start[i];
    return INFINITY;
}

/* The step near contact (appendix A: "the timestep size is decreased"): the
 * regularised contact force is explicit and stiff, rate r = sim->contact_rate,
 * so dt <= scene.contact_step / r. It bounds every step, fixed or error
 * controlled. */
static double contact_step(const fil_sim *sim, const fil_scene *sc)
{
    return sim->contact_rate > 0 ? sc->contact_step / sim->contact_rate : INFINITY;
}

/* Step growth per step: a fixed step recovers from the contact limit by at
 * most FIXED_GROWTH, the error control by at most CONTROL_GROWTH; both are
 * inside the zero-stability bound 1 + sqrt(2) of variable-step BDF2, and the
 * smaller one keeps the fixed presets' steps as they were measured. */
#define FIXED_GROWTH 1.2
#define CONTROL_GROWTH 1.5

/* The error controller (resolution.tol): a PI controller on E = (local
 * error) / tol with the exponents of Gustafsson's (0.7 and 0.4 over the
 * order of the local error, 3), a safety factor, a step cut by at most
 * CONTROL_SHRINK on rejection, and no growth right after one. */
#define CONTROL_SAFETY 0.9
#define CONTROL_SHRINK 0.2
#define CONTROL_ALPHA (0.7 / 3.0)
#define CONTROL_BETA (0.4 / 3.0)
/* the error control starts from this fraction of the largest step: the two
 * first steps (backward Euler, then BDF2 without a predictor) have no
 * estimate, and CONTROL_GROWTH reaches the largest step in 17 steps */
#define CONTROL_FIRST 1e-3

/* Its state is fil_loop's E_prev and after_reject. */
/* The step after an accepted one with normalised error E (E <= 1). */
static double control_accept(fil_loop *c, double h, double E)
{
    E = fmax(E, 1e-10); /* an exact step gives no information on the next */
    double fac = CONTROL_SAFETY * pow(E, -CONTROL_ALPHA) * pow(c->E_prev, CONTROL_BETA);
    fac = fmin(fmax(fac, CONTROL_SHRINK), c->after_reject ? 1.0 : CONTROL_GROWTH);
    c->E_prev = E;
    c->after_reject = 0;
    return h * fac;
}

/* The step to retry after a rejected candidate with normalised error E > 1
 * (NaN: a candidate that blew up). */
static double control_reject(fil_loop *c, double h, double E)
{
    c->after_reject = 1;
    double fac = E > 1.0 ? CONTROL_SAFETY * pow(E, -1.0 / 3.0) : CONTROL_SHRINK;
    return h * fmax(fac, CONTROL_SHRINK);
}

/* The scene's step, capped at a fifth of the fastest physical time: the
 * growth time 1/sigma* of the most unstable mode (eq. dispersion at F = 0,
 * the worst case) and the tension time 1/|T|^2 with |T| <= F + Omega/2 (a
 * boundary layer of width |T|^-1/2 turns on the bending time of its width,
 * |T|^-2). The tension and the end conditions are explicit in time: a step
 * longer than these tore the filament (F = 1e4 at dt = 2e-8, Omega = 2e4 at
 * 1e-8). */
#define PHYSICAL_STEP_FRACTION 0.2
static double physical_step(const fil_scene *sc)
{
    double rate = 0.0, Fmax = 0.0;
    fil_linear lin;
    if (sc->omega > 0 && fil_linear_analyse(sc->omega, 0.0, &lin, NULL) == FIL_OK && lin.unstable)
        rate = lin.sigma_star;
    for (int i = 0; i < sc->force.n; i++)
        if (sc->force.force[i] > Fmax) Fmax = sc->force.force[i];
    double T = Fmax + 0.5 * sc->omega;
    if (T * T > rate) rate = T * T;
    double cap = rate > 0 ? PHYSICAL_STEP_FRACTION / rate : INFINITY;
    return sc->dt < cap ? sc->dt : cap;
}

/* Grid refinement near contact (scene.refine): the grid is refined when a
 * contact search finds two stations closer than REFINE_RANGE epsilon, where
 * the regularisation begins to act (its factor is 1 - 0.008 at p = 12), and
 * coarsened back once none has been that close for COARSEN_AFTER, so that a
 * pair hovering at the range does not remesh every step. Not at the search's
 * own range of 4 epsilon: a bend of radius below about 2.5 epsilon brings
 * stations 4 epsilon apart in arc length within it. Searches are skipped
 * only while no pair can be within 4 epsilon, so a skipped search is no
 * contact. */
#define REFINE_RANGE 3.0
#define COARSEN_AFTER 1e-5
static int in_contact(const fil_sim *sim)
{
    return sim->contact_nearest < REFINE_RANGE * sim->epsilon;
}

static size_t grid_wanted(const fil_sim *sim, size_t M_base, size_t M_contact, double t_near)
{
    if (sim->M < M_contact && in_contact(sim)) return M_contact;
    if (sim->M > M_base && !in_contact(sim) && sim->t - t_near >= COARSEN_AFTER) return M_base;
    return sim->M;
}

/* The step also resolves the tension time 1/|T|^2 of the tension the
 * filament has, which the scale F + Omega/2 of physical_step misses where
 * the shape itself makes it: a tight bend (T = 4600 on Fig. 5c's hairpin of
 * gap 0.1, 2e4 at gap 0.025; the hairpin of gap 0.05 tore at its first step
 * of 2e-8, the one of gap 0.1 stretched by 6%, 2.3% with this cap). */
static double tension_step(const fil_sim *sim)
{
    /* a comparison, not fmax: GCC keeps fmax a library call for its NaN
     * rule, 7% of a step in contact; a NaN tension is caught after the step */
    double T_max = 0.0;
    for (size_t i = 0; i <= sim->M; i++) {
        double a = fabs(sim->T[i]);
        if (a > T_max) T_max = a;
    }
    return T_max > 0 ? PHYSICAL_STEP_FRACTION / (T_max * T_max) : INFINITY;
}

static int finite_state(const fil_sim *sim)
{
    double acc = 0.0;
    for (size_t i = 0; i <= sim->M; i++) acc += sim->x[i] * 0.0 + sim->y[i] * 0.0;
    return acc == 0.0; /* NaN or Inf anywhere makes acc NaN */
}

static int add_probe(fil_result *r, const fil_probe *p)
{
    void **arrays[] = {(void **)&r->probe_t, (void **)&r->probe_duration,
                       (void **)&r->probe_amplitude, (void **)&r->probe_distance,
                       (void **)&r->probe_outcome};
    const size_t sizes[] = {sizeof(double), sizeof(double), sizeof(double), sizeof(double),
                            sizeof(int)};
    if (grow(arrays, sizes, 5, &r->cap_probes, r->n_probe_log + 1)) return FIL_ENOMEM;
    size_t k = r->n_probe_log++;
    r->probe_t[k] = p->t;
    r->probe_duration[k] = p->duration;
    r->probe_amplitude[k] = p->amplitude;
    r->probe_distance[k] = p->distance;
    r->probe_outcome[k] = p->outcome;
    return FIL_OK;
}

/* The rest stop at a trace point (docs/scene.md, "Rest and stability"). A
 * certified rest (or, without probes, a rest) ends the run, or, when the end
 * force changes later, skips to that change: nothing happens in between. A
 * kick or a skip is an event of the adaptivity log. *done: the run ends. */
static int rest_at_trace(fil_rest *rest, fil_sim *sim, const fil_scene *sc, fil_result *r,
                         double snap_dt, int *done, fil_error *err)
{
    int verdict;
    int rc = fil_rest_check(rest, sim, sc, in_contact(sim), &verdict, err);
    if (rc) return rc;
    if (verdict == FIL_REST_PROBING) return add_event(r, sim->t, sim->dt_prev, (long)sim->M);
    if (verdict == FIL_REST_ESCAPED || verdict == FIL_REST_STABLE)
        if (add_probe(r, &rest->last)) return FIL_ENOMEM;
    if (verdict != FIL_REST_STABLE && verdict != FIL_REST_FOUND) return FIL_OK;
    double next_phase = force_change_after(&sc->force, sim->t);
    if (next_phase < sc->t_end) {
        if (snap_dt < sc->t_end && add_snapshot(r, sim)) return FIL_ENOMEM;
        sim->t = next_phase;
        fil_rest_restart(rest, sim);
        return add_event(r, sim->t, sim->dt_prev, (long)sim->M);
    }
    *done = 1;
    r->t_rest = rest->t_rest;
    if (verdict == FIL_REST_FOUND) {
        r->status = FIL_RUN_REST;
        snprintf(r->reason, sizeof r->reason, "at rest (tol %g) at t = %.6g, not probed",
                 rest->tol, sim->t);
    } else {
        r->status = FIL_RUN_STABLE;
        snprintf(r->reason, sizeof r->reason,
                 "stable: kicked by %g at t = %.6g, back within %.3g after %.3g (%ld escapes)",
                 rest->kick, rest->last.t, rest->last.distance, rest->last.duration,
                 rest->n_escapes);
    }
    return FIL_OK;
}

/* The end of a run, or of the copy of one that a checkpoint saves: the
 * probes' counts, the last trace point and snapshot, time, steps, wall time. */
static int finish(fil_result *r, fil_sim *sim, const fil_rest *rest, const fil_loop *lp,
                  double wall_s)
{
    r->n_probes = rest->n_probes;
    r->n_escapes = rest->n_escapes;
    if (r->status != FIL_RUN_DIVERGED && r->trace_step[r->n_trace - 1] != sim->step &&
        add_trace(r, sim, lp->stretch, lp->h))
        return FIL_ENOMEM;
    /* a diverged state is not a shape: the last snapshot stays the last finite one */
    if (finite_state(sim) && add_snapshot(r, sim)) return FIL_ENOMEM;
    r->t = sim->t;
    r->steps = sim->step;
    long its, jacs;
    fil_implicit_stats(sim, &its, &jacs);
    r->newton_iterations += its;
    r->jacobians += jacs;
    r->wall_s = wall_s;
    return FIL_OK;
}

/* A checkpoint handed to opts->save while the run goes on: the result so
 * far, ended as an interrupted run, on a copy, since ending it adds a trace
 * point and a snapshot (and may move the snapshots to a finer grid) that
 * the run itself must not have. Evaluating the copy's last energy writes
 * only sim's workspace, which the next step computes afresh. */
static int save_checkpoint(const fil_run_opts *o, fil_sim *sim, const fil_rest *rest,
                           const fil_loop *lp, const fil_result *r, fil_error *err)
{
    fil_result view;
    memset(&view, 0, sizeof view);
    fil_checkpoint *ck;
    if (fil_checkpoint_take(sim, rest, lp, r, &ck))
        return fil_error_set(err, FIL_ENOMEM, "run: out of memory for a checkpoint");
    int rc = fil_checkpoint_result(ck, &view, err);
    if (rc) {
        fil_checkpoint_free(ck);
        return rc;
    }
    view.checkpoint = ck;
    view.status = FIL_RUN_INTERRUPTED;
    view.t_rest = r->t_rest;
    snprintf(view.reason, sizeof view.reason,
             "checkpoint at t = %.6g (step %ld), the run still going", sim->t, sim->step);
    rc = finish(&view, sim, rest, lp, lp->wall_s);
    if (rc) rc = fil_error_set(err, rc, "run: out of memory for a checkpoint");
    else rc = o->save(&view, o->save_ctx, err);
    fil_result_free(&view);
    return rc;
}

static volatile sig_atomic_t stop_signal;

static void on_signal(int sig) { stop_signal = sig; }

volatile sig_atomic_t *fil_stop_on_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESETHAND;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    return &stop_signal;
}

int fil_run(const fil_scene *sc, fil_result *r, fil_progress_fn progress, void *ctx,
            fil_error *err)
{
    fil_run_opts opts = {.progress = progress, .ctx = ctx};
    return fil_run_with(sc, r, &opts, err);
}

int fil_run_with(const fil_scene *sc, fil_result *r, const fil_run_opts *opts, fil_error *err)
{
    memset(r, 0, sizeof *r);
    const size_t M = (size_t)sc->M, n = M + 1;
    const size_t M_contact = (size_t)fil_scene_contact_M(sc), n_max = M_contact + 1;
    const int stop_at_rest = sc->equilibrium_tol > 0;
    fil_sim sim;
    memset(&sim, 0, sizeof sim);
    fil_rest rest = {0};
    fil_loop lp = {.n_max = n_max};
    int rc = FIL_OK;
    /* x^{n-2} and t_{n-1} - t_{n-2}; zeroed, as a checkpoint stores them
     * before the first steps set them */
    lp.x2 = calloc(2 * n_max, sizeof(double));
    if (!lp.x2) return fil_error_set(err, FIL_ENOMEM, "run: out of memory");
    lp.y2 = lp.x2 + n_max;
    if (stop_at_rest && (rc = fil_rest_init(&rest, sc, M_contact, err))) {
        free(lp.x2);
        return rc;
    }

    /* Output is scheduled in time, since the step adapts near contact. */
    /* ten trace points per snapshot interval, and at least TRACE_POINTS */
    const double trace_dt = sc->output_every > 0 && sc->output_every / 10 < sc->t_end / TRACE_POINTS
                                ? sc->output_every / 10
                                : sc->t_end / TRACE_POINTS;
    /* the implicit step has no stability bound: the error control and the
     * trace interval bound it */
    const int implicit = sc->integrator == FIL_INTEGRATOR_IMPLICIT;
    const double dt_base = implicit ? fmin(sc->dt, trace_dt) : physical_step(sc);
    const double dt_min = 1e-6 * dt_base;
    const double snap_dt = sc->output_every > 0 ? sc->output_every : 2.0 * sc->t_end;
    const double t_tol = 1e-9 * dt_base;

    if (opts->resume) {
        rc = fil_checkpoint_restore(opts->resume, sc, &sim, &rest, &lp, r, err);
        if (rc) {
            fil_rest_free(&rest);
            free(lp.x2);
            return rc;
        }
        r->status = FIL_RUN_OK;
    } else {
        double *x0 = malloc(2 * n * sizeof(double));
        if (!x0) rc = fil_error_set(err, FIL_ENOMEM, "run: out of memory");
        if (!rc) rc = fil_initial_shape(&sc->initial, sc->seed, M, x0, x0 + n, err);
        if (!rc) rc = fil_sim_init(&sim, sc, x0, x0 + n, M, err);
        free(x0);
        if (rc) {
            fil_rest_free(&rest);
            free(lp.x2);
            return rc;
        }
        r->M = M;
        lp.next_trace = trace_dt;
        lp.next_snap = snap_dt;
        lp.dt_logged = dt_base;
        lp.stretch = fil_sim_stretch(&sim);
        r->max_stretch = lp.stretch;
        if (add_snapshot(r, &sim) || add_trace(r, &sim, lp.stretch, dt_base)) goto nomem;
        r->energy_initial = r->energy;
        r->status = FIL_RUN_OK;
        if (dt_base < sc->dt && add_event(r, 0.0, dt_base, (long)M)) goto nomem;
        r->t_rest = NAN;
        if (stop_at_rest) fil_rest_restart(&rest, &sim);
        lp.E_prev = 1.0;
        /* h_limit: the step the limits allow, the scene's step shortened
         * near contact; the penalty follows it. h: the step taken, h_limit
         * or, under error control, shorter. */
        lp.h = lp.h_limit_prev = dt_base;
        lp.h_tension = INFINITY;
        lp.h_want = sc->tol > 0 ? CONTROL_FIRST * dt_base : INFINITY;
    }
    /* the wall time of a resumed run counts its earlier legs */
    const double t0 = base_now_s() - lp.wall_s;
    double next_save = base_now_s() + opts->checkpoint_every;
    while (sim.t < sc->t_end - t_tol) {
        double h_limit = fmin(fmin(dt_base, implicit ? INFINITY : contact_step(&sim, sc)),
                              FIXED_GROWTH * lp.h_limit_prev);
        /* the tension cap grows back as the step limits do, not at once; at
         * fixed steps the penalty follows it like the other limits, under
         * error control it does not: beta jumping with the tension from step
         * to step read as error (3% of the steps rejected) */
        lp.h_tension =
            implicit ? INFINITY : fmin(tension_step(&sim), FIXED_GROWTH * lp.h_tension);
        if (sc->tol == 0) h_limit = fmin(h_limit, lp.h_tension);
        /* In contact the error control stands aside: the zipped strands'
         * chatter keeps the estimate near the step's own displacement at any
         * step, so control would only shrink the step (docs/tradeoff.md).
         * The step the control wanted grows back from the last one taken. */
        int controlled = sc->tol > 0 && (implicit || sim.contact_active == 0);
        double h = lp.h = fmin(fmin(lp.h_want, h_limit), lp.h_tension);
        if (h < dt_min) {
            r->status = FIL_RUN_DIVERGED;
            snprintf(r->reason, sizeof r->reason,
                     "step %.3g fell below %.3g at t = %.6g (step %ld%s)", h, dt_min, sim.t,
                     sim.step, h == h_limit ? ", near contact" : "");
            break;
        }
        /* an implicit step ends with the probe's kick, which is explicit, on
         * its end exactly, and a step that would end within 1e-6 of a step
         * short of it lands there too: a step of the kick's 5e-6 left ended
         * 4e-19 (rounding) below it, with the kick still on, the next step
         * was that sliver and the controller, growing from it, could not
         * reach the step floor again (the default grid's hairpin at
         * Omega = 3000, F = 0, t = 2.69e-3) */
        if (implicit && sim.t < sim.kick.until && sim.kick.until - sim.t <= h * (1.0 + 1e-6)) {
            h = sim.kick.until - sim.t;
            while (sim.t + h < sim.kick.until) h = nextafter(h, INFINITY);
        }
        /* land on t_end, without leaving a sliver of rounding for one more step */
        if (h >= (sc->t_end - sim.t) * (1.0 - 1e-6)) h = lp.h = sc->t_end - sim.t;
        /* a step shortened near contact keeps beta h, the penalty's
         * relaxation per step, and in contact raises it to FIL_BETA_DT; the
         * error control's shorter steps keep beta */
        double beta_dt = sc->beta * sc->dt;
        if (in_contact(&sim) && beta_dt < FIL_BETA_DT) beta_dt = FIL_BETA_DT;
        if (implicit) {
            int converged;
            rc = fil_implicit_solve(&sim, h, sc->tol, &converged, err);
            if (rc) goto fail;
            if (!converged) {
                r->steps_rejected++;
                r->newton_failures++;
                lp.h_want = control_reject(&lp, h, NAN);
                continue;
            }
        } else {
            sim.beta = beta_dt / h_limit;
            rc = fil_sim_solve(&sim, h, err);
            if (rc) goto fail;
        }
        if (controlled && sim.history >= 2) {
            double E = fil_sim_local_error(&sim, lp.x2, lp.y2, lp.dt2, h) / sc->tol;
            if (!(E <= 1.0)) {
                r->steps_rejected++;
                lp.h_want = control_reject(&lp, h, E);
                continue;
            }
            lp.h_want = control_accept(&lp, h, E);
        } else if (sc->tol > 0 && sim.history >= 2) {
            lp.h_want = CONTROL_GROWTH * h;
        }
        if (fabs(h / lp.dt_logged - 1.0) > 0.5 && sim.t + h < sc->t_end - t_tol) {
            if (add_event(r, sim.t, h, (long)sim.M)) goto nomem;
            lp.dt_logged = h;
        }
        memcpy(lp.x2, sim.xo, (sim.M + 1) * sizeof(double));
        memcpy(lp.y2, sim.yo, (sim.M + 1) * sizeof(double));
        lp.dt2 = sim.dt_prev;
        fil_sim_commit(&sim, h);
        lp.h_limit_prev = h_limit;
        double stretch = lp.stretch = fil_sim_stretch(&sim);
        if (!(stretch <= r->max_stretch)) r->max_stretch = stretch;
        if (!finite_state(&sim) || !(stretch < DIVERGED_STRETCH)) {
            r->status = FIL_RUN_DIVERGED;
            char why[64] = "NaN or Inf in the positions";
            if (finite_state(&sim))
                snprintf(why, sizeof why, "stretch exceeded %g", DIVERGED_STRETCH);
            snprintf(r->reason, sizeof r->reason, "%s at t = %.6g (step %ld)", why, sim.t,
                     sim.step);
            break;
        }
        if (in_contact(&sim)) lp.t_near = sim.t;
        size_t M_want = grid_wanted(&sim, M, M_contact, lp.t_near);
        if (M_want != sim.M) {
            long its, jacs; /* the remeshed state has a new implicit workspace */
            fil_implicit_stats(&sim, &its, &jacs);
            r->newton_iterations += its;
            r->jacobians += jacs;
            rc = fil_sim_remesh(&sim, sc, M_want, err);
            if (rc) goto fail;
            if (add_event(r, sim.t, h, (long)sim.M)) goto nomem;
            if (stop_at_rest && (rc = fil_rest_regrid(&rest, &sim, err))) goto fail;
        }
        int last = sim.t >= sc->t_end - t_tol;
        if (sim.t >= lp.next_trace - t_tol || last) {
            while (lp.next_trace <= sim.t + t_tol) lp.next_trace += trace_dt;
            if (add_trace(r, &sim, stretch, h)) goto nomem;
            if (stop_at_rest) {
                int done = 0;
                double t_was = sim.t;
                rc = rest_at_trace(&rest, &sim, sc, r, snap_dt, &done, err);
                if (rc == FIL_ENOMEM) goto nomem;
                if (rc) goto fail;
                if (done) break;
                if (sim.t != t_was) { /* skipped to the next force phase */
                    while (lp.next_trace <= sim.t + t_tol) lp.next_trace += trace_dt;
                    while (lp.next_snap <= sim.t + t_tol) lp.next_snap += snap_dt;
                }
            }
            if (opts->progress) {
                fil_progress p = {sim.t, sc->t_end, sim.step, h, r->energy, stretch,
                                  base_now_s() - t0, stop_at_rest && rest.probing};
                opts->progress(&p, opts->ctx);
            }
        }
        if (!last && sim.t >= lp.next_snap - t_tol) {
            while (lp.next_snap <= sim.t + t_tol) lp.next_snap += snap_dt;
            if (add_snapshot(r, &sim)) goto nomem;
        }
        if (sc->max_steps > 0 && sim.step >= sc->max_steps && !last) {
            r->status = FIL_RUN_STEP_LIMIT;
            snprintf(r->reason, sizeof r->reason, "limits.steps = %ld reached at t = %.6g",
                     sc->max_steps, sim.t);
            break;
        }
        if (sc->max_wall_s > 0 && base_now_s() - t0 > sc->max_wall_s && !last) {
            r->status = FIL_RUN_TIME_LIMIT;
            snprintf(r->reason, sizeof r->reason, "limits.wall_s = %g reached at t = %.6g",
                     sc->max_wall_s, sim.t);
            break;
        }
        if (last) continue;
        /* here the state is complete between two steps: a checkpoint of it
         * continues the run exactly */
        if (opts->stop && *opts->stop) {
            lp.wall_s = base_now_s() - t0;
            if (fil_checkpoint_take(&sim, &rest, &lp, r, &r->checkpoint)) goto nomem;
            r->status = FIL_RUN_INTERRUPTED;
            snprintf(r->reason, sizeof r->reason,
                     "interrupted at t = %.6g (step %ld), with a checkpoint to continue from",
                     sim.t, sim.step);
            break;
        }
        if (opts->save && opts->checkpoint_every > 0 && base_now_s() >= next_save) {
            lp.wall_s = base_now_s() - t0;
            rc = save_checkpoint(opts, &sim, &rest, &lp, r, err);
            if (rc) goto fail;
            next_save = base_now_s() + opts->checkpoint_every;
        }
    }
    if (stop_at_rest && r->status == FIL_RUN_OK) {
        r->status = FIL_RUN_EVOLVING;
        int open = fil_rest_close(&rest, &sim);
        if (open && add_probe(r, &rest.last)) goto nomem;
        snprintf(r->reason, sizeof r->reason, "t_end reached %s",
                 open ? "during a stability probe" : "still changing");
    }
    if (finish(r, &sim, &rest, &lp, base_now_s() - t0)) goto nomem;
    fil_sim_free(&sim);
    fil_rest_free(&rest);
    free(lp.x2);
    return FIL_OK;
nomem:
    rc = fil_error_set(err, FIL_ENOMEM, "run: out of memory for the output");
fail:
    fil_sim_free(&sim);
    fil_rest_free(&rest);
    free(lp.x2);
    fil_result_free(r);
    return rc;
}
