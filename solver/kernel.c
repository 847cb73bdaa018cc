/* The capillary kernel: the O(M^2) direct sum behind Omega K[x] (eq. filpos)
 * and the capillary energy (eq. Energy). Replaceable by a fast summation
 * without touching its callers: they see only fil_kernel_apply.
 *
 * fil_kernel_apply is the solver's hot loop. It runs on vectors of the
 * target's widest double width VW, in tiles of VW rows by VW columns, each
 * antisymmetric pair once, and on AVX-512 without a division: one vector
 * division holds the divider ~18 cycles, the rest of a tile row takes ~4.
 * fil_kernel_apply_direct is the plain loop, kept as its oracle.
 * Measurements: docs/performance.md. */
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

int fil_kernel_init(fil_kernel *k, size_t M, double delta, enum fil_kernel_domain domain,
                    fil_error *err)
{
    k->M = M;
    k->h = 1.0 / (double)M;
    k->delta = delta;
    k->domain = domain;
    size_t n = M + 1;
    k->W = malloc(4 * n * sizeof(double));
    if (!k->W) return fil_error_set(err, FIL_ENOMEM, "kernel: out of memory at M = %zu", M);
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
    if (!t) {
        free(k->W);
        return fil_error_set(err, FIL_ENOMEM, "kernel: out of memory for the Gauss rule");
    }
    for (size_t q = 0; q < FIL_KERNEL_NQ; q++)
        gsl_integration_glfixed_point(-delta, 0.0, q, &k->q_s[q], &k->q_w[q], t);
    gsl_integration_glfixed_table_free(t);
    k->np = (n + VW - 1) / VW * VW;
    k->work = aligned_alloc(sizeof(vd), WS_ARRAYS * k->np * sizeof(double));
    if (!k->work) {
        free(k->W);
        return fil_error_set(err, FIL_ENOMEM, "kernel: out of memory at M = %zu", M);
    }
    memset(k->work, 0, WS_ARRAYS * k->np * sizeof(double));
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
    return FIL_OK;
}

void fil_kernel_free(fil_kernel *k)
{
    free(k->W);
    free(k->work);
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

/* S_i = sum_{j != i} (x_j - x_i)/|x_j - x_i|^2 with unit weights into
 * WS_SX, WS_SY. The sum is antisymmetric, so each pair once: row block I
 * takes the column tiles from its own (masked to j > i) to the last (masked
 * to j < n); rows past n meet only masked lanes. */
static void pair_sums(const fil_kernel *k)
{
    const size_t n = k->M + 1, np = k->np, last = np - VW;
    const double *px = ws(k, WS_X), *py = ws(k, WS_Y);
    double *sx = ws(k, WS_SX), *sy = ws(k, WS_SY);
    const vl lane = LANE_INDEX, tail = lane < (long long)(n - last);
    memset(sx, 0, np * sizeof(double));
    memset(sy, 0, np * sizeof(double));
    for (size_t I = 0; I < np; I += VW) {
        vd ax[VW], ay[VW];
        vl mask[VW];
        for (int b = 0; b < VW; b++) {
            ax[b] = ay[b] = (vd){0};
            mask[b] = lane > b;
            if (I == last) mask[b] &= tail;
        }
        tile(px, py, sx, sy, I, I, mask, ax, ay);
        if (I < last) {
            for (size_t j = I + VW; j < last; j += VW) tile(px, py, sx, sy, I, j, NULL, ax, ay);
            for (int b = 0; b < VW; b++) mask[b] = tail;
            tile(px, py, sx, sy, I, last, mask, ax, ay);
        }
        *(vd *)(sx + I) += row_sums(ax);
        *(vd *)(sy + I) += row_sums(ay);
    }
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
    /* the points off the grid: the tangent extensions' Gauss points */
    double ox[2 * FIL_KERNEL_NQ], oy[2 * FIL_KERNEL_NQ], ow[2 * FIL_KERNEL_NQ];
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

#pragma GCC pop_options

double fil_kernel_log_energy(const fil_kernel *k, const double *x, const double *y,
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
