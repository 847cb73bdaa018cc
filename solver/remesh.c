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
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = gsl_spline_init(sp, s, u, M + 1);
    for (size_t j = 0; j <= M_new && st == GSL_SUCCESS; j++) {
        double sj = j == M_new ? 1.0 : (double)j / (double)M_new;
        st = gsl_spline_eval_e(sp, sj, acc, &out[j]);
    }
    gsl_set_error_handler(old);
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

size_t fil_grid_wanted(const fil_sim *sim, size_t M_base, size_t M_contact, double t_near)
{
    if (sim->M < M_contact && fil_sim_in_contact(sim)) return M_contact;
    if (sim->M > M_base && !fil_sim_in_contact(sim) && sim->t - t_near >= COARSEN_AFTER)
        return M_base;
    return sim->M;
}
