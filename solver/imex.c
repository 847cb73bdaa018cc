/* The IMEX time step of appendix A: bending implicit, everything else
 * explicit and extrapolated. First step backward Euler, then BDF2 with
 * variable-step coefficients (omega = dt_n / dt_{n-1}):
 *   a0 x^{n+1} + a1 x^n + a2 x^{n-1} = -D^4 x^{n+1} + (1+omega) N^n - omega N^{n-1}
 * with a0 = (1+2 omega)/((1+omega) dt), a1 = -(1+omega)/dt, a2 = omega^2/((1+omega) dt).
 * The end nodes are not advanced by the equation of motion: rows 0, 1, M-1, M
 * of the operator are replaced by one-sided stencils of eqs. bcs0, bcs2, bcs3
 * (ghost elimination with the equation kept at the end node is first order
 * there). The band LU is recomputed only when a0 changes.
 *
 * A step is a candidate (fil_sim_solve) and its commit (fil_sim_commit), so
 * that an error-controlled run can measure the candidate's local error
 * (fil_sim_local_error) and reject it without undoing anything. */
#include "fil_internal.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

enum { KL = FIL_IMEX_KL, KU = FIL_IMEX_KU, LDAB = FIL_IMEX_LDAB };

static void put(double *ab, size_t i, size_t j, double v) { ab[(KL + KU + i - j) + j * LDAB] = v; }

/* A boundary row: the stencil of derivative m at node `at`, scaled. */
static void boundary_row(fil_sim *sim, size_t row, int m, size_t at, double a0)
{
    size_t first, npts;
    double w[FIL_FD_MAXPTS], scale = fil_end_row_scale(sim, m, a0);
    fil_fd_stencil(&sim->fd, m, at, &first, &npts, w);
    for (size_t k = 0; k < npts; k++) put(sim->ab, row, first + k, w[k] * scale);
}

/* a0 I + D^4, minus the tension operator x -> (S x_s)_s - Omega C x_ss =
 * S_s x_s + (S - Omega C) x_ss when S (extrapolated) is given */
static int factorise(fil_sim *sim, double a0, const double *S, fil_error *err)
{
    const size_t M = sim->M, n = M + 1;
    const double h = sim->h, ih4 = 1.0 / pow(h, 4);
    memset(sim->ab, 0, LDAB * n * sizeof(double));
    for (size_t i = 2; i + 2 <= M; i++) {
        double lo = 0.0, mid = 0.0, hi = 0.0;
        if (S) {
            double Ss = (S[i + 1] - S[i - 1]) / (2.0 * h);
            double a = (S[i] - sim->omega * sim->kernel.C[i]) / (h * h);
            lo = -Ss / (2.0 * h) + a;
            mid = -2.0 * a;
            hi = Ss / (2.0 * h) + a;
        }
        put(sim->ab, i, i - 2, ih4);
        put(sim->ab, i, i - 1, -4.0 * ih4 - lo);
        put(sim->ab, i, i, a0 + 6.0 * ih4 - mid);
        put(sim->ab, i, i + 1, -4.0 * ih4 - hi);
        put(sim->ab, i, i + 2, ih4);
    }
    boundary_row(sim, 0, 2, 0, a0);
    boundary_row(sim, 1, 3, 0, a0);
    boundary_row(sim, M - 1, 3, M, a0);
    boundary_row(sim, M, 2, M, a0);
    /* LAPACKE's _work interface skips the scan for NaN of every matrix
     * entry (2% of a step); a NaN reaches the positions and ends the run */
    lapack_int info = LAPACKE_dgbtrf_work(LAPACK_COL_MAJOR, (lapack_int)n, (lapack_int)n, KL,
                                          KU, sim->ab, LDAB, sim->ipiv);
    if (info != 0)
        return fil_error_set(err, FIL_ENUMERIC, "implicit operator: dgbtrf failed (info %d)",
                             (int)info);
    sim->a0_factored = a0;
    return FIL_OK;
}

int fil_sim_solve(fil_sim *sim, double dt, fil_error *err)
{
    const size_t M = sim->M, n = M + 1;
    double a0, c1, c2, n1, n2; /* rhs = c1 x^n + c2 x^{n-1} + n1 N^n + n2 N^{n-1} */
    if (sim->history == 0) {
        a0 = 1.0 / dt;
        c1 = 1.0 / dt;
        c2 = 0.0;
        n1 = 1.0;
        n2 = 0.0;
    } else {
        double w = dt / sim->dt_prev;
        a0 = (1.0 + 2.0 * w) / ((1.0 + w) * dt);
        c1 = (1.0 + w) / dt;
        c2 = -w * w / ((1.0 + w) * dt);
        n1 = 1.0 + w;
        n2 = -w;
    }
    if (sim->tension_implicit) {
        /* S* = (1+w) S^n - w S^{n-1}: a new operator every step, O(M) */
        double w = sim->history == 0 ? 0.0 : dt / sim->dt_prev;
        double *Sx = sim->by; /* free until the right-hand side is built */
        for (size_t i = 0; i < n; i++) Sx[i] = (1.0 + w) * sim->S[i] - w * sim->So[i];
        int rc = factorise(sim, a0, Sx, err);
        if (rc) return rc;
        sim->a0_factored = NAN;
    } else if (a0 != sim->a0_factored) {
        int rc = factorise(sim, a0, NULL, err);
        if (rc) return rc;
    }
    double *bx = sim->bx, *by = sim->by;
    for (size_t i = 0; i < n; i++) {
        bx[i] = c1 * sim->x[i] + c2 * sim->xo[i] + n1 * sim->Nx[i] + n2 * sim->Nxo[i];
        by[i] = c1 * sim->y[i] + c2 * sim->yo[i] + n1 * sim->Ny[i] + n2 * sim->Nyo[i];
    }
    /* end rows: x_ss = 0; x_sss(0) = (I - t t^T) F0, x_sss(1) = -(I - t t^T) F1,
     * with F0 = F end_dir[0], F1 = F end_dir[1] (-F e and F e away from
     * contact) and t the extrapolated end tangent */
    double F = fil_force_at(&sim->force, sim->t + dt);
    double e1 = sim->history == 0 ? 0.0 : dt / sim->dt_prev;
    size_t first, npts;
    double w[FIL_FD_MAXPTS], tan0[2] = {0, 0}, tan1[2] = {0, 0};
    fil_fd_stencil(&sim->fd, 1, 0, &first, &npts, w);
    for (size_t k = 0; k < npts; k++) {
        tan0[0] += w[k] * ((1 + e1) * sim->x[k] - e1 * sim->xo[k]);
        tan0[1] += w[k] * ((1 + e1) * sim->y[k] - e1 * sim->yo[k]);
    }
    fil_fd_stencil(&sim->fd, 1, M, &first, &npts, w);
    for (size_t k = 0; k < npts; k++) {
        size_t j = first + k;
        tan1[0] += w[k] * ((1 + e1) * sim->x[j] - e1 * sim->xo[j]);
        tan1[1] += w[k] * ((1 + e1) * sim->y[j] - e1 * sim->yo[j]);
    }
    double b0[2], b1[2], h3 = fil_end_row_scale(sim, 3, a0);
    fil_end_normal(tan0[0], tan0[1], sim->end_dir[0], F, b0);
    fil_end_normal(tan1[0], tan1[1], sim->end_dir[1], F, b1);
    bx[0] = by[0] = 0.0;
    bx[M] = by[M] = 0.0;
    bx[1] = h3 * b0[0];
    by[1] = h3 * b0[1];
    bx[M - 1] = -h3 * b1[0];
    by[M - 1] = -h3 * b1[1];
    lapack_int info = LAPACKE_dgbtrs_work(LAPACK_COL_MAJOR, 'N', (lapack_int)n, KL, KU, 2,
                                          sim->ab, LDAB, sim->ipiv, bx, (lapack_int)n);
    if (info != 0)
        return fil_error_set(err, FIL_ENUMERIC, "implicit solve: dgbtrs failed (info %d)",
                             (int)info);
    return FIL_OK;
}

void fil_sim_commit(fil_sim *sim, double dt)
{
    const size_t n = sim->M + 1;
    /* shift the history: x^{n-1} <- x^n <- x^{n+1}, N^{n-1} <- N^n */
    double *t;
    t = sim->xo; sim->xo = sim->x; sim->x = t;
    t = sim->yo; sim->yo = sim->y; sim->y = t;
    memcpy(sim->x, sim->bx, n * sizeof(double));
    memcpy(sim->y, sim->by, n * sizeof(double));
    t = sim->Nxo; sim->Nxo = sim->Nx; sim->Nx = t;
    t = sim->Nyo; sim->Nyo = sim->Ny; sim->Ny = t;
    t = sim->So; sim->So = sim->S; sim->S = t;
    sim->t += dt;
    sim->dt_prev = dt;
    sim->step++;
    sim->history++;
    fil_sim_forces(sim, sim->x, sim->y, sim->t, sim->Nx, sim->Ny);
    if (sim->imp) fil_implicit_commit(sim);
}

int fil_sim_step(fil_sim *sim, double dt, fil_error *err)
{
    int rc = fil_sim_solve(sim, dt, err);
    if (rc) return rc;
    fil_sim_commit(sim, dt);
    return FIL_OK;
}

/* Milne's device. The quadratic through x^{n-2}, x^{n-1}, x^n, extrapolated
 * to t_{n+1}, misses x(t_{n+1}) by x''' h (h + h1) (h + h1 + h2) / 6 (h the
 * step, h1 and h2 the two before it); variable-step BDF2 misses it by
 * -x''' h (h + h1) / (6 a0). The candidate minus the predictor is therefore
 * x''' h (h + h1) [(h + h1 + h2) + 1/a0] / 6, and BDF2's own error is that
 * times (1/a0) / (h + h1 + h2 + 1/a0), 2/11 at a constant step. The
 * extrapolated explicit force errs by N'' h (h + h1) / 2, which moves the
 * candidate by that over a0: it is in the difference too, so the estimate
 * sees it, weighted by the same factor. */
double fil_sim_local_error(const fil_sim *sim, const double *x2, const double *y2, double dt2,
                           double dt)
{
    const size_t n = sim->M + 1;
    const double h = dt, h1 = sim->dt_prev, h2 = dt2, w = h / h1;
    /* the Lagrange weights of x^n, x^{n-1}, x^{n-2} at t_{n+1} */
    const double l0 = (h + h1) * (h + h1 + h2) / (h1 * (h1 + h2));
    const double l1 = -h * (h + h1 + h2) / (h1 * h2);
    const double l2 = h * (h + h1) / ((h1 + h2) * h2);
    const double inv_a0 = (1.0 + w) * h / (1.0 + 2.0 * w);
    const double milne = inv_a0 / (h + h1 + h2 + inv_a0);
    double acc = 0.0;
    for (size_t i = 0; i < n; i++) {
        double ex = sim->bx[i] - (l0 * sim->x[i] + l1 * sim->xo[i] + l2 * x2[i]);
        double ey = sim->by[i] - (l0 * sim->y[i] + l1 * sim->yo[i] + l2 * y2[i]);
        acc += ex * ex + ey * ey;
    }
    return milne * sqrt(acc / (double)n);
}
