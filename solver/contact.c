/* contact.c: near-contact partners of the filament's stations (appendix A).
 *
 * A uniform grid over the plane, the obvious structure, is not O(M) here: the
 * search radius is a few epsilon whatever M is, so a cell holds ~radius/h
 * stations of every strand crossing it, and the 3x3 scan of a folded filament
 * costs O(M) per station (a cell-list prototype took 7.0 ms per call at
 * M = 4000 and 21.5 ms at M = 8000 on the benchmark's accordion, against 0.7
 * and 1.6 ms for this code). The structure used instead follows the filament:
 * a complete binary tree over runs of LEAF consecutive stations, each node
 * holding the bounding box of its run. A query descends the tree closer child
 * first and skips every node whose box is farther than the best candidate so
 * far; starting from the stations next to the previous station's partner, the
 * best is nearly right from the start and only the few nodes near the answer
 * are opened: O(log M) per station on a folded filament, and nothing depends
 * on the bounding box (no cells to count, however far apart the stations).
 *
 * Exact agreement with the brute force: both compare the same squared
 * distances (x_j - x_i)^2 + (y_j - y_i)^2 in the order (distance, index), and
 * a box's bound is computed with the same operations on the box's edges, so by
 * monotonic rounding it never exceeds the squared distance of a station inside
 * (this needs no contraction into fused multiply-adds: -std=c11 turns GCC's
 * off). */
#include "fil_internal.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>

/* r^p, by repeated squaring when p is a whole number (the paper's 12): pow
 * took a tenth of a run in contact */
double fil_contact_power(double r, double p)
{
    if (p != floor(p) || p > 64) return pow(r, p);
    double acc = 1.0;
    for (unsigned k = (unsigned)p; k; k >>= 1, r *= r)
        if (k & 1u) acc *= r;
    return acc;
}

/* Stations per leaf: large enough that a leaf scan is a short vector loop,
 * small enough that a leaf near the answer is cheap to scan. In
 * bench/bench_contact.c 8 was as fast as any of 4, 16 and 32, and 10-25%
 * faster than 4 and 16 at M >= 2000. */
enum { LEAF = 8 };

/* A node's stations are lo..hi-1; an empty leaf (past the last station) has
 * lo = hi = n and an empty box, so every bound to it is infinite. */
struct node {
    double x0, x1, y0, y1;
    ptrdiff_t lo, hi;
};

struct fil_contact {
    size_t leaves;     /* leaf slots of `node`, a power of two */
    struct node *node; /* heap order: node[1] the root, node[k] has children 2k, 2k+1 */
};

/* The leaf count of the tree for n stations: ceil(n / LEAF) rounded up to a
 * power of two. */
static size_t leaf_count(size_t n)
{
    size_t want = (n + LEAF - 1) / LEAF, p = 1;
    while (p < want) p *= 2;
    return p;
}

fil_contact *fil_contact_new(size_t max_stations)
{
    fil_contact *w = malloc(sizeof *w);
    if (!w) return NULL;
    w->leaves = leaf_count(max_stations);
    w->node = malloc(2 * w->leaves * sizeof *w->node);
    if (!w->node) {
        free(w);
        return NULL;
    }
    return w;
}

void fil_contact_free(fil_contact *w)
{
    if (!w) return;
    free(w->node);
    free(w);
}

/* Checks what both finders share; NaN fails every comparison written as
 * "must hold". Coordinates must be finite: an infinite one would make
 * differences NaN. */
static int check_input(const double *x, const double *y, size_t n, double h, double exclude,
                       double radius, const int *partner, const double *dist, fil_error *err)
{
    if (n > INT_MAX)
        return fil_error_set(err, FIL_EINVAL, "contact: %zu stations, more than INT_MAX", n);
    if (n > 0 && (!x || !y || !partner || !dist))
        return fil_error_set(err, FIL_EINVAL, "contact: NULL position or output array");
    if (!(h > 0) || !isfinite(h))
        return fil_error_set(err, FIL_EINVAL, "contact: h = %g, must be positive and finite", h);
    if (!(exclude >= 0))
        return fil_error_set(err, FIL_EINVAL, "contact: exclude = %g, must be >= 0", exclude);
    if (!(radius > 0))
        return fil_error_set(err, FIL_EINVAL, "contact: radius = %g, must be > 0", radius);
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]) || !isfinite(y[i]))
            return fil_error_set(err, FIL_EINVAL, "contact: station %zu at (%g, %g) is not finite",
                                 i, x[i], y[i]);
    return FIL_OK;
}

static double sq_dist(const double *x, const double *y, ptrdiff_t i, ptrdiff_t j)
{
    double dx = x[j] - x[i], dy = y[j] - y[i];
    return dx * dx + dy * dy;
}

/* Writes station i's result and keeps the smallest squared distance. */
static void emit(ptrdiff_t i, ptrdiff_t j, double d2, int *partner, double *dist, double *min_d2)
{
    partner[i] = (int)j;
    dist[i] = j >= 0 ? sqrt(d2) : INFINITY;
    if (j >= 0 && d2 < *min_d2) *min_d2 = d2;
}

static void finish(double min_d2, double *min_dist)
{
    if (min_dist) *min_dist = sqrt(min_d2);
}

int fil_contact_find_brute(fil_contact *w, const double *x, const double *y, size_t n, double h,
                           double exclude, double radius, int *partner, double *dist,
                           double *min_dist, fil_error *err)
{
    (void)w; /* the oracle needs no workspace; the shared signature lets callers swap finders */
    int rc = check_input(x, y, n, h, exclude, radius, partner, dist, err);
    if (rc) return rc;
    double r2 = radius * radius, min_d2 = INFINITY;
    for (ptrdiff_t i = 0; i < (ptrdiff_t)n; i++) {
        double best = r2;
        ptrdiff_t bj = -1;
        for (ptrdiff_t j = 0; j < (ptrdiff_t)n; j++) {
            /* the rule as stated, independently of the fast finder's index bound */
            if (!((double)(j > i ? j - i : i - j) * h > exclude)) continue;
            double d2 = sq_dist(x, y, i, j);
            if (d2 < best) {
                best = d2;
                bj = j;
            }
        }
        emit(i, bj, best, partner, dist, &min_d2);
    }
    finish(min_d2, min_dist);
    return FIL_OK;
}

/* The smallest index gap k with k h > exclude, or n when no gap of the
 * filament qualifies. k h is monotonic in k, so a step or two from
 * exclude / h settles it. */
static ptrdiff_t min_gap(size_t n, double h, double exclude)
{
    double q = exclude / h;
    ptrdiff_t k = q < (double)n ? (ptrdiff_t)q : (ptrdiff_t)n;
    while (k > 0 && (double)(k - 1) * h > exclude) k--;
    while (k < (ptrdiff_t)n && !((double)k * h > exclude)) k++;
    return k;
}

static void build(struct node *node, size_t leaves, const double *x, const double *y, size_t n)
{
    for (size_t l = 0; l < leaves; l++) {
        struct node *t = &node[leaves + l];
        size_t lo = l * LEAF < n ? l * LEAF : n, hi = lo + LEAF < n ? lo + LEAF : n;
        t->lo = (ptrdiff_t)lo;
        t->hi = (ptrdiff_t)hi;
        t->x0 = t->y0 = INFINITY;
        t->x1 = t->y1 = -INFINITY;
        for (size_t j = lo; j < hi; j++) {
            t->x0 = fmin(t->x0, x[j]);
            t->x1 = fmax(t->x1, x[j]);
            t->y0 = fmin(t->y0, y[j]);
            t->y1 = fmax(t->y1, y[j]);
        }
    }
    for (size_t k = leaves - 1; k >= 1; k--) {
        const struct node *a = &node[2 * k], *b = &node[2 * k + 1];
        node[k] = (struct node){fmin(a->x0, b->x0), fmax(a->x1, b->x1), fmin(a->y0, b->y0),
                                fmax(a->y1, b->y1), a->lo, b->hi};
    }
}

/* Lower bound of the squared distance from (px, py) to any station in t,
 * computed as sq_dist would compute it for the box's nearest edge. */
static double box_bound(const struct node *t, double px, double py)
{
    double dx = 0, dy = 0;
    if (px < t->x0) dx = t->x0 - px;
    else if (px > t->x1) dx = t->x1 - px;
    if (py < t->y0) dy = t->y0 - py;
    else if (py > t->y1) dy = t->y1 - py;
    return dx * dx + dy * dy;
}

/* The best candidate of one query: (d2, j) in lexicographic order, so ties go
 * to the smaller index. j = -1 with d2 = radius^2 means none yet; since no
 * index is below -1, a candidate must then be strictly inside the radius. */
struct best {
    double d2;
    ptrdiff_t j;
};

static int better(double d2, ptrdiff_t j, const struct best *b)
{
    return d2 < b->d2 || (d2 == b->d2 && j < b->j);
}

static void consider(const double *x, const double *y, ptrdiff_t i, ptrdiff_t j, struct best *b)
{
    double d2 = sq_dist(x, y, i, j);
    if (better(d2, j, b)) *b = (struct best){d2, j};
}

/* A candidate's side: for the second partner, stations at least kmin from
 * the first partner along the arc and on the other side of station i from it
 * ((x_j - x_i).(x_first - x_i) < 0); first < 0 admits every station. */
struct side {
    ptrdiff_t first, kmin;
    double vx, vy;
};

static int on_side(const double *x, const double *y, ptrdiff_t i, ptrdiff_t j,
                   const struct side *sd)
{
    if (sd->first < 0) return 1;
    if (j > sd->first - sd->kmin && j < sd->first + sd->kmin) return 0;
    return (x[j] - x[i]) * sd->vx + (y[j] - y[i]) * sd->vy < 0.0;
}

/* Station i's partner: candidates j with |j - i| >= kmin on side sd. */
static void query(const struct node *node, size_t leaves, const double *x, const double *y,
                  ptrdiff_t i, ptrdiff_t kmin, const struct side *sd, struct best *b)
{
    /* Depth-first, each internal node pushing at most its two children, so
     * the stack never holds more than depth + 1 < 64 entries. */
    struct item {
        size_t k;
        double lb;
    } stack[64];
    int top = 0;
    double px = x[i], py = y[i];
    stack[top++] = (struct item){1, box_bound(&node[1], px, py)};
    while (top > 0) {
        struct item it = stack[--top];
        const struct node *t = &node[it.k];
        /* the node's bound (lb, lo) is below every (d2, j) it holds */
        if (!better(it.lb, t->lo, b)) continue;
        if (t->lo > i - kmin && t->hi <= i + kmin) continue; /* all too close along s */
        if (it.k >= leaves) {
            for (ptrdiff_t j = t->lo; j < t->hi; j++)
                if ((j <= i - kmin || j >= i + kmin) && on_side(x, y, i, j, sd))
                    consider(x, y, i, j, b);
            continue;
        }
        /* the farther child goes in first, so the nearer one is opened first */
        size_t a = 2 * it.k, c = a + 1;
        double la = box_bound(&node[a], px, py), lc = box_bound(&node[c], px, py);
        if (la <= lc) {
            stack[top++] = (struct item){c, lc};
            stack[top++] = (struct item){a, la};
        } else {
            stack[top++] = (struct item){a, la};
            stack[top++] = (struct item){c, lc};
        }
    }
}

int fil_contact_find(fil_contact *w, const double *x, const double *y, size_t n, double h,
                     double exclude, double radius, int *partner, double *dist, double *min_dist,
                     fil_error *err)
{
    if (!w) return fil_error_set(err, FIL_EINVAL, "contact: NULL workspace");
    int rc = check_input(x, y, n, h, exclude, radius, partner, dist, err);
    if (rc) return rc;
    size_t leaves = leaf_count(n);
    if (leaves > w->leaves) {
        struct node *grown = realloc(w->node, 2 * leaves * sizeof *grown);
        if (!grown)
            return fil_error_set(err, FIL_ENOMEM, "contact: no memory for %zu stations", n);
        w->node = grown;
        w->leaves = leaves;
    }
    build(w->node, leaves, x, y, n);
    ptrdiff_t kmin = min_gap(n, h, exclude), last = -1;
    double r2 = radius * radius, min_d2 = INFINITY;
    for (ptrdiff_t i = 0; i < (ptrdiff_t)n; i++) {
        struct best b = {r2, -1};
        /* Along a strand the partner moves by about one station per station:
         * the neighbours of the previous partner give a near-final bound. */
        if (last >= 0)
            for (ptrdiff_t j = last - 1; j <= last + 1; j++)
                if (j >= 0 && j < (ptrdiff_t)n && (j <= i - kmin || j >= i + kmin))
                    consider(x, y, i, j, &b);
        const struct side all = {-1, 0, 0.0, 0.0};
        query(w->node, leaves, x, y, i, kmin, &all, &b);
        emit(i, b.j, b.d2, partner, dist, &min_d2);
        last = b.j;
    }
    finish(min_d2, min_dist);
    return FIL_OK;
}

int fil_contact_find_other(fil_contact *w, const double *x, const double *y, size_t n, double h,
                           double exclude, double radius, const int *partner, int *other)
{
    const size_t leaves = leaf_count(n); /* the tree fil_contact_find built for n stations */
    if (leaves > w->leaves) return FIL_EINVAL;
    ptrdiff_t kmin = min_gap(n, h, exclude);
    double r2 = radius * radius;
    for (ptrdiff_t i = 0; i < (ptrdiff_t)n; i++) {
        other[i] = -1;
        ptrdiff_t j = partner[i];
        if (j < 0) continue;
        struct side sd = {j, kmin, x[j] - x[i], y[j] - y[i]};
        struct best b = {r2, -1};
        query(w->node, leaves, x, y, i, kmin, &sd, &b);
        other[i] = (int)b.j;
    }
    return FIL_OK;
}
