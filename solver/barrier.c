/* Near contact as a force with an energy ("contact_force": "barrier";
 * docs/model.md, "A contact force with an energy"). The strands are tubes of
 * radius epsilon: a hard core of 2 epsilon between centrelines, and a
 * barrier (incremental potential contact's, Li et al. 2020)
 *   b(g) = -(g - w)^2 log(g / w)   for 0 < g < w,   0 for g >= w,
 * of the gap g = d - 2 epsilon over a width w, C2 at w and infinite at the
 * core. Station i, of length weight l_i, sees each piece of the other
 * strand it is near (a run of stations [lo, hi] at least FIL_CONTACT_RANGE
 * epsilon from it along the arc) through the sum over the piece's segments
 * minus the sum over its interior vertices,
 *   E_i = kappa l_i [ sum_seg b(d(x_i, seg)) - sum_inner b(|x_i - x_v|) ],
 * which for a straight piece is exactly b of the distance to it: every
 * segment whose nearest point is a vertex cancels that vertex's term, so
 * neither the energy nor its gradient kinks where the nearest point passes
 * from one segment to the next (the "improved max approximation" of
 * convergent IPC, Li et al. 2023). Every term depends on distances alone, so
 * the forces -grad E sum to zero in force and torque. */
#include "fil_internal.h"

#include <math.h>

void fil_barrier_init(fil_barrier *b, double epsilon, double omega, double width, double drag,
                      double h)
{
    b->drag = drag;
    b->drag_range = epsilon;
    b->core = 2.0 * epsilon;
    b->width = width * epsilon;
    /* the energy per length kappa w^2 phi(g/w) has the scale
     * FIL_BARRIER_LOAD pi max(Omega, 1/epsilon) at every width, and the
     * force density at half the width, 1.19 kappa w, is that over w/1.19:
     * two parallel strands attract by pi Omega per length at any distance
     * (the kernel's int d/(d^2 + u^2) du), and without capillarity the
     * ends' push sets the scale (docs/model.md) */
    b->kappa = FIL_BARRIER_LOAD * M_PI * fmax(omega, 1.0 / epsilon) / (b->width * b->width);
    b->exclude = (long)ceil(FIL_CONTACT_RANGE * epsilon / h - 1e-9);
    /* a piece reaches past the nearest station by the barrier's lateral
     * range on a straight strand at the core, and two stations more (the
     * lubrication's nearest point lies within it: next to the partner) */
    const double reach = b->core + b->width;
    b->half = (long)ceil(sqrt(reach * reach - b->core * b->core) / h) + 2;
    b->h = h;
}

/* b(g)/w^2 and its derivative in g times w: phi(u) = -(u-1)^2 log u, u = g/w */
static double phi(double u, double *dphi)
{
    if (u >= 1.0) {
        *dphi = 0.0;
        return 0.0;
    }
    double v = u - 1.0, l = log(u);
    *dphi = -2.0 * v * l - v * v / u;
    return -v * v * l;
}

/* The distance from p to the segment [a, b], the parameter t in [0, 1] of its
 * nearest point and the unit vector n from that point to p. */
static double segment_distance(double px, double py, double ax, double ay, double bx, double by,
                               double *t, double *nx, double *ny)
{
    double ex = bx - ax, ey = by - ay, e2 = ex * ex + ey * ey;
    double s = e2 > 0.0 ? ((px - ax) * ex + (py - ay) * ey) / e2 : 0.0;
    s = s < 0.0 ? 0.0 : s > 1.0 ? 1.0 : s;
    double dx = px - ax - s * ex, dy = py - ay - s * ey, d = sqrt(dx * dx + dy * dy);
    *t = s;
    *nx = d > 0.0 ? dx / d : 0.0;
    *ny = d > 0.0 ? dy / d : 0.0;
    return d;
}

int fil_barrier_pieces(const fil_barrier *b, size_t M, size_t i, int j, int o, long lo[2],
                       long hi[2])
{
    int n = 0;
    const long I = (long)i, last = (long)M;
    for (int side = 0; side < 2; side++) {
        long p = side ? o : j;
        if (p < 0) continue;
        long a = p - b->half, c = p + b->half;
        if (p > I) {
            if (a < I + b->exclude) a = I + b->exclude;
            if (c > last) c = last;
        } else {
            if (a < 0) a = 0;
            if (c > I - b->exclude) c = I - b->exclude;
        }
        if (c <= a) continue; /* not one segment */
        /* a second partner on the same strand piece: merge, count once */
        if (n == 1 && (p > I) == (lo[0] > I) && a <= hi[0] && c >= lo[0]) {
            if (a < lo[0]) lo[0] = a;
            if (c > hi[0]) hi[0] = c;
            continue;
        }
        lo[n] = a;
        hi[n] = c;
        n++;
    }
    return n;
}

/* kappa w^2 phi and its gradient for one distance d between p and a point
 * q = sum_k c_k x_k: adds to E and, with g, dE/dd times dd/dx to the
 * stations (n the unit vector from q to p). */
static int term(const fil_barrier *b, double d, double sign, double weight, double nx, double ny,
                size_t ip, const size_t *k, const double *c, int nk, double *E, double *gx,
                double *gy)
{
    double u = (d - b->core) / b->width;
    if (!(u > 0.0)) return -1;
    if (u >= 1.0) return 0;
    double dphi, scale = sign * weight * b->kappa * b->width * b->width;
    *E += scale * phi(u, &dphi);
    if (!gx) return 0;
    double dd = scale * dphi / b->width; /* dE/dd */
    gx[ip] += dd * nx;
    gy[ip] += dd * ny;
    for (int m = 0; m < nk; m++) {
        gx[k[m]] -= dd * c[m] * nx;
        gy[k[m]] -= dd * c[m] * ny;
    }
    return 0;
}

/* The squared distance from p to station k. A segment of the grid is shorter
 * than 1.5 h (the stretch is a few percent at most), so a segment whose
 * nearer end is further than r + 0.75 h from p is further than r: the test
 * that skips most of a piece before the exact distance (segment_distance
 * was a fifth of Fig. 5a's run time, the barrier two fifths). */
static double d2_to(double px, double py, const double *X, const double *Y, long k)
{
    double dx = px - X[k], dy = py - Y[k];
    return dx * dx + dy * dy;
}
static int segment_beyond(double px, double py, const double *X, const double *Y, long s,
                          double r2)
{
    return d2_to(px, py, X, Y, s) > r2 && d2_to(px, py, X, Y, s + 1) > r2;
}

double fil_barrier_station(const fil_barrier *b, const double *X, const double *Y, size_t i,
                           long lo, long hi, double weight, double *gx, double *gy)
{
    double E = 0.0;
    const double px = X[i], py = Y[i], reach = b->core + b->width;
    const double seg_r = reach + 0.75 * b->h, seg_r2 = seg_r * seg_r, vert_r2 = reach * reach;
    /* A segment whose nearest point is one of its ends has that end's term
     * b(|x_i - x_v|), which the sum over the vertices takes away again: each
     * vertex's terms are counted first (`count`, the segments at it less
     * one for an inner vertex) and evaluated once if they do not cancel, on
     * a straight strand all but one (the barrier sums were a quarter of
     * the run's time with every term evaluated; docs/model.md, "Implicit
     * steps"). */
    int prev_at_end = 0; /* segment s-1's nearest point is station s */
    for (long s = lo; s <= hi; s++) {
        int at_start = 0, at_end = 0;
        if (s < hi && !segment_beyond(px, py, X, Y, s, seg_r2)) {
            double t, nx, ny;
            double d = segment_distance(px, py, X[s], Y[s], X[s + 1], Y[s + 1], &t, &nx, &ny);
            if (d < reach) {
                if (d <= b->core) return INFINITY;
                at_start = t <= 0.0;
                at_end = t >= 1.0;
                if (!at_start && !at_end) {
                    size_t k[2] = {(size_t)s, (size_t)s + 1};
                    double c[2] = {1.0 - t, t};
                    term(b, d, 1.0, weight, nx, ny, i, k, c, 2, &E, gx, gy);
                }
            }
        }
        int count = prev_at_end + at_start - (s > lo && s < hi);
        prev_at_end = at_end;
        if (!count) continue;
        double dx = px - X[s], dy = py - Y[s], d2 = dx * dx + dy * dy;
        if (d2 >= vert_r2) continue;
        double d = sqrt(d2);
        size_t k[1] = {(size_t)s};
        double c[1] = {1.0};
        if (term(b, d, (double)count, weight, dx / d, dy / d, i, k, c, 1, &E, gx, gy)) return INFINITY;
    }
    return E;
}

double fil_barrier_energy(const fil_barrier *b, const double *X, const double *Y, size_t M,
                          double h, const int *partner, const int *other, double *gx, double *gy)
{
    double E = 0.0;
    for (size_t i = 0; i <= M; i++) {
        long lo[2], hi[2];
        int n = fil_barrier_pieces(b, M, i, partner[i], partner[i] >= 0 ? other[i] : -1, lo, hi);
        const double weight = (i == 0 || i == M) ? 0.5 * h : h;
        for (int q = 0; q < n; q++) E += fil_barrier_station(b, X, Y, i, lo[q], hi[q], weight, gx, gy);
    }
    return E;
}

/* The lubrication's resistance per length at gap g (docs/model.md,
 * "Lubrication"): c (epsilon/g)^(3/2), the squeeze film's between two
 * cylinders of radius epsilon in units of the strand's own drag, turned off
 * as (1 - g/epsilon)^2 so that it and its slope vanish at g = epsilon. */
static double drag_resistance(const fil_barrier *b, double gap)
{
    if (gap >= b->drag_range) return 0.0;
    double u = gap / b->drag_range, off = 1.0 - u;
    return b->drag / (u * sqrt(u)) * off * off;
}

void fil_barrier_drag(const fil_barrier *b, const double *X, const double *Y, const double *VX,
                      const double *VY, size_t M, double h, const int *partner, const int *other,
                      double *gx, double *gy)
{
    const double reach = b->core + b->drag_range + 0.75 * h, reach2 = reach * reach;
    for (size_t i = 0; i <= M; i++) {
        long lo[2], hi[2];
        int n = fil_barrier_pieces(b, M, i, partner[i], partner[i] >= 0 ? other[i] : -1, lo, hi);
        /* each pair is seen from both strands: half each, so that two
         * parallel strands meet the resistance c (epsilon/g)^(3/2) once */
        const double weight = 0.5 * ((i == 0 || i == M) ? 0.5 * h : h);
        for (int q = 0; q < n; q++) {
            double best = INFINITY, bt = 0.0, bnx = 0.0, bny = 0.0;
            long bs = -1;
            for (long s = lo[q]; s < hi[q]; s++) {
                if (segment_beyond(X[i], Y[i], X, Y, s, reach2)) continue;
                double t, nx, ny;
                double d = segment_distance(X[i], Y[i], X[s], Y[s], X[s + 1], Y[s + 1], &t, &nx, &ny);
                if (d < best) {
                    best = d, bt = t, bnx = nx, bny = ny;
                    bs = s;
                }
            }
            double zeta = bs < 0 ? 0.0 : drag_resistance(b, best - b->core);
            if (zeta == 0.0) continue;
            /* the relative normal velocity of i and its nearest point */
            double ux = VX[i] - (1.0 - bt) * VX[bs] - bt * VX[bs + 1];
            double uy = VY[i] - (1.0 - bt) * VY[bs] - bt * VY[bs + 1];
            double f = weight * zeta * (ux * bnx + uy * bny); /* minus the force on i along n */
            gx[i] += f * bnx;
            gy[i] += f * bny;
            gx[bs] -= (1.0 - bt) * f * bnx;
            gy[bs] -= (1.0 - bt) * f * bny;
            gx[bs + 1] -= bt * f * bnx;
            gy[bs + 1] -= bt * f * bny;
        }
    }
}

/* Conservative advancement (additive CCD, Li et al. 2021): along x + a dx the
 * distance of p to a segment falls by at most a (|dp| + max over the
 * segment's ends |dx_k|), so a pair at gap g cannot reach the core before
 * a = g / that bound. Advancing by the bound and measuring again converges
 * to the first time of contact from below; the step returned is
 * FIL_BARRIER_CCD_KEEP of it, so that the pair keeps part of its gap. */
double fil_barrier_step_bound(const fil_barrier *b, const double *X, const double *Y,
                              const double *dX, const double *dY, size_t M, const int *partner,
                              const int *other, double *Xw, double *Yw)
{
    double a = 0.0;
    for (int it = 0; it < 16; it++) {
        for (size_t k = 0; k <= M; k++) {
            Xw[k] = X[k] + a * dX[k];
            Yw[k] = Y[k] + a * dY[k];
        }
        double first = INFINITY; /* a lower bound on the time left to the first contact */
        for (size_t i = 0; i <= M; i++) {
            long lo[2], hi[2];
            int n = fil_barrier_pieces(b, M, i, partner[i], partner[i] >= 0 ? other[i] : -1, lo, hi);
            const double dp = sqrt(dX[i] * dX[i] + dY[i] * dY[i]);
            for (int q = 0; q < n; q++)
                for (long s = lo[q]; s < hi[q]; s++) {
                    double d0 = sqrt(dX[s] * dX[s] + dY[s] * dY[s]);
                    double d1 = sqrt(dX[s + 1] * dX[s + 1] + dY[s + 1] * dY[s + 1]);
                    double move = dp + (d0 > d1 ? d0 : d1);
                    /* a pair that cannot close to the core in the rest of
                     * the update bounds nothing (as in fil_barrier_station) */
                    double r = b->core + 0.75 * b->h + (1.0 - a) * move;
                    if (segment_beyond(Xw[i], Yw[i], Xw, Yw, s, r * r)) continue;
                    double t, nx, ny;
                    double gap = segment_distance(Xw[i], Yw[i], Xw[s], Yw[s], Xw[s + 1],
                                                  Yw[s + 1], &t, &nx, &ny) - b->core;
                    if (!(gap > 0.0)) return 0.0;
                    if (move > 0.0 && gap / move < first) first = gap / move;
                }
        }
        if (first >= 1.0 - a) return 1.0;
        a += first;
        if (first < 1e-3 * a) break; /* converged on the contact */
    }
    return FIL_BARRIER_CCD_KEEP * a;
}
