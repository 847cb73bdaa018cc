/* A run's result as it grows: snapshots, the trace of observables, the
 * adaptivity log and the probes, each a set of arrays grown together. */
#include "fil_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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
int fil_result_add_snapshot(fil_result *r, const fil_sim *sim)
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

int fil_result_add_trace(fil_result *r, fil_sim *sim, double stretch, double dt)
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
    if (k > 0) {
        const double t0 = r->trace_t[k - 1];
        /* the kick is in the explicit force the step after it ends
         * extrapolates from (as minus w times the last kick), so the
         * interval that starts as it ends has its work too */
        const int kicked = sim->kick.force != 0.0 && sim->kick.until >= t0;
        const int pulled = fil_force_at(&sim->force, t0) != fil_force_at(&sim->force, sim->t);
        if (!kicked && !pulled) {
            double rise = e.total - r->trace_energy[k - 1];
            r->energy_checked++;
            if (rise > 0.0) r->energy_rise_sum += rise;
            if (rise > r->energy_rise_max) r->energy_rise_max = rise;
            if (rise > FIL_ENERGY_RISE_TOL * fabs(e.total)) r->energy_rises++;
        }
    }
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

int fil_result_add_event(fil_result *r, double t, double dt, long M)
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

int fil_result_add_probe(fil_result *r, const fil_probe *p)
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
