/* The sweep's time left, learnt from the runs that have finished.
 *
 * The a-priori cost (swp_run.cost: steps to t_end x (M+1)^2 x (1 +
 * (Omega/500)^1.5)) orders the queue, but as a clock it is far off: a run
 * with the equilibrium stop ends at its certified rest, often a tenth of
 * t_end, and a shape in contact costs orders of magnitude more per unit of
 * time than one that is not (issue 15: the first estimate was ~1h37m for a
 * sweep of 2m42s). So each finished run's wall time is a data point, and
 *
 *     log(wall_s / cost) = b0 + sum_j b_j z_j,
 *     z = (log(1 + Omega), F, log M, unstable, hairpin), each standardised
 *     over the finished runs,
 *
 * is fitted by least squares with a ridge of RIDGE on the slopes, and a run
 * outside the finished runs' range of a feature takes the correction at the
 * range's edge: the queue runs the largest a-priori cost first, so the first
 * records are all at the largest Omega, and a slope from Omega = 2500 and
 * 3000 carried to 200 once predicted 3.6e5 hours for an 8-minute sweep (on
 * configs/eta-grid.json). Beyond the data the a-priori cost's own shape
 * carries the estimate. Fitting the
 * log cost per unit of simulated time and the log time reached separately,
 * on the same features, would give the same sum: least squares is linear in
 * y. The prior cost is the offset, so with slopes 0 (fewer than MIN_FIT runs,
 * a feature that does not vary yet, or the ridge on little data) the estimate
 * is the a-priori cost's shape scaled by what the runs so far took: the
 * estimate the sweep had before, without its t_end.
 *
 * The last two are what the cost scatters by at one (Omega, F, M), a factor
 * of 10: whether Omega is above the linear threshold Omega_c(F) (below it
 * the seed decays and rests in a fraction of a second, above it folds into
 * contact), and whether the shape starts in contact (the hairpin). Without
 * them the default sweep's estimate at 90% was 4.77 times the time left:
 * its last runs are the cheap ones below the threshold, which the fit on
 * log(1 + Omega) alone expected to cost the grid's average run. What is
 * left of the scatter is handled so: a run is expected to take exp(fit) times each finished run's
 * exp(residual) in turn, averaged (Duan's smearing; exp(fit) alone is the
 * geometric mean, below the sum), and a run under way for `age` seconds
 * the same average over the residuals that take it past its age, less the
 * age: on configs/eta-grid.json the sweep ended on a sine run at Omega = 700
 * of 26.6 s among neighbours of 3 to 13 s, and an expected time less its age
 * put the time left at 3 s when 12 were left. */
#include "sweep.h"

#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Slopes are fitted from this many finished runs on: with fewer, a slope is
 * as much the scatter between shapes as an effect of the feature. */
#define MIN_FIT 4
/* The ridge, in units of one run's weight on a standardised feature: it
 * keeps a slope from extrapolating off two nearby points, and fades as runs
 * come in. */
#define RIDGE 1.0

static void features(const swp_run *r, double z[SWP_ETA_NFEAT])
{
    z[0] = log1p(r->omega > 0 ? r->omega : 0);
    z[1] = r->force;
    z[2] = log(r->M > 1 ? r->M : 1);
    z[3] = r->unstable;
    z[4] = r->hairpin;
}

int swp_eta_init(swp_eta *e, const swp_config *cfg, swp_error *err)
{
    memset(e, 0, sizeof *e);
    e->cfg = cfg;
    e->x = malloc((cfg->n + 1) * SWP_ETA_NFEAT * sizeof *e->x);
    e->y = malloc((cfg->n + 1) * sizeof *e->y);
    e->ratio = malloc((cfg->n + 1) * sizeof *e->ratio);
    e->sorted = malloc((cfg->n + 1) * sizeof *e->sorted);
    e->tail = malloc((cfg->n + 2) * sizeof *e->tail);
    if (!e->x || !e->y || !e->ratio || !e->sorted || !e->tail) {
        swp_eta_free(e);
        return swp_error_set(err, SWP_ENOMEM, "out of memory for the time-left fit");
    }
    return SWP_OK;
}

void swp_eta_free(swp_eta *e)
{
    free(e->x);
    free(e->y);
    free(e->ratio);
    free(e->sorted);
    free(e->tail);
    memset(e, 0, sizeof *e);
}

/* Below this many finished runs the fit is made again at every one; above,
 * when they have grown by 1/16 since the last: a fit costs O(runs), and at
 * every record of a sweep of 1e5 runs that is O(runs^2) on rank 0. */
#define REFIT_ALWAYS 256

/* The log of the cost factor the fit gives features z. */
static double fit_of(const swp_eta *e, const double *z)
{
    double fit = e->b0;
    for (int j = 0; j < SWP_ETA_NFEAT; j++)
        if (e->scale[j] > 0) fit += e->b[j] * (z[j] - e->mean[j]) / e->scale[j];
    return fit;
}

static int ascending(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The fit over the e->n points: mean, scale, range, slopes, residuals. */
static void refit(swp_eta *e)
{
    const size_t n = e->n;
    double ybar = 0;
    for (size_t k = 0; k < n; k++) ybar += e->y[k] / (double)n;
    e->b0 = ybar;
    for (int j = 0; j < SWP_ETA_NFEAT; j++) {
        double m = 0, v = 0;
        for (size_t k = 0; k < n; k++) m += e->x[k * SWP_ETA_NFEAT + j] / (double)n;
        for (size_t k = 0; k < n; k++) v += pow(e->x[k * SWP_ETA_NFEAT + j] - m, 2) / (double)n;
        e->mean[j] = m;
        e->scale[j] = v > 0 ? sqrt(v) : 0;
        e->lo[j] = e->hi[j] = e->x[j];
        for (size_t k = 1; k < n; k++) {
            e->lo[j] = fmin(e->lo[j], e->x[k * SWP_ETA_NFEAT + j]);
            e->hi[j] = fmax(e->hi[j], e->x[k * SWP_ETA_NFEAT + j]);
        }
        e->b[j] = 0;
    }
    if (n >= MIN_FIT) {
        double a[SWP_ETA_NFEAT * SWP_ETA_NFEAT] = {0}, rhs[SWP_ETA_NFEAT] = {0};
        for (size_t k = 0; k < n; k++) {
            double z[SWP_ETA_NFEAT];
            for (int j = 0; j < SWP_ETA_NFEAT; j++)
                z[j] = e->scale[j] > 0 ? (e->x[k * SWP_ETA_NFEAT + j] - e->mean[j]) / e->scale[j] : 0;
            for (int i = 0; i < SWP_ETA_NFEAT; i++) {
                rhs[i] += z[i] * (e->y[k] - ybar);
                for (int j = 0; j < SWP_ETA_NFEAT; j++) a[i * SWP_ETA_NFEAT + j] += z[i] * z[j];
            }
        }
        for (int i = 0; i < SWP_ETA_NFEAT; i++) a[i * SWP_ETA_NFEAT + i] += RIDGE;
        /* positive definite by the ridge: Cholesky cannot fail */
        gsl_matrix_view A = gsl_matrix_view_array(a, SWP_ETA_NFEAT, SWP_ETA_NFEAT);
        gsl_vector_view B = gsl_vector_view_array(rhs, SWP_ETA_NFEAT);
        gsl_linalg_cholesky_decomp1(&A.matrix);
        gsl_linalg_cholesky_svx(&A.matrix, &B.vector);
        memcpy(e->b, rhs, sizeof rhs);
    }
    e->ratio_sum = 0;
    for (size_t k = 0; k < n; k++) {
        e->ratio[k] = exp(e->y[k] - fit_of(e, &e->x[k * SWP_ETA_NFEAT]));
        e->ratio_sum += e->ratio[k];
    }
    memcpy(e->sorted, e->ratio, n * sizeof *e->sorted);
    qsort(e->sorted, n, sizeof *e->sorted, ascending);
    e->tail[n] = 0;
    for (size_t k = n; k-- > 0;) e->tail[k] = e->tail[k + 1] + e->sorted[k];
    e->fitted = n;
}

void swp_eta_add(swp_eta *e, size_t i, double wall_s)
{
    const swp_run *r = &e->cfg->runs[i];
    /* a failed run's record has no wall time: it says nothing of the cost */
    if (!(wall_s > 0) || !(r->cost > 0) || e->n >= e->cfg->n) return;
    features(r, &e->x[e->n * SWP_ETA_NFEAT]);
    e->y[e->n] = log(wall_s / r->cost);
    e->n++;
    if (e->n <= REFIT_ALWAYS || e->n >= e->fitted + e->fitted / 16) {
        refit(e);
        return;
    }
    /* between fits: its residual from the last fit */
    size_t k = e->n - 1;
    e->ratio[k] = exp(e->y[k] - fit_of(e, &e->x[k * SWP_ETA_NFEAT]));
    e->ratio_sum += e->ratio[k];
}

double swp_eta_left_s(const swp_eta *e, size_t i, double age)
{
    if (e->n == 0) return -1;
    const swp_run *r = &e->cfg->runs[i];
    double z[SWP_ETA_NFEAT], fit = e->b0;
    features(r, z);
    for (int j = 0; j < SWP_ETA_NFEAT; j++)
        if (e->scale[j] > 0)
            fit += e->b[j] * (fmin(fmax(z[j], e->lo[j]), e->hi[j]) - e->mean[j]) / e->scale[j];
    double p = exp(fit) * r->cost;
    if (!(age > 0)) return p * e->ratio_sum / (double)e->n;
    /* the ratios that take it past its age, among those of the last fit
     * (all but at most 1/16 of the finished runs): O(log runs) */
    size_t lo = 0, hi = e->fitted;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (p * e->sorted[mid] > age) hi = mid; else lo = mid + 1;
    }
    size_t m = e->fitted - lo;
    /* older than any finished run took, for its fit: no data says how much
     * longer; as long again as it has run */
    return m ? (p * e->tail[lo] - age * (double)m) / (double)m : age;
}
