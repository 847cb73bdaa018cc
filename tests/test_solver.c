/* The solver against independent truth: exact finite differences on
 * polynomials, the vector kernel and energy against plain loops, the
 * straight filament's energy against its closed form, the free-free beam
 * rates, eq. T0 against the tension equation solved by quadrature, the exact
 * linear growth rates, energy decay, convergence orders, symmetry and
 * invariance. */
#include "fil_internal.h"
#include "testutil.h"

#include <check.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

/* ---- finite differences ---- */

START_TEST(fd_exact_on_polynomials)
{
    /* second-order stencils of derivative m are exact on polynomials of
     * degree m+1, at every node including the one-sided ends */
    const size_t M = 20;
    fil_fd fd;
    fil_fd_init(&fd, M);
    double u[21], du[21];
    for (int m = 1; m <= 4; m++) {
        for (size_t i = 0; i <= M; i++) {
            double s = (double)i / M;
            u[i] = pow(s, m + 1) - 0.3 * pow(s, m);
        }
        fil_fd_apply(&fd, m, u, du);
        for (size_t i = 0; i <= M; i++) {
            double s = (double)i / M, exact;
            /* d^m/ds^m of s^{m+1} - 0.3 s^m = (m+1)! s - 0.3 m! */
            double fm = tgamma(m + 1.0), fm1 = tgamma(m + 2.0);
            exact = fm1 * s - 0.3 * fm;
            ck_assert_msg(fabs(du[i] - exact) < 1e-6 * (1 + fabs(exact)),
                          "D%d at node %zu: %g vs %g", m, i, du[i], exact);
        }
    }
}
END_TEST

START_TEST(fd_second_order_on_sine)
{
    for (int m = 1; m <= 4; m++) {
        double err[2];
        for (int r = 0; r < 2; r++) {
            size_t M = 80u << r;
            fil_fd fd;
            fil_fd_init(&fd, M);
            double *u = malloc((M + 1) * sizeof(double)), *du = malloc((M + 1) * sizeof(double));
            for (size_t i = 0; i <= M; i++) u[i] = sin(3.0 * i / (double)M + 0.2);
            fil_fd_apply(&fd, m, u, du);
            err[r] = 0;
            for (size_t i = 0; i <= M; i++) {
                double s = (double)i / M, a = 3.0 * s + 0.2;
                double ex = pow(3.0, m) * (m % 4 == 1 ? cos(a) : m % 4 == 2 ? -sin(a)
                                                     : m % 4 == 3 ? -cos(a) : sin(a));
                err[r] = fmax(err[r], fabs(du[i] - ex));
            }
            free(u);
            free(du);
        }
        double order = log2(err[0] / err[1]);
        ck_assert_msg(order > 1.8 && order < 2.4, "D%d: order %g", m, order);
    }
}
END_TEST

/* ---- the capillary kernel and energy: the vector code against plain loops ---- */

/* A shape on M intervals and its first two derivatives, in one allocation
 * with room for `extra` more arrays of M + 1 (a[6], a[7], ...). */
typedef struct grid_shape {
    size_t M;
    double *a, *x, *y, *xs, *ys, *xss, *yss;
} grid_shape;

static void grid_shape_make(grid_shape *g, const fil_initial *init, size_t M, size_t extra)
{
    const size_t n = M + 1;
    g->M = M;
    g->a = malloc((6 + extra) * n * sizeof *g->a);
    ck_assert_ptr_nonnull(g->a);
    g->x = g->a, g->y = g->a + n, g->xs = g->a + 2 * n, g->ys = g->a + 3 * n;
    g->xss = g->a + 4 * n, g->yss = g->a + 5 * n;
    fil_error err;
    ck_assert_int_eq(fil_initial_shape(init, 1, M, g->x, g->y, &err), FIL_OK);
    fil_fd fd;
    fil_fd_init(&fd, M);
    fil_fd_apply(&fd, 1, g->x, g->xs);
    fil_fd_apply(&fd, 1, g->y, g->ys);
    fil_fd_apply(&fd, 2, g->x, g->xss);
    fil_fd_apply(&fd, 2, g->y, g->yss);
}

/* The shapes both are checked on: the straight filament, whose energy is
 * known (straight_filament_energy_is_analytic) and whose K vanishes, sines,
 * folds down to a gap of half a diameter, random modes. */
static const struct {
    const char *name;
    fil_initial init;
} test_shapes[] = {
    {"straight", {.shape = FIL_SHAPE_STRAIGHT}},
    {"sine 0.05 sin(pi s)", {.shape = FIL_SHAPE_SINE, .mode = 1, .amplitude = 0.05}},
    {"sine 7 pi, skewed", {.shape = FIL_SHAPE_SINE, .mode = 7, .amplitude = 0.03, .skew = 0.3}},
    {"hairpin gap 0.02", {.shape = FIL_SHAPE_HAIRPIN, .gap = 0.02, .fold = 0.5}},
    {"hairpin gap 0.005, off-centre", {.shape = FIL_SHAPE_HAIRPIN, .gap = 0.005, .fold = 0.3}},
    {"noise, 8 modes of 0.05", {.shape = FIL_SHAPE_STRAIGHT, .noise = 0.05, .noise_modes = 8}},
};
enum { N_TEST_SHAPES = sizeof test_shapes / sizeof test_shapes[0] };

/* max |K - K_direct| / max |K_direct| over both components, for the shape
 * `init` on M intervals in the domain `domain`. */
static double kernel_disagreement(const fil_initial *init, size_t M,
                                  enum fil_kernel_domain domain)
{
    const size_t n = M + 1;
    grid_shape g;
    grid_shape_make(&g, init, M, 4);
    double *Kx = g.a + 6 * n, *Ky = g.a + 7 * n, *Rx = g.a + 8 * n, *Ry = g.a + 9 * n;
    fil_error err;
    fil_kernel k;
    ck_assert_int_eq(fil_kernel_init(&k, M, 0.01, domain, &err), FIL_OK);
    fil_kernel_apply(&k, g.x, g.y, g.xs, g.ys, g.xss, g.yss, Kx, Ky);
    fil_kernel_apply_direct(&k, g.x, g.y, g.xs, g.ys, g.xss, g.yss, Rx, Ry);
    double diff = 0, size = 0;
    for (size_t i = 0; i < n; i++) {
        double d = fmax(fabs(Kx[i] - Rx[i]), fabs(Ky[i] - Ry[i]));
        diff = isnan(d) ? INFINITY : fmax(diff, d);
        size = fmax(size, fmax(fabs(Rx[i]), fabs(Ry[i])));
    }
    fil_kernel_free(&k);
    free(g.a);
    ck_assert(size > 0);
    return diff / size;
}

START_TEST(vector_kernel_matches_plain_loop)
{
    /* both builds of the kernel (solver/kernel_build.h): the one this CPU
     * picks (the AVX-512 build where it has x86-64-v4), then the base build
     * FIL_KERNEL=portable asks for; grids whose M + 1 is odd and not a
     * multiple of any vector width exercise the tails */
    static const size_t Ms[] = {200, 257, 1000};
    static const enum fil_kernel_domain domains[] = {FIL_KERNEL_TANGENT, FIL_KERNEL_UNIT};
    for (int portable = 0; portable < 2; portable++) {
        if (portable) setenv("FIL_KERNEL", "portable", 1);
        ck_assert(!portable || !fil_kernel_wide());
        /* from 1: K of the straight filament is rounding alone */
        for (size_t sh = 1; sh < N_TEST_SHAPES; sh++)
            for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++)
                for (size_t d = 0; d < 2; d++) {
                    double e = kernel_disagreement(&test_shapes[sh].init, Ms[m], domains[d]);
                    ck_assert_msg(e <= 1e-12, "%s, M = %zu, %s domain, %s build: %.2e of max |K|",
                                  test_shapes[sh].name, Ms[m], d ? "unit" : "tangent",
                                  portable ? "base" : "chosen", e);
                }
    }
    unsetenv("FIL_KERNEL");
}
END_TEST

/* u log u - u and its antiderivative u^2/2 log u - 3u^2/4 */
static long double log_phi(long double u) { return u * logl(u) - u; }
static long double log_psi(long double u) { return u * u / 2 * logl(u) - 0.75L * u * u; }

/* eq. Energy's int_0^1 int' log R(s, s') ds' ds as docs/model.md writes it,
 * by a plain double loop in long double, from nothing of the library's but
 * the shape: log|s' - s| integrated exactly over the primed domain
 * [-delta, s - delta] U [s + delta, 1 + delta]; log(R/|s' - s|) by the
 * trapezoid rule on the grid, log|x_s| on the diagonal, and on the tangent
 * extensions (the tangent domain) by Gauss-Legendre. */
static double plain_log_energy(const grid_shape *g, double delta,
                               enum fil_kernel_domain domain)
{
    const size_t M = g->M;
    const long double h = 1.0L / M;
    gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc(FIL_KERNEL_NQ);
    ck_assert_ptr_nonnull(t);
    long double total = 0;
    for (size_t i = 0; i <= M; i++) {
        const long double si = i * h, xi = g->x[i], yi = g->y[i];
        long double acc = 0;
        for (size_t j = 0; j <= M; j++) {
            long double wj = (j == 0 || j == M) ? h / 2 : h, r2;
            if (j == i)
                r2 = (long double)g->xs[i] * g->xs[i] + (long double)g->ys[i] * g->ys[i];
            else
                r2 = ((g->x[j] - xi) * (g->x[j] - xi) + (g->y[j] - yi) * (g->y[j] - yi)) /
                     ((j * h - si) * (j * h - si));
            acc += wj * logl(r2) / 2;
        }
        for (size_t q = 0; domain == FIL_KERNEL_TANGENT && q < FIL_KERNEL_NQ; q++) {
            double u, w;
            gsl_integration_glfixed_point(-delta, 0.0, q, &u, &w, t);
            /* s' = u before the start, 1 - u past the end */
            long double lx = g->x[0] + u * g->xs[0] - xi, ly = g->y[0] + u * g->ys[0] - yi;
            long double rx = g->x[M] - u * g->xs[M] - xi, ry = g->y[M] - u * g->ys[M] - yi;
            acc += w * logl((lx * lx + ly * ly) / ((u - si) * (u - si))) / 2;
            acc += w * logl((rx * rx + ry * ry) / ((1 - u - si) * (1 - u - si))) / 2;
        }
        long double primed = log_phi(si + delta) + log_phi(1 + delta - si) - 2 * log_phi(delta);
        total += ((i == 0 || i == M) ? h / 2 : h) * (acc + primed);
    }
    gsl_integration_glfixed_table_free(t);
    return (double)total;
}

static double fast_log_energy(const grid_shape *g, double delta, enum fil_kernel_domain domain)
{
    fil_kernel k;
    fil_error err;
    ck_assert_int_eq(fil_kernel_init(&k, g->M, delta, domain, &err), FIL_OK);
    double e = fil_kernel_log_energy(&k, g->x, g->y, g->xs, g->ys);
    fil_kernel_free(&k);
    return e;
}

START_TEST(fast_energy_matches_plain_double_loop)
{
    /* test_shapes on grids whose M + 1 takes every residue of the vector
     * widths (the masked tiles) from the scenes' smallest M, 16, and on the
     * kernel test's grids; a log per pair against one per tile's product,
     * so within rounding */
    static const size_t Ms[] = {16, 17, 18, 19, 20, 21, 22, 23, 200, 257, 1000};
    for (size_t sh = 0; sh < N_TEST_SHAPES; sh++)
        for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++) {
            grid_shape g;
            grid_shape_make(&g, &test_shapes[sh].init, Ms[m], 0);
            for (int d = 0; d < 2; d++) {
                enum fil_kernel_domain domain = d ? FIL_KERNEL_UNIT : FIL_KERNEL_TANGENT;
                double fast = fast_log_energy(&g, 0.01, domain);
                double plain = plain_log_energy(&g, 0.01, domain);
                double e = fabs(fast - plain) / fabs(plain);
                ck_assert_msg(e <= 1e-12, "%s, M = %zu, %s domain: %.17g against %.17g (%.2e)",
                              test_shapes[sh].name, Ms[m], d ? "unit" : "tangent", fast, plain,
                              e);
            }
            free(g.a);
        }
}
END_TEST

START_TEST(straight_filament_energy_is_analytic)
{
    /* R = |s' - s| on a straight filament, so the energy is int_0^1 L(s) ds,
     * L(s) = phi(s + delta) + phi(1 + delta - s) - 2 phi(delta), phi = u log u - u:
     * I = 2 (psi(1 + delta) - psi(delta)) - 2 phi(delta), -3/2 as delta -> 0.
     * The trapezoid rule on the smooth L differs from it by
     * h^2/12 (L'(1) - L'(0)) + O(h^4), L'(1) - L'(0) = 2 log((1 + delta)/delta);
     * what is left was 1.1e-9 at M = 400, 6.8e-11 at 800, 4.2e-12 at 1600. */
    const size_t M = 1600;
    const double delta = 0.01, h = 1.0 / M;
    fil_initial straight = {.shape = FIL_SHAPE_STRAIGHT};
    grid_shape g;
    grid_shape_make(&g, &straight, M, 0);
    double I = (double)(2 * (log_psi(1 + delta) - log_psi(delta)) - 2 * log_phi(delta));
    double euler_maclaurin = h * h / 12 * 2 * log((1 + delta) / delta);
    for (int d = 0; d < 2; d++) {
        double E = fast_log_energy(&g, delta, d ? FIL_KERNEL_UNIT : FIL_KERNEL_TANGENT);
        ck_assert_msg(fabs(E - I - euler_maclaurin) < 1e-11, "%s domain: %.15g against %.15g",
                      d ? "unit" : "tangent", E, I + euler_maclaurin);
    }
    ck_assert(fabsl(2 * log_psi(1) + 1.5L) < 1e-18L); /* I at delta = 0: int int log|s' - s| */
    free(g.a);
}
END_TEST

START_TEST(degenerate_energy_is_the_plain_loops)
{
    /* states the fast sum does not vouch for take the plain loop's value:
     * two stations at one point (log 0), a NaN, a filament 1e20 long */
    const size_t M = 200, n = M + 1;
    fil_initial sine = {.shape = FIL_SHAPE_SINE, .mode = 3, .amplitude = 0.05};
    fil_kernel k;
    fil_error err;
    ck_assert_int_eq(fil_kernel_init(&k, M, 0.01, FIL_KERNEL_TANGENT, &err), FIL_OK);
    for (int c = 0; c < 3; c++) {
        grid_shape g;
        grid_shape_make(&g, &sine, M, 0);
        if (c == 0) g.x[101] = g.x[100], g.y[101] = g.y[100];
        if (c == 1) g.y[57] = NAN;
        if (c == 2)
            for (size_t i = 0; i < n; i++) g.x[i] *= 1e20, g.xs[i] *= 1e20;
        double fast = fil_kernel_log_energy(&k, g.x, g.y, g.xs, g.ys);
        double plain = fil_kernel_log_energy_direct(&k, g.x, g.y, g.xs, g.ys);
        ck_assert_msg(memcmp(&fast, &plain, sizeof fast) == 0, "case %d: %.17g against %.17g",
                      c, fast, plain);
        ck_assert(c != 0 || fast == -INFINITY);
        ck_assert(c != 1 || isnan(fast));
        free(g.a);
    }
    fil_kernel_free(&k);
}
END_TEST

/* An allocation that fails after another succeeded: in a child whose
 * address space is capped between the grid's arrays (32 (M + 1) bytes) and
 * the workspace (80 (M + 1)), with every block that large from mmap so that
 * the cap alone decides. The caller's cleanup, fil_kernel_free as
 * fil_sim_free calls it, then frees nothing twice: a second free of the
 * unmapped arrays ends the child by a signal. */
START_TEST(kernel_out_of_memory_frees_once)
{
#if defined(__SANITIZE_ADDRESS__)
    return; /* AddressSanitizer needs the address space it reserved */
#endif
    const size_t M = 10000;
    pid_t pid = fork();
    ck_assert_int_ge(pid, 0);
    if (pid == 0) {
        if (!mallopt(M_MMAP_THRESHOLD, 64 << 10)) _exit(10);
        long pages = 0;
        FILE *statm = fopen("/proc/self/statm", "r");
        if (!statm || fscanf(statm, "%ld", &pages) != 1) _exit(11);
        fclose(statm);
        rlim_t cap = (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE) + 48 * (M + 1);
        struct rlimit lim = {cap, cap};
        if (setrlimit(RLIMIT_AS, &lim)) _exit(12);
        fil_kernel k = {0};
        fil_error err = {0};
        int rc = fil_kernel_init(&k, M, 0.01, FIL_KERNEL_TANGENT, &err);
        fil_kernel_free(&k);
        _exit(rc == FIL_ENOMEM && strstr(err.msg, "out of memory") ? 0 : 20 + rc);
    }
    int status;
    ck_assert_int_eq(waitpid(pid, &status, 0), pid);
    ck_assert_msg(WIFEXITED(status) && WEXITSTATUS(status) == 0, "child: %s %d",
                  WIFSIGNALED(status) ? "signal" : "exit",
                  WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
}
END_TEST

/* ---- helpers ---- */

static void scene_for(fil_scene *sc, double omega, double force, size_t M, double dt)
{
    fil_scene_defaults(sc);
    sc->omega = omega;
    sc->force.force[0] = force;
    fil_scene_fixed_step(sc, (int)M, dt);
    sc->beta = 5e6 * dt <= 0.05 ? 5e6 : 0.05 / dt;
    sc->epsilon = sc->delta;
}

static void sine_scene(fil_scene *sc, double omega, double force, size_t M, double dt, int mode,
                       double amplitude)
{
    scene_for(sc, omega, force, M, dt);
    sc->initial.shape = FIL_SHAPE_SINE;
    sc->initial.mode = mode;
    sc->initial.amplitude = amplitude;
}

static void init_sim(fil_sim *sim, fil_scene *sc, double *xy)
{
    fil_error err;
    const size_t M = (size_t)sc->M, n = M + 1;
    ck_assert_int_eq(fil_initial_shape(&sc->initial, sc->seed, M, xy, xy + n, &err), 0);
    ck_assert_int_eq(fil_sim_init(sim, sc, xy, xy + n, M, &err), 0);
}

static void advance(fil_sim *sim, double dt, long steps)
{
    fil_error err;
    for (long k = 0; k < steps; k++) ck_assert_int_eq(fil_sim_step(sim, dt, &err), 0);
}

/* int_0^1 y phi_n ds by the trapezoid rule */
static double beam_projection(const fil_sim *sim, int mode)
{
    double acc = 0;
    for (size_t i = 0; i <= sim->M; i++) {
        double w = (i == 0 || i == sim->M) ? 0.5 : 1.0;
        acc += w * sim->y[i] * fil_beam_mode(mode, (double)i / sim->M);
    }
    return acc / sim->M;
}

START_TEST(beam_modes_decay_at_free_free_rates)
{
    /* Omega = 0, F = 0: y = A e^{-lambda^4 t} phi_n, cosh(l) cos(l) = 1 */
    static const double lambda[] = {4.730040744862704, 7.853204624095838, 10.995607838001671};
    for (int n = 1; n <= 3; n++) {
        ck_assert(fabs(fil_beam_lambda(n) - lambda[n - 1]) < 1e-9);
        fil_scene sc;
        double rate = pow(lambda[n - 1], 4), t = 0.7 / rate, dt = t / 400;
        scene_for(&sc, 0.0, 0.0, 200, dt);
        sc.initial.shape = FIL_SHAPE_BEAM_MODE;
        sc.initial.mode = n;
        sc.initial.amplitude = 1e-4;
        double xy[402];
        fil_sim sim;
        init_sim(&sim, &sc, xy);
        double a0 = beam_projection(&sim, n);
        advance(&sim, dt, 400);
        double measured = -log(beam_projection(&sim, n) / a0) / sim.t;
        ck_assert_msg(fabs(measured / rate - 1) < 0.01, "mode %d: rate %g vs lambda^4 = %g", n,
                      measured, rate);
        fil_sim_free(&sim);
    }
}
END_TEST

/* ---- eq. T0 from the tension equation ----
 * On the straight filament x_ss = 0 and K = 0, so eq. filten is
 * T'' = -Omega c'(s) with T(0) = T(1) = F (eq. bcs1 for F0 = -F e, F1 = F e):
 * T = F + Omega u with -u'' = c', u(0) = u(1) = 0, that is
 * u(s) = int_0^1 G(s,t) c'(t) dt with G(s,t) = min(s,t) (1 - max(s,t)),
 * c'(t) = -1/(1+delta-t) - 1/(t+delta). Adaptive quadrature, split at the
 * kink t = s: nothing of the closed form of eq. T0 goes in. */
typedef struct green_ctx {
    double s, delta;
} green_ctx;

static double green_integrand(double t, void *p)
{
    const green_ctx *g = p;
    double G = t < g->s ? t * (1 - g->s) : g->s * (1 - t);
    return G * (-1 / (1 + g->delta - t) - 1 / (t + g->delta));
}

static double tension_by_quadrature(double s, double omega, double F, double delta,
                                    gsl_integration_workspace *w)
{
    green_ctx g = {s, delta};
    gsl_function f = {green_integrand, &g};
    /* breakpoints, increasing: the kink, and delta from the ends where the
     * integrand turns fastest; repeated ones (s near an end) dropped */
    const double cand[5] = {0, fmin(delta, s), s, fmax(s, 1 - delta), 1};
    double pts[5], u, abserr;
    size_t npts = 0;
    for (int k = 0; k < 5; k++)
        if (npts == 0 || cand[k] > pts[npts - 1]) pts[npts++] = cand[k];
    ck_assert_int_eq(gsl_integration_qagp(&f, pts, npts, 1e-14, 1e-13, 2000, w, &u, &abserr),
                     GSL_SUCCESS);
    return F + omega * u;
}

START_TEST(straight_tension_solves_the_tension_equation)
{
    const double cases[][3] = {{0, 0, 0.01},     {2500, 0, 0.01},  {1000, 300, 0.01},
                               {3500, 500, 0.002}, {200, 50, 0.05}, {1e5, 0, 1e-3}};
    gsl_integration_workspace *w = gsl_integration_workspace_alloc(2000);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const double omega = cases[c][0], F = cases[c][1], delta = cases[c][2];
        double worst = 0;
        /* uniform, and close to the ends where c is steepest */
        for (int i = 0; i <= 408; i++) {
            double s = i <= 400 ? i / 400.0 : i <= 404 ? pow(10, 400 - i - 3)
                                                       : 1 - pow(10, 404 - i - 3);
            double T = fil_straight_tension(s, omega, F, delta);
            worst = fmax(worst, fabs(T - tension_by_quadrature(s, omega, F, delta, w)));
        }
        /* measured: below 1e-15 (1 + Omega), rounding of u = O(log(1/delta)) */
        ck_assert_msg(worst < 1e-12 * (1 + omega), "case %zu: |T0 - T| = %g", c, worst);
    }
    gsl_integration_workspace_free(w);
}
END_TEST

/* The solver's discrete tension of the straight filament is eq. T0
 * (fil_straight_tension, checked above), and the state stays put. */
START_TEST(straight_filament_tension_is_T0)
{
    const double cases[][3] = {{0, 0, 0.01}, {2500, 0, 0.01}, {1000, 300, 0.01},
                               {3500, 500, 0.002}, {200, 50, 0.05}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        fil_scene sc;
        scene_for(&sc, cases[c][0], cases[c][1], 200, 1e-8);
        sc.delta = sc.epsilon = cases[c][2];
        sc.initial.shape = FIL_SHAPE_STRAIGHT;
        double xy[402];
        fil_sim sim;
        init_sim(&sim, &sc, xy);
        double worst = 0, scale = 1 + cases[c][0] + cases[c][1];
        for (size_t i = 0; i <= sim.M; i++) {
            double s = (double)i / sim.M;
            worst = fmax(worst, fabs(sim.T[i] - fil_straight_tension(s, cases[c][0], cases[c][1],
                                                                       cases[c][2])));
        }
        ck_assert_msg(worst < 1e-6 * scale, "case %zu: |T - T0| = %g", c, worst);
        /* and it stays straight and still */
        advance(&sim, 1e-8, 20);
        for (size_t i = 0; i <= sim.M; i++) {
            ck_assert(fabs(sim.y[i]) < 1e-12);
            ck_assert(fabs(sim.x[i] - (double)i / sim.M) < 1e-10);
        }
        fil_sim_free(&sim);
    }
}
END_TEST

START_TEST(growth_rates_match_exact_linear_rates)
{
    /* the Fig. 2 cases; dt = 1e-10 so that the seed's violation of the end
     * condition on x_sss costs little (docs/validation.md) */
    const double cases[][2] = {{140, 0}, {2000, 0}, {2500, 600}, {3200, 600}};
    const double kpi[] = {1, 3, 5, 8, 12};
    int checked = 0;
    for (size_t c = 0; c < 4; c++) {
        for (size_t j = 0; j < sizeof kpi / sizeof kpi[0]; j++) {
            fil_growth g;
            fil_growth_defaults(&g);
            g.omega = cases[c][0];
            g.force = cases[c][1];
            g.k = kpi[j] * M_PI;
            g.dt = 1e-10;
            fil_error err;
            ck_assert_int_eq(fil_growth_measure(&g, &err), 0);
            /* "not near zero": sigma is a sum of terms of size k^4 and
             * |Omega - 2F| k^2 / 2 that cancel near the band edges; skip
             * where it is below 5% of them */
            double terms = pow(g.k, 4) + fabs(g.omega - 2 * g.force) * g.k * g.k / 2;
            if (fabs(g.sigma_linear) < 0.05 * terms) continue;
            ck_assert_msg(fabs(g.sigma_numeric - g.sigma_linear) < 0.02 * fabs(g.sigma_linear),
                          "Omega %g F %g k %g pi: numeric %g linear %g", g.omega, g.force,
                          kpi[j], g.sigma_numeric, g.sigma_linear);
            checked++;
        }
    }
    ck_assert_int_ge(checked, 12);
}
END_TEST

START_TEST(energy_decreases_and_stretch_small_in_smooth_run)
{
    /* the first buckling of 0.05 sin(pi s) at Omega = 2500, before any contact */
    fil_scene sc;
    sine_scene(&sc, 2500, 0, 200, 1e-8, 1, 0.05);
    double xy[402];
    fil_sim sim;
    init_sim(&sim, &sc, xy);
    fil_energy e;
    fil_sim_energy(&sim, &e);
    double prev = e.total, first = e.total;
    for (int k = 0; k < 50; k++) {
        advance(&sim, 1e-8, 100);
        fil_sim_energy(&sim, &e);
        ck_assert_msg(e.total <= prev + 1e-9 * fabs(prev), "energy rose at t = %g: %.12g > %.12g",
                      sim.t, e.total, prev);
        prev = e.total;
        ck_assert_msg(fil_sim_stretch(&sim) < 1e-3, "stretch %g at t = %g",
                      fil_sim_stretch(&sim), sim.t);
    }
    ck_assert(prev < first - 10.0); /* it did buckle */
    fil_sim_free(&sim);
}
END_TEST

/* final y after time t from 0.05 sin(pi s), Omega = 2500 */
static void smooth_run(size_t M, double dt, double t, double *y_out)
{
    fil_scene sc;
    sine_scene(&sc, 2500, 0, M, dt, 1, 0.05);
    sc.beta = 5e5;
    double *xy = malloc(2 * (M + 1) * sizeof(double));
    fil_sim sim;
    init_sim(&sim, &sc, xy);
    advance(&sim, dt, (long)llround(t / dt));
    memcpy(y_out, sim.y, (M + 1) * sizeof(double));
    fil_sim_free(&sim);
    free(xy);
}

START_TEST(second_order_in_space)
{
    /* nodes of M = 50 are shared by every finer grid */
    const size_t Ms[] = {50, 100, 200, 400};
    double *y[4];
    for (int r = 0; r < 4; r++) {
        y[r] = malloc((Ms[r] + 1) * sizeof(double));
        smooth_run(Ms[r], 2e-8, 1e-5, y[r]);
    }
    /* successive differences d_r = |y_r - y_{r+1}| ~ C h_r^p */
    double d[3];
    for (int r = 0; r < 3; r++) {
        d[r] = 0;
        for (size_t i = 0; i <= 50; i++)
            d[r] = fmax(d[r], fabs(y[r][i * (Ms[r] / 50)] - y[r + 1][i * (Ms[r + 1] / 50)]));
    }
    double p1 = log2(d[0] / d[1]), p2 = log2(d[1] / d[2]);
    ck_assert_msg(p2 > 1.7 && p2 < 2.4, "spatial order %g, %g (differences %g %g %g)", p1, p2,
                  d[0], d[1], d[2]);
    for (int r = 0; r < 4; r++) free(y[r]);
}
END_TEST

START_TEST(second_order_in_time)
{
    const double dts[] = {4e-8, 2e-8, 1e-8, 5e-9};
    double *y[4];
    for (int r = 0; r < 4; r++) {
        y[r] = malloc(101 * sizeof(double));
        smooth_run(100, dts[r], 2e-5, y[r]);
    }
    double d[3];
    for (int r = 0; r < 3; r++) {
        d[r] = 0;
        for (size_t i = 0; i <= 100; i++) d[r] = fmax(d[r], fabs(y[r][i] - y[r + 1][i]));
    }
    double p1 = log2(d[0] / d[1]), p2 = log2(d[1] / d[2]);
    ck_assert_msg(p1 > 1.7 && p2 > 1.7 && p2 < 2.4, "temporal order %g, %g", p1, p2);
    for (int r = 0; r < 4; r++) free(y[r]);
}
END_TEST

START_TEST(mirror_symmetric_shape_stays_symmetric)
{
    fil_scene sc;
    sine_scene(&sc, 2500, 300, 200, 1e-8, 3, 0.05);
    double xy[402];
    fil_sim sim;
    init_sim(&sim, &sc, xy);
    advance(&sim, 1e-8, 2000);
    const size_t M = sim.M;
    double xmid = 0.5 * (sim.x[0] + sim.x[M]), worst = 0, size = 0;
    for (size_t i = 0; i <= M; i++) {
        worst = fmax(worst, fabs(sim.y[i] - sim.y[M - i]));
        worst = fmax(worst, fabs((sim.x[i] - xmid) + (sim.x[M - i] - xmid)));
        size = fmax(size, fabs(sim.y[i] - xy[M + 1 + i]));
    }
    ck_assert(size > 1e-3); /* it moved */
    ck_assert_msg(worst < 1e-9, "asymmetry %g", worst);
    fil_sim_free(&sim);
}
END_TEST

START_TEST(rigid_motion_commutes_with_dynamics)
{
    fil_scene sc;
    sine_scene(&sc, 2000, 200, 100, 2e-8, 2, 0.08);
    sc.initial.skew = 0.3;
    const size_t M = 100, n = M + 1;
    double xy[202], rxy[202];
    fil_error err;
    ck_assert_int_eq(fil_initial_shape(&sc.initial, 0, M, xy, xy + n, &err), 0);
    const double a = 0.7, c = cos(a), s = sin(a), tx = 3.0, ty = -1.5;
    for (size_t i = 0; i < n; i++) {
        rxy[i] = c * xy[i] - s * xy[n + i] + tx;
        rxy[n + i] = s * xy[i] + c * xy[n + i] + ty;
    }
    fil_sim A, B;
    ck_assert_int_eq(fil_sim_init(&A, &sc, xy, xy + n, M, &err), 0);
    ck_assert_int_eq(fil_sim_init(&B, &sc, rxy, rxy + n, M, &err), 0);
    advance(&A, 2e-8, 1000);
    advance(&B, 2e-8, 1000);
    double worst = 0;
    for (size_t i = 0; i < n; i++) {
        double px = c * A.x[i] - s * A.y[i] + tx, py = s * A.x[i] + c * A.y[i] + ty;
        worst = fmax(worst, hypot(px - B.x[i], py - B.y[i]));
    }
    ck_assert_msg(worst < 1e-8, "rotated run differs by %g", worst);
    fil_sim_free(&A);
    fil_sim_free(&B);
}
END_TEST

START_TEST(divergence_is_a_status)
{
    /* far too large a step for Omega = 1e5 at M = 400 */
    fil_scene sc;
    sine_scene(&sc, 1e5, 0, 400, 1e-5, 1, 0.05);
    sc.beta = 0;
    sc.t_end = 1e-2;
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_int_eq(r.status, FIL_RUN_DIVERGED);
    ck_assert(strstr(r.reason, "at t =") != NULL);
    ck_assert(r.n_snap >= 1);
    for (size_t i = 0; i < 2 * (r.M + 1); i++) ck_assert(isfinite(r.snap_xy[2 * (r.M + 1) * (r.n_snap - 1) + i]));
    fil_result_free(&r);
}
END_TEST

/* segments (a,b) and (c,d) cross (proper intersection) */
static int segments_cross(const double *a, const double *b, const double *c, const double *d)
{
    double d1 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    double d2 = (b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]);
    double d3 = (d[0] - c[0]) * (a[1] - c[1]) - (d[1] - c[1]) * (a[0] - c[0]);
    double d4 = (d[0] - c[0]) * (b[1] - c[1]) - (d[1] - c[1]) * (b[0] - c[0]);
    return d1 * d2 < 0 && d3 * d4 < 0;
}

/* Fig. 5a at a preset: Omega = 2500, 0.05 sin(pi s), F = 0 */
static void fig5a_at(fil_scene *sc, const char *preset, double t_end)
{
    fil_scene_defaults(sc);
    fil_preset(preset, sc, NULL);
    sc->omega = 2500;
    sc->epsilon = sc->delta;
    sc->t_end = t_end;
    sc->initial.shape = FIL_SHAPE_SINE;
    sc->initial.mode = 1;
    sc->initial.amplitude = 0.05;
}

START_TEST(folding_never_crosses_itself)
{
    /* Fig. 5a's first folding at draft resolution and at the standard one
     * (both refined to M = 400 in contact), past first contact (t ~ 8e-5)
     * into the accordion: every snapshot is free of crossings, and stations
     * more than 5 epsilon apart in arc length, ends included, keep their
     * centrelines at least 1.5 epsilon apart (the regularisation aims at
     * 2 epsilon; a quarter of that is the stated tolerance). Before the ends
     * had their contact (implicit.c) the IMEX draft's ends came within
     * 1.21 epsilon of a strand. */
    static const char *const presets[] = {"draft", "standard"};
    fil_scene sc;
    fig5a_at(&sc, presets[_i], 2.5e-4);
    sc.output_every = 5e-6;
    fil_result r;
    fil_error err;
    ck_assert_int_eq(fil_run(&sc, &r, NULL, NULL, &err), 0);
    ck_assert_msg(r.status == FIL_RUN_OK, "status %s: %s", fil_status_name(r.status), r.reason);
    const size_t n = r.M + 1;
    for (size_t k = 0; k < r.n_snap; k++) {
        const double *p = r.snap_xy + 2 * n * k;
        for (size_t i = 0; i + 1 < n; i++)
            for (size_t j = i + 2; j + 1 < n; j++)
                ck_assert_msg(!segments_cross(p + 2 * i, p + 2 * i + 2, p + 2 * j, p + 2 * j + 2),
                              "segments %zu and %zu cross at t = %g", i, j, r.snap_t[k]);
    }
    double closest = tu_closest_far_pair(&r, 5 * sc.epsilon);
    ck_assert_msg(closest >= 1.5 * sc.epsilon, "closest approach %g epsilon", closest / sc.epsilon);
    ck_assert(closest < 3 * sc.epsilon); /* it did come into contact */
    ck_assert(r.energy < -2700);          /* and folded */
    /* into the accordion of about five teardrop lobes the independent
     * reference implementation found (the classifier's criteria: docs/shapes.md) */
    int loops;
    ck_assert_str_eq(tu_final_class(&r, sc.epsilon, &loops), "accordion");
    ck_assert_msg(loops >= 4 && loops <= 6, "%d loops", loops);
    fil_result_free(&r);
}
END_TEST

/* max over k = n pi, n = 1..8, of the protocol's rate (M = 2000, dt = 1e-9) */
static double max_protocol_rate(double omega, double force)
{
    double best = -INFINITY;
    for (int nk = 1; nk <= 8; nk++) {
        fil_growth g;
        fil_growth_defaults(&g);
        g.omega = omega;
        g.force = force;
        g.k = nk * M_PI;
        fil_error err;
        ck_assert_int_eq(fil_growth_measure(&g, &err), 0);
        best = fmax(best, g.sigma_numeric);
    }
    return best;
}

/* GSL's error handler is the program's (fil.h): the library leaves it as
 * the program set it, so a handler of the test's own sees the roundoff that
 * the exact rate's quadrature meets at k = 11 pi, which the rate survives
 * (growth.c, kernel_at). */
static int gsl_reports;

static void count_gsl_reports(const char *reason, const char *file, int line, int gsl_errno)
{
    (void)reason, (void)file, (void)line;
    gsl_reports += gsl_errno == GSL_EROUND;
}

START_TEST(gsl_error_handler_is_the_programs)
{
    gsl_error_handler_t *off = gsl_set_error_handler(count_gsl_reports);
    double sigma;
    fil_error err;
    int rc = fil_growth_linear(1, 0, 11 * M_PI, 0.01, FIL_KERNEL_TANGENT, &sigma, &err);
    ck_assert(gsl_set_error_handler(off) == count_gsl_reports);
    ck_assert_msg(rc == FIL_OK, "%s", err.msg);
    ck_assert_int_gt(gsl_reports, 0);
}
END_TEST

START_TEST(critical_omega_of_fig3b)
{
    /* The numbers behind Fig. 3b. The exact linear rate is affine in Omega,
     * so its critical Omega on the seeds k = n pi is min_k -s0/(s1 - s0)
     * (rates at Omega = 0 and 1); the solver's protocol must change sign
     * within 1% of it, and both lie 10-30% above eq. dispersion's Omega_c
     * (the paper's formula assumes the mean tension F - Omega/2; at
     * delta = 0.01 it is F - 0.463 Omega: docs/validation.md section 3). */
    const double forces[] = {200, 600};
    for (size_t f = 0; f < 2; f++) {
        double omega_lin = INFINITY;
        for (int nk = 1; nk <= 8; nk++) {
            double s0, s1;
            fil_error err;
            ck_assert_int_eq(fil_growth_linear(0, forces[f], nk * M_PI, 0.01, FIL_KERNEL_TANGENT,
                                               &s0, &err), 0);
            ck_assert_int_eq(fil_growth_linear(1, forces[f], nk * M_PI, 0.01, FIL_KERNEL_TANGENT,
                                               &s1, &err), 0);
            if (s1 > s0) omega_lin = fmin(omega_lin, -s0 / (s1 - s0));
        }
        ck_assert_msg(max_protocol_rate(0.99 * omega_lin, forces[f]) < 0,
                      "F = %g: growth below Omega = %g", forces[f], omega_lin);
        ck_assert_msg(max_protocol_rate(1.01 * omega_lin, forces[f]) > 0,
                      "F = %g: no growth above Omega = %g", forces[f], omega_lin);
        double omega_c;
        fil_error err;
        ck_assert_int_eq(fil_linear_omega_c(forces[f], &omega_c, &err), 0);
        ck_assert_msg(omega_lin > 1.1 * omega_c && omega_lin < 1.3 * omega_c,
                      "F = %g: solver Omega_c %g against eq. dispersion %g", forces[f], omega_lin,
                      omega_c);
    }
}
END_TEST

/* ---- the step control (step.c) ---- */

/* The PI controller's bounds: growth at most 1.5 per step and none right
 * after a rejection, a cut of at most 5, Gustafsson's factors in between. */
START_TEST(pi_controller_keeps_its_bounds)
{
    fil_loop c = {.E_prev = 1.0};
    const double h = 1e-6;
    /* an exact step: the largest growth, and E is floored so it says no more */
    ck_assert_double_eq_tol(fil_control_accept(&c, h, 0.0), 1.5 * h, 1e-20);
    c.E_prev = 1.0;
    ck_assert_double_eq_tol(fil_control_accept(&c, h, 1.0), 0.9 * h, 1e-20);
    /* E = 0.5 after E_prev = 1: 0.9 0.5^(-0.7/3) */
    ck_assert_double_eq_tol(fil_control_accept(&c, h, 0.5), 0.9 * pow(0.5, -0.7 / 3) * h, 1e-18);
    ck_assert(c.E_prev == 0.5 && !c.after_reject);
    /* a rejection: 0.9 E^(-1/3), at most a cut by 5, 5 for a blown-up step */
    ck_assert_double_eq_tol(fil_control_reject(&c, h, 8.0), 0.45 * h, 1e-18);
    ck_assert(c.after_reject);
    ck_assert_double_eq_tol(fil_control_reject(&c, h, 1e6), 0.2 * h, 1e-20);
    ck_assert_double_eq_tol(fil_control_reject(&c, h, NAN), 0.2 * h, 1e-20);
    /* and then no growth, however small the error */
    ck_assert(fil_control_accept(&c, h, 1e-9) <= h);
    ck_assert(!c.after_reject);
    ck_assert(fil_control_accept(&c, h, 1e-9) > h);
}
END_TEST

/* Landing: a step that would end within 1e-6 of t_end ends on it, and an
 * implicit step that would end within 1e-6 of the probe's kick ends at or
 * just past it (never a rounding below), so no sliver is left. */
START_TEST(steps_land_on_t_end_and_on_the_kick)
{
    fil_scene sc;
    fil_scene_defaults(&sc); /* the standard preset: the implicit step */
    ck_assert_int_eq(sc.integrator, FIL_INTEGRATOR_IMPLICIT);
    sc.t_end = 1e-3;
    fil_sim sim;
    memset(&sim, 0, sizeof sim);
    fil_loop lp = {0};
    sim.t = 1e-3 - 1e-7;
    fil_step_size st = {.h = 1e-7 * (1 - 1e-7), .h_limit = 1e-6};
    fil_step_land(&sc, &sim, &lp, &st);
    ck_assert(st.h == sc.t_end - sim.t && lp.h == st.h);
    st.h = 0.9e-7;
    fil_step_land(&sc, &sim, &lp, &st);
    ck_assert(st.h == 0.9e-7);
    /* the kick ends at 0.3 + 1e-7 * 3: awkward in binary */
    sim.t = 0.3;
    sim.kick.until = 0.3 + 3e-7;
    sc.t_end = 1.0;
    st.h = 3e-7 * (1 - 1e-7);
    fil_step_land(&sc, &sim, &lp, &st);
    ck_assert(sim.t + st.h >= sim.kick.until && st.h <= 3e-7 * (1 + 1e-9));
    st.h = 2e-7;
    fil_step_land(&sc, &sim, &lp, &st);
    ck_assert(st.h == 2e-7);
    /* the IMEX step does not land on the kick */
    sc.integrator = FIL_INTEGRATOR_IMEX;
    st.h = 3e-7 * (1 - 1e-7);
    fil_step_land(&sc, &sim, &lp, &st);
    ck_assert(st.h == 3e-7 * (1 - 1e-7));
}
END_TEST

Suite *solver_suite(void)
{
    Suite *s = suite_create("solver");
    TCase *fd = tcase_create("fd");
    tcase_add_test(fd, fd_exact_on_polynomials);
    tcase_add_test(fd, fd_second_order_on_sine);
    suite_add_tcase(s, fd);
    TCase *kernel = tcase_create("kernel");
    tcase_add_test(kernel, vector_kernel_matches_plain_loop);
    tcase_add_test(kernel, fast_energy_matches_plain_double_loop);
    tcase_add_test(kernel, straight_filament_energy_is_analytic);
    tcase_add_test(kernel, degenerate_energy_is_the_plain_loops);
    tcase_add_test(kernel, kernel_out_of_memory_frees_once);
    suite_add_tcase(s, kernel);
    TCase *step = tcase_create("step");
    tcase_add_test(step, pi_controller_keeps_its_bounds);
    tcase_add_test(step, steps_land_on_t_end_and_on_the_kick);
    suite_add_tcase(s, step);
    TCase *gsl = tcase_create("gsl");
    tcase_add_test(gsl, gsl_error_handler_is_the_programs);
    suite_add_tcase(s, gsl);
    TCase *phys = tcase_create("physics");
    tcase_set_timeout(phys, 600);
    tcase_add_test(phys, beam_modes_decay_at_free_free_rates);
    tcase_add_test(phys, straight_tension_solves_the_tension_equation);
    tcase_add_test(phys, straight_filament_tension_is_T0);
    tcase_add_test(phys, growth_rates_match_exact_linear_rates);
    tcase_add_test(phys, energy_decreases_and_stretch_small_in_smooth_run);
    tcase_add_test(phys, second_order_in_space);
    tcase_add_test(phys, second_order_in_time);
    tcase_add_test(phys, mirror_symmetric_shape_stays_symmetric);
    tcase_add_test(phys, rigid_motion_commutes_with_dynamics);
    tcase_add_test(phys, divergence_is_a_status);
    tcase_add_loop_test(phys, folding_never_crosses_itself, 0, 2);
    tcase_add_test(phys, critical_omega_of_fig3b);
    suite_add_tcase(s, phys);
    return s;
}
