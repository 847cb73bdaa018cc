/* The spectrum of a rest state (docs/spectrum.md; issue 34): the dynamics
 * of the implicit step's equations (implicit.c, fil_implicit_rest_residual:
 * bending, tension, near contact and the capillary kernel, the end
 * conditions and eq. filten as constraints) linearised about the state,
 *
 *     B dz/dt = A z,   A = -dR/dz,   B = 1 on the motion rows, 0 elsewhere,
 *
 * a generalised eigenproblem A v = lambda B v whose constraint rows are
 * algebraic. A is formed densely, column by column, by central differences
 * of the residual (the kernel couples every station to every other), and
 * the pencil is solved by LAPACK's QZ (dggev). Of its 3(M+1) eigenvalues the
 * 2(M-3) of the motion rows are finite; the rigid motions (two translations,
 * and at F = 0 the rotation: symmetries of the equations) are exact zeros,
 * found by their eigenvectors and set aside. Their computed values measure
 * the error of the rest, and set the margin within which the sign of an
 * eigenvalue is not decided. */
#include "fil_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Central differences: the residual is at most quadratic in the positions
 * apart from the kernel's 1/d and the contact terms, so the step is limited
 * by rounding, not by curvature: X_STEP h in the positions (the rows' terms
 * are of size |x|/h^4, so a step of h/1e3 leaves 1e-16 M^4/1e-3 M ~ 1e-4 of
 * the largest entries at M = 400), S_STEP of the tension's scale. */
#define X_STEP 1e-3
#define S_STEP 1e-6
/* An eigenvalue beyond this times the largest finite scale of the rows is
 * one of the algebraic rows' infinite ones. */
#define INFINITE_ABOVE 1e6
/* The rigid modes' error times this is the margin; at least MARGIN_FLOOR
 * (a rate whose e-folding time is beyond any run: t_end is at most 1e-2). */
#define MARGIN_FACTOR 10.0
#define MARGIN_FLOOR 1.0

/* The columns of A = -dR/dz at z (3n unknowns, interleaved x, y, S), by
 * central differences of the residual. */
static void form_matrix(fil_sim *sim, const double *z0, double *A, double *zp, double *Rp,
                        double *Rm)
{
    const size_t n = sim->M + 1, N = 3 * n;
    double S_scale = 1.0;
    for (size_t i = 0; i < n; i++) S_scale = fmax(S_scale, fabs(z0[3 * i + 2]));
    memcpy(zp, z0, N * sizeof(double));
    for (size_t c = 0; c < N; c++) {
        double e = c % 3 == 2 ? S_STEP * S_scale : X_STEP * sim->h;
        zp[c] = z0[c] + e;
        double up = zp[c] - z0[c];
        fil_implicit_rest_residual(sim, zp, Rp);
        zp[c] = z0[c] - e;
        double down = z0[c] - zp[c];
        fil_implicit_rest_residual(sim, zp, Rm);
        zp[c] = z0[c];
        for (size_t r = 0; r < N; r++) A[r + c * N] = -(Rp[r] - Rm[r]) / (up + down);
    }
}

/* The share of a mode's positions (vx, vy; complex modes give two parts)
 * that the rigid motions hold: translations alone (rotation 0) or with the
 * rotation about the centroid (xc, yc). */
static double rigid_share(const fil_sim *sim, const double *v, const double *w, int rotation)
{
    const size_t n = sim->M + 1;
    double xc = 0, yc = 0;
    for (size_t i = 0; i < n; i++) {
        xc += sim->x[i];
        yc += sim->y[i];
    }
    xc /= (double)n;
    yc /= (double)n;
    double r2 = 0;
    for (size_t i = 0; i < n; i++)
        r2 += (sim->x[i] - xc) * (sim->x[i] - xc) + (sim->y[i] - yc) * (sim->y[i] - yc);
    double held = 0, all = 0;
    for (int part = 0; part < (w ? 2 : 1); part++) {
        const double *u = part ? w : v;
        double tx = 0, ty = 0, rot = 0;
        for (size_t i = 0; i < n; i++) {
            double ux = u[3 * i], uy = u[3 * i + 1];
            tx += ux;
            ty += uy;
            rot += -(sim->y[i] - yc) * ux + (sim->x[i] - xc) * uy;
            all += ux * ux + uy * uy;
        }
        /* the three are orthogonal about the centroid */
        held += (tx * tx + ty * ty) / (double)n + (rotation && r2 > 0 ? rot * rot / r2 : 0.0);
    }
    return all > 0 ? held / all : 0.0;
}

/* The work of one spectrum: the matrices and the pencil's eigenvalues. */
typedef struct work {
    double *A, *B, *V, *ar, *ai, *be, *z, *zp, *Rp, *Rm, *saved;
    size_t N;
} work;

/* The arrays of sim that the residual overwrites, saved and put back: the
 * spectrum leaves the run's state as it found it. */
static double **overwritten(fil_sim *sim, size_t k)
{
    double **a[] = {&sim->xs,    &sim->ys,    &sim->xss, &sim->yss, &sim->xsss, &sim->ysss,
                    &sim->xssss, &sim->yssss, &sim->Ss,  &sim->bx,  &sim->by};
    return k < sizeof a / sizeof a[0] ? a[k] : NULL;
}

static void keep_arrays(fil_sim *sim, double *saved, int back)
{
    const size_t n = sim->M + 1;
    for (size_t k = 0; overwritten(sim, k); k++) {
        double *u = *overwritten(sim, k);
        if (back) memcpy(u, saved + k * n, n * sizeof(double));
        else memcpy(saved + k * n, u, n * sizeof(double));
    }
}

static int work_new(work *wk, size_t n)
{
    const size_t N = 3 * n;
    wk->N = N;
    wk->A = malloc((3 * N * N + 7 * N + 11 * n) * sizeof(double));
    if (!wk->A) return FIL_ENOMEM;
    wk->B = wk->A + N * N;
    wk->V = wk->B + N * N;
    wk->ar = wk->V + N * N;
    wk->ai = wk->ar + N;
    wk->be = wk->ai + N;
    wk->z = wk->be + N;
    wk->zp = wk->z + N;
    wk->Rp = wk->zp + N;
    wk->Rm = wk->Rp + N;
    wk->saved = wk->Rm + N;
    return FIL_OK;
}

/* The pencil's finite eigenvalues: the 2(M-3) of the motion rows, the
 * smallest in modulus (the constraint rows' are infinite: beta = 0 or
 * rounding's alpha/beta beyond INFINITE_ABOVE of them). Their indices into
 * idx, by modulus. */
static size_t finite_modes(const work *wk, size_t want, size_t *idx)
{
    size_t m = 0;
    for (size_t j = 0; j < wk->N; j++)
        if (wk->be[j] != 0.0) idx[m++] = j;
    /* insertion by modulus: a few hundred */
    for (size_t a = 1; a < m; a++) {
        size_t j = idx[a], b = a;
        double mj = hypot(wk->ar[j], wk->ai[j]) / fabs(wk->be[j]);
        while (b > 0 && hypot(wk->ar[idx[b - 1]], wk->ai[idx[b - 1]]) / fabs(wk->be[idx[b - 1]]) > mj) {
            idx[b] = idx[b - 1];
            b--;
        }
        idx[b] = j;
    }
    return m < want ? m : want;
}

/* Mode j's real and imaginary parts in V (NULL for a real mode): LAPACK
 * stores a complex pair j, j+1 as the real part and the imaginary part. */
static void mode_parts(const work *wk, size_t j, const double **re, const double **im)
{
    const size_t N = wk->N;
    if (wk->ai[j] == 0.0) {
        *re = wk->V + j * N;
        *im = NULL;
    } else if (wk->ai[j] > 0.0) {
        *re = wk->V + j * N;
        *im = wk->V + (j + 1) * N;
    } else {
        *re = wk->V + (j - 1) * N;
        *im = wk->V + j * N;
    }
}

static double eigenvalue(const work *wk, size_t j, double *im)
{
    *im = wk->ai[j] / wk->be[j];
    return wk->ar[j] / wk->be[j];
}

/* The rigid modes: of the finite modes idx[0..m), the n_sym whose
 * positions the rigid motions hold most of, marked in `rigid`. */
static void set_rigid_aside(const fil_sim *sim, const work *wk, const size_t *idx, size_t m,
                            int n_sym, char *rigid, fil_spectrum *sp)
{
    memset(rigid, 0, m);
    for (int r = 0; r < n_sym; r++) {
        size_t best = m;
        double best_share = -1.0;
        for (size_t a = 0; a < m; a++) {
            if (rigid[a]) continue;
            const double *re, *im;
            mode_parts(wk, idx[a], &re, &im);
            double share = rigid_share(sim, re, im, n_sym == 3);
            if (share > best_share) best_share = share, best = a;
        }
        if (best == m) return;
        rigid[best] = 1;
        double im_part, re_part = eigenvalue(wk, idx[best], &im_part);
        sp->rigid[sp->n_rigid++] = hypot(re_part, im_part);
    }
}

/* A mode's positions, unit RMS displacement, into (vx, vy). */
static void mode_positions(const work *wk, size_t j, size_t n, double *vx, double *vy)
{
    const double *re, *im;
    mode_parts(wk, j, &re, &im);
    double acc = 0.0;
    for (size_t i = 0; i < n; i++) acc += re[3 * i] * re[3 * i] + re[3 * i + 1] * re[3 * i + 1];
    double scale = acc > 0.0 ? 1.0 / sqrt(acc / (double)n) : 0.0;
    for (size_t i = 0; i < n; i++) {
        vx[i] = scale * re[3 * i];
        vy[i] = scale * re[3 * i + 1];
    }
}

/* The finite eigenvalues less the rigid modes into sp, by decreasing real
 * part, with the leading modes' positions, the margin and the count above
 * it. FIL_ENOMEM. */
static int select_modes(const fil_sim *sim, const work *wk, fil_spectrum *sp)
{
    const size_t n = sim->M + 1, want = 2 * (sim->M - 3);
    size_t *idx = malloc(wk->N * sizeof *idx);
    char *rigid = malloc(wk->N);
    sp->re = malloc(2 * want * sizeof(double));
    sp->vx = malloc(2 * FIL_SPECTRUM_VECTORS * n * sizeof(double));
    if (!idx || !rigid || !sp->re || !sp->vx) {
        free(idx);
        free(rigid);
        return FIL_ENOMEM;
    }
    sp->im = sp->re + want;
    sp->vy = sp->vx + FIL_SPECTRUM_VECTORS * n;
    size_t m = finite_modes(wk, want, idx);
    int n_sym = fil_force_at(&sim->force, sim->t) == 0.0 ? 3 : 2;
    set_rigid_aside(sim, wk, idx, m, n_sym, rigid, sp);
    size_t k = 0;
    for (size_t a = 0; a < m; a++) {
        if (rigid[a]) continue;
        idx[k++] = idx[a];
    }
    for (size_t a = 1; a < k; a++) { /* by decreasing real part */
        size_t j = idx[a], b = a;
        double rj = wk->ar[j] / wk->be[j];
        while (b > 0 && wk->ar[idx[b - 1]] / wk->be[idx[b - 1]] < rj) {
            idx[b] = idx[b - 1];
            b--;
        }
        idx[b] = j;
    }
    sp->M = sim->M;
    sp->n = k;
    double err_rigid = 0.0;
    for (int r = 0; r < sp->n_rigid; r++) err_rigid = fmax(err_rigid, sp->rigid[r]);
    sp->margin = fmax(MARGIN_FACTOR * err_rigid, MARGIN_FLOOR);
    for (size_t a = 0; a < k; a++) {
        sp->re[a] = eigenvalue(wk, idx[a], &sp->im[a]);
        if (sp->re[a] > sp->margin) sp->unstable++;
    }
    sp->growth = k ? sp->re[0] : NAN;
    sp->n_vectors = k < FIL_SPECTRUM_VECTORS ? k : FIL_SPECTRUM_VECTORS;
    for (size_t a = 0; a < sp->n_vectors; a++)
        mode_positions(wk, idx[a], n, sp->vx + a * n, sp->vy + a * n);
    free(idx);
    free(rigid);
    return FIL_OK;
}

/* The pencil (A, B) at sim's state into wk, and its eigenvalues and right
 * eigenvectors, with the state's largest station speed |x_t|; sim's arrays
 * put back. LAPACK's info. */
static int solve_pencil(fil_sim *sim, work *wk, double *speed)
{
    const size_t M = sim->M, n = M + 1, N = wk->N;
    keep_arrays(sim, wk->saved, 0);
    fil_implicit_rest_setup(sim);
    for (size_t i = 0; i < n; i++) {
        wk->z[3 * i] = sim->x[i];
        wk->z[3 * i + 1] = sim->y[i];
        wk->z[3 * i + 2] = sim->S[i];
    }
    fil_implicit_rest_residual(sim, wk->z, wk->Rp);
    *speed = 0.0;
    for (size_t i = 2; i + 2 <= M; i++)
        *speed = fmax(*speed, hypot(wk->Rp[3 * i], wk->Rp[3 * i + 1]));
    form_matrix(sim, wk->z, wk->A, wk->zp, wk->Rp, wk->Rm);
    keep_arrays(sim, wk->saved, 1);
    memset(wk->B, 0, N * N * sizeof(double));
    for (size_t i = 2; i + 2 <= M; i++)
        for (size_t c = 0; c < 2; c++) wk->B[(3 * i + c) * (N + 1)] = 1.0;
    return LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'V', (lapack_int)N, wk->A, (lapack_int)N, wk->B,
                         (lapack_int)N, wk->ar, wk->ai, wk->be, NULL, 1, wk->V, (lapack_int)N);
}

int fil_spectrum_compute(fil_sim *sim, fil_spectrum *sp, fil_error *err)
{
    memset(sp, 0, sizeof *sp);
    const double t0 = base_now_s();
    const size_t n = sim->M + 1;
    const int own = sim->imp == NULL; /* an IMEX run's state: a workspace for the residual */
    int rc = own ? fil_implicit_new(sim, err) : FIL_OK;
    if (rc) return rc;
    work wk;
    if (work_new(&wk, n)) {
        if (own) fil_implicit_free(sim);
        return fil_error_set(err, FIL_ENOMEM, "spectrum: out of memory at M = %zu", sim->M);
    }
    double speed;
    int info = solve_pencil(sim, &wk, &speed);
    if (own) fil_implicit_free(sim);
    if (info)
        rc = fil_error_set(err, FIL_ENUMERIC, "spectrum: LAPACK's dggev failed (info %d) at "
                           "M = %zu, t = %g", info, sim->M, sim->t);
    else if (select_modes(sim, &wk, sp))
        rc = fil_error_set(err, FIL_ENOMEM, "spectrum: out of memory at M = %zu", sim->M);
    free(wk.A);
    if (rc) fil_spectrum_free(sp);
    sp->speed = speed;
    sp->seconds = base_now_s() - t0;
    return rc;
}

void fil_spectrum_free(fil_spectrum *sp)
{
    free(sp->re);
    free(sp->vx);
    sp->re = sp->im = sp->vx = sp->vy = NULL;
    sp->n = sp->n_vectors = 0;
}
