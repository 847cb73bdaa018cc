/* The spectrum of a rest state (docs/spectrum.md; issue 34): the dynamics
 * of the implicit step's equations (implicit.c, fil_implicit_rest_residual:
 * bending, tension, near contact and the capillary kernel, the end
 * conditions and eq. filten as constraints) linearised about the state,
 *
 *     B dz/dt = A z,   A = -dR/dz,   B = 1 on the motion rows, 0 elsewhere,
 *
 * a generalised eigenproblem A v = lambda B v whose constraint rows are
 * algebraic. A is formed densely, column by column, by central differences
 * of the residual (the kernel couples every station to every other). Of
 * the pencil's 3(M+1) eigenvalues the 2(M-3) of the motion rows are
 * finite: the constraints are eliminated (a Schur complement onto the
 * motion rows), and the finite eigenvalues nearest 0 (the rigid modes,
 * every growing one and the slowest decays) are found by shift-invert
 * Arnoldi (arnoldi). The rigid motions (two translations,
 * and at F = 0 the rotation: symmetries of the equations) are exact zeros,
 * found by their eigenvectors and set aside. Their computed values measure
 * the error of the rest, and set the margin within which the sign of an
 * eigenvalue is not decided. The state given is first converged to the
 * rest nearest it by Newton on the residual, the rigid motions pinned
 * (converge_rest): a state that looks at rest in its RMS shape can still
 * move and turn as a whole (Fig. 5c's racquet swims in a circle), and is
 * then linearised in the frame that moves with it. */
#include "fil_internal.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Central differences: the residual is at most quadratic in the positions
 * apart from the kernel's 1/d and the contact terms, so rounding sets the
 * step away from contact: X_STEP h in the positions, S_STEP of the
 * tension's scale. In contact the barrier's pieces switch from a segment's
 * interior to its vertex (barrier.c), where the force has no second
 * derivative, and a long step straddles the switch. Measured by the rigid
 * modes' error (docs/spectrum.md): Fig. 5c's racquet with the barrier
 * (M = 400) left them at 494, 3805 at 1e-3 h, 2.3, 4.4 at 1e-5 h and 1.8,
 * 0.17 at 1e-4 h; the straight filament (Omega = 3500) at 1e-5 h grows
 * them with M^4 (5.9 at M = 400, 55 at 800: rounding), at 1e-4 h 0.96 and
 * 2.2. */
#define X_STEP 1e-4
#define S_STEP 1e-6
/* The rigid modes' error times this is the margin; at least MARGIN_FLOOR
 * (a rate whose e-folding time is beyond any run: t_end is at most 1e-2). */
#define MARGIN_FACTOR 10.0
#define MARGIN_FLOOR 1.0
/* The rest's Newton solve (converge_rest): at most REST_ITERATIONS
 * updates, each halved at most REST_HALVINGS times until the speed falls;
 * it stops once an update falls short of contracting the speed by
 * REST_CONTRACTION (rounding reached) or moves the stations by less than
 * REST_STEP_TOL h (RMS). */
/* Arnoldi (arnoldi): the Krylov space's dimension, the shift (below the
 * rigid modes' 0, so that the operator is regular), and the relative
 * residual below which a Ritz pair counts as converged. */
#define ARNOLDI_STEPS 100
#define SHIFT (-1.0)
#define RITZ_TOL 1e-10
#define REST_ITERATIONS 8
#define REST_HALVINGS 4
#define REST_CONTRACTION 0.5
#define REST_STEP_TOL 1e-12
/* ... and does not start below a station speed of REST_SPEED_FLOOR M^4:
 * the rows' bending terms are |x|/h^4, and rounding leaves 1e-16 of them
 * (the straight filament's speed is 1e-5 at M = 200, 1e-5 M^4 / 1.6e9) */
#define REST_SPEED_FLOOR 1e-13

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

/* The centroid of stations lo..hi-1 of z (interleaved x, y, S). */
static void centroid(const double *z, size_t lo, size_t hi, double *xc, double *yc)
{
    double sx = 0, sy = 0;
    for (size_t i = lo; i < hi; i++) {
        sx += z[3 * i];
        sy += z[3 * i + 1];
    }
    *xc = sx / (double)(hi - lo);
    *yc = sy / (double)(hi - lo);
}

/* The share of a mode's positions (vx, vy; complex modes give two parts)
 * that the rigid motions about the rest z (interleaved x, y, S) hold:
 * translations alone (rotation 0) or with the rotation about the centroid. */
static double rigid_share(const double *z, size_t n, const double *v, const double *w,
                          int rotation)
{
    double xc, yc;
    centroid(z, 0, n, &xc, &yc);
    double r2 = 0;
    for (size_t i = 0; i < n; i++)
        r2 += (z[3 * i] - xc) * (z[3 * i] - xc) + (z[3 * i + 1] - yc) * (z[3 * i + 1] - yc);
    double held = 0, all = 0;
    for (int part = 0; part < (w ? 2 : 1); part++) {
        const double *u = part ? w : v;
        double tx = 0, ty = 0, rot = 0;
        for (size_t i = 0; i < n; i++) {
            double ux = u[3 * i], uy = u[3 * i + 1];
            tx += ux;
            ty += uy;
            rot += -(z[3 * i + 1] - yc) * ux + (z[3 * i] - xc) * uy;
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

/* The arrays of sim that the residual and the rest's Newton iterates
 * overwrite, saved and put back: the spectrum leaves the run's state as it
 * found it. */
static double **overwritten(fil_sim *sim, size_t k)
{
    double **a[] = {&sim->xs,    &sim->ys,    &sim->xss, &sim->yss, &sim->xsss, &sim->ysss,
                    &sim->xssss, &sim->yssss, &sim->Ss,  &sim->bx,  &sim->by,   &sim->x,
                    &sim->y,     &sim->S};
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
    wk->A = malloc((3 * N * N + 7 * N + 14 * n) * sizeof(double));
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

/* The eigenvalues found (beta = 1; the others 0), at most `want`, the
 * smallest in modulus first: their indices into idx. */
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
            double share = rigid_share(wk->z, sim->M + 1, re, im, n_sym == 3);
            if (share > best_share) best_share = share, best = a;
        }
        if (best == m) return;
        rigid[best] = 1;
        /* exact: 0, and for the translations of a rest that turns at the
         * spin Omega, +-i Omega in the frame that turns with it */
        double im_part, re_part = eigenvalue(wk, idx[best], &im_part);
        sp->rigid[sp->n_rigid++] = fmin(hypot(re_part, im_part),
                                        hypot(re_part, fabs(im_part) - fabs(sp->drift[2])));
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
static int select_modes(const fil_sim *sim, const work *wk, int n_sym, fil_spectrum *sp)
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

/* The rigid velocity (V_x, V_y and, with n_sym = 3, the spin Omega about
 * the centroid) that fits the motion rows' velocities x_t = -R best (least
 * squares) into drift, and the largest station speed left beside it. */
static double comoving_speed(const fil_sim *sim, const double *z, const double *R, int n_sym,
                             double drift[3])
{
    const size_t M = sim->M;
    const double m = (double)(M - 3);
    double xc, yc;
    centroid(z, 2, M - 1, &xc, &yc);
    double vx = 0, vy = 0, torque = 0, r2 = 0;
    for (size_t i = 2; i + 2 <= M; i++) {
        double rx = z[3 * i] - xc, ry = z[3 * i + 1] - yc;
        vx -= R[3 * i];
        vy -= R[3 * i + 1];
        torque -= rx * R[3 * i + 1] - ry * R[3 * i];
        r2 += rx * rx + ry * ry;
    }
    /* about the centroid of the moving stations the three are orthogonal */
    drift[0] = vx / m;
    drift[1] = vy / m;
    drift[2] = n_sym == 3 && r2 > 0 ? torque / r2 : 0.0;
    double speed = 0.0;
    for (size_t i = 2; i + 2 <= M; i++) {
        double rx = z[3 * i] - xc, ry = z[3 * i + 1] - yc;
        speed = fmax(speed, hypot(-R[3 * i] - drift[0] + drift[2] * ry,
                                  -R[3 * i + 1] - drift[1] - drift[2] * rx));
    }
    return speed;
}

/* The state z (interleaved x, y, S) made sim's, and what the residual
 * holds fixed set up there; the residual at z into R, and the largest
 * station speed in the frame that moves with it (comoving_speed). */
static double state_at(fil_sim *sim, const double *z, int n_sym, double *R, double drift[3])
{
    const size_t n = sim->M + 1;
    for (size_t i = 0; i < n; i++) {
        sim->x[i] = z[3 * i];
        sim->y[i] = z[3 * i + 1];
        sim->S[i] = z[3 * i + 2];
    }
    fil_implicit_rest_setup(sim);
    fil_implicit_rest_residual(sim, z, R);
    return comoving_speed(sim, z, R, n_sym, drift);
}

/* The rigid motions' generators at the positions of z into the n_sym
 * columns of G (N rows each): the translations in x and y and, with
 * n_sym = 3, the rotation about the centroid, each of length `scale`. */
static void rigid_generators(const double *z, size_t n, int n_sym, double scale, double *G)
{
    const size_t N = 3 * n;
    double xc, yc;
    centroid(z, 0, n, &xc, &yc);
    memset(G, 0, (size_t)n_sym * N * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        G[3 * i] = G[N + 3 * i + 1] = 1.0;
        if (n_sym == 3) {
            G[2 * N + 3 * i] = -(z[3 * i + 1] - yc);
            G[2 * N + 3 * i + 1] = z[3 * i] - xc;
        }
    }
    for (int r = 0; r < n_sym; r++) {
        double norm = 0;
        for (size_t j = 0; j < N; j++) norm += G[r * N + j] * G[r * N + j];
        for (size_t j = 0; j < N; j++) G[r * N + j] *= norm > 0 ? scale / sqrt(norm) : 0.0;
    }
}

/* The Newton update dz of the rest from the matrix A = -dR/dz formed at z
 * and the residual R there: dR/dz is singular along the rigid motions
 * (symmetries, which leave R unchanged), so the update is pinned to be
 * orthogonal to them by bordering,
 *     [-A  G] [dz]   [-R]
 *     [G^T 0] [mu] = [ 0],
 * and mu takes up what of R lies outside the range of dR/dz. K: scratch
 * of (N + n_sym)^2. LAPACK's info. */
static int rest_update(const work *wk, const double *R, int n_sym, double *K, double *G,
                       double *dz)
{
    const size_t N = wk->N, L = N + (size_t)n_sym, n = N / 3;
    double scale = 0.0;
    for (size_t j = 0; j < N * N; j++) scale = fmax(scale, fabs(wk->A[j]));
    rigid_generators(wk->z, n, n_sym, scale, G);
    memset(K, 0, L * L * sizeof(double));
    for (size_t c = 0; c < N; c++)
        for (size_t r = 0; r < N; r++) K[r + c * L] = -wk->A[r + c * N];
    for (int g = 0; g < n_sym; g++)
        for (size_t j = 0; j < N; j++) {
            K[j + (N + (size_t)g) * L] = G[(size_t)g * N + j];
            K[N + (size_t)g + j * L] = G[(size_t)g * N + j];
        }
    for (size_t j = 0; j < N; j++) dz[j] = -R[j];
    for (int g = 0; g < n_sym; g++) dz[N + (size_t)g] = 0.0;
    lapack_int *piv = malloc(L * sizeof *piv);
    if (!piv) return -1;
    int info = LAPACKE_dgesv(LAPACK_COL_MAJOR, (lapack_int)L, 1, K, (lapack_int)L, piv, dz,
                             (lapack_int)L);
    free(piv);
    return info;
}

/* The rest itself: Newton on R(z) = 0 from sim's state, the rigid motions
 * pinned (rest_update), each update halved until the largest station speed
 * falls, until it falls no more or the update is at rounding. A state that
 * merely looks at rest (its RMS shape settled) can still have stations that
 * move fast in contact, and the rotation's eigenvalue is then the speed
 * over the filament's size, not zero (docs/spectrum.md). A state whose
 * speed is below rounding's (REST_SPEED_FLOOR M^4) is taken as it is.
 * Leaves wk->z at the rest, set up, with its matrix in wk->A if *formed
 * (no update after the last one formed); sp->speed_state,
 * sp->speed, sp->rest_distance and sp->rest_iterations. LAPACK's info, -1
 * out of memory. */
static int converge_rest(fil_sim *sim, work *wk, int n_sym, fil_spectrum *sp, int *formed)
{
    const size_t N = wk->N, L = N + (size_t)n_sym, n = N / 3;
    double *K = malloc((L * L + 4 * N + 2 * L) * sizeof(double));
    if (!K) return -1;
    double *G = K + L * L, *dz = G + 3 * N, *z0 = dz + L, *R = z0 + L;
    memcpy(z0, wk->z, N * sizeof(double));
    double drift[3], speed = state_at(sim, wk->z, n_sym, R, drift);
    sp->speed_state = speed;
    int info = 0;
    const double floor = REST_SPEED_FLOOR * pow((double)sim->M, 4);
    *formed = 0;
    for (int it = 0; it < REST_ITERATIONS && speed > floor; it++) {
        form_matrix(sim, wk->z, wk->A, wk->zp, wk->Rp, wk->Rm);
        *formed = 1;
        state_at(sim, wk->z, n_sym, R, drift);
        if ((info = rest_update(wk, R, n_sym, K, G, dz))) break;
        double lam = 1.0, trial = INFINITY, step = 0.0;
        for (int half = 0; half <= REST_HALVINGS; half++, lam *= 0.5) {
            for (size_t j = 0; j < N; j++) wk->zp[j] = wk->z[j] + lam * dz[j];
            if ((trial = state_at(sim, wk->zp, n_sym, R, drift)) < speed) break;
        }
        if (!(trial < speed)) break;
        *formed = 0;
        for (size_t j = 0; j < N; j++) {
            wk->z[j] = wk->zp[j];
            if (j % 3 != 2) step += lam * lam * dz[j] * dz[j];
        }
        sp->rest_iterations++;
        int stalled = trial > REST_CONTRACTION * speed;
        speed = trial;
        if (stalled || sqrt(step / (double)n) < REST_STEP_TOL * sim->h) break;
    }
    sp->speed = state_at(sim, wk->z, n_sym, R, sp->drift);
    double d = 0.0;
    for (size_t i = 0; i < n; i++)
        d += (wk->z[3 * i] - z0[3 * i]) * (wk->z[3 * i] - z0[3 * i]) +
             (wk->z[3 * i + 1] - z0[3 * i + 1]) * (wk->z[3 * i + 1] - z0[3 * i + 1]);
    sp->rest_distance = sqrt(d / (double)n);
    free(K);
    return info;
}

/* Whether unknown r of z (interleaved x, y, S) is a motion row's, where
 * B is 1: the positions of stations 2..M-2. */
static int is_motion(size_t M, size_t r)
{
    const size_t i = r / 3;
    return r % 3 != 2 && i >= 2 && i + 2 <= M;
}

/* The pencil with its algebraic rows eliminated. With the unknowns split
 * into the motion rows' m and the constraints' c (end stations, S),
 * A = [Amm Amc; Acm Acc], the constraints give v_c = -Acc^{-1} Acm v_m, and
 * the finite eigenvalues are those of the Schur complement
 *     C = Amm - Amc Acc^{-1} Acm   (2(M-3) square),
 * a standard eigenproblem without the infinite ones (the tension is an
 * index-2 multiplier: its Jordan blocks at infinity left spurious Ritz
 * values of 1e7 to 1e9 in a shift-invert of the pencil itself). Into wk->B:
 * X = Acc^{-1} Acm (q x p) and C (p x p), p + q = N; midx, cidx the two
 * index sets. LAPACK's info, -1 out of memory. */
static int eliminate_constraints(work *wk, size_t M, size_t *midx, size_t *cidx, size_t *p_out)
{
    const size_t N = wk->N;
    size_t p = 0, q = 0;
    for (size_t r = 0; r < N; r++) {
        if (is_motion(M, r)) midx[p++] = r;
        else cidx[q++] = r;
    }
    *p_out = p;
    double *X = wk->B, *C = X + q * p, *Acc = malloc(q * q * sizeof(double));
    lapack_int *piv = malloc(q * sizeof *piv);
    if (!Acc || !piv) {
        free(Acc), free(piv);
        return -1;
    }
    const double *A = wk->A;
    for (size_t b = 0; b < q; b++)
        for (size_t a = 0; a < q; a++) Acc[a + b * q] = A[cidx[a] + cidx[b] * N];
    for (size_t b = 0; b < p; b++)
        for (size_t a = 0; a < q; a++) X[a + b * q] = A[cidx[a] + midx[b] * N];
    int info = LAPACKE_dgesv(LAPACK_COL_MAJOR, (lapack_int)q, (lapack_int)p, Acc, (lapack_int)q,
                             piv, X, (lapack_int)q);
    /* Amc gathered contiguous, then C = Amm - Amc X */
    double *Amc = info ? NULL : realloc(Acc, p * q * sizeof(double));
    if (!info && !Amc) info = -1;
    if (Amc) Acc = Amc;
    for (size_t k = 0; !info && k < q; k++)
        for (size_t a = 0; a < p; a++) Amc[a + k * p] = A[midx[a] + cidx[k] * N];
    for (size_t b = 0; !info && b < p; b++) {
        double *restrict col = C + b * p;
        for (size_t a = 0; a < p; a++) col[a] = A[midx[a] + midx[b] * N];
        for (size_t k = 0; k < q; k++) {
            const double x = X[k + b * q], *restrict amc = Amc + k * p;
            if (x != 0.0)
                for (size_t a = 0; a < p; a++) col[a] -= amc[a] * x;
        }
    }
    free(Acc);
    free(piv);
    return info;
}

/* w against the first k columns of Q (p rows), twice (classical
 * Gram-Schmidt, reorthogonalised), the coefficients added into h; returns
 * the norm left. */
static double orthogonalise(const double *Q, size_t p, size_t k, double *w, double *h)
{
    for (int pass = 0; pass < 2; pass++)
        for (size_t i = 0; i < k; i++) {
            double c = 0.0;
            for (size_t r = 0; r < p; r++) c += Q[i * p + r] * w[r];
            for (size_t r = 0; r < p; r++) w[r] -= c * Q[i * p + r];
            h[i] += c;
        }
    double norm = 0.0;
    for (size_t r = 0; r < p; r++) norm += w[r] * w[r];
    return sqrt(norm);
}

/* Ritz vector y of the basis Q (p x k) as a whole mode of z into v: the
 * motion unknowns Q y, and the constraints' -X Q y. */
static void whole_mode(const work *wk, const size_t *midx, const size_t *cidx, size_t p,
                       const double *Q, size_t k, const double *y, double sign, double *v)
{
    const size_t q = wk->N - p;
    const double *X = wk->B;
    double *vm = wk->Rm;
    for (size_t r = 0; r < p; r++) {
        double acc = 0.0;
        for (size_t c = 0; c < k; c++) acc += Q[c * p + r] * y[c];
        vm[r] = sign * acc;
        v[midx[r]] = vm[r];
    }
    for (size_t a = 0; a < q; a++) {
        double acc = 0.0;
        for (size_t b = 0; b < p; b++) acc += X[a + b * q] * vm[b];
        v[cidx[a]] = -acc;
    }
}

/* The converged Ritz pairs of the Krylov basis Q (p x k) and its
 * Hessenberg matrix H ((k + 1) x k) into wk as the eigenvalues
 * lambda = SHIFT + 1/theta and their whole modes, in LAPACK's layout of a
 * complex pair (mode_parts); the rest get beta = 0. LAPACK's info. */
static int ritz_pairs(work *wk, const size_t *midx, const size_t *cidx, size_t p,
                      const double *Q, const double *H, size_t k)
{
    const size_t N = wk->N;
    double *T = malloc((k * k * 2 + 2 * k) * sizeof(double));
    if (!T) return -1;
    double *Y = T + k * k, *tr = Y + k * k, *ti = tr + k;
    for (size_t c = 0; c < k; c++)
        for (size_t r = 0; r < k; r++) T[r + c * k] = H[r + c * (k + 1)];
    int info = LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'V', (lapack_int)k, T, (lapack_int)k, tr, ti,
                             NULL, 1, Y, (lapack_int)k);
    memset(wk->be, 0, N * sizeof(double));
    const double beyond = fabs(H[k + (k - 1) * (k + 1)]);
    for (size_t j = 0; !info && j < k; j++) {
        const size_t pair = ti[j] != 0.0 ? 2 : 1;
        double t2 = tr[j] * tr[j] + ti[j] * ti[j], yk = 0.0, ynorm = 0.0;
        /* the Ritz pair's residual |h_{k+1,k}| |y_k| against |theta| |y| */
        for (size_t q = 0; q < pair; q++) {
            yk += Y[k - 1 + (j + q) * k] * Y[k - 1 + (j + q) * k];
            for (size_t r = 0; r < k; r++) ynorm += Y[r + (j + q) * k] * Y[r + (j + q) * k];
        }
        if (t2 > 0.0 && beyond * sqrt(yk) < RITZ_TOL * sqrt(t2 * ynorm))
            /* 1/theta conjugates: theta's vector is lambda's, and the pair
             * is stored with the positive imaginary part first */
            for (size_t q = 0; q < pair; q++) {
                whole_mode(wk, midx, cidx, p, Q, k, Y + (j + q) * k, q ? -1.0 : 1.0,
                           wk->V + (j + q) * N);
                wk->ar[j + q] = SHIFT + tr[j] / t2;
                wk->ai[j + q] = (q ? -1.0 : 1.0) * ti[j] / t2;
                wk->be[j + q] = 1.0;
            }
        j += pair - 1;
    }
    free(T);
    return info;
}

/* The finite eigenvalues of the pencil (A, B) nearest SHIFT and their
 * modes: the constraints eliminated (eliminate_constraints), then Arnoldi's
 * method on the shift-invert operator (C - SHIFT)^{-1}, whose largest
 * eigenvalues 1/(lambda - SHIFT) are the slowest modes: the rigid ones,
 * every mode the kernel makes grow (their rates are far below the
 * bending's) and the slowest decays. Two dense LUs (of the constraints'
 * block and of C) and ARNOLDI_STEPS solves, against dggev's QZ of the
 * whole pencil. LAPACK's info, -1 out of memory. */
static int arnoldi(work *wk, size_t M)
{
    const size_t N = wk->N;
    size_t *idx = malloc(N * sizeof *idx), p;
    if (!idx) return -1;
    int info = eliminate_constraints(wk, M, idx, idx + 2 * (M - 3), &p);
    const size_t k = p - 1 < ARNOLDI_STEPS ? p - 1 : ARNOLDI_STEPS;
    double *Q = malloc(((k + 1) * p + (k + 1) * k) * sizeof(double));
    lapack_int *piv = malloc(p * sizeof *piv);
    if (!Q || !piv || info) {
        free(Q), free(piv), free(idx);
        return info ? info : -1;
    }
    double *H = Q + (k + 1) * p, *C = wk->B + (N - p) * p;
    memset(H, 0, (k + 1) * k * sizeof(double));
    for (size_t a = 0; a < p; a++) C[a * (p + 1)] -= SHIFT;
    info = LAPACKE_dgetrf(LAPACK_COL_MAJOR, (lapack_int)p, (lapack_int)p, C, (lapack_int)p, piv);
    /* a start from a fixed sequence: the spectrum is reproducible */
    for (size_t r = 0; r < p; r++) Q[r] = sin(1.0 + 0.7 * (double)r);
    double norm = orthogonalise(Q, p, 0, Q, NULL);
    for (size_t r = 0; r < p; r++) Q[r] /= norm;
    for (size_t j = 1; !info && j <= k; j++) {
        double *w = Q + j * p;
        memcpy(w, Q + (j - 1) * p, p * sizeof(double));
        info = LAPACKE_dgetrs(LAPACK_COL_MAJOR, 'N', (lapack_int)p, 1, C, (lapack_int)p, piv, w,
                              (lapack_int)p);
        norm = orthogonalise(Q, p, j, w, H + (j - 1) * (k + 1));
        H[j + (j - 1) * (k + 1)] = norm;
        if (!(norm > 0.0)) break;
        for (size_t r = 0; r < p; r++) w[r] /= norm;
    }
    if (!info) info = ritz_pairs(wk, idx, idx + p, p, Q, H, k);
    free(Q);
    free(piv);
    free(idx);
    return info;
}

/* The pencil (A, B) at the rest nearest sim's state into wk, and its
 * eigenvalues nearest 0 and their modes; sim's arrays put back. LAPACK's
 * info, -1 out of memory. */
static int solve_pencil(fil_sim *sim, work *wk, int n_sym, fil_spectrum *sp)
{
    const size_t M = sim->M, n = M + 1, N = wk->N;
    keep_arrays(sim, wk->saved, 0);
    for (size_t i = 0; i < n; i++) {
        wk->z[3 * i] = sim->x[i];
        wk->z[3 * i + 1] = sim->y[i];
        wk->z[3 * i + 2] = sim->S[i];
    }
    int formed, info = converge_rest(sim, wk, n_sym, sp, &formed);
    if (!info && !formed) form_matrix(sim, wk->z, wk->A, wk->zp, wk->Rp, wk->Rm);
    keep_arrays(sim, wk->saved, 1);
    if (info) return info;
    /* a rest that turns as a whole at the spin Omega (a relative
     * equilibrium) is linearised in the frame that turns with it: the
     * perturbation's velocity less Omega z x dx (the frame's translation and
     * the centroid's share are rigid motions, set aside) */
    const double spin = sp->drift[2];
    for (size_t i = 2; i + 2 <= M; i++) {
        wk->A[3 * i + (3 * i + 1) * N] += spin;
        wk->A[3 * i + 1 + 3 * i * N] -= spin;
    }
    return arnoldi(wk, M);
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
    const int n_sym = fil_force_at(&sim->force, sim->t) == 0.0 ? 3 : 2;
    int info = solve_pencil(sim, &wk, n_sym, sp);
    if (own) fil_implicit_free(sim);
    if (info < 0)
        rc = fil_error_set(err, FIL_ENOMEM, "spectrum: out of memory at M = %zu", sim->M);
    else if (info)
        rc = fil_error_set(err, FIL_ENUMERIC, "spectrum: LAPACK failed (info %d) at M = %zu, "
                           "t = %g", info, sim->M, sim->t);
    else if (select_modes(sim, &wk, n_sym, sp))
        rc = fil_error_set(err, FIL_ENOMEM, "spectrum: out of memory at M = %zu", sim->M);
    free(wk.A);
    if (rc) fil_spectrum_free(sp);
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
