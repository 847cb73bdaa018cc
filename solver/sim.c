/* The simulation state and the explicit forces of eq. filpos, with the
 * tension of eq. filten solved for S = T + Omega C(s) (C' = c): the source
 * Omega c_s then cancels, so a straight filament is an exact discrete
 * equilibrium (docs/model.md, "Tension as S = T + Omega C(s)"). */
#include "fil_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The tension's band matrix in contact (tension_with_contact): S_{i-2} ..
 * S_{i+2}, in LAPACK's band storage with room for the LU's fill-in. */
enum { TENSION_KL = 2, TENSION_KU = 2, TENSION_LD = 2 * TENSION_KL + TENSION_KU + 1 };
/* solve_tension's three diagonals, in sim->tri */
#define TRI_ARRAYS 3

int fil_sim_init(fil_sim *sim, const fil_scene *scene, const double *x0, const double *y0,
                 size_t M, fil_error *err)
{
    return fil_sim_init_at(sim, scene, x0, y0, M, 0.0, NULL, err);
}

int fil_sim_init_at(fil_sim *sim, const fil_scene *scene, const double *x0, const double *y0,
                    size_t M, double t, const double e[2], fil_error *err)
{
    memset(sim, 0, sizeof *sim);
    if (M < 8) return fil_error_set(err, FIL_EINVAL, "M: %zu is below 8", M);
    sim->M = M;
    sim->h = 1.0 / (double)M;
    sim->omega = scene->omega;
    sim->delta = scene->delta;
    sim->epsilon = scene->epsilon;
    sim->p = scene->p;
    sim->beta = scene->beta;
    sim->force = scene->force;
    sim->contact = scene->contact;
    /* a barrier's energy sums every strand a station is near, so it
     * always searches both sides */
    sim->contact_both_sides = scene->contact_both_sides || scene->contact_barrier;
    sim->contact_barrier = scene->contact_barrier;
    fil_barrier_init(&sim->barrier, scene->epsilon, scene->omega, scene->contact_width,
                     scene->contact_drag, sim->h);
    sim->tension_implicit = scene->tension_implicit;
    sim->kT = scene->kT;
    sim->seed = scene->seed;
    sim->replica = scene->replica;
    const size_t n = M + 1;
    /* the workspace of one array of n per station each, in one block; tri is
     * last, with the room of TRI_ARRAYS */
    double **arrays[] = {&sim->x,    &sim->y,     &sim->xo,    &sim->yo,   &sim->Nx,
                         &sim->Ny,   &sim->Nxo,   &sim->Nyo,   &sim->T,    &sim->xs,
                         &sim->ys,   &sim->xss,   &sim->yss,   &sim->xsss, &sim->ysss,
                         &sim->xssss, &sim->yssss, &sim->Kx,   &sim->Ky,   &sim->Kxs,
                         &sim->Kys,  &sim->S,     &sim->rhs,   &sim->diag, &sim->bx,
                         &sim->by,   &sim->So,    &sim->x_searched, &sim->y_searched,
                         &sim->Ss,   &sim->contact_nx, &sim->contact_ny, &sim->contact_q,
                         &sim->kick_fx, &sim->kick_fy, &sim->thermal_x, &sim->thermal_y,
                         &sim->tri};
    const size_t na = sizeof arrays / sizeof arrays[0];
    double *block = calloc((na - 1 + TRI_ARRAYS) * n, sizeof(double));
    sim->block = block;
    sim->ab = calloc(FIL_IMEX_LDAB * n, sizeof(double));
    /* the IMEX operator's n pivots, then from n on the tension's M - 1 */
    sim->ipiv = calloc(n + n, sizeof(int));
    sim->contact_ab = calloc(TENSION_LD * n, sizeof(double));
    sim->partner = calloc(n, sizeof(int));
    sim->partner_other = calloc(n, sizeof(int));
    sim->partner_dist = calloc(n, sizeof(double));
    sim->contact_ws = fil_contact_new(n);
    if (!block || !sim->ab || !sim->ipiv || !sim->partner || !sim->partner_other ||
        !sim->partner_dist || !sim->contact_ws || !sim->contact_ab) {
        fil_sim_free(sim); /* frees what was allocated: the rest is NULL */
        return fil_error_set(err, FIL_ENOMEM, "solver: out of memory at M = %zu", M);
    }
    for (size_t i = 0; i < n; i++) sim->partner[i] = sim->partner_other[i] = -1; /* no search yet */
    for (size_t a = 0; a < na; a++) *arrays[a] = block + a * n;
    fil_fd_init(&sim->fd, M);
    int rc = fil_kernel_init(&sim->kernel, M, scene->delta,
                             scene->kernel_domain, err);
    if (rc) {
        fil_sim_free(sim);
        return rc;
    }
    memcpy(sim->x, x0, n * sizeof(double));
    memcpy(sim->y, y0, n * sizeof(double));
    memcpy(sim->xo, x0, n * sizeof(double));
    memcpy(sim->yo, y0, n * sizeof(double));
    double ex = x0[M] - x0[0], ey = y0[M] - y0[0], len = hypot(ex, ey);
    sim->e[0] = e ? e[0] : len > 0 ? ex / len : 1.0;
    sim->e[1] = e ? e[1] : len > 0 ? ey / len : 0.0;
    sim->t = t;
    sim->contact_nearest = INFINITY;
    /* the implicit step's penalty has another target and a beta the
     * explicit tension's cannot take (implicit.c): its first tension has none */
    const int implicit = scene->integrator == FIL_INTEGRATOR_IMPLICIT;
    if (implicit) sim->beta = 0.0;
    fil_sim_forces(sim, sim->x, sim->y, t, sim->Nx, sim->Ny);
    sim->beta = scene->beta;
    memcpy(sim->So, sim->S, n * sizeof(double));
    if (implicit) {
        rc = fil_implicit_new(sim, err);
        if (rc) {
            fil_sim_free(sim);
            return rc;
        }
        fil_implicit_explicit_part(sim);
    }
    return FIL_OK;
}

void fil_sim_free(fil_sim *sim)
{
    fil_implicit_free(sim);
    free(sim->block);
    free(sim->ab);
    free(sim->contact_ab);
    free(sim->ipiv);
    free(sim->partner);
    free(sim->partner_other);
    free(sim->partner_dist);
    fil_contact_free(sim->contact_ws);
    fil_kernel_free(&sim->kernel);
    memset(sim, 0, sizeof *sim);
}

/* Solves S_ss - d S = rhs on the interior nodes with S_0, S_M given
 * (second-order central differences; tridiagonal, O(M)). */
static void solve_tension(fil_sim *sim, double S0, double SM)
{
    const size_t M = sim->M, m = M - 1;
    const double ih2 = 1.0 / (sim->h * sim->h);
    double *sub = sim->tri, *mid = sub + m, *sup = mid + m, *b = sim->S + 1;
    for (size_t k = 0; k < m; k++) {
        size_t i = k + 1;
        mid[k] = -2.0 * ih2 - sim->diag[i];
        sub[k] = sup[k] = ih2;
        b[k] = sim->rhs[i];
    }
    b[0] -= ih2 * S0;
    b[m - 1] -= ih2 * SM;
    /* diagonally dominant (mid <= -2/h^2): no pivoting needed, cannot fail */
    LAPACKE_dgtsv_work(LAPACK_COL_MAJOR, (lapack_int)m, 1, sub, mid, sup, b, (lapack_int)m);
    sim->S[0] = S0;
    sim->S[M] = SM;
}

/* Appendix A: for each station with a partner s* (the nearest station at least
 * 4 epsilon away in arc length), the component of the non-bending force along
 * nu = (x(s*) - x(s))/|x(s*) - x(s)| is regularised (contact_apply). Beyond
 * 4 eps the factor differs from 1 by < 2^-p: no work. */
/* The search costs O(M log M) a step, so it is skipped while the filament is
 * far from itself: it looks CONTACT_REACH epsilon wide, and until a station
 * has moved half the margin between the nearest pair found (or the reach) and
 * the 4 epsilon of the rule, no pair can have come within it. */
#define CONTACT_REACH 8.0
static int contact_possible(const fil_sim *sim, const double *x, const double *y)
{
    if (sim->contact_margin <= 0.0) return 1;
    double moved2 = 0.0;
    for (size_t i = 0; i <= sim->M; i++) {
        double dx = x[i] - sim->x_searched[i], dy = y[i] - sim->y_searched[i];
        double d2 = dx * dx + dy * dy;
        if (!(d2 <= moved2)) moved2 = d2; /* NaN: search, which reports it */
    }
    return !(2.0 * sqrt(moved2) < sim->contact_margin);
}

/* The end forces away from contact: F0 = -F e, F1 = F e (eq. bcs1). */
static void end_forces_apart(fil_sim *sim)
{
    for (int k = 0; k < 2; k++) {
        sim->end_dir[k][0] = (k ? 1.0 : -1.0) * sim->e[0];
        sim->end_dir[k][1] = (k ? 1.0 : -1.0) * sim->e[1];
    }
}

/* The geometry of the near-contact rule at (x, y): for each station 2..M-2
 * with a partner within FIL_CONTACT_RANGE epsilon, nu (contact_nx, ny) and
 * q = (2 eps/d)^p (contact_q; 0 for the others), and the end forces
 * regularised from end_forces_apart's. Returns whether any station has one.
 * Stations 0, 1, M-1, M are placed by the end conditions, not moved by
 * forces: they take no contact force, and a station near one of them is
 * kept off the nearest station that does move (2 or M-2), of which the tip
 * is the straight continuation (x_ss = x_sss = 0 there). Pushing against the
 * tip itself, which does not yield, collapsed the step when a free end met a
 * strand or the other end. */
static int contact_geometry(fil_sim *sim, const double *x, const double *y)
{
    const size_t n = sim->M + 1;
    const double eps = sim->epsilon, reach = FIL_CONTACT_RANGE * eps;
    double min_d = INFINITY;
    memset(sim->contact_q, 0, n * sizeof(double));
    if (!contact_possible(sim, x, y)) return 0;
    if (fil_contact_find(sim->contact_ws, x, y, n, sim->h, reach, CONTACT_REACH * eps,
                         sim->partner, sim->partner_dist, &min_d, NULL) != FIL_OK) {
        sim->contact_margin = 0.0; /* non-finite positions: the run loop declares divergence */
        return 0;
    }
    /* on the tree the search just built, which therefore fits n */
    if (sim->contact_both_sides)
        fil_contact_find_other(sim->contact_ws, x, y, n, sim->h, reach, reach, sim->partner,
                               sim->partner_other);
    sim->contact_margin = (isfinite(min_d) ? min_d : CONTACT_REACH * eps) - reach;
    sim->contact_nearest = min_d;
    memcpy(sim->x_searched, x, n * sizeof(double));
    memcpy(sim->y_searched, y, n * sizeof(double));
    if (!(min_d < reach)) return 0;
    /* The end forces are the ends' non-bending force: the rule applies to
     * them with the end station's partner, so an end pulled into a strand
     * is held off it instead of tearing the station next to it (Fig. 5d's
     * wrapped end under F = 3500). */
    for (int k = 0; k < 2 && !sim->contact_barrier; k++) {
        size_t i = k ? sim->M : 0;
        int j = sim->partner[i];
        if (j < 0 || !(sim->partner_dist[i] < reach) || sim->partner_dist[i] == 0.0) continue;
        double d = sim->partner_dist[i];
        double nx = (x[j] - x[i]) / d, ny = (y[j] - y[i]) / d;
        double *u = sim->end_dir[k], g = u[0] * nx + u[1] * ny;
        if (!(g > 0.0)) continue;
        double q = fil_contact_power(2.0 * eps / d, sim->p);
        u[0] -= q * g * nx;
        u[1] -= q * g * ny;
    }
    const int last = (int)sim->M - 2;
    int any = 0;
    for (size_t i = 2; i + 2 <= sim->M; i++) {
        int j = sim->partner[i];
        if (j < 0 || !(sim->partner_dist[i] < reach)) continue;
        if (j < 2) j = 2;
        if (j > last) j = last;
        double dx = x[j] - x[i], dy = y[j] - y[i];
        double d = j == sim->partner[i] ? sim->partner_dist[i] : sqrt(dx * dx + dy * dy);
        if (!(d < reach) || d == 0.0) continue;
        sim->contact_nx[i] = dx / d;
        sim->contact_ny[i] = dy / d;
        sim->contact_q[i] = fil_contact_power(2.0 * eps / d, sim->p);
        sim->partner_dist[i] = d;
        any = 1;
    }
    return any;
}

/* Appendix A's rule on the force N: at each station with q > 0 the part
 * along nu becomes min(G.nu, G.nu (1 - q)), closing forces fading to zero at
 * d = 2 eps and reversing inside it, separating forces passing. The
 * regularised force is explicit, so it limits the step: its rate of change
 * with the gap, |G.nu| p q / d, is kept in sim->contact_rate. */
static void contact_apply(fil_sim *sim, double *Nx, double *Ny)
{
    for (size_t i = 2; i + 2 <= sim->M; i++) {
        double q = sim->contact_q[i];
        if (q == 0.0) continue;
        double nx = sim->contact_nx[i], ny = sim->contact_ny[i];
        double g = Nx[i] * nx + Ny[i] * ny;
        if (!(g > 0.0)) continue; /* separating: unchanged */
        Nx[i] -= q * g * nx;
        Ny[i] -= q * g * ny;
        double rate = g * sim->p * q / sim->partner_dist[i];
        if (rate > sim->contact_rate) sim->contact_rate = rate;
        sim->contact_active++;
    }
}

/* N = (S x_s)_s - Omega C x_ss + Omega K from S, with T = S - Omega C. */
static void tension_forces(fil_sim *sim, double *Nx, double *Ny)
{
    const size_t n = sim->M + 1;
    const double omega = sim->omega, *C = sim->kernel.C;
    double *Ss = sim->Ss;
    fil_fd_apply(&sim->fd, 1, sim->S, Ss);
    for (size_t i = 0; i < n; i++) {
        double a = sim->S[i] - omega * C[i];
        sim->T[i] = a;
        Nx[i] = Ss[i] * sim->xs[i] + a * sim->xss[i];
        Ny[i] = Ss[i] * sim->ys[i] + a * sim->yss[i];
        if (omega != 0.0) {
            Nx[i] += omega * sim->Kx[i];
            Ny[i] += omega * sim->Ky[i];
        }
    }
}

/* Whether station j's correction enters the tension (tension_with_contact):
 * where the rule closes (g_j > 0), except on bends tighter than the
 * filament's radius (|x_ss| > 1/epsilon). There the partner lies across the
 * bend, not on another strand, and the coupled tension, more compressive
 * than the plain one, folded the tip of a lobe into a kink (Fig. 5d's scene,
 * t = 4.7e-5, at M = 300): those stations keep the plain tension. */
static int tension_couples(const fil_sim *sim, const double *Nx, const double *Ny, size_t j)
{
    return sim->contact_q[j] > 0.0 &&
           Nx[j] * sim->contact_nx[j] + Ny[j] * sim->contact_ny[j] > 0.0 &&
           sim->diag[j] * sim->epsilon * sim->epsilon <= 1.0;
}

/* The tension that keeps the filament inextensible under the regularised
 * force. The rule changes the force by Delta_j = -q_j g_j nu_j at the
 * stations where it closes (g_j = N_j.nu_j > 0 for the N of the plain
 * tension), and Delta enters eq. filten as x_s.Delta_s on the left:
 *   S_ss - |x_ss|^2 S + x_s.Delta_s = rhs.
 * g_j is linear in S (N_j = S_s x_s + (S - Omega C) x_ss + Omega K), so with
 * central differences the system is pentadiagonal in S_1 .. S_{M-1}; it is
 * solved directly (LAPACK dgbsv), because the tension and the correction
 * answer each other with a gain near -1 and an iteration between them (the
 * correction of the last step in this step's tension) did not converge: it
 * made the first contact unstable. Returns whether it changed S. */
static int tension_with_contact(fil_sim *sim, const double *Nx, const double *Ny)
{
    const size_t M = sim->M, m = M - 1;
    const double h = sim->h, ih2 = 1.0 / (h * h), omega = sim->omega, *C = sim->kernel.C;
    /* per closing station j: g_j = A_j (S_{j+1} - S_{j-1}) + B_j S_j + c_j,
     * in arrays that are free while forces are evaluated */
    double *A = sim->bx, *B = sim->by, *c = sim->tri;
    int any = 0;
    for (size_t j = 0; j <= M; j++) {
        A[j] = B[j] = c[j] = 0.0;
        if (!tension_couples(sim, Nx, Ny, j)) continue;
        double nx = sim->contact_nx[j], ny = sim->contact_ny[j];
        A[j] = (nx * sim->xs[j] + ny * sim->ys[j]) / (2.0 * h);
        B[j] = nx * sim->xss[j] + ny * sim->yss[j];
        c[j] = -B[j] * omega * C[j] + omega * (nx * sim->Kx[j] + ny * sim->Ky[j]);
        any = 1;
    }
    if (!any) return 0;
    double *ab = sim->contact_ab, *b = sim->S + 1;
    memset(ab, 0, TENSION_LD * m * sizeof(double));
#define AB(r, col) ab[(TENSION_KL + TENSION_KU + (r) - (col)) + (col) * TENSION_LD]
    for (size_t k = 0; k < m; k++) {
        size_t i = k + 1;
        double coef[5] = {0, ih2, -2.0 * ih2 - sim->diag[i], ih2, 0}; /* S_{i-2} .. S_{i+2} */
        double rhs = sim->rhs[i];
        /* + x_s,i.Delta_s,i = (x_s,i.Delta_{i+1} - x_s,i.Delta_{i-1}) / 2h,
         * x_s,i.Delta_j = -g_j q_j (x_s,i.nu_j) */
        for (int side = -1; side <= 1; side += 2) {
            size_t j = i + side;
            if (!tension_couples(sim, Nx, Ny, j)) continue;
            double w = sim->contact_q[j] *
                       (sim->xs[i] * sim->contact_nx[j] + sim->ys[i] * sim->contact_ny[j]);
            double u = -side * w / (2.0 * h); /* this term is u g_j */
            coef[2 + side - 1] -= u * A[j];   /* S_{j-1} */
            coef[2 + side] += u * B[j];       /* S_j */
            coef[2 + side + 1] += u * A[j];   /* S_{j+1} */
            rhs -= u * c[j];
        }
        for (int d = -2; d <= 2; d++) {
            long col = (long)i + d;
            double v = coef[2 + d];
            if (v == 0.0) continue;
            if (col == 0) rhs -= v * sim->S[0];
            else if (col == (long)M) rhs -= v * sim->S[M];
            else AB(k, (size_t)col - 1) = v;
        }
        b[k] = rhs;
    }
#undef AB
    lapack_int info = LAPACKE_dgbsv_work(LAPACK_COL_MAJOR, (lapack_int)m, TENSION_KL, TENSION_KU,
                                         1, ab, TENSION_LD, sim->ipiv + M + 1, b, (lapack_int)m);
    if (info != 0) {
        solve_tension(sim, sim->S[0], sim->S[M]); /* singular: the plain tension stands */
        return 0;
    }
    return 1;
}

/* The stability probe's kick (rest.c): a smooth normal body force
 * f(s) = force phi(s) n(s), phi = sum_k c_k cos(k pi s), for t < kick.until.
 * Like the capillary force it enters eq. filten, as x_s.f_s, so that the
 * kicked filament stays inextensible; f_s goes in bx, by, which are free
 * until the implicit solve. */
static void kick_force(fil_sim *sim)
{
    const size_t n = sim->M + 1;
    for (size_t i = 0; i < n; i++) {
        double s = (double)i * sim->h, phi = 0.0;
        for (int k = 0; k < FIL_KICK_MODES; k++) phi += sim->kick.c[k] * cos((k + 1) * M_PI * s);
        double g = hypot(sim->xs[i], sim->ys[i]), a = sim->kick.force * phi / g;
        sim->kick_fx[i] = -a * sim->ys[i];
        sim->kick_fy[i] = a * sim->xs[i];
    }
    fil_fd_apply(&sim->fd, 1, sim->kick_fx, sim->bx);
    fil_fd_apply(&sim->fd, 1, sim->kick_fy, sim->by);
}

void fil_sim_derivatives(fil_sim *sim, const double *x, const double *y)
{
    const fil_fd *fd = &sim->fd;
    fil_fd_apply(fd, 1, x, sim->xs);
    fil_fd_apply(fd, 1, y, sim->ys);
    fil_fd_apply(fd, 2, x, sim->xss);
    fil_fd_apply(fd, 2, y, sim->yss);
    fil_fd_apply(fd, 3, x, sim->xsss);
    fil_fd_apply(fd, 3, y, sim->ysss);
    fil_fd_apply(fd, 4, x, sim->xssss);
    fil_fd_apply(fd, 4, y, sim->yssss);
}

void fil_sim_forces(fil_sim *sim, const double *x, const double *y, double t, double *Nx,
                    double *Ny)
{
    const size_t M = sim->M, n = M + 1;
    const double omega = sim->omega, beta = sim->beta;
    const fil_fd *fd = &sim->fd;
    fil_sim_derivatives(sim, x, y);
    const double *C = sim->kernel.C;
    if (omega != 0.0) {
        fil_kernel_apply(&sim->kernel, x, y, sim->xs, sim->ys, sim->xss, sim->yss, sim->Kx,
                         sim->Ky);
        fil_fd_apply(fd, 1, sim->Kx, sim->Kxs);
        fil_fd_apply(fd, 1, sim->Ky, sim->Kys);
    }
    const int kicking = t < sim->kick.until && sim->kick.force != 0.0;
    if (kicking) kick_force(sim);
    /* eq. filten in S: S_ss - |x_ss|^2 S = -Omega C |x_ss|^2
     *   - [4 x_ss.x_ssss + 3 |x_sss|^2] - Omega x_s.K_s + beta (1 - |x_s|^2) */
    for (size_t i = 0; i < n; i++) {
        double k2 = sim->xss[i] * sim->xss[i] + sim->yss[i] * sim->yss[i];
        double bend = 4.0 * (sim->xss[i] * sim->xssss[i] + sim->yss[i] * sim->yssss[i]) +
                      3.0 * (sim->xsss[i] * sim->xsss[i] + sim->ysss[i] * sim->ysss[i]);
        double g2 = sim->xs[i] * sim->xs[i] + sim->ys[i] * sim->ys[i];
        double r = -bend + beta * (1.0 - g2);
        if (omega != 0.0)
            r -= omega * (C[i] * k2 + sim->xs[i] * sim->Kxs[i] + sim->ys[i] * sim->Kys[i]);
        if (kicking) r -= sim->xs[i] * sim->bx[i] + sim->ys[i] * sim->by[i];
        sim->diag[i] = k2;
        sim->rhs[i] = r;
    }
    /* near contact (appendix A), which also regularises the end forces */
    sim->contact_active = 0;
    sim->contact_rate = 0.0;
    end_forces_apart(sim);
    int near = sim->contact && contact_geometry(sim, x, y);
    /* eq. bcs1, T(0) = -F0.x_s(0), T(1) = F1.x_s(1), with F0 = F end_dir[0]
     * (-F e away from contact) and F1 = F end_dir[1] (F e) */
    double F = fil_force_at(&sim->force, t);
    const double *u0 = sim->end_dir[0], *u1 = sim->end_dir[1];
    double T0 = -F * (u0[0] * sim->xs[0] + u0[1] * sim->ys[0]);
    double T1 = F * (u1[0] * sim->xs[M] + u1[1] * sim->ys[M]);
    solve_tension(sim, T0 + omega * C[0], T1 + omega * C[M]);
    tension_forces(sim, Nx, Ny);
    if (kicking)
        for (size_t i = 0; i < n; i++) {
            Nx[i] += sim->kick_fx[i];
            Ny[i] += sim->kick_fy[i];
        }
    /* the contact rule sees the whole non-bending force ... */
    if (near) {
        if (tension_with_contact(sim, Nx, Ny)) tension_forces(sim, Nx, Ny);
        contact_apply(sim, Nx, Ny);
    }
    if (!sim->tension_implicit) return;
    /* ... but an implicit tension force is the time step's, not N's */
    const double *Ss = sim->Ss;
    for (size_t i = 0; i < n; i++) {
        Nx[i] -= Ss[i] * sim->xs[i] + sim->T[i] * sim->xss[i];
        Ny[i] -= Ss[i] * sim->ys[i] + sim->T[i] * sim->yss[i];
    }
}

double fil_sim_stretch(fil_sim *sim)
{
    /* called every step: the extremes of |x_s|^2, two square roots, no hypot */
    fil_fd_apply(&sim->fd, 1, sim->x, sim->xs);
    fil_fd_apply(&sim->fd, 1, sim->y, sim->ys);
    double lo = INFINITY, hi = 0.0;
    for (size_t i = 0; i <= sim->M; i++) {
        double g2 = sim->xs[i] * sim->xs[i] + sim->ys[i] * sim->ys[i];
        if (!(g2 >= lo)) lo = g2; /* NaN propagates */
        if (!(g2 <= hi)) hi = g2;
    }
    double a = fabs(1.0 - sqrt(lo)), b = fabs(1.0 - sqrt(hi));
    return isnan(lo) || isnan(hi) ? NAN : (a > b ? a : b);
}

double fil_sim_max_curvature(fil_sim *sim)
{
    fil_fd_apply(&sim->fd, 2, sim->x, sim->xss);
    fil_fd_apply(&sim->fd, 2, sim->y, sim->yss);
    double k2 = 0.0;
    for (size_t i = 0; i <= sim->M; i++) {
        double a2 = sim->xss[i] * sim->xss[i] + sim->yss[i] * sim->yss[i];
        if (!(a2 <= k2)) k2 = a2; /* NaN propagates */
    }
    return sqrt(k2);
}

void fil_sim_energy(fil_sim *sim, fil_energy *out)
{
    const size_t M = sim->M;
    const double h = sim->h;
    fil_fd_apply(&sim->fd, 1, sim->x, sim->xs);
    fil_fd_apply(&sim->fd, 1, sim->y, sim->ys);
    fil_fd_apply(&sim->fd, 2, sim->x, sim->xss);
    fil_fd_apply(&sim->fd, 2, sim->y, sim->yss);
    double bend = 0.0, ten = 0.0;
    for (size_t i = 0; i <= M; i++) {
        double w = (i == 0 || i == M) ? 0.5 * h : h;
        double k2 = sim->xss[i] * sim->xss[i] + sim->yss[i] * sim->yss[i];
        bend += w * 0.5 * k2;
        /* the multiplier's term, on the constraint the tension holds: the
         * implicit step's is the central difference's |x_s|^2 on an
         * arc-length curve, 1 - (k h)^2/3 (implicit.c, tension_rows), and
         * against 1 the term followed the tension at the bends (+5.2 in
         * Fig. 5a's accordion at standard) and rose by about 0.01 a trace
         * interval as the accordion settled, while bending and capillary
         * energy together fell */
        double target = sim->imp ? 1.0 - k2 * h * h / 3.0 : 1.0;
        ten += w * sim->T[i] * (sim->xs[i] * sim->xs[i] + sim->ys[i] * sim->ys[i] - target);
    }
    out->bending = bend;
    out->tension = ten;
    out->capillary = sim->omega != 0.0
                         ? 0.5 * sim->omega *
                               fil_kernel_log_energy(&sim->kernel, sim->x, sim->y, sim->xs, sim->ys)
                         : 0.0;
    /* E_F = -F0.x(0) - F1.x(1) = -F e.(x(1) - x(0)) */
    double F = fil_force_at(&sim->force, sim->t);
    out->work = -F * (sim->e[0] * (sim->x[M] - sim->x[0]) + sim->e[1] * (sim->y[M] - sim->y[0]));
    out->contact = sim->contact_barrier
                       ? fil_barrier_energy(&sim->barrier, sim->x, sim->y, M, h, sim->partner,
                                            sim->partner_other, NULL, NULL)
                       : 0.0;
    out->total = out->bending + out->tension + out->capillary + out->work + out->contact;
}
