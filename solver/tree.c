/* The capillary kernel's pair sum by a dual-tree fast multipole method, for
 * long filaments (docs/performance.md, "A fast summation").
 *
 * The O(M^2) part of K[x] (eq. filpos) is S_i = sum_{j != i} (x_j - x_i) /
 * |x_j - x_i|^2, in complex numbers z = x + i y the conjugate of
 * g(z_i) = sum_j 1/(z_j - z_i): the field of 2D point vortices, the gradient
 * of the logarithmic potential. The stations are clustered by index, which
 * along a filament is clustering in the plane: a binary tree of consecutive
 * blocks of stations (kernel.c's vector blocks), each node bounded by a
 * circle. Two nodes interact
 *   - through expansions when r_A + r_B <= theta |c_A - c_B|: A's multipole
 *     (Laurent) expansion of order P becomes a local (Taylor) expansion at B
 *     and B's at A (M2L), rotated so that it is a real Hankel matrix times
 *     the coefficients;
 *   - directly otherwise when both are leaves: kernel.c's tiles (the near
 *     field, antisymmetric, each pair once), which also take each leaf with
 *     itself.
 * The traversal of pairs of nodes is Dehnen's (falcON) dual walk: O(M)
 * interactions for a filament. The leaves' multipoles are summed from
 * their stations (P2M) and shifted up the tree (M2M), the local expansions
 * shifted down (L2L) and evaluated at the leaves' stations (L2P): summing
 * and evaluating at every level instead took 53% of the tree's time on the
 * sine at M = 8000, the shifts take 6% (docs/performance.md).
 *
 * Errors: the truncated double series of one interaction is bounded by
 * ~ n_A / |d| theta^P / (1 - theta); P and theta were chosen by measurement
 * against the direct sum (docs/performance.md) for 1e-10 of max |K| with a
 * margin, and fil_tree_plan estimates both sums' cost so that the kernel
 * takes the tree only where it is the cheaper. */
#include "kernel_build.h" /* before fil_internal.h: the build's names */
#include "fil_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#if defined(__AVX512F__)
#define TV 8
#elif defined(__AVX__)
#define TV 4
#else
#define TV 2
#endif
typedef double tv __attribute__((vector_size(TV * sizeof(double))));

/* Fused multiply-adds in the expansions (ISO C mode turns contraction
 * off), as in kernel.c: the M2L's Hankel product is 8 of them per block. */
#pragma GCC optimize("fp-contract=fast")

/* P: order of the expansions, a multiple of every vector width; THETA: the
 * acceptance ratio; LEAF: stations per leaf at most. Measured at M = 1200
 * to 8000 on the sine, the accordion and the hairpin (bench_tree,
 * docs/performance.md): P = 24, THETA = 0.4 gave at worst 6.0e-13 of
 * max |K| (the nearly straight sine), 1/170 of the 1e-10; at
 * THETA = 0.5, 5.9e-11, too near it; P = 16, 1.5e-7. A side build may
 * set them (-DTREE_P=...) to measure others. */
#ifndef TREE_P
#define TREE_P 24
#endif
#ifndef TREE_LEAF
#define TREE_LEAF 32
#endif
#ifndef TREE_THETA
#define TREE_THETA 0.4
#endif
enum { P = TREE_P, LEAF = TREE_LEAF };
static const double THETA = TREE_THETA;

typedef struct tnode {
    size_t lo, hi;     /* stations [lo, hi), lo a multiple of the block width */
    int left, right;   /* children, -1 for a leaf */
    double cx, cy, r;  /* bounding circle */
    double bx[2], by[2];
} tnode;

struct fil_tree {
    size_t n, block;
    tnode *node;
    int nodes;
    /* expansions, P complex coefficients a node: re then im */
    double *mp, *loc;
    unsigned char *need_loc; /* cap entries: the node gets a local expansion */
    size_t cap;
    /* the plan: M2L pairs (each both ways) and near-field leaf pairs */
    int (*far)[2];
    size_t n_far, cap_far;
    size_t (*near)[4];
    size_t n_near, cap_near;
    double near_pairs, exp_points; /* what the plan costs, for the choice */
    int used;                      /* the last sum was the tree's */
    double inv_scale;              /* 1 / L, L the root's radius: the expansions' unit */
    double binom[P][P];            /* binom[m][k] = (m + k choose k) */
    double pascal[P][P];           /* pascal[l][m] = (m choose l), 0 for m < l */
    double pascal_t[P][P];         /* pascal_t[k][j] = (k choose j), 0 for j > k */
    double alt[P];                 /* (-1)^k */
};

static int build(fil_tree *t, size_t lo, size_t hi)
{
    int id = t->nodes++;
    tnode *nd = &t->node[id];
    nd->lo = lo;
    nd->hi = hi;
    nd->left = nd->right = -1;
    if (hi - lo > LEAF) {
        /* split at a block boundary near the middle */
        size_t blocks = (hi - lo + t->block - 1) / t->block;
        size_t mid = lo + (blocks / 2) * t->block;
        int l = build(t, lo, mid), r = build(t, mid, hi);
        t->node[id].left = l;
        t->node[id].right = r;
    }
    return id;
}

fil_tree *fil_tree_new(size_t n, size_t block)
{
    /* the expansions read and write whole vectors of TV stations from a
     * block's start, within the kernel's padded arrays */
    if (block == 0 || block % TV) return NULL;
    fil_tree *t = calloc(1, sizeof *t);
    if (!t) return NULL;
    t->n = n;
    t->block = block;
    size_t cap = 4 * (n / (LEAF / 2) + 2); /* nodes of a bisection with leaves >= LEAF/2 */
    t->node = malloc(cap * sizeof *t->node);
    t->mp = malloc(2 * P * cap * sizeof(double));
    t->loc = malloc(2 * P * cap * sizeof(double));
    t->need_loc = malloc(cap);
    if (!t->node || !t->mp || !t->loc || !t->need_loc) {
        fil_tree_free(t);
        return NULL;
    }
    t->cap = cap;
    build(t, 0, n);
    for (int m = 0; m < P; m++)
        for (int k = 0; k < P; k++) {
            /* (m + k)! / (m! k!) by a product of exact ratios */
            double b = 1;
            for (int q = 1; q <= k; q++) b = b * (double)(m + q) / (double)q;
            t->binom[m][k] = b;
        }
    for (int k = 0; k < P; k++) t->alt[k] = k % 2 ? -1.0 : 1.0;
    for (int a = 0; a < P; a++)
        for (int b = 0; b < P; b++) {
            /* (b choose a) for b >= a, exact in doubles below 2^53 */
            double c = 0;
            if (b >= a) {
                c = 1;
                for (int q = 1; q <= a; q++) c = c * (double)(b - a + q) / (double)q;
            }
            t->pascal[a][b] = c;
            t->pascal_t[b][a] = c;
        }
    return t;
}

void fil_tree_free(fil_tree *t)
{
    if (!t) return;
    free(t->node);
    free(t->mp);
    free(t->loc);
    free(t->need_loc);
    free(t->far);
    free(t->near);
    free(t);
}

/* Bounding boxes bottom-up (children follow their parent in t->node), then
 * circles: the box's centre, and for a leaf the farthest station's distance,
 * for an inner node the smaller of its box's half diagonal and its
 * children's circles' reach. A NaN makes the box NaN, which the acceptance
 * test rejects, so such a state ends in the near field and gives NaN, as the
 * direct sum does. */
static void bound(fil_tree *t, const double *x, const double *y)
{
    for (int id = t->nodes - 1; id >= 0; id--) {
        tnode *nd = &t->node[id];
        if (nd->left < 0) {
            double x0 = x[nd->lo], x1 = x0, y0 = y[nd->lo], y1 = y0;
            for (size_t i = nd->lo + 1; i < nd->hi; i++) {
                x0 = x[i] < x0 ? x[i] : x0;
                x1 = x[i] > x1 ? x[i] : x1;
                y0 = y[i] < y0 ? y[i] : y0;
                y1 = y[i] > y1 ? y[i] : y1;
            }
            nd->bx[0] = x0, nd->bx[1] = x1, nd->by[0] = y0, nd->by[1] = y1;
            nd->cx = 0.5 * (x0 + x1);
            nd->cy = 0.5 * (y0 + y1);
            double r2 = 0;
            for (size_t i = nd->lo; i < nd->hi; i++) {
                double dx = x[i] - nd->cx, dy = y[i] - nd->cy, d2 = dx * dx + dy * dy;
                r2 = d2 > r2 ? d2 : r2;
            }
            nd->r = sqrt(r2);
            if (x0 != x0 || y0 != y0 || x1 != x1 || y1 != y1) nd->r = NAN;
        } else {
            const tnode *a = &t->node[nd->left], *b = &t->node[nd->right];
            nd->bx[0] = fmin(a->bx[0], b->bx[0]);
            nd->bx[1] = fmax(a->bx[1], b->bx[1]);
            nd->by[0] = fmin(a->by[0], b->by[0]);
            nd->by[1] = fmax(a->by[1], b->by[1]);
            nd->cx = 0.5 * (nd->bx[0] + nd->bx[1]);
            nd->cy = 0.5 * (nd->by[0] + nd->by[1]);
            double half = 0.5 * hypot(nd->bx[1] - nd->bx[0], nd->by[1] - nd->by[0]);
            double ra = hypot(a->cx - nd->cx, a->cy - nd->cy) + a->r;
            double rb = hypot(b->cx - nd->cx, b->cy - nd->cy) + b->r;
            nd->r = fmin(half, fmax(ra, rb));
            if (isnan(a->r) || isnan(b->r)) nd->r = NAN;
        }
    }
    double L = t->node[0].r;
    t->inv_scale = L > 0 && L < INFINITY ? 1.0 / L : 1.0;
}

static int push_far(fil_tree *t, int a, int b)
{
    if (t->n_far == t->cap_far) {
        size_t cap = t->cap_far ? 2 * t->cap_far : 1024;
        void *p = realloc(t->far, cap * sizeof *t->far);
        if (!p) return -1;
        t->far = p;
        t->cap_far = cap;
    }
    t->far[t->n_far][0] = a;
    t->far[t->n_far][1] = b;
    t->n_far++;
    t->need_loc[a] = t->need_loc[b] = 1;
    return 0;
}

static int push_near(fil_tree *t, int a, int b)
{
    if (t->n_near == t->cap_near) {
        size_t cap = t->cap_near ? 2 * t->cap_near : 1024;
        void *p = realloc(t->near, cap * sizeof *t->near);
        if (!p) return -1;
        t->near = p;
        t->cap_near = cap;
    }
    const tnode *A = &t->node[a], *B = &t->node[b];
    size_t *e = t->near[t->n_near++];
    e[0] = A->lo, e[1] = A->hi, e[2] = B->lo, e[3] = B->hi;
    double na = (double)(A->hi - A->lo), nb = (double)(B->hi - B->lo);
    t->near_pairs += a == b ? 0.5 * na * na : na * nb;
    return 0;
}

/* The dual walk from (a, b); a == b: a node with itself. */
static int walk(fil_tree *t, int a, int b)
{
    const tnode *A = &t->node[a], *B = &t->node[b];
    if (a == b) {
        if (A->left < 0) return push_near(t, a, a);
        return walk(t, A->left, A->left) || walk(t, A->right, A->right) ||
               walk(t, A->left, A->right);
    }
    double dx = B->cx - A->cx, dy = B->cy - A->cy, s = A->r + B->r;
    if (s * s <= THETA * THETA * (dx * dx + dy * dy)) return push_far(t, a, b);
    if (A->left < 0 && B->left < 0) return push_near(t, a, b);
    if (A->left < 0 || (B->left >= 0 && B->r > A->r))
        return walk(t, a, B->left) || walk(t, a, B->right);
    return walk(t, A->left, b) || walk(t, A->right, b);
}

/* The cost model of the choice, in units of one pair of the direct sum
 * (0.21-0.24 ns measured): a near-field pair, an M2L pair (both ways), and
 * a station (its P2M and L2P, the shifts, the plan, the O(M) rest). Fitted
 * by least squares to the tree's times in bench_tree's table, 21 rows of
 * M = 1200-8000 on three shapes (0.260 ns, 159 ns, 50.7 ns; within 14% of
 * every row; docs/performance.md). */
static const double COST_NEAR = 1.18, COST_FAR = 724, COST_STATION = 230;

int fil_tree_plan(fil_tree *t, const double *x, const double *y, int force)
{
    bound(t, x, y);
    t->n_far = t->n_near = 0;
    t->near_pairs = t->exp_points = 0;
    memset(t->need_loc, 0, t->cap);
    if (walk(t, 0, 0)) return -1;
    /* a local expansion reaches the leaves below it by L2L; every leaf's
     * multipole is summed (P2M) and shifted up (M2M) */
    for (int id = 0; id < t->nodes; id++) {
        const tnode *nd = &t->node[id];
        if (nd->left >= 0) {
            t->need_loc[nd->left] |= t->need_loc[id];
            t->need_loc[nd->right] |= t->need_loc[id];
        } else {
            t->exp_points += (double)(nd->hi - nd->lo) * (1.0 + t->need_loc[id]);
        }
    }
    if (force) return 1;
    double n = (double)t->n;
    double tree = COST_NEAR * t->near_pairs + COST_FAR * (double)t->n_far + COST_STATION * n;
    return tree < 0.5 * n * n;
}

size_t fil_tree_near(const fil_tree *t, const size_t (**ranges)[4])
{
    *ranges = (const size_t(*)[4])t->near;
    return t->n_near;
}

void fil_tree_counts(const fil_tree *t, double *near_pairs, double *far, double *exp_points)
{
    *near_pairs = t->near_pairs;
    *far = (double)t->n_far;
    *exp_points = t->exp_points;
}

static inline tv tload(const double *p)
{
    tv v;
    memcpy(&v, p, sizeof v);
    return v;
}

static inline double tsum(tv v)
{
    double s = 0;
    for (int l = 0; l < TV; l++) s += v[l];
    return s;
}

/* The multipole of node id in units of the root's radius L (so that no
 * power over- or underflows for any M in reach):
 *   a_m = sum_{j in node} ((z_j - c) / L)^m,  m < P
 * on vectors of stations; the padding past n weighs 0. */
static void p2m(fil_tree *t, int id, const double *x, const double *y)
{
    const tnode *nd = &t->node[id];
    tv ar[P], ai[P];
    for (int m = 0; m < P; m++) ar[m] = ai[m] = (tv){0};
    const double il = t->inv_scale;
    for (size_t j = nd->lo; j < nd->hi; j += TV) {
        tv er = (tload(x + j) - nd->cx) * il, ei = (tload(y + j) - nd->cy) * il;
        tv pr = (tv){0} + 1.0, pi = (tv){0};
        for (int l = 0; l < TV; l++)
            if (j + (size_t)l >= nd->hi) pr[l] = er[l] = ei[l] = 0;
        for (int m = 0; m < P; m++) {
            ar[m] += pr;
            ai[m] += pi;
            tv qr = pr * er - pi * ei;
            pi = pr * ei + pi * er;
            pr = qr;
        }
    }
    double *a = t->mp + 2 * P * (size_t)id;
    for (int m = 0; m < P; m++) {
        a[m] = tsum(ar[m]);
        a[P + m] = tsum(ai[m]);
    }
}

static inline void tstore(double *p, tv v) { memcpy(p, &v, sizeof v); }

/* The powers q^0 .. q^(count-1) of a complex q into pr, pi (count + TV
 * entries of room), built in registers: lane l of the first block is the
 * product of q^b over the bits b of l (q, q^2, q^4 by squaring), then each
 * block is the last times q^TV. Stored scalars read back as a vector
 * stalled the store forwarding: half of this function's time, a fifth of
 * the tree's on the accordion at M = 8000 (perf). */
static inline void powers(double qr, double qi, int count, double *pr, double *pi)
{
    typedef long long tl __attribute__((vector_size(TV * sizeof(long long))));
    tl lane;
    for (int l = 0; l < TV; l++) lane[l] = l;
    tv vr = (tv){0} + 1.0, vi = (tv){0};
    double br = qr, bi = qi; /* q^b */
    for (int b = 1; b < TV; b *= 2) {
        /* lanes with bit b: times q^b; the others: times 1 */
        tv has = __builtin_convertvector((lane / b) & 1, tv);
        tv fr = 1.0 + has * (br - 1.0), fi = has * bi;
        tv nr = vr * fr - vi * fi;
        vi = vr * fi + vi * fr;
        vr = nr;
        double sr = br * br - bi * bi;
        bi = 2 * br * bi;
        br = sr;
    }
    /* br + i bi is now q^TV */
    for (int q = 0; q < count; q += TV) {
        tstore(pr + q, vr);
        tstore(pi + q, vi);
        tv nr = vr * br - vi * bi;
        vi = vr * bi + vi * br;
        vr = nr;
    }
}

/* The same for a real q, a multiplication a step. */
static inline void real_powers(double q, int count, double *p)
{
    typedef long long tl __attribute__((vector_size(TV * sizeof(long long))));
    tl lane;
    for (int l = 0; l < TV; l++) lane[l] = l;
    tv v = (tv){0} + 1.0;
    double b = q;
    for (int s = 1; s < TV; s *= 2) {
        v *= 1.0 + __builtin_convertvector((lane / s) & 1, tv) * (b - 1.0);
        b *= b;
    }
    for (int k = 0; k < count; k += TV) {
        tstore(p + k, v);
        v *= b;
    }
}

/* The M2L of a pair of nodes, both ways, in units of L: with d = cB - cA,
 *   g(z) = sum_{j in A} 1/(z_j - z) = -sum_m a_m / (z - cA)^(m+1)
 *        = sum_k b_k (z - cB)^k,  b_k = -(-1)^k sum_m C(m+k, k) a_m d^-(m+k+1),
 * and from B to A (d -> -d) the same sum with (-1)^m on B's a_m and no
 * sign before it. Rotated to a real d: with d = rho e^(i phi) and
 * r = e^(-i phi), d^-(m+k+1) = rho^-(m+k+1) r^m r^(k+1), so the
 * coefficients turned by r^m go through a real Hankel matrix
 * C(m+k, k) rho^-(m+k+1) (one multiplication and four fused multiply-adds
 * per block of TV k, both ways, where the complex one took ten: the whole
 * tree 1.38 times faster on the accordion at M = 8000, 2695 against
 * 1952 us with the powers below, docs/performance.md), and come out
 * turned by r^(k+1). */
static void m2l(fil_tree *t, int a, int b)
{
    const tnode *A = &t->node[a], *B = &t->node[b];
    const double *ma = t->mp + 2 * P * (size_t)a, *mb = t->mp + 2 * P * (size_t)b;
    double *la = t->loc + 2 * P * (size_t)a, *lb = t->loc + 2 * P * (size_t)b;
    const double il = t->inv_scale;
    const double dr = (B->cx - A->cx) * il, di = (B->cy - A->cy) * il;
    const double rho = sqrt(dr * dr + di * di), irho = 1.0 / rho;
    double rr[P + 2 * TV], ri[P + 2 * TV], g[2 * P + TV];
    powers(dr * irho, -di * irho, P + 1, rr, ri);
    real_powers(irho, 2 * P, g);
    double alr[P], ali[P], ber[P], bei[P];
    for (int v = 0; v < P / TV; v++) {
        const tv R = tload(rr + v * TV), I = tload(ri + v * TV), sgn = tload(t->alt + v * TV);
        const tv xr = tload(ma + v * TV), xi = tload(ma + P + v * TV);
        const tv yr = sgn * tload(mb + v * TV), yi = sgn * tload(mb + P + v * TV);
        tstore(alr + v * TV, xr * R - xi * I);
        tstore(ali + v * TV, xr * I + xi * R);
        tstore(ber + v * TV, yr * R - yi * I);
        tstore(bei + v * TV, yr * I + yi * R);
    }
    tv bar[P / TV], bai[P / TV], abr[P / TV], abi[P / TV];
    for (int v = 0; v < P / TV; v++) bar[v] = bai[v] = abr[v] = abi[v] = (tv){0};
    for (int m = 0; m < P; m++) {
        const double xr = alr[m], xi = ali[m], yr = ber[m], yi = bei[m];
        const double *row = t->binom[m];
#pragma GCC unroll 8
        for (int v = 0; v < P / TV; v++) {
            tv h = tload(row + v * TV) * tload(g + m + 1 + v * TV);
            bar[v] += xr * h;
            bai[v] += xi * h;
            abr[v] += yr * h;
            abi[v] += yi * h;
        }
    }
    for (int v = 0; v < P / TV; v++) {
        const tv R = tload(rr + 1 + v * TV), I = tload(ri + 1 + v * TV);
        const tv sgn = -tload(t->alt + v * TV); /* -(-1)^k */
        tstore(lb + v * TV, tload(lb + v * TV) + sgn * (bar[v] * R - bai[v] * I));
        tstore(lb + P + v * TV, tload(lb + P + v * TV) + sgn * (bar[v] * I + bai[v] * R));
        tstore(la + v * TV, tload(la + v * TV) + (abr[v] * R - abi[v] * I));
        tstore(la + P + v * TV, tload(la + P + v * TV) + (abr[v] * I + abi[v] * R));
    }
}

/* Node id's local expansion at its stations: S_j += conj(g(z_j)) / L (g in
 * units of L), Horner. */
static void l2p(const fil_tree *t, int id, const double *x, const double *y, double *sx,
                double *sy)
{
    const tnode *nd = &t->node[id];
    const double *Lc = t->loc + 2 * P * (size_t)id;
    const double il = t->inv_scale;
    for (size_t j = nd->lo; j < nd->hi; j += TV) {
        tv wr = (tload(x + j) - nd->cx) * il, wi = (tload(y + j) - nd->cy) * il;
        tv gr = (tv){0} + Lc[P - 1], gi = (tv){0} + Lc[2 * P - 1];
        for (int k = P - 2; k >= 0; k--) {
            tv hr = gr * wr - gi * wi + Lc[k];
            gi = gr * wi + gi * wr + Lc[P + k];
            gr = hr;
        }
        /* the padding past n takes garbage the kernel never reads */
        tv ox = tload(sx + j) + il * gr, oy = tload(sy + j) - il * gi;
        memcpy(sx + j, &ox, sizeof ox);
        memcpy(sy + j, &oy, sizeof oy);
    }
}

/* The powers u^n of a shift u (in units of L) for the M2M, at pw[P + n],
 * n < P, with zeros at pw[0 .. P-1] for the negative n; and for the L2L
 * reversed, u^(P-1-q) at rv[q], q < P, zeros at rv[P .. 2P-1]. */
static void shift_powers(double ur, double ui, double *pr, double *pi, int reversed)
{
    double a = 1, b = 0;
    for (int q = 0; q < P; q++) {
        int at = reversed ? P - 1 - q : P + q;
        pr[at] = a, pi[at] = b;
        double c = a * ur - b * ui;
        b = a * ui + b * ur;
        a = c;
    }
    for (int q = 0; q < P; q++) {
        int at = reversed ? P + q : q;
        pr[at] = pi[at] = 0;
    }
}

/* An expansion shifted by u = c_child - c_parent (in units of L) and added
 * to another, on vectors of the output coefficient:
 *   up (M2M), child's multipole to the parent's:
 *     a^P_m += sum_{l <= m} C(m, l) a^c_l u^(m-l),
 *     C(m, l) = pascal[l][m], u^(m-l) = pw[P + m - l], 0 for m < l;
 *   down (L2L), the parent's local to the child's:
 *     b^c_j += sum_{k >= j} C(k, j) b^P_k u^(k-j),
 *     C(k, j) = pascal_t[k][j], u^(k-j) = rv[P - 1 - k + j], 0 for j > k. */
static void shift(const fil_tree *t, int child, int parent, int down)
{
    const tnode *C = &t->node[child], *Pn = &t->node[parent];
    const double il = t->inv_scale;
    double ur[2 * P], ui[2 * P];
    shift_powers((C->cx - Pn->cx) * il, (C->cy - Pn->cy) * il, ur, ui, down);
    const double *src = down ? t->loc + 2 * P * (size_t)parent : t->mp + 2 * P * (size_t)child;
    double *dst = down ? t->loc + 2 * P * (size_t)child : t->mp + 2 * P * (size_t)parent;
    tv accr[P / TV], acci[P / TV];
    for (int v = 0; v < P / TV; v++) accr[v] = acci[v] = (tv){0};
    for (int q = 0; q < P; q++) {
        const double xr = src[q], xi = src[P + q];
        const double *row = down ? t->pascal_t[q] : t->pascal[q];
        const int at = down ? P - 1 - q : P - q;
#pragma GCC unroll 8
        for (int v = 0; v < P / TV; v++) {
            tv cb = tload(row + v * TV);
            tv pr = cb * tload(ur + at + v * TV), pi = cb * tload(ui + at + v * TV);
            accr[v] += xr * pr;
            accr[v] -= xi * pi;
            acci[v] += xr * pi;
            acci[v] += xi * pr;
        }
    }
    for (int v = 0; v < P / TV; v++)
        for (int l = 0; l < TV; l++) {
            dst[v * TV + l] += accr[v][l];
            dst[P + v * TV + l] += acci[v][l];
        }
}

void fil_tree_far(fil_tree *t, const double *x, const double *y, double *sx, double *sy)
{
    /* up: leaves' multipoles from their stations, inner nodes' by M2M
     * (children follow their parent in t->node) */
    for (int id = t->nodes - 1; id >= 0; id--) {
        const tnode *nd = &t->node[id];
        if (nd->left < 0) {
            p2m(t, id, x, y);
        } else {
            memset(t->mp + 2 * P * (size_t)id, 0, 2 * P * sizeof(double));
            shift(t, nd->left, id, 0);
            shift(t, nd->right, id, 0);
        }
        if (t->need_loc[id]) memset(t->loc + 2 * P * (size_t)id, 0, 2 * P * sizeof(double));
    }
    for (size_t f = 0; f < t->n_far; f++) m2l(t, t->far[f][0], t->far[f][1]);
    /* down: locals by L2L to the leaves, evaluated there */
    for (int id = 0; id < t->nodes; id++) {
        const tnode *nd = &t->node[id];
        if (!t->need_loc[id]) continue;
        if (nd->left >= 0) {
            shift(t, nd->left, id, 1);
            shift(t, nd->right, id, 1);
        } else {
            l2p(t, id, x, y, sx, sy);
        }
    }
}

int fil_tree_last_used(const fil_tree *t) { return t->used; }
void fil_tree_set_used(fil_tree *t, int used) { t->used = used; }
