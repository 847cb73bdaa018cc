/* The capillary kernel: the O(M^2) direct sum behind Omega K[x] (eq. filpos)
 * and the capillary energy (eq. Energy). Replaceable by a fast summation
 * without touching its callers: they see only fil_kernel_apply.
 *
 * fil_kernel_apply is the solver's hot loop. It runs on vectors of the
 * target's widest double width VW, in tiles of VW rows by VW columns, each
 * antisymmetric pair once, and on AVX-512 without a division: one vector
 * division holds the divider ~18 cycles, the rest of a tile row takes ~4.
 * fil_kernel_apply_direct is the plain loop, kept as its oracle.
 *
 * fil_kernel_log_energy, the energy at a trace point, shares that pair loop:
 * each symmetric pair once, and no log per pair. The logs of a tile's pairs
 * are one log of their product: a running product per lane, brought back to
 * [1, 2) once a tile by moving its exponent bits into an integer sum, and one
 * libm log at the end. A tile row then takes 5 vector operations (the
 * kernel's 15), and the energy 0.29 of a kernel call at M = 4000 where the
 * plain loop, a libm log per pair, took 47 kernel calls. Measured and not
 * taken: a log per pair even as a vector polynomial (a 20-term stand-in:
 * 3.6 kernel calls), and R^2/(s' - s)^2 per pair from a table by offset
 * (0.37; the arc-length part is now E_arc, once at init).
 * Measurements: docs/performance.md. */
#include "kernel_build.h" /* before fil_internal.h: the build's names */
#include "fil_internal.h"

#include <gsl/gsl_integration.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#if defined(__AVX512F__)
#include <immintrin.h>
#define VW 8
#define LANE_INDEX {0, 1, 2, 3, 4, 5, 6, 7}
#elif defined(__AVX__)
#define VW 4
#define LANE_INDEX {0, 1, 2, 3}
#else
#define VW 2
#define LANE_INDEX {0, 1}
#endif
typedef double vd __attribute__((vector_size(VW * sizeof(double))));
typedef long long vl __attribute__((vector_size(VW * sizeof(long long))));
typedef unsigned long long vu __attribute__((vector_size(VW * sizeof(long long))));

/* The workspace's arrays, np entries each: padded copies of the inputs (the
 * padding stays zero: finite, so masked-out lanes give 0 and never NaN), the
 * pair sums, the trapezoid weights and the subtraction's weight sums. */
enum { WS_X, WS_Y, WS_XS, WS_YS, WS_XSS, WS_YSS, WS_SX, WS_SY, WS_WEIGHT, WS_SUB, WS_ARRAYS };

static double *ws(const fil_kernel *k, int a) { return k->work + (size_t)a * k->np; }

double fil_kernel_c(double s, double delta) { return log((1.0 + delta - s) / (s + delta)); }

static double xlogx(double u) { return u > 0.0 ? u * log(u) : 0.0; }

double fil_kernel_C(double s, double delta)
{
    return -xlogx(1.0 + delta - s) - xlogx(s + delta);
}

/* int_{-delta}^{s-delta} log(s-s') ds' + int_{s+delta}^{1+delta} log(s'-s) ds' */
static double primed_log_integral(double s, double delta)
{
    double phi_d = xlogx(delta) - delta;
    return (xlogx(s + delta) - (s + delta)) + (xlogx(1.0 + delta - s) - (1.0 + delta - s)) -
           2.0 * phi_d;
}

/* E_arc (fil_internal.h): sum_i w_i L_i less the rule's sum of log|s' - s_i|
 * over the pairs and Gauss points fil_kernel_log_energy takes log R at. The
 * pairs at distance d h, d < M, weigh h^2 (M - d) in all (the two with an end
 * node at half weight); the pair (0, M) is at distance 1. In long double:
 * O(M) terms of size up to ~20 whose sum is O(1). */
static double arc_part(const fil_kernel *k)
{
    const size_t M = k->M;
    const double h = k->h;
    const double *weight = ws(k, WS_WEIGHT);
    long double acc = 0;
    for (size_t i = 0; i <= M; i++) acc += weight[i] * k->L[i];
    for (size_t d = 1; d < M; d++) {
        double ds = (double)d * h;
        acc -= (long double)(h * h * (double)(M - d)) * log(ds * ds);
    }
    if (k->domain == FIL_KERNEL_TANGENT)
        for (size_t i = 0; i <= M; i++) {
            double si = (double)i * h;
            for (size_t q = 0; q < FIL_KERNEL_NQ; q++) {
                double u = k->q_s[q], l = u - si, r = 1.0 - u - si;
                acc -= weight[i] * 0.5 * k->q_w[q] * (long double)(log(l * l) + log(r * r));
            }
        }
    return (double)acc;
}

int fil_kernel_init(fil_kernel *k, size_t M, double delta, enum fil_kernel_domain domain,
                    fil_error *err)
{
    k->M = M;
    k->h = 1.0 / (double)M;
    k->delta = delta;
    k->domain = domain;
    size_t n = M + 1;
    /* every failure below leaves through fil_kernel_free, which frees what
     * was allocated and sets each pointer to NULL, so that the caller's own
     * cleanup (fil_sim_free) can call it again */
    k->W = k->c = k->C = k->L = k->work = NULL;
    k->tree = NULL;
    k->sum = FIL_KERNEL_SUM_AUTO;
    k->np = (n + VW - 1) / VW * VW;
    const char *what = "";
    if (k->np > SIZE_MAX / (WS_ARRAYS * sizeof(double))) goto out_of_memory;
    k->W = malloc(4 * n * sizeof(double));
    k->work = k->W ? aligned_alloc(sizeof(vd), WS_ARRAYS * k->np * sizeof(double)) : NULL;
    if (!k->work) goto out_of_memory;
    memset(k->work, 0, WS_ARRAYS * k->np * sizeof(double));
    k->c = k->W + n;
    k->C = k->c + n;
    k->L = k->C + n;
    for (size_t i = 0; i < n; i++) {
        double s = (double)i * k->h, acc = 0.0;
        for (size_t j = 0; j < n; j++) {
            if (j == i) continue;
            double wj = (j == 0 || j == M) ? 0.5 * k->h : k->h;
            acc += wj / (((double)j - (double)i) * k->h);
        }
        k->W[i] = acc;
        k->c[i] = fil_kernel_c(s, delta);
        k->C[i] = fil_kernel_C(s, delta);
        k->L[i] = primed_log_integral(s, delta);
    }
    gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc(FIL_KERNEL_NQ);
    what = " for the Gauss rule";
    if (!t) goto out_of_memory;
    for (size_t q = 0; q < FIL_KERNEL_NQ; q++)
        gsl_integration_glfixed_point(-delta, 0.0, q, &k->q_s[q], &k->q_w[q], t);
    gsl_integration_glfixed_table_free(t);
    what = " for the tree";
    if (n >= FIL_TREE_MIN_POINTS && !(k->tree = fil_tree_new(n, VW))) goto out_of_memory;
    /* the subtraction -x_s(s_i)/(s'-s_i) over the whole domain: the grid's W and,
     * for the tangent extensions, their Gauss sums (independent of the shape) */
    double *weight = ws(k, WS_WEIGHT), *sub = ws(k, WS_SUB);
    for (size_t i = 0; i < n; i++) {
        double si = (double)i * k->h, acc = k->W[i];
        if (domain == FIL_KERNEL_TANGENT)
            for (size_t q = 0; q < FIL_KERNEL_NQ; q++)
                acc += k->q_w[q] * (1.0 / (k->q_s[q] - si) + 1.0 / (1.0 - k->q_s[q] - si));
        weight[i] = (i == 0 || i == M) ? 0.5 * k->h : k->h;
        sub[i] = acc;
    }
    k->E_arc = arc_part(k);
    return FIL_OK;
out_of_memory:
    fil_kernel_free(k);
    return fil_error_set(err, FIL_ENOMEM, "kernel: out of memory%s at M = %zu", what, M);
}

void fil_kernel_free(fil_kernel *k)
{
    free(k->W);
    free(k->work);
    fil_tree_free(k->tree);
    k->tree = NULL;
    k->W = k->c = k->C = k->L = k->work = NULL;
}

/* Adds the tangent-extension parts of K at node i: the filament continued as
 * x(0) + s' x_s(0) for s' in [-delta, 0] and x(1) + (s'-1) x_s(1) beyond 1. */
static void extension_terms(const fil_kernel *k, size_t i, const double *x, const double *y,
                            const double *xs, const double *ys, double *kx, double *ky)
{
    const size_t M = k->M;
    const double si = (double)i * k->h;
    double ax = 0.0, ay = 0.0;
    for (size_t q = 0; q < FIL_KERNEL_NQ; q++) {
        double u = k->q_s[q], w = k->q_w[q]; /* u in [-delta, 0] */
        /* left: s' = u */
        double dx = x[0] + u * xs[0] - x[i], dy = y[0] + u * ys[0] - y[i];
        double inv = 1.0 / (dx * dx + dy * dy), sub = 1.0 / (u - si);
        ax += w * (dx * inv - xs[i] * sub);
        ay += w * (dy * inv - ys[i] * sub);
        /* right: s' = 1 - u */
        dx = x[M] - u * xs[M] - x[i];
        dy = y[M] - u * ys[M] - y[i];
        inv = 1.0 / (dx * dx + dy * dy);
        sub = 1.0 / (1.0 - u - si);
        ax += w * (dx * inv - xs[i] * sub);
        ay += w * (dy * inv - ys[i] * sub);
    }
    *kx += ax;
    *ky += ay;
}

void fil_kernel_apply_direct(const fil_kernel *k, const double *restrict x,
                             const double *restrict y, const double *xs, const double *ys,
                             const double *xss, const double *yss, double *restrict Kx,
                             double *restrict Ky)
{
    const size_t M = k->M, n = M + 1;
    const double h = k->h;
    for (size_t i = 0; i < n; i++) Kx[i] = Ky[i] = 0.0;
    /* (x_j - x_i)/|x_j - x_i|^2 is antisymmetric in (i, j): each pair once, with
     * unit weights; the half weights of the end nodes are corrected below. */
    for (size_t i = 0; i < n; i++) {
        const double xi = x[i], yi = y[i];
        double ax = 0.0, ay = 0.0;
        for (size_t j = i + 1; j < n; j++) {
            double dx = x[j] - xi, dy = y[j] - yi;
            double inv = 1.0 / (dx * dx + dy * dy);
            double fx = dx * inv, fy = dy * inv;
            ax += fx;
            ay += fy;
            Kx[j] -= fx;
            Ky[j] -= fy;
        }
        Kx[i] += ax;
        Ky[i] += ay;
    }
    for (size_t i = 0; i < n; i++) {
        double sx = h * Kx[i], sy = h * Ky[i];
        /* the end nodes carry weight h/2 */
        for (size_t e = 0; e <= M; e += M) {
            if (e == i) continue;
            double dx = x[e] - x[i], dy = y[e] - y[i];
            double inv = 1.0 / (dx * dx + dy * dy);
            sx -= 0.5 * h * dx * inv;
            sy -= 0.5 * h * dy * inv;
        }
        /* diagonal: finite part x_ss/(2|x_s|^2) - x_s (x_s.x_ss)/|x_s|^4 */
        double g2 = xs[i] * xs[i] + ys[i] * ys[i], dot = xs[i] * xss[i] + ys[i] * yss[i];
        double wi = (i == 0 || i == M) ? 0.5 * h : h;
        sx += wi * (0.5 * xss[i] / g2 - xs[i] * dot / (g2 * g2));
        sy += wi * (0.5 * yss[i] / g2 - ys[i] * dot / (g2 * g2));
        sx -= xs[i] * k->W[i];
        sy -= ys[i] * k->W[i];
        if (k->domain == FIL_KERNEL_TANGENT) extension_terms(k, i, x, y, xs, ys, &sx, &sy);
        Kx[i] = sx;
        Ky[i] = sy;
    }
}

/* The vector code contracts a * b + c into fused multiply-adds (ISO C mode
 * turns that off): a third fewer operations in the tile, and a smaller rounding
 * error. The plain loop above keeps the strict semantics, so it stays the
 * exact old result. */
#pragma GCC push_options
#pragma GCC optimize("fp-contract=fast")

#if defined(__AVX512F__)
/* 1/r by vrcp14pd (relative error below 2^-14) and one correction of order
 * four, y (1 + e)(1 + e^2) with e = 1 - r y: error e^4 < 2^-56, so within an
 * ulp of the quotient, in seven vector operations where one vdivpd occupies
 * the divider for ~18 cycles. r = 0 gives NaN, as 0 * (1/0) did. */
static inline vd recip(vd r)
{
    vd y = (vd)_mm512_rcp14_pd((__m512d)r);
    vd e = 1.0 - r * y;
    y += y * e;
    return y + y * (e * e);
}
#else
static inline vd recip(vd r) { return 1.0 / r; }
#endif

static inline vd keep(vd v, vl mask) { return (vd)((vl)v & mask); }

/* v where mask is set, 1 elsewhere: the neutral factor of a product */
static inline vd keep_or_one(vd v, vl mask)
{
    const vd one = (vd){0} + 1.0;
    return (vd)(((vl)v & mask) | ((vl)one & ~mask));
}

static inline vd square(vd dx, vd dy) { return dx * dx + dy * dy; }

static inline vd load(const double *p) { return *(const vd *)p; }

/* Rows I..I+VW-1 against the VW columns from j: f = (x_j - x_i)/|x_j - x_i|^2
 * into the rows' lane accumulators and -f into the columns' sums. mask, when
 * given, keeps the pairs that row b owns: j > i on the diagonal tile, j < n
 * on the last one. */
static inline __attribute__((always_inline)) void tile(const double *restrict px,
                                                       const double *restrict py,
                                                       double *restrict sx,
                                                       double *restrict sy, size_t I,
                                                       size_t j, const vl *mask, vd *ax,
                                                       vd *ay)
{
    const vd xj = load(px + j), yj = load(py + j);
    vd sxj = load(sx + j), syj = load(sy + j);
#pragma GCC unroll 8
    for (int b = 0; b < VW; b++) {
        vd dx = xj - px[I + b], dy = yj - py[I + b];
        vd inv = recip(dx * dx + dy * dy);
        if (mask) inv = keep(inv, mask[b]);
        ax[b] += dx * inv;
        ay[b] += dy * inv;
        sxj -= dx * inv;
        syj -= dy * inv;
    }
    *(vd *)(sx + j) = sxj;
    *(vd *)(sy + j) = syj;
}

/* The row totals of VW lane accumulators as one vector (lane b: the sum of
 * a[b]), by a transpose tree of VW - 1 shuffle pairs instead of VW horizontal
 * sums. At level s, a[p] and a[p + s] merge into a[p], which holds blocks of s
 * lanes alternately from each, their two halves added. */
static inline vd row_sums(vd *a)
{
    const vl lane = LANE_INDEX;
#pragma GCC unroll 8
    for (int s = VW / 2; s >= 1; s /= 2) {
        const vl bit = lane & s, lo = (lane ^ bit) + bit * (VW / s), hi = lo + s;
#pragma GCC unroll 8
        for (int p = 0; p < s; p++)
            a[p] = __builtin_shuffle(a[p], a[p + s], lo) + __builtin_shuffle(a[p], a[p + s], hi);
    }
    return a[0];
}

/* A product of many positive factors, lane by lane, as m 2^(e - 1023 n) with
 * m in [1, 2): e sums the biased exponents of the n partial products, so the
 * sum of the factors' logs is one log at the end, exact but for the rounding
 * of each multiplication (2^-53 of a factor, against ~1 ulp of each log's
 * value for libm). bad marks a lane whose partial product left
 * [2^-LP_RANGE, 2^LP_RANGE]: a factor 0, infinite or NaN, or one so small or
 * large that the mantissa may have lost bits; its sum is then not to be
 * trusted. */
enum { LP_RANGE = 512 };
typedef struct log_product {
    vd m;
    vl e, bad;
    long long n;
} log_product;

static void lp_init(log_product *a)
{
    a->m = (vd){0} + 1.0;
    a->e = a->bad = (vl){0};
    a->n = 0;
}

static inline void lp_mul(log_product *a, vd f)
{
    const vl mantissa = (vl){0} + 0x000FFFFFFFFFFFFFLL, exponent_0 = (vl){0} + 0x3FF0000000000000LL;
    const vl b = (vl)(a->m * f), biased = (vl)((vu)b >> 52); /* > 2047: the sign bit (NaN) */
    a->e += biased;
    a->bad |= (vl)((vu)(biased - (1023 - LP_RANGE)) > (vu){0} + 2 * LP_RANGE);
    a->m = (vd)((b & mantissa) | exponent_0);
    a->n++;
}

/* The sum of the logs: the lanes' mantissas multiplied (VW factors in [1, 2),
 * no overflow), their exponents added. */
static double lp_log(const log_product *a)
{
    double m = 1.0;
    long long e = 0;
    for (int l = 0; l < VW; l++) {
        m *= a->m[l];
        e += a->e[l] - 1023 * a->n;
    }
    return (double)e * M_LN2 + log(m);
}

static int lp_bad(const log_product *a)
{
    long long any = 0;
    for (int l = 0; l < VW; l++) any |= a->bad[l];
    return any != 0;
}

/* Rows I..I+VW-1 against the VW columns from j: the product of |x_j - x_i|^2
 * over the rows, lane by lane, 1 for the pairs that mask drops (as in tile).
 * By a tree three multiplications deep, whose partial products stay normal
 * when no factor exceeds 2^64 and the whole is within lp_mul's range
 * (checked by the caller): a partial product is at least the whole over
 * VW - 1 other factors, 2^(-LP_RANGE - 1 - 448) >= 2^-961. */
static inline __attribute__((always_inline)) vd tile_square_distances(const double *restrict px,
                                                                      const double *restrict py,
                                                                      size_t I, size_t j,
                                                                      const vl *mask)
{
    const vd xj = load(px + j), yj = load(py + j);
    vd f[VW];
#pragma GCC unroll 8
    for (int b = 0; b < VW; b++) {
        f[b] = square(xj - px[I + b], yj - py[I + b]);
        if (mask) f[b] = keep_or_one(f[b], mask[b]);
    }
#pragma GCC unroll 8
    for (int s = 1; s < VW; s *= 2)
#pragma GCC unroll 8
        for (int b = 0; b < VW; b += 2 * s) f[b] *= f[b + s];
    return f[0];
}

/* What the pair loop computes: the kernel's pair sums, or the energy's
 * product of squared distances. A constant at each call of pair_pass, so
 * each gets its own loop. */
enum pass { PASS_FORCE, PASS_ENERGY };

static inline __attribute__((always_inline)) void pass_tile(enum pass pass, const fil_kernel *k,
                                                            size_t I, size_t j, const vl *mask,
                                                            vd *ax, vd *ay, log_product *lp)
{
    const double *px = ws(k, WS_X), *py = ws(k, WS_Y);
    if (pass == PASS_FORCE)
        tile(px, py, ws(k, WS_SX), ws(k, WS_SY), I, j, mask, ax, ay);
    else
        lp_mul(lp, tile_square_distances(px, py, I, j, mask));
}

/* Each pair i < j once over the workspace's positions: row block I takes
 * the column tiles from its own (masked to j > i) to the last (masked to
 * j < n); rows past n meet only masked lanes. PASS_FORCE: S_i = sum_{j != i}
 * (x_j - x_i)/|x_j - x_i|^2 with unit weights into WS_SX, WS_SY (it is
 * antisymmetric: +f to the rows, -f to the columns). PASS_ENERGY: the
 * product of |x_j - x_i|^2 into lp, one lp_mul a tile. */
static inline __attribute__((always_inline)) void pair_pass(const fil_kernel *k, enum pass pass,
                                                            log_product *lp)
{
    const size_t n = k->M + 1, np = k->np, last = np - VW;
    double *sx = ws(k, WS_SX), *sy = ws(k, WS_SY);
    const vl lane = LANE_INDEX, tail = lane < (long long)(n - last);
    if (pass == PASS_FORCE) {
        memset(sx, 0, np * sizeof(double));
        memset(sy, 0, np * sizeof(double));
    }
    for (size_t I = 0; I < np; I += VW) {
        vd ax[VW], ay[VW];
        vl mask[VW];
        for (int b = 0; b < VW; b++) {
            ax[b] = ay[b] = (vd){0};
            mask[b] = lane > b;
            if (I == last) mask[b] &= tail;
        }
        pass_tile(pass, k, I, I, mask, ax, ay, lp);
        if (I < last) {
            for (size_t j = I + VW; j < last; j += VW) pass_tile(pass, k, I, j, NULL, ax, ay, lp);
            for (int b = 0; b < VW; b++) mask[b] = tail;
            pass_tile(pass, k, I, last, mask, ax, ay, lp);
        }
        if (pass == PASS_FORCE) {
            *(vd *)(sx + I) += row_sums(ax);
            *(vd *)(sy + I) += row_sums(ay);
        }
    }
}

/* The tree's near field (tree.c): for each pair of station ranges the
 * tiles of pair_pass, each pair once, rows and columns past n masked; a
 * range with itself as pair_pass does the whole. Sums into WS_SX, WS_SY,
 * which the caller has cleared. */
static void near_pass(const fil_kernel *k, const size_t (*r)[4], size_t count)
{
    const size_t n = k->M + 1, last = k->np - VW;
    double *sx = ws(k, WS_SX), *sy = ws(k, WS_SY);
    const vl lane = LANE_INDEX, tail = lane < (long long)(n - last), none = (vl){0};
    for (size_t c = 0; c < count; c++) {
        const size_t a0 = r[c][0], a1 = r[c][1], b0 = r[c][2], b1 = r[c][3];
        const int self = a0 == b0;
        for (size_t I = a0; I < a1; I += VW) {
            vd ax[VW], ay[VW];
            vl mask[VW];
            for (int b = 0; b < VW; b++) ax[b] = ay[b] = (vd){0};
            for (size_t j = self ? I : b0; j < b1; j += VW) {
                for (int b = 0; b < VW; b++) {
                    mask[b] = j == I ? (vl)(lane > b) : ~none;
                    if (j == last) mask[b] &= tail;
                    if (I == last && I + (size_t)b >= n) mask[b] = none;
                }
                if (j == I || j == last || I == last)
                    pass_tile(PASS_FORCE, k, I, j, mask, ax, ay, NULL);
                else
                    pass_tile(PASS_FORCE, k, I, j, NULL, ax, ay, NULL);
            }
            *(vd *)(sx + I) += row_sums(ax);
            *(vd *)(sy + I) += row_sums(ay);
        }
    }
}

/* The pair sums S into WS_SX, WS_SY from the workspace's positions: by the
 * tree where it plans to be cheaper (or is asked for), else directly. */
static void pair_sums(const fil_kernel *k)
{
    int tree = 0;
    if (k->tree && k->sum != FIL_KERNEL_SUM_DIRECT)
        tree = fil_tree_plan(k->tree, ws(k, WS_X), ws(k, WS_Y), k->sum == FIL_KERNEL_SUM_TREE) == 1;
    if (k->tree) fil_tree_set_used(k->tree, tree);
    if (!tree) {
        pair_pass(k, PASS_FORCE, NULL);
        return;
    }
    double *sx = ws(k, WS_SX), *sy = ws(k, WS_SY);
    memset(sx, 0, k->np * sizeof(double));
    memset(sy, 0, k->np * sizeof(double));
    const size_t(*ranges)[4];
    size_t count = fil_tree_near(k->tree, &ranges);
    near_pass(k, ranges, count);
    fil_tree_far(k->tree, ws(k, WS_X), ws(k, WS_Y), sx, sy);
}

int fil_kernel_used_tree(const fil_kernel *k) { return k->tree && fil_tree_last_used(k->tree); }

/* The points off the grid, the tangent extensions' Gauss points: left and
 * right of each Gauss node in turn (2 q and 2 q + 1), with its weight.
 * Returns how many (none in the unit domain). */
static size_t extension_points(const fil_kernel *k, const double *x, const double *y,
                               const double *xs, const double *ys, double *ox, double *oy,
                               double *ow)
{
    const size_t M = k->M;
    size_t no = 0;
    if (k->domain == FIL_KERNEL_TANGENT) {
        for (size_t q = 0; q < FIL_KERNEL_NQ; q++, no += 2) {
            double u = k->q_s[q];
            ox[no] = x[0] + u * xs[0];
            oy[no] = y[0] + u * ys[0];
            ox[no + 1] = x[M] - u * xs[M];
            oy[no + 1] = y[M] - u * ys[M];
            ow[no] = ow[no + 1] = k->q_w[q];
        }
    }
    return no;
}

void fil_kernel_apply(const fil_kernel *k, const double *restrict x, const double *restrict y,
                      const double *xs, const double *ys, const double *xss, const double *yss,
                      double *restrict Kx, double *restrict Ky)
{
    const size_t M = k->M, n = M + 1, np = k->np;
    const double h = k->h;
    const double *in[] = {x, y, xs, ys, xss, yss};
    for (int a = WS_X; a <= WS_YSS; a++) memcpy(ws(k, a), in[a], n * sizeof(double));
    pair_sums(k);
    double ox[2 * FIL_KERNEL_NQ], oy[2 * FIL_KERNEL_NQ], ow[2 * FIL_KERNEL_NQ];
    const size_t no = extension_points(k, x, y, xs, ys, ox, oy, ow);
    const vl lane = LANE_INDEX;
    double *sx = ws(k, WS_SX), *sy = ws(k, WS_SY);
    for (size_t v = 0; v < np; v += VW) {
        const vd X = load(ws(k, WS_X) + v), Y = load(ws(k, WS_Y) + v);
        const vd gx = load(ws(k, WS_XS) + v), gy = load(ws(k, WS_YS) + v);
        const vd cx = load(ws(k, WS_XSS) + v), cy = load(ws(k, WS_YSS) + v);
        vd ax = h * load(sx + v), ay = h * load(sy + v);
        /* the end nodes carry weight h/2, not the pair sum's h */
        const vl node = lane + (long long)v;
        for (size_t e = 0; e <= M; e += M) {
            vd dx = ws(k, WS_X)[e] - X, dy = ws(k, WS_Y)[e] - Y;
            vd t = keep(-0.5 * h * recip(dx * dx + dy * dy), node != (long long)e);
            ax += dx * t;
            ay += dy * t;
        }
        for (size_t o = 0; o < no; o++) {
            vd dx = ox[o] - X, dy = oy[o] - Y;
            vd t = ow[o] * recip(dx * dx + dy * dy);
            ax += dx * t;
            ay += dy * t;
        }
        /* diagonal: finite part x_ss/(2|x_s|^2) - x_s (x_s.x_ss)/|x_s|^4 */
        vd ig2 = recip(gx * gx + gy * gy), dot = (gx * cx + gy * cy) * ig2 * ig2;
        vd wi = load(ws(k, WS_WEIGHT) + v), sub = load(ws(k, WS_SUB) + v);
        ax += wi * (0.5 * cx * ig2 - gx * dot) - gx * sub;
        ay += wi * (0.5 * cy * ig2 - gy * dot) - gy * sub;
        *(vd *)(sx + v) = ax;
        *(vd *)(sy + v) = ay;
    }
    memcpy(Kx, sx, n * sizeof(double));
    memcpy(Ky, sy, n * sizeof(double));
}

/* Widens [lo, hi] in x and y to the points' box; a NaN makes it NaN. */
static void bounding_box(const double *x, const double *y, size_t count, double lo[2],
                         double hi[2])
{
    for (size_t i = 0; i < count; i++) {
        const double p[2] = {x[i], y[i]};
        for (int c = 0; c < 2; c++) {
            if (!(p[c] >= lo[c])) lo[c] = p[c];
            if (!(p[c] <= hi[c])) hi[c] = p[c];
        }
    }
}

/* The capillary energy of eq. Energy as the plain loop has it, regrouped by
 * weight:
 *   sum_i w_i [sum_{j != i} w_j log(R_ij / |s_j - s_i|) + w_i log|x_s(s_i)|
 *              + sum_o w_o log(R_io / |s_o - s_i|) + L_i]
 * = sum_{i<j} w_i w_j log R_ij^2 + sum_i w_i^2 log|x_s|^2 / 2
 *   + sum_i w_i sum_o w_o log R_io^2 / 2 + E_arc,
 * where each sum over stations is a log_product of one weight: the pairs at
 * h^2 less the end rows' half (the pair (0, M), at h^2/4, by itself); the
 * end stations' half weight of the one-station sums by a product of the
 * factor's square at the inner stations against the factor itself at the
 * ends. States the products cannot vouch for (a span of more than 2^32, a
 * zero distance, a non-finite position) go to the plain loop, which gives
 * them their old value. */
double fil_kernel_log_energy(const fil_kernel *k, const double *x, const double *y,
                             const double *xs, const double *ys)
{
    const size_t M = k->M, n = M + 1, np = k->np;
    const double h = k->h, h2 = h * h;
    const double *in[] = {x, y, xs, ys};
    for (int a = WS_X; a <= WS_YS; a++) memcpy(ws(k, a), in[a], n * sizeof(double));
    double ox[2 * FIL_KERNEL_NQ], oy[2 * FIL_KERNEL_NQ], ow[2 * FIL_KERNEL_NQ];
    const size_t no = extension_points(k, x, y, xs, ys, ox, oy, ow);
    /* every squared distance below is at most the bounding box's diagonal
     * squared, which tile_square_distances needs within 2^64 */
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    bounding_box(x, y, n, lo, hi);
    bounding_box(ox, oy, no, lo, hi);
    double span_x = hi[0] - lo[0], span_y = hi[1] - lo[1];
    if (!(span_x * span_x + span_y * span_y <= 0x1p64))
        return fil_kernel_log_energy_direct(k, x, y, xs, ys);

    log_product pairs, ends, diag, ext[FIL_KERNEL_NQ];
    lp_init(&pairs);
    lp_init(&ends);
    lp_init(&diag);
    for (size_t q = 0; q < FIL_KERNEL_NQ; q++) lp_init(&ext[q]);
    pair_pass(k, PASS_ENERGY, &pairs);
    const vl lane = LANE_INDEX;
    const double *px = ws(k, WS_X), *py = ws(k, WS_Y);
    for (size_t v = 0; v < np; v += VW) {
        const vl node = lane + (long long)v, on = node < (long long)n;
        const vl inner = (node > 0) & (node < (long long)M);
        const vd X = load(px + v), Y = load(py + v);
        /* the end rows' pairs with the inner stations */
        lp_mul(&ends, keep_or_one(square(px[0] - X, py[0] - Y) * square(px[M] - X, py[M] - Y),
                                  inner));
        /* w_i^2 is h^2 inside and h^2/4 at the ends: |x_s|^8 against |x_s|^2 */
        vd g = square(load(ws(k, WS_XS) + v), load(ws(k, WS_YS) + v));
        g *= keep_or_one(g, inner);
        lp_mul(&diag, keep_or_one(g * keep_or_one(g, inner), on));
        /* both extensions of a Gauss node share its weight */
        for (size_t o = 0; o < no; o += 2) {
            vd f = square(ox[o] - X, oy[o] - Y) * square(ox[o + 1] - X, oy[o + 1] - Y);
            lp_mul(&ext[o / 2], keep_or_one(f * keep_or_one(f, inner), on));
        }
    }
    int bad = lp_bad(&pairs) || lp_bad(&ends) || lp_bad(&diag);
    for (size_t q = 0; q < no / 2; q++) bad |= lp_bad(&ext[q]);
    if (bad) return fil_kernel_log_energy_direct(k, x, y, xs, ys);

    double dx = x[M] - x[0], dy = y[M] - y[0], end_pair = dx * dx + dy * dy;
    double E = k->E_arc + h2 * lp_log(&pairs) - 0.5 * h2 * lp_log(&ends) -
               0.75 * h2 * log(end_pair) + 0.125 * h2 * lp_log(&diag);
    for (size_t q = 0; q < no / 2; q++) E += 0.25 * h * ow[2 * q] * lp_log(&ext[q]);
    return E;
}

#pragma GCC pop_options

double fil_kernel_log_energy_direct(const fil_kernel *k, const double *x, const double *y,
                                    const double *xs, const double *ys)
{
    /* log R = log|s'-s| + log(R/|s'-s|): the first part analytically over the
     * primed domain (k->L), the second, regular, by the kernel's quadrature. */
    const size_t M = k->M, n = M + 1;
    const double h = k->h;
    double total = 0.0;
    for (size_t i = 0; i < n; i++) {
        double wi = (i == 0 || i == M) ? 0.5 * h : h, acc = 0.0;
        for (size_t j = 0; j < n; j++) {
            double wj = (j == 0 || j == M) ? 0.5 * h : h;
            if (j == i) {
                acc += wj * 0.5 * log(xs[i] * xs[i] + ys[i] * ys[i]);
                continue;
            }
            double dx = x[j] - x[i], dy = y[j] - y[i], ds = ((double)j - (double)i) * h;
            acc += wj * 0.5 * log((dx * dx + dy * dy) / (ds * ds));
        }
        if (k->domain == FIL_KERNEL_TANGENT) {
            double si = (double)i * h;
            for (size_t q = 0; q < FIL_KERNEL_NQ; q++) {
                double u = k->q_s[q], w = k->q_w[q];
                double dx = x[0] + u * xs[0] - x[i], dy = y[0] + u * ys[0] - y[i];
                acc += w * 0.5 * log((dx * dx + dy * dy) / ((u - si) * (u - si)));
                dx = x[M] - u * xs[M] - x[i];
                dy = y[M] - u * ys[M] - y[i];
                acc += w * 0.5 * log((dx * dx + dy * dy) / ((1.0 - u - si) * (1.0 - u - si)));
            }
        }
        total += wi * (acc + k->L[i]);
    }
    return total;
}
