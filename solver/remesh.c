/* Remeshing near contact (appendix A: "the spatial resolution is increased
 * adaptively" when the filament approaches itself). The state is carried to
 * the new grid by a natural cubic spline in arc length, station by station
 * in s, so the parametrisation by arc length is kept: each new station sits
 * at the same s on the same curve, and the curve's length changes only by the
 * interpolation error (fourth order in h, tests/test_remesh.c). */
#include "fil_internal.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_spline.h>
#include <stdlib.h>

/* GSL's failures come back as the statuses below, not through its error
 * handler: that is one per process, the program's to turn off once (fil.h).
 * A swap here at each call changed it for every thread of the process, and
 * hid failures from a handler the program had set, for each remesh. */
int fil_resample(const double *u, size_t M, double *out, size_t M_new, fil_error *err)
{
    if (M < 2 || M_new < 2) return fil_error_set(err, FIL_EINVAL, "resample: M %zu or %zu below 2", M, M_new);
    double *s = malloc((M + 1) * sizeof(double));
    gsl_spline *sp = gsl_spline_alloc(gsl_interp_cspline, M + 1);
    gsl_interp_accel *acc = gsl_interp_accel_alloc();
    int rc = FIL_OK;
    if (!s || !sp || !acc) {
        rc = fil_error_set(err, FIL_ENOMEM, "resample: out of memory at M = %zu", M);
        goto done;
    }
    for (size_t i = 0; i <= M; i++) s[i] = (double)i / (double)M;
    s[M] = 1.0;
    int st = gsl_spline_init(sp, s, u, M + 1);
    for (size_t j = 0; j <= M_new && st == GSL_SUCCESS; j++) {
        double sj = j == M_new ? 1.0 : (double)j / (double)M_new;
        st = gsl_spline_eval_e(sp, sj, acc, &out[j]);
    }
    if (st != GSL_SUCCESS)
        rc = fil_error_set(err, FIL_ENUMERIC, "resample: %s", gsl_strerror(st));
done:
    gsl_interp_accel_free(acc);
    gsl_spline_free(sp);
    free(s);
    return rc;
}

int fil_sim_restart(fil_sim *sim, const fil_scene *scene, const double *x, const double *y,
                    size_t M_new, fil_error *err)
{
    fil_sim fresh;
    int rc = fil_sim_init_at(&fresh, scene, x, y, M_new, sim->t, sim->e, err);
    if (rc) return rc;
    fresh.step = sim->step;
    fresh.dt_prev = sim->dt_prev;
    fresh.beta = sim->beta;
    fresh.kick = sim->kick;
    if (fresh.t < fresh.kick.until) /* the forces of the state, with the kick */
        fil_sim_forces(&fresh, fresh.x, fresh.y, fresh.t, fresh.Nx, fresh.Ny);
    fil_sim_free(sim);
    *sim = fresh;
    return FIL_OK;
}

int fil_sim_remesh(fil_sim *sim, const fil_scene *scene, size_t M_new, fil_error *err)
{
    const size_t n = M_new + 1;
    double *xy = malloc(2 * n * sizeof(double));
    if (!xy) return fil_error_set(err, FIL_ENOMEM, "remesh: out of memory at M = %zu", M_new);
    int rc = fil_resample(sim->x, sim->M, xy, M_new, err);
    if (!rc) rc = fil_resample(sim->y, sim->M, xy + n, M_new, err);
    if (!rc) rc = fil_sim_restart(sim, scene, xy, xy + n, M_new, err);
    free(xy);
    return rc;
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
int fil_sim_in_contact(const fil_sim *sim)
{
    return sim->contact_nearest < REFINE_RANGE * sim->epsilon;
}

/* Bends too tight for the grid in contact. The filament can bend tighter
 * than its own radius (nothing in the centreline model forbids it), and at
 * Omega = 1e5, epsilon = 2e-3 its strands do: a compressed strand between two
 * others (configs/long/straight-1e5.json at t = 1.6e-6) buckled into bends
 * that went from k epsilon = 0.3 to 2.5 in 5e-8, and at h = epsilon/4 the
 * run tore (stretch 0.2) at k epsilon = 2.5, at tol 1e-5 as at 1e-6. From
 * the state at k epsilon = 1.08 on h = epsilon/8 the same bends rose to 1.8
 * and relaxed, the run untorn (docs/validation.md section 9). So while a
 * bend is tighter than the filament's radius (k epsilon > BEND_REFINE) the
 * grid doubles; it returns once every bend has been below BEND_COARSEN /
 * epsilon for BEND_CALM accepted steps, so that a bend at the threshold does
 * not remesh every step. The threshold is the radius, not a fraction of h:
 * at 0.25 / h the coarser grids in contact of tests/test_stepping.c
 * (h = epsilon/2, epsilon/3) doubled at the loose tips of Fig. 5a's
 * accordion. The curvature is |x_ss| of the positions after the step
 * (fil_sim_max_curvature). */
#define BEND_REFINE 1.0
#define BEND_COARSEN 0.7
#define BEND_CALM 500

size_t fil_grid_wanted(fil_sim *sim, const fil_grids *g, double t_near, long *calm)
{
    if (sim->M < g->contact && fil_sim_in_contact(sim)) return g->contact;
    if (sim->M > g->base && !fil_sim_in_contact(sim) && sim->t - t_near >= COARSEN_AFTER)
        return g->base;
    if (g->finest > g->contact && sim->M >= g->contact) {
        double k_eps = fil_sim_max_curvature(sim) * sim->epsilon;
        if (!(k_eps <= BEND_REFINE)) {
            *calm = 0;
            return g->finest;
        }
        *calm = k_eps < BEND_COARSEN ? *calm + 1 : 0;
        if (sim->M == g->finest && *calm >= BEND_CALM) return g->contact;
    }
    return sim->M;
}
