/* Shape descriptors and the classifier. The criteria and the reasons for the
 * thresholds are in docs/shapes.md; this file follows its sections:
 *   1. descriptors on the stations as given (curvature, turning, moments);
 *   2. everything that counts (bends, contact bands, crossings) on a copy
 *      resampled at a spacing fixed in arc length, so that counts do not
 *      depend on the caller's resolution;
 *   3. the decision between the classes. */
#include "cat.h"

#include <gsl/gsl_fft_real.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* Resampling spacing as a fraction of the contact distance: fine enough that
 * a strand crossing a contact disk leaves ~20 stations in it. */
#define SAMPLES_PER_CONTACT 12
/* More stations than this after resampling means a contact distance absurdly
 * small for the filament's length: the pair search is quadratic, 1 s here
 * at this bound (a filament 50 times as long as the default contact
 * distance's unit), and took 23 s at 10^5 (catalogue classify of a CSV of
 * 200 stations along 240 lengths, found by the run file's fuzz target). */
#define MAX_SAMPLES 20000

#define CAT_X(id, name) name,
static const char *const class_names[CAT_NCLASSES] = {CAT_CLASSES(CAT_X)};
#undef CAT_X

const char *cat_class_name(enum cat_class c)
{
    return (unsigned)c < CAT_NCLASSES ? class_names[c] : NULL;
}

int cat_class_from_name(const char *name)
{
    return base_name_find(class_names, CAT_NCLASSES, name);
}

void cat_shape_defaults(cat_shape_opts *o, double epsilon)
{
    o->contact = 3 * epsilon;
    o->exclude = 2 * o->contact;
    o->min_band = o->contact / 2;
    o->eye_max = 4 * o->contact;
    o->bend_min = 0.25;
    o->fold_turn = 0.75 * PI;
}

void cat_shape_free(cat_shape *shape)
{
    free(shape->curvature);
    free(shape->bands);
    shape->curvature = NULL;
    shape->bands = NULL;
    shape->n = shape->nbands = 0;
}

/* ------------------------------------------- 1. descriptors on the stations */

static double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

static int check_input(const double *x, const double *y, size_t n, cat_error *err)
{
    if (n < 3) return cat_error_set(err, CAT_EINVAL, "stations: %zu given, at least 3 needed", n);
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]) || !isfinite(y[i]))
            return cat_error_set(err, CAT_EINVAL, "station %zu: (%g, %g) is not finite", i, x[i],
                                 y[i]);
    return CAT_OK;
}

int cat_curvature(const double *x, const double *y, size_t n, double *kappa, cat_error *err)
{
    int rc = check_input(x, y, n, err);
    if (rc) return rc;
    for (size_t i = 1; i + 1 < n; i++) {
        double ax = x[i] - x[i - 1], ay = y[i] - y[i - 1];
        double bx = x[i + 1] - x[i], by = y[i + 1] - y[i];
        double den = hypot(ax, ay) * hypot(bx, by) * hypot(ax + bx, ay + by);
        /* A repeated station has no defined bend: zero rather than a NaN. */
        kappa[i] = den > 0 ? 2 * cross2(ax, ay, bx, by) / den : 0.0;
    }
    kappa[0] = kappa[1];
    kappa[n - 1] = kappa[n - 2];
    return CAT_OK;
}

/* Exterior angles summed over the interior stations, plus half the first and
 * last at the ends: the chords of the end segments miss half a station's
 * turn each, and this makes the sum exact on a circular arc. */
static void turning(const double *x, const double *y, size_t n, double *signed_turn,
                    double *abs_turn)
{
    double sum = 0, asum = 0, first = 0, last = 0;
    for (size_t i = 1; i + 1 < n; i++) {
        double ax = x[i] - x[i - 1], ay = y[i] - y[i - 1];
        double bx = x[i + 1] - x[i], by = y[i + 1] - y[i];
        double phi = atan2(cross2(ax, ay, bx, by), ax * bx + ay * by);
        if (i == 1) first = phi;
        last = phi;
        sum += phi;
        asum += fabs(phi);
    }
    *signed_turn = sum + (first + last) / 2;
    *abs_turn = asum + (fabs(first) + fabs(last)) / 2;
}

/* Second moments of the polyline as a uniform line density (exact on each
 * segment), so a straight filament has R_g = L / sqrt(12) at any N. They are
 * taken about the first station, which keeps the cancellation in
 * <x^2> - <x>^2 small wherever the filament lies. */
static void moments(const double *x, const double *y, size_t n, cat_shape *out)
{
    double L = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (size_t i = 0; i + 1 < n; i++) {
        double l = hypot(x[i + 1] - x[i], y[i + 1] - y[i]);
        double px = x[i] - x[0], py = y[i] - y[0], qx = x[i + 1] - x[0], qy = y[i + 1] - y[0];
        L += l;
        sx += l * (px + qx) / 2;
        sy += l * (py + qy) / 2;
        sxx += l * (px * px + px * qx + qx * qx) / 3;
        syy += l * (py * py + py * qy + qy * qy) / 3;
        sxy += l * (2 * px * py + 2 * qx * qy + px * qy + qx * py) / 6;
    }
    double mx = sx / L, my = sy / L;
    double cxx = fmax(sxx / L - mx * mx, 0), cyy = fmax(syy / L - my * my, 0);
    double cxy = sxy / L - mx * my;
    double tr = cxx + cyy, disc = sqrt((cxx - cyy) * (cxx - cyy) / 4 + cxy * cxy);
    double l1 = tr / 2 + disc, l2 = fmax(tr / 2 - disc, 0);
    out->length = L;
    out->gyration_radius = sqrt(tr);
    out->aspect = l1 > 0 ? sqrt(l2 / l1) : 0;
    out->end_to_end = hypot(x[n - 1] - x[0], y[n - 1] - y[0]);
}

/* ------------------------------------------ 2. the resampled centreline */

typedef struct curve {
    size_t m;       /* stations 0..m-1 */
    double h;       /* their spacing in arc length */
    double *x, *y;  /* positions */
    double *tx, *ty;/* unit tangents */
    double *theta;  /* unwrapped angle of segment k (k < m - 1) */
} curve;

static void curve_free(curve *c) { free(c->x); }

static int resample(const double *x, const double *y, size_t n, double length, double spacing,
                    curve *c, cat_error *err)
{
    double segs = ceil(length / spacing);
    if (segs > MAX_SAMPLES)
        return cat_error_set(err, CAT_EINVAL,
                             "contact: %g is too small for a filament of length %g", spacing *
                             SAMPLES_PER_CONTACT, length);
    c->m = (size_t)fmax(segs, 2) + 1;
    c->h = length / (double)(c->m - 1);
    c->x = malloc(5 * c->m * sizeof *c->x);
    if (!c->x) return cat_error_set(err, CAT_ENOMEM, "out of memory resampling %zu stations", c->m);
    c->y = c->x + c->m;
    c->tx = c->y + c->m;
    c->ty = c->tx + c->m;
    c->theta = c->ty + c->m;
    size_t seg = 0;
    double s0 = 0, l = hypot(x[1] - x[0], y[1] - y[0]);
    for (size_t k = 0; k < c->m; k++) {
        double s = (double)k * c->h;
        while (seg + 2 < n && s0 + l < s) {
            s0 += l;
            seg++;
            l = hypot(x[seg + 1] - x[seg], y[seg + 1] - y[seg]);
        }
        double u = l > 0 ? fmin(fmax((s - s0) / l, 0), 1) : 0;
        c->x[k] = x[seg] + u * (x[seg + 1] - x[seg]);
        c->y[k] = y[seg] + u * (y[seg + 1] - y[seg]);
    }
    for (size_t k = 0; k < c->m; k++) {
        size_t a = k ? k - 1 : 0, b = k + 1 < c->m ? k + 1 : k;
        double dx = c->x[b] - c->x[a], dy = c->y[b] - c->y[a], d = hypot(dx, dy);
        c->tx[k] = d > 0 ? dx / d : 1;
        c->ty[k] = d > 0 ? dy / d : 0;
    }
    for (size_t k = 0; k + 1 < c->m; k++) {
        double a = atan2(c->y[k + 1] - c->y[k], c->x[k + 1] - c->x[k]);
        if (k) a += 2 * PI * round((c->theta[k - 1] - a) / (2 * PI));
        c->theta[k] = a;
    }
    return CAT_OK;
}

/* A bend: a monotone stretch of the tangent angle, ended when the angle turns
 * back by at least `bend_min` (a zigzag filter: wiggles smaller than that,
 * noise included, never split or end a bend). */
typedef struct bend {
    double turn; /* signed angle turned */
    double s;    /* where half of it has been turned */
} bend;

static bend make_bend(const curve *c, size_t from, size_t to)
{
    double mid = (c->theta[from] + c->theta[to]) / 2, dir = c->theta[to] > c->theta[from] ? 1 : -1;
    size_t k = from;
    while (k < to && (c->theta[k] - mid) * dir < 0) k++;
    return (bend){c->theta[to] - c->theta[from], ((double)k + 0.5) * c->h};
}

static size_t find_bends(const curve *c, double thr, bend *out)
{
    size_t nseg = c->m - 1, nb = 0, lo = 0, hi = 0, piv = 0, ext = 0;
    const double *th = c->theta;
    int dir = 0;
    for (size_t k = 1; k < nseg; k++) {
        if (!dir) {
            if (th[k] > th[hi]) hi = k;
            if (th[k] < th[lo]) lo = k;
            if (th[hi] - th[lo] >= thr) {
                dir = hi > lo ? 1 : -1;
                piv = dir > 0 ? lo : hi;
                ext = k;
            }
        } else if ((th[k] - th[ext]) * dir > 0) {
            ext = k;
        } else if ((th[ext] - th[k]) * dir >= thr) {
            out[nb++] = make_bend(c, piv, ext);
            piv = ext;
            ext = k;
            dir = -dir;
        }
    }
    if (dir) out[nb++] = make_bend(c, piv, ext);
    return nb;
}

/* Contact pairs (i, j), j - i > exclude / h, closer than `contact`, stored
 * row by row as runs of consecutive j. A band is a connected set of runs:
 * runs of rows up to `reach` apart whose j ranges come within `reach`
 * stations of each other, which bridges gaps shorter than contact / 2. */
typedef struct run {
    size_t i, j0, j1;
    size_t parent;
    double dmin, dot; /* distance and tangent dot product at the closest pair */
} run;

static size_t find_root(run *r, size_t k)
{
    while (r[k].parent != k) k = r[k].parent = r[r[k].parent].parent;
    return k;
}

static int find_runs(const curve *c, const cat_shape_opts *o, run **out, size_t *nout,
                     cat_error *err)
{
    size_t cap = 64, n = 0, skip = (size_t)floor(o->exclude / c->h) + 1;
    double c2 = o->contact * o->contact;
    run *r = malloc(cap * sizeof *r);
    if (!r) return cat_error_set(err, CAT_ENOMEM, "out of memory (contact map)");
    for (size_t i = 0; i < c->m; i++) {
        for (size_t j = i + skip; j < c->m; j++) {
            double dx = c->x[j] - c->x[i], dy = c->y[j] - c->y[i], d2 = dx * dx + dy * dy;
            if (d2 >= c2) continue;
            if (!n || r[n - 1].i != i || r[n - 1].j1 + 1 != j) {
                if (n == cap) {
                    run *g = realloc(r, (cap *= 2) * sizeof *r);
                    if (!g) {
                        free(r);
                        return cat_error_set(err, CAT_ENOMEM, "out of memory (contact map)");
                    }
                    r = g;
                }
                r[n] = (run){i, j, j, n, INFINITY, 0};
                n++;
            }
            run *cur = &r[n - 1];
            cur->j1 = j;
            if (sqrt(d2) < cur->dmin) {
                cur->dmin = sqrt(d2);
                cur->dot = c->tx[i] * c->tx[j] + c->ty[i] * c->ty[j];
            }
        }
    }
    *out = r;
    *nout = n;
    return CAT_OK;
}

static int cmp_band(const void *a, const void *b)
{
    const cat_band *p = a, *q = b;
    return (p->a0 > q->a0) - (p->a0 < q->a0);
}

static int find_bands(const curve *c, const cat_shape_opts *o, cat_shape *out, cat_error *err)
{
    run *r = NULL;
    size_t nr = 0;
    int rc = find_runs(c, o, &r, &nr, err);
    if (rc) return rc;
    size_t reach = (size_t)ceil(0.5 * o->contact / c->h);
    for (size_t a = 0; a < nr; a++)
        for (size_t b = a + 1; b < nr && r[b].i <= r[a].i + reach; b++)
            if (r[b].i > r[a].i && r[b].j0 <= r[a].j1 + reach && r[b].j1 + reach >= r[a].j0) {
                /* the smaller root stays: a set's root is its first run */
                size_t ra = find_root(r, a), rb = find_root(r, b);
                r[ra > rb ? ra : rb].parent = ra < rb ? ra : rb;
            }
    cat_band *bands = calloc(nr ? nr : 1, sizeof *bands);
    size_t *slot = malloc((nr ? nr : 1) * sizeof *slot), nb = 0;
    double *weight = calloc(nr ? nr : 1, sizeof *weight);
    if (!bands || !slot || !weight) {
        free(r), free(bands), free(slot), free(weight);
        return cat_error_set(err, CAT_ENOMEM, "out of memory (contact bands)");
    }
    /* Runs come in increasing i, so a root is met before or with its members. */
    for (size_t k = 0; k < nr; k++) {
        size_t root = find_root(r, k);
        if (root == k) {
            slot[k] = nb;
            bands[nb++] = (cat_band){.a0 = (double)r[k].i, .a1 = (double)r[k].i,
                                     .b0 = (double)r[k].j0, .b1 = (double)r[k].j1,
                                     .eye = (double)(r[k].j0 - r[k].i)};
        }
        cat_band *b = &bands[slot[root]];
        b->a0 = fmin(b->a0, (double)r[k].i);
        b->a1 = fmax(b->a1, (double)r[k].i);
        b->b0 = fmin(b->b0, (double)r[k].j0);
        b->b1 = fmax(b->b1, (double)r[k].j1);
        b->eye = fmin(b->eye, (double)(r[k].j0 - r[k].i));
        b->gap += r[k].dmin;
        b->alignment += r[k].dot;
        weight[slot[root]] += 1;
    }
    size_t kept = 0;
    for (size_t k = 0; k < nb; k++) {
        cat_band b = bands[k];
        b.a0 *= c->h, b.a1 *= c->h, b.b0 *= c->h, b.b1 *= c->h, b.eye *= c->h;
        b.gap /= weight[k];
        b.alignment /= weight[k];
        b.length = ((b.a1 - b.a0) + (b.b1 - b.b0)) / 2;
        b.parallel = b.alignment > 0;
        /* A parallel band always closes a loop: the strand between its sides
         * has turned all the way round to run alongside itself again. */
        b.loop = b.parallel || b.eye > o->eye_max;
        if (b.length >= o->min_band) bands[kept++] = b;
    }
    qsort(bands, kept, sizeof *bands, cmp_band);
    free(r), free(slot), free(weight);
    out->bands = bands;
    out->nbands = kept;
    return CAT_OK;
}

/* Proper intersections of non-adjacent segments: a filament in contact never
 * crosses itself, one run without the contact model may. */
static int count_crossings(const curve *c)
{
    int n = 0;
    for (size_t a = 0; a + 1 < c->m; a++) {
        double ax = c->x[a], ay = c->y[a], bx = c->x[a + 1], by = c->y[a + 1];
        for (size_t k = a + 2; k + 1 < c->m; k++) {
            double px = c->x[k], py = c->y[k], qx = c->x[k + 1], qy = c->y[k + 1];
            if (fmax(px, qx) < fmin(ax, bx) || fmin(px, qx) > fmax(ax, bx) ||
                fmax(py, qy) < fmin(ay, by) || fmin(py, qy) > fmax(ay, by))
                continue;
            double d1 = cross2(bx - ax, by - ay, px - ax, py - ay);
            double d2 = cross2(bx - ax, by - ay, qx - ax, qy - ay);
            double d3 = cross2(qx - px, qy - py, ax - px, ay - py);
            double d4 = cross2(qx - px, qy - py, bx - px, by - py);
            n += d1 * d2 < 0 && d3 * d4 < 0;
        }
    }
    return n;
}

/* Whether band y's span lies within a side of band x, to within x's gap. */
static int folds_a_side_of(const cat_band *y, const cat_band *x)
{
    double tol = x->gap;
    return (y->a0 >= x->a0 - tol && y->b1 <= x->a1 + tol) ||
           (y->a0 >= x->b0 - tol && y->b1 <= x->b1 + tol);
}

int cat_fold_generations(cat_band *bands, size_t nbands)
{
    /* A band within a side of another is shorter in span than that side, so
     * settling the bands in order of span, longest first, settles every
     * parent before its children (O(n^2) in the bands, a few dozen at most) */
    int deepest = 0;
    for (size_t k = 0; k < nbands; k++) bands[k].generation = -1;
    for (size_t left = nbands; left; left--) {
        size_t pick = 0;
        double longest = -1;
        for (size_t k = 0; k < nbands; k++) {
            double span = bands[k].b1 - bands[k].a0;
            if (bands[k].generation < 0 && span > longest) longest = span, pick = k;
        }
        cat_band *y = &bands[pick];
        int g = 0;
        if (!y->parallel) {
            g = 1;
            for (size_t k = 0; k < nbands; k++)
                if (k != pick && bands[k].generation > 0 && folds_a_side_of(y, &bands[k]) &&
                    bands[k].generation + 1 > g)
                    g = bands[k].generation + 1;
        }
        y->generation = g;
        deepest = g > deepest ? g : deepest;
    }
    return deepest;
}

/* ------------------------------------------------------- 3. the decision */

static enum cat_class decide(const cat_shape *s, const bend *bends, size_t nb,
                             const cat_shape_opts *o, int anti, int par)
{
    if (s->crossings) return CAT_OTHER;
    if (!s->nbands) {
        if (!nb) return CAT_STRAIGHT;
        if (nb == 1) return fabs(bends[0].turn) >= o->fold_turn ? CAT_HAIRPIN : CAT_ARC;
        return CAT_WAVY;
    }
    if (anti >= 2) return CAT_ACCORDION;
    if (anti == 1 && !par) {
        const cat_band *b = s->bands;
        while (b->parallel) b++;
        /* Zipped: the band is at least as long as either free tail, so the
         * contact holds the legs rather than touching them in passing. */
        int zipped = b->length >= fmax(s->tail0, s->tail1);
        if (b->loop) return zipped ? CAT_RACQUET : CAT_LOOP;
        return zipped ? CAT_NEEDLE : CAT_HAIRPIN;
    }
    return anti ? CAT_OTHER : CAT_LOOP;
}

static void classify(cat_shape *s, const bend *bends, size_t nb, const cat_shape_opts *o)
{
    int anti = 0, par = 0, open = 0;
    double first = s->length, last = 0;
    s->loops = 0;
    for (size_t k = 0; k < s->nbands; k++) {
        const cat_band *b = &s->bands[k];
        par += b->parallel;
        anti += !b->parallel;
        s->loops += b->loop;
        first = fmin(first, b->a0);
        last = fmax(last, b->b1);
    }
    s->tail0 = s->nbands ? first : s->length;
    s->tail1 = s->nbands ? fmax(s->length - last, 0) : s->length;
    /* A fold that no band holds is an open hairpin turn; a turn inside a band's
     * span belongs to that band's fold or loop. */
    for (size_t k = 0; k < nb; k++) {
        if (fabs(bends[k].turn) < o->fold_turn) continue;
        int held = 0;
        for (size_t j = 0; j < s->nbands; j++)
            held |= bends[k].s >= s->bands[j].a0 && bends[k].s <= s->bands[j].b1;
        open += !held;
    }
    s->folds = anti + open;
    s->generations = cat_fold_generations(s->bands, s->nbands);
    s->contacts = (int)s->nbands;
    s->bends = (int)nb;
    s->inflections = nb ? (int)nb - 1 : 0;
    s->cls = decide(s, bends, nb, o, anti, par);
}

/* The transverse wave on the resampled centreline (uniform in arc length):
 * the chord deviation d_k at s_k = k h, k = 0..N, continued oddly to a period
 * of 2N, whose real FFT (GSL, any length) gives the sine coefficients
 * b_n = (2/N) sum_k d_k sin(pi n k/N) = -Im F_n / N. Modes up to N/4 (at
 * least 8 samples a wavelength: a sine of any such n gives back n to
 * rounding, tests/test_shapes.c) enter the mean. */
static int wave(const curve *c, cat_shape *out, cat_error *err)
{
    const size_t N = c->m - 1, len = 2 * N, nmax = N / 4;
    double ex = c->x[N] - c->x[0], ey = c->y[N] - c->y[0], chord = hypot(ex, ey);
    out->wave_mode = out->wave_amplitude = NAN;
    if (!(chord > c->h) || nmax < 1) return CAT_OK;
    ex /= chord;
    ey /= chord;
    double *f = malloc(len * sizeof *f);
    gsl_fft_real_wavetable *table = gsl_fft_real_wavetable_alloc(len);
    gsl_fft_real_workspace *work = gsl_fft_real_workspace_alloc(len);
    int rc = CAT_OK;
    if (!f || !table || !work) {
        rc = cat_error_set(err, CAT_ENOMEM, "out of memory (the wave's %zu samples)", len);
        goto done;
    }
    double amp = 0;
    f[0] = f[N] = 0;
    for (size_t k = 1; k < N; k++) {
        double d = cross2(ex, ey, c->x[k] - c->x[0], c->y[k] - c->y[0]);
        f[k] = d;
        f[len - k] = -d;
        amp = fmax(amp, fabs(d));
    }
    if (gsl_fft_real_transform(f, 1, len, table, work) != 0) {
        rc = cat_error_set(err, CAT_EINVAL, "the wave's FFT of %zu samples failed", len);
        goto done;
    }
    /* halfcomplex order: F_n = f[2n - 1] + i f[2n] for 0 < n < len/2 */
    double power = 0, moment = 0;
    for (size_t n = 1; n <= nmax; n++) {
        double b = -f[2 * n] / (double)N, p = b * b;
        power += p;
        moment += (double)n * p;
    }
    out->wave_amplitude = amp;
    out->wave_mode = power > 0 ? moment / power : 0;
done:
    gsl_fft_real_workspace_free(work);
    gsl_fft_real_wavetable_free(table);
    free(f);
    return rc;
}

static int check_opts(const cat_shape_opts *o, cat_error *err)
{
    const struct { const char *name; double v; } f[] = {
        {"contact", o->contact},   {"exclude", o->exclude},   {"min_band", o->min_band},
        {"eye_max", o->eye_max},   {"bend_min", o->bend_min}, {"fold_turn", o->fold_turn}};
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++)
        if (!(f[i].v > 0) || !isfinite(f[i].v))
            return cat_error_set(err, CAT_EINVAL, "%s: %g is not a positive number", f[i].name,
                                 f[i].v);
    return CAT_OK;
}

int cat_classify(const double *x, const double *y, size_t n, const cat_shape_opts *opts,
                 cat_shape *out, cat_error *err)
{
    cat_shape_opts def;
    if (!opts) {
        cat_shape_defaults(&def, 0.01);
        opts = &def;
    }
    memset(out, 0, sizeof *out);
    int rc = check_input(x, y, n, err);
    if (rc || (rc = check_opts(opts, err))) return rc;
    moments(x, y, n, out);
    if (!(out->length > 0))
        return cat_error_set(err, CAT_EINVAL, "stations: all %zu coincide (zero length)", n);
    out->n = n;
    out->curvature = malloc(n * sizeof *out->curvature);
    if (!out->curvature) return cat_error_set(err, CAT_ENOMEM, "out of memory (%zu stations)", n);
    cat_curvature(x, y, n, out->curvature, NULL);
    for (size_t i = 0; i < n; i++) out->max_curvature = fmax(out->max_curvature, fabs(out->curvature[i]));
    turning(x, y, n, &out->turning, &out->total_curvature);

    curve c = {0};
    bend *bends = NULL;
    rc = resample(x, y, n, out->length, opts->contact / SAMPLES_PER_CONTACT, &c, err);
    if (!rc && !(bends = malloc(c.m * sizeof *bends)))
        rc = cat_error_set(err, CAT_ENOMEM, "out of memory (bends)");
    if (!rc) rc = find_bands(&c, opts, out, err);
    if (!rc) rc = wave(&c, out, err);
    if (!rc) {
        size_t nb = find_bends(&c, opts->bend_min, bends);
        out->crossings = count_crossings(&c);
        classify(out, bends, nb, opts);
    }
    free(bends);
    curve_free(&c);
    if (rc) cat_shape_free(out);
    return rc;
}
