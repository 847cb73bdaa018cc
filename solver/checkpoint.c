/* Checkpoints: the complete state of a run between two steps, taken and
 * restored bit for bit (REBOUND's simulation archive is the model: a run
 * continued from a checkpoint ends exactly where the same run without the
 * interruption ends, given the same binary and flags).
 *
 * Every piece of state is named once, in the visit_* functions below, which
 * serve both directions: taking copies each piece into the checkpoint,
 * restoring copies it back. Nothing is recomputed on restore, since what the
 * next step reads was computed at the last one (the forces, the tension and
 * the contact search's state at x^n) and evaluating it again would move the
 * contact search's state. Not stored are two factorisations, made again
 * from what is stored by the same call on the same matrix, hence to the
 * same bits: the LU of the IMEX step's implicit operator (LAPACK, sim->ab),
 * and the implicit integrator's kept Jacobian (KLU, on the pattern built
 * from the stored partners, with the stored values). The kept Jacobian is
 * state like the rest: formed afresh at a resume, it led Newton to another
 * iterate, and Fig. 5a's seed to t = 1.6e-4 at tol 1e-5 (M = 100, 1022
 * steps) resumed from step 953 ended 1.4e-5 off in energy.
 *
 * In the run file the checkpoint is the group /checkpoint, one dataset per
 * piece under the names used here (docs/runfile.md). */
#include "fil_internal.h"

#include <hdf5.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the format of /checkpoint; a reader refuses another (2: the implicit
 * step's kept Jacobian, the contact partners and the Newton counters, which
 * a checkpoint of format 1 lacks; 3: the partners on the other side of
 * "contact_partners": "both_sides"; 4: the energy law's counts and the
 * barrier's Newton memory h_newton) */
#define CHECKPOINT_FORMAT 4

enum ck_type { CK_DOUBLE, CK_LONG, CK_INT };

struct ck_item {
    char name[48];
    enum ck_type type;
    size_t n;
    void *data;
};

struct fil_checkpoint {
    char version[64];
    size_t n, cap;
    struct ck_item *item;
};

static size_t type_size(enum ck_type t)
{
    return t == CK_DOUBLE ? sizeof(double) : t == CK_LONG ? sizeof(long) : sizeof(int);
}

void fil_checkpoint_free(fil_checkpoint *ck)
{
    if (!ck) return;
    for (size_t i = 0; i < ck->n; i++) free(ck->item[i].data);
    free(ck->item);
    free(ck);
}

static fil_checkpoint *checkpoint_new(void)
{
    fil_checkpoint *ck = calloc(1, sizeof *ck);
    if (ck) snprintf(ck->version, sizeof ck->version, "%s", fil_version());
    return ck;
}

/* Appends a copy of n values (the item owns it). */
static int append(fil_checkpoint *ck, const char *name, enum ck_type type, const void *data,
                  size_t n)
{
    if (ck->n == ck->cap) {
        size_t cap = ck->cap ? 2 * ck->cap : 128;
        struct ck_item *p = realloc(ck->item, cap * sizeof *p);
        if (!p) return FIL_ENOMEM;
        ck->item = p;
        ck->cap = cap;
    }
    struct ck_item *it = &ck->item[ck->n];
    snprintf(it->name, sizeof it->name, "%s", name);
    it->type = type;
    it->n = n;
    it->data = malloc(n * type_size(type) + 1);
    if (!it->data) return FIL_ENOMEM;
    memcpy(it->data, data, n * type_size(type));
    ck->n++;
    return FIL_OK;
}

static const struct ck_item *find(const fil_checkpoint *ck, const char *name)
{
    for (size_t i = 0; i < ck->n; i++)
        if (!strcmp(ck->item[i].name, name)) return &ck->item[i];
    return NULL;
}

/* One pass over the state, taking (restore = 0) or restoring (1). */
struct pass {
    fil_checkpoint *ck;
    int restore;
    int rc;
    fil_error *err;
    const fil_scene *sc; /* restoring: the scene, whose grids are the only ones a run allocates */
};

/* n values at `data`, which in a restore must be allocated for them. */
static void field(struct pass *p, const char *name, enum ck_type type, void *data, size_t n)
{
    if (p->rc || n == 0) return;
    if (!p->restore) {
        if (append(p->ck, name, type, data, n))
            p->rc = fil_error_set(p->err, FIL_ENOMEM, "checkpoint: out of memory");
        return;
    }
    const struct ck_item *it = find(p->ck, name);
    if (!it || it->type != type || it->n != n) {
        p->rc = fil_error_set(p->err, FIL_EINVAL,
                              "checkpoint: %s: %s (expected %zu values)", name,
                              !it ? "missing" : it->type != type ? "of another type"
                                                                 : "of another size",
                              n);
        return;
    }
    memcpy(data, it->data, n * type_size(type));
}

static void dbl(struct pass *p, const char *name, double *v, size_t n)
{
    field(p, name, CK_DOUBLE, v, n);
}
static void lng(struct pass *p, const char *name, long *v) { field(p, name, CK_LONG, v, 1); }
static void integer(struct pass *p, const char *name, int *v) { field(p, name, CK_INT, v, 1); }

/* A count that sizes arrays: taken as a long, restored into *n. */
static void count(struct pass *p, const char *name, size_t *n)
{
    long v = (long)*n;
    field(p, name, CK_LONG, &v, 1);
    if (p->rc || !p->restore) return;
    if (v < 0) p->rc = fil_error_set(p->err, FIL_EINVAL, "checkpoint: %s: %ld", name, v);
    else *n = (size_t)v;
}

/* Whether M is one of the scene's grids: the scene's, the grid in contact,
 * the finest (run.c, fil_grids), for which alone a run allocates. */
static int scene_grid(const fil_scene *sc, const char *name, long M, fil_error *err)
{
    if (M == sc->M || M == fil_scene_contact_M(sc) || M == fil_scene_finest_M(sc)) return FIL_OK;
    return fil_error_set(err, FIL_EINVAL,
                         "checkpoint: %s: %ld is not one of the scene's grids %d, %d in contact, "
                         "%d at tight bends",
                         name, M, sc->M, fil_scene_contact_M(sc), fil_scene_finest_M(sc));
}

/* A grid M that sizes arrays, restored only when it is one of the scene's. */
static void grid(struct pass *p, const char *name, size_t *M)
{
    count(p, name, M);
    if (p->restore && !p->rc) p->rc = scene_grid(p->sc, name, (long)*M, p->err);
}

/* The number of entries of arrays the checkpoint holds, `array` one of
 * them: a restore refuses a count that is not its length, so that no count
 * from a file sizes an allocation by itself. */
static void entries(struct pass *p, const char *name, size_t *n, const char *array)
{
    count(p, name, n);
    if (!p->restore || p->rc) return;
    const struct ck_item *it = find(p->ck, array);
    size_t held = it ? it->n : 0;
    if (held != *n)
        p->rc = fil_error_set(p->err, FIL_EINVAL, "checkpoint: %s: %zu, but %s holds %zu values",
                              name, *n, array, held);
}

/* a b, or 0 with p->rc set when it overflows */
static size_t product(struct pass *p, const char *what, size_t a, size_t b)
{
    if (b == 0 || a <= SIZE_MAX / b) return a * b;
    if (!p->rc)
        p->rc = fil_error_set(p->err, FIL_EINVAL, "checkpoint: %s: %zu by %zu overflows", what, a,
                              b);
    return 0;
}

/* Stations' partners, -1 for none, restored only when they are stations. */
static void partners(struct pass *p, const char *name, int *partner, size_t n)
{
    field(p, name, CK_INT, partner, n);
    if (!p->restore || p->rc) return;
    for (size_t i = 0; i < n; i++)
        if (partner[i] < -1 || partner[i] >= (long)n) {
            p->rc = fil_error_set(p->err, FIL_EINVAL,
                                  "checkpoint: %s: station %zu's partner %d is off the grid of %zu "
                                  "stations",
                                  name, i, partner[i], n);
            return;
        }
}

/* An array that a restore allocates: n elements of `size` bytes at *ptr,
 * n checked against the stored array before the allocation. */
static void owned(struct pass *p, const char *name, enum ck_type type, void **ptr, size_t n)
{
    if (p->rc || n == 0) return;
    if (p->restore) {
        const struct ck_item *it = find(p->ck, name);
        if (it && it->type == type && it->n == n && !(*ptr = malloc(n * type_size(type)))) {
            p->rc = fil_error_set(p->err, FIL_ENOMEM, "checkpoint: out of memory");
            return;
        }
    }
    field(p, name, type, *ptr, n);
}

/* The integrator (sim.c, imex.c): x^n, x^{n-1}, the explicit forces N^n,
 * N^{n-1}, the tension S and S^{n-1} (its extrapolation), T, the step
 * history, the end forces' directions, the contact search's state and the
 * probe's kick. */
static void visit_sim(struct pass *p, fil_sim *sim)
{
    const size_t n = sim->M + 1;
    size_t M = sim->M;
    count(p, "sim/M", &M);
    if (p->restore && !p->rc && M != sim->M)
        p->rc = fil_error_set(p->err, FIL_EINVAL, "checkpoint: sim/M: %zu, not %zu", M, sim->M);
    dbl(p, "sim/t", &sim->t, 1);
    dbl(p, "sim/dt_prev", &sim->dt_prev, 1);
    lng(p, "sim/step", &sim->step);
    lng(p, "sim/history", &sim->history);
    dbl(p, "sim/beta", &sim->beta, 1);
    dbl(p, "sim/e", sim->e, 2);
    dbl(p, "sim/end_dir", &sim->end_dir[0][0], 4);
    dbl(p, "sim/x", sim->x, n);
    dbl(p, "sim/y", sim->y, n);
    dbl(p, "sim/xo", sim->xo, n);
    dbl(p, "sim/yo", sim->yo, n);
    dbl(p, "sim/Nx", sim->Nx, n);
    dbl(p, "sim/Ny", sim->Ny, n);
    dbl(p, "sim/Nxo", sim->Nxo, n);
    dbl(p, "sim/Nyo", sim->Nyo, n);
    dbl(p, "sim/T", sim->T, n);
    dbl(p, "sim/S", sim->S, n);
    dbl(p, "sim/So", sim->So, n);
    dbl(p, "sim/x_searched", sim->x_searched, n);
    dbl(p, "sim/y_searched", sim->y_searched, n);
    /* the implicit step's rule reads the partners, when they are from a
     * search at x^n: the search on restore would find them fresh where the
     * run had skipped it (Fig. 5a's seed resumed at step 155, pairs 5
     * epsilon apart, ended 7.9e-7 off in energy) */
    partners(p, "sim/partner", sim->partner, n);
    partners(p, "sim/partner_other", sim->partner_other, n);
    dbl(p, "sim/contact_margin", &sim->contact_margin, 1);
    dbl(p, "sim/contact_nearest", &sim->contact_nearest, 1);
    integer(p, "sim/contact_active", &sim->contact_active);
    dbl(p, "sim/contact_rate", &sim->contact_rate, 1);
    dbl(p, "sim/kick_c", sim->kick.c, FIL_KICK_MODES);
    dbl(p, "sim/kick_force", &sim->kick.force, 1);
    dbl(p, "sim/kick_until", &sim->kick.until, 1);
    /* the LU of the IMEX step's implicit operator is factorised again (see the top) */
    if (p->restore) sim->a0_factored = NAN;
}

/* The implicit step's kept Jacobian (implicit.c): the partners its pattern
 * holds, the a0 and age that decide when Newton forms a new one, its values
 * and the counters. A restore builds the pattern from the stored partners
 * before it reads the values, whose number the pattern gives, and KLU
 * factorises them again (see the top). */
static void visit_implicit(struct pass *p, fil_sim *sim)
{
    if (!sim->imp) return;
    fil_implicit_kept k;
    fil_implicit_kept_state(sim, &k);
    field(p, "implicit/pattern_partner", CK_INT, k.pattern_partner, k.n);
    field(p, "implicit/pattern_second", CK_INT, k.pattern_second, 2);
    if (sim->contact_barrier) field(p, "implicit/pattern_other", CK_INT, k.pattern_other, k.n);
    integer(p, "implicit/have_pattern", k.have_pattern);
    dbl(p, "implicit/a0_J", k.a0_J, 1);
    lng(p, "implicit/steps_J", k.steps_J);
    lng(p, "implicit/newton_iterations", k.newton_iterations);
    lng(p, "implicit/jacobians", k.jacobians);
    if (p->restore && !p->rc) p->rc = fil_implicit_restore_pattern(sim, p->err);
    fil_implicit_kept_state(sim, &k);
    dbl(p, "implicit/Ax", k.Ax, k.nnz);
    if (p->restore && !p->rc) p->rc = fil_implicit_refactor(sim, p->err);
}

/* The rest detector and the stability probe (rest.c): the windows, the
 * probe's state, the shapes it compares with. */
static void visit_rest(struct pass *p, fil_rest *r)
{
    if (!r->buf) return;
    /* the grid of the window's shape and the rest shape, which rest.c
     * copies and resamples within buf, sized for the finest */
    grid(p, "rest/M", &r->M);
    dbl(p, "rest/t_win", &r->t_win, 1);
    dbl(p, "rest/v0", &r->v0, 1);
    dbl(p, "rest/W0", &r->W0, 1);
    dbl(p, "rest/lambda0", &r->lambda0, 1);
    integer(p, "rest/probing", &r->probing);
    integer(p, "rest/extended", &r->extended);
    dbl(p, "rest/t_kick", &r->t_kick, 1);
    dbl(p, "rest/d_kick", &r->d_kick, 1);
    dbl(p, "rest/probe_len", &r->probe_len, 1);
    dbl(p, "rest/probe_len0", &r->probe_len0, 1);
    dbl(p, "rest/d_check", &r->d_check, 1);
    dbl(p, "rest/t_rest", &r->t_rest, 1);
    lng(p, "rest/n_probes", &r->n_probes);
    lng(p, "rest/n_escapes", &r->n_escapes);
    dbl(p, "rest/last_t", &r->last.t, 1);
    dbl(p, "rest/last_duration", &r->last.duration, 1);
    dbl(p, "rest/last_amplitude", &r->last.amplitude, 1);
    dbl(p, "rest/last_distance", &r->last.distance, 1);
    integer(p, "rest/last_outcome", &r->last.outcome);
    /* the window's start shape and the rest shape (the rest of buf is scratch) */
    dbl(p, "rest/shapes", r->buf, 4 * r->n_max);
}

/* The run loop (run.c, step.c): the predictor's past state, the error controller,
 * the step limits that grow back, the output schedule. */
static void visit_loop(struct pass *p, fil_loop *l)
{
    const size_t n_max = l->n_max;
    dbl(p, "loop/x2", l->x2, n_max);
    dbl(p, "loop/y2", l->y2, n_max);
    dbl(p, "loop/dt2", &l->dt2, 1);
    dbl(p, "loop/E_prev", &l->E_prev, 1);
    integer(p, "loop/after_reject", &l->after_reject);
    dbl(p, "loop/h", &l->h, 1);
    dbl(p, "loop/h_limit_prev", &l->h_limit_prev, 1);
    dbl(p, "loop/h_tension", &l->h_tension, 1);
    dbl(p, "loop/h_want", &l->h_want, 1);
    dbl(p, "loop/h_newton", &l->h_newton, 1);
    dbl(p, "loop/t_near", &l->t_near, 1);
    lng(p, "loop/bend_calm", &l->bend_calm);
    dbl(p, "loop/next_trace", &l->next_trace, 1);
    dbl(p, "loop/next_snap", &l->next_snap, 1);
    dbl(p, "loop/dt_logged", &l->dt_logged, 1);
    dbl(p, "loop/stretch", &l->stretch, 1);
    dbl(p, "loop/wall_s", &l->wall_s, 1);
}

/* The result so far: its scalars, snapshots (on the grid r->M), trace,
 * adaptivity log and probe log, as they are before the end of the run adds
 * its last trace point and snapshot. */
static void visit_result(struct pass *p, fil_result *r)
{
    lng(p, "result/steps_rejected", &r->steps_rejected);
    lng(p, "result/newton_iterations", &r->newton_iterations);
    lng(p, "result/jacobians", &r->jacobians);
    lng(p, "result/newton_failures", &r->newton_failures);
    dbl(p, "result/energy_initial", &r->energy_initial, 1);
    dbl(p, "result/energy", &r->energy, 1);
    dbl(p, "result/energy_bending", &r->energy_bending, 1);
    dbl(p, "result/energy_capillary", &r->energy_capillary, 1);
    dbl(p, "result/energy_work", &r->energy_work, 1);
    dbl(p, "result/max_stretch", &r->max_stretch, 1);
    lng(p, "result/energy_rises", &r->energy_rises);
    lng(p, "result/energy_checked", &r->energy_checked);
    dbl(p, "result/energy_rise_max", &r->energy_rise_max, 1);
    dbl(p, "result/energy_rise_sum", &r->energy_rise_sum, 1);
    dbl(p, "result/t_rest", &r->t_rest, 1);
    grid(p, "result/M", &r->M);
    entries(p, "result/n_snap", &r->n_snap, "result/snap_step");
    entries(p, "result/n_trace", &r->n_trace, "result/trace_step");
    entries(p, "result/n_events", &r->n_events, "result/event_t");
    entries(p, "result/n_probe_log", &r->n_probe_log, "result/probe_t");
    /* a run's result holds its first trace point from the start, and
     * run.c's finish reads the last */
    if (p->restore && !p->rc && r->n_trace == 0)
        p->rc = fil_error_set(p->err, FIL_EINVAL,
                              "checkpoint: result/n_trace: 0, not even the first trace point");
    if (p->restore) {
        r->cap_snap = r->n_snap;
        r->cap_trace = r->n_trace;
        r->cap_events = r->n_events;
        r->cap_probes = r->n_probe_log;
    }
    const size_t ns = r->n_snap, nst = r->M + 1, nt = r->n_trace;
    const size_t n_tension = product(p, "result/snap_tension", ns, nst);
    owned(p, "result/snap_step", CK_LONG, (void **)&r->snap_step, ns);
    owned(p, "result/snap_t", CK_DOUBLE, (void **)&r->snap_t, ns);
    owned(p, "result/snap_xy", CK_DOUBLE, (void **)&r->snap_xy,
          product(p, "result/snap_xy", 2, n_tension));
    owned(p, "result/snap_tension", CK_DOUBLE, (void **)&r->snap_tension, n_tension);
    owned(p, "result/trace_step", CK_LONG, (void **)&r->trace_step, nt);
    owned(p, "result/trace_t", CK_DOUBLE, (void **)&r->trace_t, nt);
    owned(p, "result/trace_energy", CK_DOUBLE, (void **)&r->trace_energy, nt);
    owned(p, "result/trace_bending", CK_DOUBLE, (void **)&r->trace_bending, nt);
    owned(p, "result/trace_capillary", CK_DOUBLE, (void **)&r->trace_capillary, nt);
    owned(p, "result/trace_stretch", CK_DOUBLE, (void **)&r->trace_stretch, nt);
    owned(p, "result/trace_dt", CK_DOUBLE, (void **)&r->trace_dt, nt);
    owned(p, "result/event_t", CK_DOUBLE, (void **)&r->event_t, r->n_events);
    owned(p, "result/event_dt", CK_DOUBLE, (void **)&r->event_dt, r->n_events);
    owned(p, "result/event_M", CK_LONG, (void **)&r->event_M, r->n_events);
    owned(p, "result/probe_t", CK_DOUBLE, (void **)&r->probe_t, r->n_probe_log);
    owned(p, "result/probe_duration", CK_DOUBLE, (void **)&r->probe_duration, r->n_probe_log);
    owned(p, "result/probe_amplitude", CK_DOUBLE, (void **)&r->probe_amplitude, r->n_probe_log);
    owned(p, "result/probe_distance", CK_DOUBLE, (void **)&r->probe_distance, r->n_probe_log);
    owned(p, "result/probe_outcome", CK_INT, (void **)&r->probe_outcome, r->n_probe_log);
}

int fil_checkpoint_take(const fil_sim *sim, const fil_rest *rest, const fil_loop *loop,
                        const fil_result *r, fil_checkpoint **out)
{
    *out = NULL;
    struct pass p = {checkpoint_new(), 0, FIL_OK, NULL, NULL};
    if (!p.ck) return FIL_ENOMEM;
    /* taking only reads: the casts serve the visitors' two directions */
    visit_sim(&p, (fil_sim *)sim);
    visit_implicit(&p, (fil_sim *)sim);
    visit_rest(&p, (fil_rest *)rest);
    visit_loop(&p, (fil_loop *)loop);
    visit_result(&p, (fil_result *)r);
    if (p.rc) {
        fil_checkpoint_free(p.ck);
        return p.rc;
    }
    *out = p.ck;
    return FIL_OK;
}

int fil_checkpoint_result(const fil_checkpoint *ck, const fil_scene *sc, fil_result *r,
                          fil_error *err)
{
    struct pass p = {(fil_checkpoint *)ck, 1, FIL_OK, err, sc};
    visit_result(&p, r);
    if (p.rc) fil_result_free(r);
    return p.rc;
}

/* The values of a checkpoint's item, which must hold n of `type`. */
static const void *item_data(const fil_checkpoint *ck, const char *name, enum ck_type type,
                             size_t n, fil_error *err)
{
    const struct ck_item *it = find(ck, name);
    if (!it || it->type != type || it->n != n) {
        fil_error_set(err, FIL_EINVAL, "checkpoint: %s missing or malformed", name);
        return NULL;
    }
    return it->data;
}

int fil_checkpoint_restore(const fil_checkpoint *ck, const fil_scene *sc, fil_sim *sim,
                           fil_rest *rest, fil_loop *loop, fil_result *r, fil_error *err)
{
    /* the grid, the positions, the time and the pulling direction set up the
     * simulation; the pass then overwrites all of its state */
    const long *M = item_data(ck, "sim/M", CK_LONG, 1, err);
    if (!M) return FIL_EINVAL;
    int rc = scene_grid(sc, "sim/M", *M, err);
    if (rc) return rc;
    const size_t n = (size_t)*M + 1;
    const double *x = item_data(ck, "sim/x", CK_DOUBLE, n, err);
    const double *y = item_data(ck, "sim/y", CK_DOUBLE, n, err);
    const double *t = item_data(ck, "sim/t", CK_DOUBLE, 1, err);
    const double *e = item_data(ck, "sim/e", CK_DOUBLE, 2, err);
    if (!x || !y || !t || !e) return FIL_EINVAL;
    rc = fil_sim_init_at(sim, sc, x, y, (size_t)*M, *t, e, err);
    if (rc) return rc;
    struct pass p = {(fil_checkpoint *)ck, 1, FIL_OK, err, sc};
    visit_sim(&p, sim);
    visit_implicit(&p, sim);
    visit_rest(&p, rest);
    visit_loop(&p, loop);
    if (!p.rc) visit_result(&p, r);
    if (p.rc) {
        fil_sim_free(sim);
        fil_result_free(r);
    }
    return p.rc;
}

/* ------------------------------------------------------------- HDF5 */

static hid_t h5_type(enum ck_type t)
{
    return t == CK_DOUBLE ? H5T_NATIVE_DOUBLE : t == CK_LONG ? H5T_NATIVE_LONG : H5T_NATIVE_INT;
}

int fil_checkpoint_put_h5(int64_t file, const fil_checkpoint *ck)
{
    hid_t g = H5Gcreate2(file, "checkpoint", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) return -1;
    int format = CHECKPOINT_FORMAT;
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(g, "format", H5T_NATIVE_INT, space, H5P_DEFAULT, H5P_DEFAULT);
    herr_t st = a < 0 ? -1 : H5Awrite(a, H5T_NATIVE_INT, &format);
    if (a >= 0) H5Aclose(a);
    H5Sclose(space);
    st |= base_h5_put_string(g, ".", "code_version", ck->version);
    /* one group per state block, one dataset per piece */
    for (size_t i = 0; i < ck->n && st >= 0; i++) {
        const struct ck_item *it = &ck->item[i];
        char group[sizeof it->name];
        snprintf(group, sizeof group, "%s", it->name);
        char *slash = strchr(group, '/');
        if (!slash) return H5Gclose(g), -1;
        *slash = '\0';
        hid_t sub = H5Lexists(g, group, H5P_DEFAULT) > 0
                        ? H5Gopen2(g, group, H5P_DEFAULT)
                        : H5Gcreate2(g, group, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        unsigned long long dim = it->n;
        hid_t type = h5_type(it->type);
        st = sub < 0 ? -1 : base_h5_put_dataset(sub, slash + 1, type, type, 1, &dim, 0, it->data);
        if (sub >= 0) H5Gclose(sub);
    }
    H5Gclose(g);
    return st < 0 ? -1 : 0;
}

/* Reading: H5Ovisit over /checkpoint, each dataset an item. */
struct reader {
    fil_checkpoint *ck;
    const char *file;
    int rc;
    fil_error *err;
};

static herr_t read_item(hid_t g, const char *name, const H5O_info_t *info, void *data)
{
    struct reader *rd = data;
    if (info->type != H5O_TYPE_DATASET) return 0;
    /* numbers on one axis that the file stores in full, told before their
     * size is allocated */
    char why[BASE_H5_WHY_MAX];
    hsize_t n = 0;
    hid_t ds = strlen(name) < sizeof ((struct ck_item *)NULL)->name
                   ? base_h5_open_dataset(g, name, BASE_H5_NUMBERS, 1, &n, why)
                   : (snprintf(why, sizeof why, "a name no piece has"), -1);
    if (ds >= 0 && n == 0) {
        snprintf(why, sizeof why, "empty");
        H5Dclose(ds);
        ds = -1;
    }
    if (ds < 0) {
        rd->rc = fil_error_set(rd->err, FIL_EINVAL, "%s: /checkpoint/%s: %s", rd->file, name, why);
        return -1;
    }
    hid_t type = H5Dget_type(ds);
    enum ck_type t = H5Tget_class(type) == H5T_FLOAT ? CK_DOUBLE
                     : H5Tget_size(type) == sizeof(long) ? CK_LONG : CK_INT;
    H5Tclose(type);
    void *buf = malloc((size_t)n * type_size(t));
    int rc = !buf ? FIL_ENOMEM
             : H5Dread(ds, h5_type(t), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0
                 ? FIL_EINVAL
                 : append(rd->ck, name, t, buf, (size_t)n);
    free(buf);
    H5Dclose(ds);
    if (!rc) return 0;
    rd->rc = fil_error_set(rd->err, rc, "%s: /checkpoint/%s: %s", rd->file, name,
                           rc == FIL_EINVAL ? "cannot be read (corrupt: checksum mismatch)"
                                            : "out of memory");
    return -1;
}

int fil_checkpoint_get_h5(int64_t file, const char *name, fil_checkpoint **out, fil_error *err)
{
    *out = NULL;
    hid_t g = H5Gopen2(file, "checkpoint", H5P_DEFAULT);
    if (g < 0) return fil_error_set(err, FIL_EINVAL, "%s: no /checkpoint", name);
    int format = 0;
    char why[BASE_H5_WHY_MAX], *version = NULL;
    int got = base_h5_get_number(g, ".", "format", H5T_NATIVE_INT, &format, why);
    if (got || format != CHECKPOINT_FORMAT) {
        H5Gclose(g);
        if (got)
            return fil_error_set(err, FIL_EINVAL, "%s: /checkpoint attribute format: %s", name,
                                 got > 0 ? "missing" : why);
        return fil_error_set(err, FIL_EINVAL, "%s: /checkpoint format %d, this code reads %d",
                             name, format, CHECKPOINT_FORMAT);
    }
    /* a version that is not one string stays unknown: it only warns */
    base_h5_get_string(g, ".", "code_version", &version, why);
    struct reader rd = {checkpoint_new(), name, FIL_OK, err};
    if (rd.ck) snprintf(rd.ck->version, sizeof rd.ck->version, "%s", version ? version : "");
    free(version);
    if (!rd.ck) {
        H5Gclose(g);
        return fil_error_set(err, FIL_ENOMEM, "%s: out of memory", name);
    }
    herr_t st = H5Ovisit(g, H5_INDEX_NAME, H5_ITER_NATIVE, read_item, &rd);
    H5Gclose(g);
    if (st < 0 || rd.rc) {
        fil_checkpoint_free(rd.ck);
        /* read_item's refusal, or HDF5's own failure to visit the group */
        return rd.rc ? rd.rc
                     : fil_error_set(err, FIL_EINVAL, "%s: /checkpoint cannot be read (corrupt)",
                                     name);
    }
    *out = rd.ck;
    return FIL_OK;
}

/* A string attribute of /parameters, malloc'ed; NULL when absent or not
 * one string. */
static char *parameter(hid_t file, const char *name)
{
    char why[BASE_H5_WHY_MAX], *text;
    base_h5_get_string(file, "/parameters", name, &text, why);
    return text;
}

static int read_checkpoint(const char *path, const void *image, size_t len, char **scene_json,
                           char code_version[64], fil_checkpoint **ck, fil_error *err)
{
    const char *name = path ? path : "run file image";
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    if (!path) {
        /* the core driver reads the image in place of a file */
        H5Pset_fapl_core(fapl, 1 << 20, 0);
        H5Pset_file_image(fapl, (void *)image, len);
    }
    hid_t file = H5Fopen(path ? path : "run-image.h5", H5F_ACC_RDONLY, fapl);
    H5Pclose(fapl);
    if (file < 0)
        return fil_error_set(err, FIL_EINVAL,
                             "%s: cannot open as HDF5 (not a run file, or truncated or corrupt)",
                             name);
    char *status = parameter(file, "status");
    char *scene = parameter(file, "scene");
    int rc = FIL_OK;
    if (!status || !scene || !*scene)
        rc = fil_error_set(err, FIL_EINVAL, "%s: not a run file (no /parameters status, scene)",
                           name);
    else if (H5Lexists(file, "checkpoint", H5P_DEFAULT) <= 0)
        rc = fil_error_set(err, FIL_EINVAL,
                           "%s: status %s, no checkpoint to resume (only an interrupted run "
                           "has one)", name, status);
    else
        rc = fil_checkpoint_get_h5(file, name, ck, err);
    H5Fclose(file);
    free(status);
    if (!rc) {
        snprintf(code_version, 64, "%s", (*ck)->version);
        *scene_json = scene;
    } else {
        free(scene);
    }
    return rc;
}

int fil_read_checkpoint(const char *path, const void *image, size_t len, char **scene_json,
                        char code_version[64], fil_checkpoint **ck, fil_error *err)
{
    *scene_json = NULL;
    *ck = NULL;
    base_h5_printer printer;
    base_h5_quiet(&printer);
    int rc = read_checkpoint(path, image, len, scene_json, code_version, ck, err);
    base_h5_restore(&printer);
    return rc;
}
