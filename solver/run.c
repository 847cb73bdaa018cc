/* The driver of a run (GSL's split: step.c is the stepper, the step control
 * and one step's evolve): the initial state or a checkpoint's, then for each
 * accepted step the divergence check, remeshing, the trace point with the
 * rest stop, snapshots, the stop limits and checkpoints; the result's arrays
 * grow in result.c. */
#include "fil_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A run is declared diverged when the stretch |1 - |x_s|| passes this: on
 * the default grid (standard) the largest stretch of a run is 2.4e-3 in
 * the median and 4.8e-2 at most (the rule, 2026-12-25; the barrier 3.1e-3
 * and 7.4e-3), the long filaments' nested folds reach a few percent
 * (docs/model.md, "Implicit steps"), so 0.2 means the scheme lost it. */
#define DIVERGED_STRETCH 0.2

/* The driver's state: what the scene fixes for the whole run, the state
 * that one step hands to the next, and the result so far. */
typedef struct run {
    const fil_scene *sc;
    const fil_run_opts *opts;
    fil_result *r;
    fil_sim sim;
    fil_rest rest;
    fil_loop lp;
    fil_grids grid;            /* the scene's grid, the grid in contact, the finest */
    int stop_at_rest;
    double trace_dt, snap_dt;  /* the output schedule, in time: the step adapts */
    double dt_base, dt_min;    /* the largest step, and the floor below which it diverged */
    double t_tol;              /* times closer than this are one */
    double t0, next_save;      /* wall clock: the run's start, the next periodic checkpoint */
    int done;                  /* the run has its status: the loop ends */
} run;

static int nomem(fil_error *err)
{
    return fil_error_set(err, FIL_ENOMEM, "run: out of memory for the output");
}

/* The start of the first force phase after t, or INFINITY. */
static double force_change_after(const fil_force_schedule *f, double t)
{
    for (int i = 0; i < f->n; i++)
        if (f->t_start[i] > t) return f->t_start[i];
    return INFINITY;
}

static int finite_state(const fil_sim *sim)
{
    double acc = 0.0;
    for (size_t i = 0; i <= sim->M; i++) acc += sim->x[i] * 0.0 + sim->y[i] * 0.0;
    return acc == 0.0; /* NaN or Inf anywhere makes acc NaN */
}

/* A certified rest (or, without probes, a rest) when the end force changes
 * later: nothing happens in between, so the run skips to that change. */
static int skip_to_phase(run *u, double next_phase, fil_error *err)
{
    fil_sim *sim = &u->sim;
    if (u->snap_dt < u->sc->t_end && fil_result_add_snapshot(u->r, sim)) return nomem(err);
    sim->t = next_phase;
    fil_rest_restart(&u->rest, sim);
    if (fil_result_add_event(u->r, sim->t, sim->dt_prev, (long)sim->M)) return nomem(err);
    while (u->lp.next_trace <= sim->t + u->t_tol) u->lp.next_trace += u->trace_dt;
    while (u->lp.next_snap <= sim->t + u->t_tol) u->lp.next_snap += u->snap_dt;
    return FIL_OK;
}

/* A certified rest, or a rest, that ends the run. */
static void end_at_rest(run *u, int verdict)
{
    fil_result *r = u->r;
    const fil_rest *rest = &u->rest;
    u->done = 1;
    r->t_rest = rest->t_rest;
    if (verdict == FIL_REST_FOUND) {
        r->status = FIL_RUN_REST;
        snprintf(r->reason, sizeof r->reason, "at rest (tol %g) at t = %.6g, not probed",
                 rest->tol, u->sim.t);
    } else {
        r->status = FIL_RUN_STABLE;
        snprintf(r->reason, sizeof r->reason,
                 "stable: kicked by %g at t = %.6g, back within %.3g after %.3g (%ld escapes)",
                 rest->kick, rest->last.t, rest->last.distance, rest->last.duration,
                 rest->n_escapes);
    }
}

/* The rest stop at a trace point (docs/scene.md, "Rest and stability"). A
 * kick or a skip is an event of the adaptivity log. */
static int rest_at_trace(run *u, fil_error *err)
{
    fil_sim *sim = &u->sim;
    int verdict;
    int rc = fil_rest_check(&u->rest, sim, u->sc, fil_sim_in_contact(sim), &verdict, err);
    if (rc) return rc == FIL_ENOMEM ? nomem(err) : rc;
    if (verdict == FIL_REST_PROBING || verdict == FIL_REST_SADDLE) {
        if (fil_result_add_event(u->r, sim->t, sim->dt_prev, (long)sim->M)) return nomem(err);
        return FIL_OK;
    }
    if (verdict == FIL_REST_ESCAPED || verdict == FIL_REST_STABLE)
        if (fil_result_add_probe(u->r, &u->rest.last)) return nomem(err);
    if (verdict != FIL_REST_STABLE && verdict != FIL_REST_FOUND) return FIL_OK;
    double next_phase = force_change_after(&u->sc->force, sim->t);
    if (next_phase < u->sc->t_end) return skip_to_phase(u, next_phase, err);
    end_at_rest(u, verdict);
    return FIL_OK;
}

/* The end of a run, or of the copy of one that a checkpoint saves: the
 * probes' counts, the last trace point and snapshot, time, steps, wall time. */
static int finish(fil_result *r, fil_sim *sim, const fil_rest *rest, const fil_loop *lp,
                  double wall_s)
{
    r->n_probes = rest->n_probes;
    r->n_escapes = rest->n_escapes;
    /* here, not at the start: a resumed run's result comes from its checkpoint */
    r->growth = rest->spectrum ? rest->growth : NAN;
    r->unstable = rest->spectrum ? rest->unstable : -1;
    r->n_saddles = rest->spectrum ? rest->n_saddles : 0;
    if (r->status != FIL_RUN_DIVERGED && r->trace_step[r->n_trace - 1] != sim->step &&
        fil_result_add_trace(r, sim, lp->stretch, lp->h))
        return FIL_ENOMEM;
    /* a diverged state is not a shape: the last snapshot stays the last finite one */
    if (finite_state(sim) && fil_result_add_snapshot(r, sim)) return FIL_ENOMEM;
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
static int save_checkpoint(const fil_run_opts *o, const fil_scene *sc, fil_sim *sim,
                           const fil_rest *rest, const fil_loop *lp, const fil_result *r,
                           fil_error *err)
{
    fil_result view;
    memset(&view, 0, sizeof view);
    fil_checkpoint *ck;
    if (fil_checkpoint_take(sim, rest, lp, r, &ck))
        return fil_error_set(err, FIL_ENOMEM, "run: out of memory for a checkpoint");
    int rc = fil_checkpoint_result(ck, sc, &view, err);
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
    /* a request stops the run it came in, not every later run of the process */
    stop_signal = 0;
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

/* The output schedule and the step's bounds, from the scene. */
static void schedule(run *u)
{
    const fil_scene *sc = u->sc;
    u->trace_dt = fil_scene_trace_interval(sc);
    u->dt_base = fil_step_base(sc, u->trace_dt);
    u->dt_min = 1e-6 * u->dt_base;
    u->snap_dt = sc->output_every > 0 ? sc->output_every : 2.0 * sc->t_end;
    u->t_tol = 1e-9 * u->dt_base;
}

/* An initial shape with strands inside the barrier's hard core has no
 * energy and no first step: refused as the scene's, by the first such
 * station (a sweep records the row as failed, with this reason). */
static int check_outside_core(const fil_sim *sim, fil_error *err)
{
    if (!sim->contact || !sim->contact_barrier) return FIL_OK;
    for (size_t i = 0; i <= sim->M; i++) {
        int j = sim->partner[i];
        if (j < 0) continue;
        long lo[2], hi[2];
        int n = fil_barrier_pieces(&sim->barrier, sim->M, i, j, sim->partner_other[i], lo, hi);
        for (int q = 0; q < n; q++)
            if (!isfinite(fil_barrier_station(&sim->barrier, sim->x, sim->y, i, lo[q], hi[q], 1.0,
                                              NULL, NULL)))
                return fil_error_set(err, FIL_EINVAL, "initial: station %zu is %.3g epsilon from "
                                     "station %d of another strand, inside the barrier's hard "
                                     "core of 2 epsilon (contact_force \"barrier\"); open the "
                                     "shape or set contact_force \"rule\"", i,
                                     sim->partner_dist[i] / sim->epsilon, j);
    }
    return FIL_OK;
}

/* The state at t = 0 from the scene's initial shape, its first snapshot and
 * trace point. */
static int start_fresh(run *u, fil_error *err)
{
    const fil_scene *sc = u->sc;
    fil_result *r = u->r;
    fil_loop *lp = &u->lp;
    const size_t n = u->grid.base + 1;
    double *x0 = malloc(2 * n * sizeof(double));
    int rc = x0 ? FIL_OK : fil_error_set(err, FIL_ENOMEM, "run: out of memory");
    if (!rc) rc = fil_initial_shape(&sc->initial, sc->seed, u->grid.base, x0, x0 + n, err);
    if (!rc) rc = fil_sim_init(&u->sim, sc, x0, x0 + n, u->grid.base, err);
    free(x0);
    if (!rc) rc = check_outside_core(&u->sim, err);
    if (rc) return rc;
    r->M = u->grid.base;
    lp->next_trace = u->trace_dt;
    lp->next_snap = u->snap_dt;
    lp->dt_logged = u->dt_base;
    lp->stretch = fil_sim_stretch(&u->sim);
    r->max_stretch = lp->stretch;
    if (fil_result_add_snapshot(r, &u->sim) ||
        fil_result_add_trace(r, &u->sim, lp->stretch, u->dt_base))
        return nomem(err);
    r->energy_initial = r->energy;
    r->status = FIL_RUN_OK;
    if (u->dt_base < sc->dt && fil_result_add_event(r, 0.0, u->dt_base, (long)u->grid.base))
        return nomem(err);
    r->t_rest = NAN;
    if (u->stop_at_rest) fil_rest_restart(&u->rest, &u->sim);
    fil_step_start(sc, lp, u->dt_base);
    return FIL_OK;
}

/* The run's state, fresh or from opts->resume; on failure what was made is
 * for release to free. */
static int start(run *u, fil_error *err)
{
    const fil_scene *sc = u->sc;
    u->grid = (fil_grids){(size_t)sc->M, (size_t)fil_scene_contact_M(sc),
                          (size_t)fil_scene_finest_M(sc)};
    u->stop_at_rest = sc->equilibrium_tol > 0;
    u->lp.n_max = u->grid.finest + 1;
    /* x^{n-2} and t_{n-1} - t_{n-2}; zeroed, as a checkpoint stores them
     * before the first steps set them */
    u->lp.x2 = calloc(2 * u->lp.n_max, sizeof(double));
    if (!u->lp.x2) return fil_error_set(err, FIL_ENOMEM, "run: out of memory");
    u->lp.y2 = u->lp.x2 + u->lp.n_max;
    int rc = u->stop_at_rest ? fil_rest_init(&u->rest, sc, u->grid.finest, err) : FIL_OK;
    if (rc) return rc;
    schedule(u);
    if (u->opts->resume) {
        rc = fil_checkpoint_restore(u->opts->resume, sc, &u->sim, &u->rest, &u->lp, u->r, err);
        if (rc) return rc;
        u->r->status = FIL_RUN_OK;
    } else if ((rc = start_fresh(u, err))) {
        return rc;
    }
    /* the wall time of a resumed run counts its earlier legs */
    u->t0 = base_now_s() - u->lp.wall_s;
    u->next_save = base_now_s() + u->opts->checkpoint_every;
    return FIL_OK;
}

static void release(run *u)
{
    fil_sim_free(&u->sim);
    fil_rest_free(&u->rest);
    free(u->lp.x2);
}

/* The step fell below the floor: the run has diverged. */
static void below_floor(run *u, const fil_step_size *s)
{
    fil_result *r = u->r;
    r->status = FIL_RUN_DIVERGED;
    snprintf(r->reason, sizeof r->reason, "step %.3g fell below %.3g at t = %.6g (step %ld%s)",
             s->h, u->dt_min, u->sim.t, u->sim.step, s->h == s->h_limit ? ", near contact" : "");
    u->done = 1;
}

/* After a step: NaN or a stretch past DIVERGED_STRETCH ends the run. */
static int diverged(run *u)
{
    fil_result *r = u->r;
    const fil_sim *sim = &u->sim;
    double stretch = u->lp.stretch = fil_sim_stretch(&u->sim);
    if (!(stretch <= r->max_stretch)) r->max_stretch = stretch;
    if (finite_state(sim) && stretch < DIVERGED_STRETCH) return 0;
    r->status = FIL_RUN_DIVERGED;
    char why[64] = "NaN or Inf in the positions";
    if (finite_state(sim)) snprintf(why, sizeof why, "stretch exceeded %g", DIVERGED_STRETCH);
    snprintf(r->reason, sizeof r->reason, "%s at t = %.6g (step %ld)", why, sim->t, sim->step);
    u->done = 1;
    return 1;
}

/* The grid refined in contact and at tight bends, and coarsened after (remesh.c). */
static int remesh(run *u, double h, fil_error *err)
{
    fil_sim *sim = &u->sim;
    fil_result *r = u->r;
    if (fil_sim_in_contact(sim)) u->lp.t_near = sim->t;
    size_t M_want = fil_grid_wanted(sim, &u->grid, u->lp.t_near, &u->lp.bend_calm);
    if (M_want == sim->M) return FIL_OK;
    long its, jacs; /* the remeshed state has a new implicit workspace */
    fil_implicit_stats(sim, &its, &jacs);
    r->newton_iterations += its;
    r->jacobians += jacs;
    int rc = fil_sim_remesh(sim, u->sc, M_want, err);
    if (rc) return rc;
    if (fil_result_add_event(r, sim->t, h, (long)sim->M)) return nomem(err);
    return u->stop_at_rest ? fil_rest_regrid(&u->rest, sim, err) : FIL_OK;
}

/* A trace point: the observables, the rest stop, the progress report. */
static int trace_point(run *u, double h, fil_error *err)
{
    fil_sim *sim = &u->sim;
    while (u->lp.next_trace <= sim->t + u->t_tol) u->lp.next_trace += u->trace_dt;
    if (fil_result_add_trace(u->r, sim, u->lp.stretch, h)) return nomem(err);
    if (u->stop_at_rest) {
        int rc = rest_at_trace(u, err);
        if (rc || u->done) return rc;
    }
    if (u->opts->progress) {
        fil_progress p = {sim->t,        u->sc->t_end,  sim->step,
                          h,             u->r->energy,  u->lp.stretch,
                          base_now_s() - u->t0, u->stop_at_rest && u->rest.probing};
        u->opts->progress(&p, u->opts->ctx);
    }
    return FIL_OK;
}

/* limits.steps and limits.wall_s: whether one ended the run. */
static int stop_limits(run *u)
{
    const fil_scene *sc = u->sc;
    fil_result *r = u->r;
    if (sc->max_steps > 0 && u->sim.step >= sc->max_steps) {
        r->status = FIL_RUN_STEP_LIMIT;
        snprintf(r->reason, sizeof r->reason, "limits.steps = %ld reached at t = %.6g",
                 sc->max_steps, u->sim.t);
    } else if (sc->max_wall_s > 0 && base_now_s() - u->t0 > sc->max_wall_s) {
        r->status = FIL_RUN_TIME_LIMIT;
        snprintf(r->reason, sizeof r->reason, "limits.wall_s = %g reached at t = %.6g",
                 sc->max_wall_s, u->sim.t);
    } else {
        return 0;
    }
    u->done = 1;
    return 1;
}

/* Between two steps the state is complete, so a checkpoint of it continues
 * the run exactly: on a stop request the run ends with one, and every
 * opts->checkpoint_every seconds a copy is saved. */
static int checkpoint(run *u, fil_error *err)
{
    const fil_run_opts *o = u->opts;
    fil_result *r = u->r;
    if (o->stop && *o->stop) {
        u->lp.wall_s = base_now_s() - u->t0;
        if (fil_checkpoint_take(&u->sim, &u->rest, &u->lp, r, &r->checkpoint)) return nomem(err);
        r->status = FIL_RUN_INTERRUPTED;
        snprintf(r->reason, sizeof r->reason,
                 "interrupted at t = %.6g (step %ld), with a checkpoint to continue from",
                 u->sim.t, u->sim.step);
        u->done = 1;
        return FIL_OK;
    }
    if (!o->save || o->checkpoint_every <= 0 || base_now_s() < u->next_save) return FIL_OK;
    u->lp.wall_s = base_now_s() - u->t0;
    int rc = save_checkpoint(o, u->sc, &u->sim, &u->rest, &u->lp, r, err);
    u->next_save = base_now_s() + o->checkpoint_every;
    return rc;
}

/* What follows an accepted step of size h, in order. */
static int after_step(run *u, double h, fil_error *err)
{
    if (diverged(u)) return FIL_OK;
    int rc = remesh(u, h, err);
    if (rc) return rc;
    fil_loop *lp = &u->lp;
    const double t = u->sim.t;
    const int last = t >= u->sc->t_end - u->t_tol;
    if (t >= lp->next_trace - u->t_tol || last) {
        rc = trace_point(u, h, err);
        if (rc || u->done) return rc;
    }
    /* a skip to the next force phase moved the time */
    if (!last && u->sim.t >= lp->next_snap - u->t_tol) {
        while (lp->next_snap <= u->sim.t + u->t_tol) lp->next_snap += u->snap_dt;
        if (fil_result_add_snapshot(u->r, &u->sim)) return nomem(err);
    }
    if (last || stop_limits(u)) return FIL_OK;
    return checkpoint(u, err);
}

/* One attempt at a step (step.c) and, when it is accepted, what follows. */
static int step(run *u, fil_error *err)
{
    fil_step_size s;
    fil_step_limits(u->sc, &u->sim, &u->lp, u->dt_base, &s);
    if (s.h < u->dt_min) {
        below_floor(u, &s);
        return FIL_OK;
    }
    fil_step_land(u->sc, &u->sim, &u->lp, &s);
    int accepted;
    int rc = fil_step_try(u->sc, &u->sim, &u->lp, u->r, &s, &accepted, err);
    if (rc || !accepted) return rc;
    /* an adaptivity event when the step changed by half since the last one */
    if (fabs(s.h / u->lp.dt_logged - 1.0) > 0.5 && u->sim.t + s.h < u->sc->t_end - u->t_tol) {
        if (fil_result_add_event(u->r, u->sim.t, s.h, (long)u->sim.M)) return nomem(err);
        u->lp.dt_logged = s.h;
    }
    fil_step_commit(&u->sim, &u->lp, &s);
    return after_step(u, s.h, err);
}

/* t_end reached, or another end: the status of a run with the rest stop
 * that reached t_end, and the last trace point and snapshot. */
static int end(run *u, fil_error *err)
{
    fil_result *r = u->r;
    if (u->stop_at_rest && r->status == FIL_RUN_OK) {
        r->status = u->rest.at_saddle ? FIL_RUN_SADDLE : FIL_RUN_EVOLVING;
        int open = fil_rest_close(&u->rest, &u->sim);
        if (open && fil_result_add_probe(r, &u->rest.last)) return nomem(err);
        if (u->rest.at_saddle)
            snprintf(r->reason, sizeof r->reason, "t_end reached leaving a saddle at t = %.6g "
                     "(growth %.4g, %ld unstable)", u->rest.t_rest, u->rest.growth,
                     u->rest.unstable);
        else
            snprintf(r->reason, sizeof r->reason, "t_end reached %s",
                     open ? "during a stability probe" : "still changing");
    }
    if (finish(r, &u->sim, &u->rest, &u->lp, base_now_s() - u->t0)) return nomem(err);
    return FIL_OK;
}

int fil_run_with(const fil_scene *sc, fil_result *r, const fil_run_opts *opts, fil_error *err)
{
    memset(r, 0, sizeof *r);
    run u = {.sc = sc, .opts = opts, .r = r};
    int rc = start(&u, err);
    while (!rc && !u.done && u.sim.t < sc->t_end - u.t_tol) rc = step(&u, err);
    if (!rc) rc = end(&u, err);
    release(&u);
    if (rc) fil_result_free(r);
    return rc;
}
