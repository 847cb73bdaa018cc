/* Ensemble statistics of final shapes: the probability of each class and of
 * each loop count over a group of runs, with Wilson score intervals. Wilson
 * rather than the normal (Wald) interval because ensembles are small (tens of
 * seeds) and outcomes are often certain or rare: Wald gives [p, p] at k = 0
 * or k = n and can leave [0, 1], Wilson does neither. */
#include "cat.h"

#include <gsl/gsl_cdf.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int cat_wilson(size_t k, size_t n, double confidence, cat_proportion *out, cat_error *err)
{
    if (!(confidence > 0 && confidence < 1))
        return cat_error_set(err, CAT_EINVAL, "confidence: %g is not in (0, 1)", confidence);
    if (k > n) return cat_error_set(err, CAT_EINVAL, "k: %zu successes in %zu trials", k, n);
    *out = (cat_proportion){.k = k, .n = n, .p = NAN, .lo = 0, .hi = 1};
    if (!n) return CAT_OK;
    double z = gsl_cdf_ugaussian_Pinv(0.5 + confidence / 2), nn = (double)n, p = (double)k / nn;
    double z2n = z * z / nn, centre = (p + z2n / 2) / (1 + z2n);
    double half = z / (1 + z2n) * sqrt(p * (1 - p) / nn + z2n / (4 * nn));
    out->p = p;
    /* At k = 0 and k = n the formula gives exactly 0 and 1 up to rounding. */
    out->lo = k ? fmax(0, centre - half) : 0;
    out->hi = k < n ? fmin(1, centre + half) : 1;
    return CAT_OK;
}

/* The columns that set up a run besides its seed and replica: a group is an
 * ensemble of noise seeds (or of thermal trajectories) only when all of them
 * are constant across it; kT among them, as each temperature is its own
 * ensemble. */
static const char *const inputs[] = {"omega", "force",  "delta", "shape", "mode",
                                     "k",     "amplitude", "kT", "preset", "M"};
_Static_assert(sizeof inputs / sizeof inputs[0] == CAT_ENSEMBLE_INPUTS, "cat.h names them");


int cat_ensemble_stats(const cat_row *const *rows, size_t n, double confidence,
                       cat_ensemble *out, cat_error *err)
{
    memset(out, 0, sizeof *out);
    size_t count[CAT_NCLASSES + 1] = {0};
    int lo = 0, hi = -1;
    for (size_t i = 0; i < n; i++) {
        int c = cat_class_from_name(rows[i]->class_name);
        count[c < 0 ? CAT_NCLASSES : c]++;
        if (c < 0) continue;
        out->shaped++;
        if (hi < lo || rows[i]->loops < lo) lo = rows[i]->loops;
        if (rows[i]->loops > hi) hi = rows[i]->loops;
    }
    out->runs = n;
    int rc = CAT_OK;
    for (int c = 0; c <= CAT_NCLASSES && !rc; c++)
        rc = cat_wilson(count[c], n, confidence, &out->classes[c], err);
    if (rc) return rc;
    out->loops_min = lo;
    out->nloops = hi - lo + 1;
    if (out->nloops > 0 && !(out->loops = calloc((size_t)out->nloops, sizeof *out->loops)))
        return cat_error_set(err, CAT_ENOMEM, "out of memory");
    /* the counts first, in one pass over the rows */
    for (size_t i = 0; i < n && out->nloops > 0; i++)
        if (cat_class_from_name(rows[i]->class_name) >= 0) out->loops[rows[i]->loops - lo].k++;
    for (int v = 0; v < out->nloops && !rc; v++)
        rc = cat_wilson(out->loops[v].k, out->shaped, confidence, &out->loops[v], err);
    for (size_t c = 0; c < sizeof inputs / sizeof inputs[0] && !rc; c++) {
        const cat_column *col = cat_column_find(inputs[c]);
        for (size_t i = 1; i < n; i++)
            if (cat_row_compare(rows[0], rows[i], &col, 1)) {
                out->varies[out->nvaries++] = col;
                break;
            }
    }
    if (rc) cat_ensemble_free(out);
    return rc;
}

void cat_ensemble_free(cat_ensemble *e)
{
    free(e->loops);
    e->loops = NULL;
    e->nloops = 0;
}
