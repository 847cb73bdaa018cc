/* Finite differences on the uniform arc-length grid. One module serves the
 * tension, the explicit forces, the implicit operator and the diagnostics. */
#include "fil_internal.h"

#include <string.h>

/* Fornberg's weights w[0..n-1] for derivative m at z on nodes t[0..n-1]. */
static void fornberg_weights(double z, const double *t, size_t n, int m, double *w)
{
    /* Fornberg (1988): c[j][k] is the weight of t[j] for the k-th derivative. */
    double c[FIL_FD_MAXPTS][FIL_FD_MAXORDER + 1];
    memset(c, 0, sizeof c);
    double c1 = 1.0, c4 = t[0] - z;
    c[0][0] = 1.0;
    for (size_t i = 1; i < n; i++) {
        int mn = (int)i < m ? (int)i : m;
        double c2 = 1.0, c5 = c4;
        c4 = t[i] - z;
        for (size_t j = 0; j < i; j++) {
            double c3 = t[i] - t[j];
            c2 *= c3;
            if (j == i - 1) {
                for (int k = mn; k >= 1; k--)
                    c[i][k] = c1 * (k * c[i - 1][k - 1] - c5 * c[i - 1][k]) / c2;
                c[i][0] = -c1 * c5 * c[i - 1][0] / c2;
            }
            for (int k = mn; k >= 1; k--) c[j][k] = (c4 * c[j][k] - k * c[j][k - 1]) / c3;
            c[j][0] = c4 * c[j][0] / c3;
        }
        c1 = c2;
    }
    for (size_t j = 0; j < n; j++) w[j] = c[j][m];
}

static size_t radius_of(int m) { return m <= 2 ? 1 : 2; }

void fil_fd_init(fil_fd *fd, size_t M)
{
    memset(fd, 0, sizeof *fd);
    fd->M = M;
    fd->h = 1.0 / (double)M;
    const double t[FIL_FD_MAXPTS] = {0, 1, 2, 3, 4, 5};
    for (int m = 1; m <= FIL_FD_MAXORDER; m++) {
        double scale = 1.0;
        for (int k = 0; k < m; k++) scale /= fd->h;
        for (size_t i = 0; i < radius_of(m); i++) {
            fornberg_weights((double)i, t, (size_t)m + 2, m, fd->edge[m][i]);
            for (int k = 0; k < m + 2; k++) fd->edge[m][i][k] *= scale;
        }
    }
}

static double edge_value(const fil_fd *fd, int m, size_t i, const double *u)
{
    size_t first, npts;
    double w[FIL_FD_MAXPTS], acc = 0.0;
    fil_fd_stencil(fd, m, i, &first, &npts, w);
    for (size_t k = 0; k < npts; k++) acc += w[k] * u[first + k];
    return acc;
}

void fil_fd_stencil(const fil_fd *fd, int m, size_t i, size_t *first, size_t *npts,
                    double w[FIL_FD_MAXPTS])
{
    static const double central[FIL_FD_MAXORDER + 1][5] = {
        {0}, {-0.5, 0, 0.5}, {1, -2, 1}, {-0.5, 1, 0, -1, 0.5}, {1, -4, 6, -4, 1}};
    const size_t r = radius_of(m), M = fd->M;
    if (i >= r && i + r <= M) {
        double scale = 1.0;
        for (int k = 0; k < m; k++) scale /= fd->h;
        *first = i - r;
        *npts = 2 * r + 1;
        for (size_t k = 0; k < *npts; k++) w[k] = central[m][k] * scale;
        return;
    }
    *npts = (size_t)m + 2;
    if (i < r) {
        *first = 0;
        for (size_t k = 0; k < *npts; k++) w[k] = fd->edge[m][i][k];
        return;
    }
    /* Node M-j mirrors node j: weights reversed, times (-1)^m. */
    const double sign = (m % 2) ? -1.0 : 1.0;
    *first = M + 1 - *npts;
    for (size_t k = 0; k < *npts; k++) w[k] = sign * fd->edge[m][M - i][*npts - 1 - k];
}

void fil_fd_apply(const fil_fd *fd, int m, const double *u, double *du)
{
    const size_t M = fd->M, r = radius_of(m);
    const double h = fd->h, ih = 1.0 / h, ih2 = ih * ih, ih3 = ih2 * ih, ih4 = ih2 * ih2;
    for (size_t i = r; i + r <= M; i++) {
        switch (m) {
        case 1: du[i] = 0.5 * ih * (u[i + 1] - u[i - 1]); break;
        case 2: du[i] = ih2 * (u[i + 1] - 2.0 * u[i] + u[i - 1]); break;
        case 3: du[i] = 0.5 * ih3 * (u[i + 2] - 2.0 * u[i + 1] + 2.0 * u[i - 1] - u[i - 2]); break;
        default:
            du[i] = ih4 * (u[i + 2] - 4.0 * u[i + 1] + 6.0 * u[i] - 4.0 * u[i - 1] + u[i - 2]);
        }
    }
    for (size_t i = 0; i < r; i++) {
        du[i] = edge_value(fd, m, i, u);
        du[M - i] = edge_value(fd, m, M - i, u);
    }
}
