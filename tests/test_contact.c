/* Contact detection (solver/contact.c): the fast finder against the brute
 * force, exactly, on clouds, curves and folded shapes; folded shapes and a
 * closed circle against their analytic partners; the exclusion and radius
 * rules at their boundaries; bad and degenerate input. The partners on the
 * other side (fil_contact_find_other) against a brute force of their own
 * rule and against a stacked accordion's strand above. */
#include "fil_internal.h"

#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const double PI = 3.14159265358979323846;

/* epsilon = 2^-7 ~ 0.01 makes the gap 2 epsilon and the stacked legs' y
 * exact, so the analytic distances below hold to the last bit. */
#define EPS (1.0 / 128)

struct cloud {
    size_t n;
    double *x, *y;
};

static struct cloud cloud_new(size_t n)
{
    struct cloud c = {n, calloc(n + 1, sizeof(double)), calloc(n + 1, sizeof(double))};
    ck_assert(c.x && c.y);
    return c;
}

static void cloud_free(struct cloud *c)
{
    free(c->x);
    free(c->y);
}

/* splitmix64: reproducible on every platform, unlike rand(). */
static double uniform(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15u);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
    z ^= z >> 31;
    return (double)(z >> 11) * 0x1p-53;
}

/* n stations uniform in [0, scale]^2. */
static struct cloud random_cloud(size_t n, uint64_t seed, double scale)
{
    struct cloud c = cloud_new(n);
    for (size_t i = 0; i < n; i++) c.x[i] = scale * uniform(&seed), c.y[i] = scale * uniform(&seed);
    return c;
}

/* The smallest index gap that the exclusion rule lets through. */
static size_t gap_allowed(double h, double exclude)
{
    size_t k = 1;
    while (!((double)k * h > exclude)) k++;
    return k;
}

struct found {
    int *partner;
    double *dist;
    double min_dist;
};

static void found_free(struct found *f)
{
    free(f->partner);
    free(f->dist);
}

/* Runs both finders and requires identical output; returns the fast one's.
 * The fast finder uses workspace w, or a fresh one when w is NULL. */
static struct found find_both(fil_contact *w, const struct cloud *c, double h, double exclude,
                              double radius)
{
    size_t m = c->n + 1;
    struct found fast = {malloc(m * sizeof(int)), malloc(m * sizeof(double)), 0};
    struct found slow = {malloc(m * sizeof(int)), malloc(m * sizeof(double)), 0};
    ck_assert(fast.partner && fast.dist && slow.partner && slow.dist);
    fil_contact *own = w ? NULL : fil_contact_new(c->n);
    ck_assert(w || own);
    fil_error err = {0};
    ck_assert_int_eq(fil_contact_find(w ? w : own, c->x, c->y, c->n, h, exclude, radius, fast.partner,
                                      fast.dist, &fast.min_dist, &err),
                     FIL_OK);
    ck_assert_int_eq(fil_contact_find_brute(NULL, c->x, c->y, c->n, h, exclude, radius,
                                            slow.partner, slow.dist, &slow.min_dist, &err),
                     FIL_OK);
    fil_contact_free(own);
    for (size_t i = 0; i < c->n; i++) {
        ck_assert_msg(fast.partner[i] == slow.partner[i], "n %zu station %zu: partner %d, brute %d",
                      c->n, i, fast.partner[i], slow.partner[i]);
        ck_assert_msg(fast.dist[i] == slow.dist[i], "n %zu station %zu: dist %.17g, brute %.17g",
                      c->n, i, fast.dist[i], slow.dist[i]);
    }
    ck_assert(fast.min_dist == slow.min_dist);
    found_free(&slow);
    return fast;
}

static void agree(const struct cloud *c, double h, double exclude, double radius)
{
    struct found f = find_both(NULL, c, h, exclude, radius);
    found_free(&f);
}

static size_t contacts(const struct found *f, size_t n)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) k += f->partner[i] >= 0;
    return k;
}

static const size_t SIZES[] = {51, 201, 601, 2001, 4001};
#define NSIZES (sizeof SIZES / sizeof SIZES[0])

/* ------------------------------------------------------------ clouds */

START_TEST(test_random_clouds)
{
    for (size_t s = 0; s < NSIZES; s++) {
        size_t n = SIZES[s];
        struct cloud c = random_cloud(n, 7 + s, 1);
        double h = 1.0 / (double)(n - 1), spacing = 1 / sqrt((double)n);
        /* radii below, at and well above the mean spacing */
        const double radii[] = {0.3 * spacing, spacing, 4 * spacing, INFINITY};
        for (size_t r = 0; r < 4; r++) {
            struct found f = find_both(NULL, &c, h, 4 * EPS, radii[r]);
            if (r > 0) ck_assert_uint_gt(contacts(&f, n), 0);
            found_free(&f);
        }
        cloud_free(&c);
    }
}
END_TEST

/* Points of a coarse lattice: many equal distances and coincident points, so
 * the smaller-index rule decides most partners. */
START_TEST(test_lattice_ties)
{
    const size_t n = 3000;
    struct cloud c = cloud_new(n);
    uint64_t seed = 3;
    for (size_t i = 0; i < n; i++) {
        c.x[i] = floor(uniform(&seed) * 40) * 0x1p-5;
        c.y[i] = floor(uniform(&seed) * 40) * 0x1p-5;
    }
    agree(&c, 1.0 / (double)(n - 1), 4 * EPS, 0.05);
    agree(&c, 1.0 / (double)(n - 1), 0, 0.01);
    cloud_free(&c);
}
END_TEST

/* ------------------------------------------------------------ curves */

/* Unit-speed curve of random tangent angle sum_k a_k sin(k pi s + phi_k):
 * loops and near-crossings at every scale. */
START_TEST(test_smooth_curves)
{
    for (size_t s = 0; s < NSIZES; s++) {
        for (uint64_t seed = 1; seed <= 3; seed++) {
            size_t n = SIZES[s];
            double h = 1.0 / (double)(n - 1), a[6], phi[6];
            uint64_t st = seed * 1000 + s;
            for (int k = 0; k < 6; k++) {
                a[k] = 14 * (2 * uniform(&st) - 1) / (k + 1);
                phi[k] = 2 * PI * uniform(&st);
            }
            struct cloud c = cloud_new(n);
            for (size_t i = 1; i < n; i++) {
                double sm = ((double)i - 0.5) * h, th = 0;
                for (int k = 0; k < 6; k++) th += a[k] * sin((k + 1) * PI * sm + phi[k]);
                c.x[i] = c.x[i - 1] + h * cos(th);
                c.y[i] = c.y[i - 1] + h * sin(th);
            }
            agree(&c, h, 4 * EPS, 3 * EPS);
            agree(&c, h, 4 * EPS, 0.2);
            cloud_free(&c);
        }
    }
}
END_TEST

/* ------------------------------------------------------- folded shapes */

/* K horizontal legs at y = k g, g = 2 epsilon, alternately rightward and
 * leftward, joined by semicircles of diameter g; leg stations sit at x = c h
 * (c = 0..nl) on every leg, so stations of adjacent legs face each other
 * exactly. Fills c with about m stations (less when the turns round down);
 * *nl is the last x index of a leg, *first[k] the index of leg k's first
 * station. */
static struct cloud accordion(int K, size_t m, double h, size_t *nl, size_t *first)
{
    double g = 2 * EPS;
    size_t turn = (size_t)lround(PI * g / 2 / h); /* segments per semicircle */
    if (turn < 1) turn = 1;
    *nl = (m - (size_t)(K - 1) * (turn - 1)) / (size_t)K - 1;
    struct cloud c = cloud_new((size_t)K * (*nl + 1) + (size_t)(K - 1) * (turn - 1));
    size_t i = 0;
    for (int k = 0; k < K; k++) {
        first[k] = i;
        for (size_t q = 0; q <= *nl; q++, i++) {
            c.x[i] = (double)(k % 2 ? *nl - q : q) * h;
            c.y[i] = k * g;
        }
        if (k == K - 1) break;
        /* the turn to leg k+1, at the right end after a rightward leg */
        double cx = k % 2 ? 0 : (double)*nl * h, side = k % 2 ? -1 : 1;
        for (size_t q = 1; q < turn; q++, i++) {
            double a = PI * (double)q / (double)turn;
            c.x[i] = cx + side * (g / 2) * sin(a);
            c.y[i] = k * g + (g / 2) * (1 - cos(a));
        }
    }
    ck_assert_uint_eq(i, c.n);
    return c;
}

/* Stations at least 2g from both ends of their leg face a station of the
 * adjacent leg at exactly g, and nothing else is that close: the partner is
 * the one below (smaller index), on leg 1 for leg 0; g is also the minimum. */
static void check_zipped(int K, size_t m)
{
    double g = 2 * EPS, h = 1.0 / (double)(m - 1);
    size_t nl, first[16];
    struct cloud c = accordion(K, m, h, &nl, first);
    struct found f = find_both(NULL, &c, h, 4 * EPS, 3 * EPS);
    size_t checked = 0;
    for (int k = 0; k < K; k++) {
        for (size_t q = 0; q <= nl; q++) {
            double xq = (double)q * h;
            if (xq < 2 * g || xq > (double)nl * h - 2 * g) continue;
            size_t i = first[k] + (k % 2 ? nl - q : q);
            int below = k > 0 ? k - 1 : 1;
            size_t j = first[below] + (below % 2 ? nl - q : q);
            ck_assert_msg(f.dist[i] == g, "K %d m %zu station %zu: dist %.17g", K, m, i,
                          f.dist[i]);
            ck_assert_int_eq(f.partner[i], (int)j);
            checked++;
        }
    }
    ck_assert_uint_gt(checked, c.n / 3);
    ck_assert(f.min_dist == g);
    found_free(&f);
    cloud_free(&c);
}

START_TEST(test_hairpin)
{
    for (size_t s = 0; s < NSIZES; s++) check_zipped(2, SIZES[s]);
}
END_TEST

START_TEST(test_accordion)
{
    for (size_t s = 0; s < NSIZES; s++) check_zipped(6, SIZES[s]);
    check_zipped(3, 601);
}
END_TEST

/* A circle of circumference 1 through stations i = 0..M, so station M lies on
 * station 0: along the circle every station within radius is excluded, and
 * only stations near the closure touch, each side's partner the other end. */
START_TEST(test_circle_closure)
{
    const size_t Ms[] = {50, 200, 1000, 4000};
    double exclude = 0.04, radius = 0.03;
    for (size_t s = 0; s < 4; s++) {
        size_t M = Ms[s];
        double h = 1.0 / (double)M, R = 1 / (2 * PI);
        struct cloud c = cloud_new(M + 1);
        for (size_t i = 0; i <= M; i++) {
            c.x[i] = R * cos(2 * PI * (double)i * h);
            c.y[i] = R * sin(2 * PI * (double)i * h);
        }
        struct found f = find_both(NULL, &c, h, exclude, radius);
        size_t kmin = gap_allowed(h, exclude);
        for (size_t i = 0; i <= M; i++) {
            size_t k = i < M - i ? i : M - i; /* stations from the closure */
            double chord = sin(PI * (double)k * h) / PI;
            if (k < kmin && chord < radius) {
                ck_assert_int_eq(f.partner[i], i < M - i ? (int)M : 0);
                ck_assert_double_eq_tol(f.dist[i], chord, 1e-14);
            } else {
                ck_assert_int_eq(f.partner[i], -1);
                ck_assert(isinf(f.dist[i]));
            }
        }
        ck_assert_double_eq_tol(f.min_dist, 0, 1e-15);
        found_free(&f);
        cloud_free(&c);
    }
}
END_TEST

/* ------------------------------------------------------------- the rules */

/* Stations on a line at x = i h with h = 2^-6: every distance is an exact
 * multiple of h, so both boundaries can be hit to the bit. */
START_TEST(test_exclusion_boundary)
{
    const size_t n = 65;
    double h = 0x1p-6;
    struct cloud c = cloud_new(n);
    for (size_t i = 0; i < n; i++) c.x[i] = (double)i * h;
    /* |s_j - s_i| > exclude is strict: at exclude = 4h the gap 4 is out */
    const struct {
        double exclude, radius;
        int gap;
    } cases[] = {
        {4 * h, 8 * h, 5},
        {nextafter(4 * h, 0), 8 * h, 4},
        {0, 8 * h, 1},
        {4 * h, 5 * h, 0},                      /* distance < radius is strict too */
        {4 * h, nextafter(5 * h, INFINITY), 5},
        {1.0, 8 * h, 0},                        /* longer than the filament */
        {INFINITY, 8 * h, 0},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        struct found f = find_both(NULL, &c, h, cases[k].exclude, cases[k].radius);
        int gap = cases[k].gap;
        for (size_t i = 0; i < n; i++) {
            /* equidistant on both sides: the smaller index wins */
            int want = gap == 0 ? -1 : (int)i >= gap ? (int)i - gap : (int)i + gap;
            ck_assert_msg(f.partner[i] == want, "case %zu station %zu: partner %d, want %d", k, i,
                          f.partner[i], want);
            ck_assert(gap == 0 ? isinf(f.dist[i]) : f.dist[i] == gap * h);
        }
        ck_assert(gap == 0 ? isinf(f.min_dist) : f.min_dist == gap * h);
        found_free(&f);
    }
    /* a spacing that is not a binary fraction: the rule still holds as
     * |j - i| h > exclude, whatever i h - j h rounds to */
    double h5 = 1.0 / 200;
    for (size_t i = 0; i < n; i++) c.x[i] = (double)i * h5;
    struct found f = find_both(NULL, &c, h5, 4 * h5, 10 * h5);
    for (size_t i = 0; i < n; i++) ck_assert_int_eq(abs(f.partner[i] - (int)i), 5);
    found_free(&f);
    cloud_free(&c);
}
END_TEST

/* ------------------------------------------------------- degenerate input */

static int find_rc(fil_contact *w, const double *x, const double *y, size_t n, double h,
                   double exclude, double radius, int brute)
{
    int partner[4];
    double dist[4], min_dist;
    fil_error err = {0};
    int rc = (brute ? fil_contact_find_brute : fil_contact_find)(
        w, x, y, n, h, exclude, radius, partner, dist, &min_dist, &err);
    if (rc) {
        ck_assert_int_eq(err.code, rc);
        ck_assert(err.msg[0] != '\0');
    }
    return rc;
}

START_TEST(test_bad_input)
{
    fil_contact *w = fil_contact_new(4);
    ck_assert_ptr_nonnull(w);
    double x[4] = {0, 0.1, 0.2, 0.3}, y[4] = {0, 0, 0, 0}, h = 0.1;
    for (int brute = 0; brute <= 1; brute++) {
        ck_assert_int_eq(find_rc(w, x, y, 4, h, 0.15, 0.5, brute), FIL_OK);
        const double bad_h[] = {0, -1, NAN, INFINITY}, bad_r[] = {0, -0.1, NAN};
        const double bad_e[] = {-1e-300, NAN};
        for (int k = 0; k < 4; k++)
            ck_assert_int_eq(find_rc(w, x, y, 4, bad_h[k], 0.15, 0.5, brute), FIL_EINVAL);
        for (int k = 0; k < 3; k++)
            ck_assert_int_eq(find_rc(w, x, y, 4, h, 0.15, bad_r[k], brute), FIL_EINVAL);
        for (int k = 0; k < 2; k++)
            ck_assert_int_eq(find_rc(w, x, y, 4, h, bad_e[k], 0.5, brute), FIL_EINVAL);
        const double bad_xy[] = {NAN, INFINITY, -INFINITY};
        for (int k = 0; k < 3; k++) {
            x[2] = bad_xy[k];
            ck_assert_int_eq(find_rc(w, x, y, 4, h, 0.15, 0.5, brute), FIL_EINVAL);
            x[2] = 0.2, y[3] = bad_xy[k];
            ck_assert_int_eq(find_rc(w, x, y, 4, h, 0.15, 0.5, brute), FIL_EINVAL);
            y[3] = 0;
        }
        ck_assert_int_eq(find_rc(w, NULL, y, 4, h, 0.15, 0.5, brute), FIL_EINVAL);
    }
    ck_assert_int_eq(find_rc(NULL, x, y, 4, h, 0.15, 0.5, 0), FIL_EINVAL);
    fil_contact_free(w);
    fil_contact_free(NULL);
}
END_TEST

START_TEST(test_few_stations)
{
    fil_contact *w = fil_contact_new(0);
    ck_assert_ptr_nonnull(w);
    int partner[2] = {7, 7};
    double x[2] = {0, 0.01}, y[2] = {0, 0}, dist[2], min_dist = 0;
    ck_assert_int_eq(fil_contact_find(w, NULL, NULL, 0, 0.5, 0, 1, NULL, NULL, &min_dist, NULL),
                     FIL_OK);
    ck_assert(isinf(min_dist));
    ck_assert_int_eq(fil_contact_find(w, x, y, 1, 0.5, 0, 1, partner, dist, &min_dist, NULL),
                     FIL_OK);
    ck_assert_int_eq(partner[0], -1);
    ck_assert(isinf(dist[0]) && isinf(min_dist));
    ck_assert_int_eq(fil_contact_find(w, x, y, 2, 0.5, 0.4, 1, partner, dist, NULL, NULL),
                     FIL_OK);
    ck_assert(partner[0] == 1 && partner[1] == 0 && dist[0] == 0.01 && dist[1] == 0.01);
    fil_contact_free(w);
}
END_TEST

/* Every station on one point: all distances tie at 0 and the partner is the
 * smallest index outside the exclusion. */
START_TEST(test_one_point)
{
    const size_t n = 4001;
    struct cloud c = cloud_new(n);
    for (size_t i = 0; i < n; i++) c.x[i] = c.y[i] = 0.5;
    double h = 1.0 / (double)(n - 1);
    struct found f = find_both(NULL, &c, h, 4 * EPS, 3 * EPS);
    size_t kmin = gap_allowed(h, 4 * EPS);
    for (size_t i = 0; i < n; i++) {
        ck_assert_int_eq(f.partner[i], i >= kmin ? 0 : (int)(i + kmin));
        ck_assert(f.dist[i] == 0);
    }
    ck_assert(f.min_dist == 0);
    found_free(&f);
    cloud_free(&c);
}
END_TEST

/* Stations spread over 1e12 (and a few near +-1e300, whose differences
 * overflow) with a radius of 1e-3: a grid over the bounding box would need
 * 1e30 cells. Planted pairs are the only contacts. */
START_TEST(test_huge_box)
{
    const size_t n = 2000;
    struct cloud c = random_cloud(n, 11, 1e12);
    c.x[5] = 1e300, c.x[1500] = -1e300, c.y[900] = 1e300;
    for (size_t i = 0; i < 10; i++) {
        c.x[1000 + i] = c.x[100 + i] + 1e-4;
        c.y[1000 + i] = c.y[100 + i];
    }
    struct found f = find_both(NULL, &c, 1.0 / (double)(n - 1), 4 * EPS, 1e-3);
    ck_assert_uint_eq(contacts(&f, n), 20);
    for (size_t i = 0; i < 10; i++) ck_assert_int_eq(f.partner[100 + i], (int)(1000 + i));
    found_free(&f);
    cloud_free(&c);
}
END_TEST

/* A workspace made for few stations grows for many and still serves few. */
START_TEST(test_workspace_reuse)
{
    fil_contact *w = fil_contact_new(10);
    ck_assert_ptr_nonnull(w);
    const size_t sizes[] = {51, 4001, 201, 2001, 51};
    size_t nl, first[6];
    for (size_t s = 0; s < 5; s++) {
        double h = 1.0 / (double)(sizes[s] - 1);
        struct cloud c = accordion(6, sizes[s], h, &nl, first);
        struct found f = find_both(w, &c, h, 4 * EPS, 3 * EPS);
        ck_assert(f.min_dist == 2 * EPS);
        found_free(&f);
        cloud_free(&c);
    }
    fil_contact_free(w);
}
END_TEST

/* ------------------------------------------------ the other side */

/* The other side's rule as stated (fil_internal.h): for i with partner j,
 * the nearest k within radius, |k - i| h and |k - j| h above exclude, with
 * (x_k - x_i).(x_j - x_i) < 0; ties to the smaller k. */
static void other_brute(const struct cloud *c, double h, double exclude, double radius,
                        const int *partner, int *other)
{
    for (size_t i = 0; i < c->n; i++) {
        other[i] = -1;
        int j = partner[i];
        if (j < 0) continue;
        double best = radius * radius, vx = c->x[j] - c->x[i], vy = c->y[j] - c->y[i];
        for (size_t k = 0; k < c->n; k++) {
            double di = fabs((double)k - (double)i), dj = fabs((double)k - (double)j);
            if (!(di * h > exclude) || !(dj * h > exclude)) continue;
            double dx = c->x[k] - c->x[i], dy = c->y[k] - c->y[i];
            if (!(dx * vx + dy * vy < 0.0)) continue;
            double d2 = dx * dx + dy * dy;
            if (d2 < best) {
                best = d2;
                other[i] = (int)k;
            }
        }
    }
}

/* fil_contact_find then fil_contact_find_other on c, against other_brute;
 * returns the other side's partners (the caller frees them). */
static int *other_both(const struct cloud *c, double h, double exclude, double radius,
                       size_t *found)
{
    struct found f = find_both(NULL, c, h, exclude, radius);
    int *fast = malloc(c->n * sizeof(int)), *slow = malloc(c->n * sizeof(int));
    ck_assert(fast && slow);
    fil_contact *w = fil_contact_new(c->n);
    ck_assert(w);
    fil_error err = {0};
    /* the tree of the search that found the partners is the one queried */
    ck_assert_int_eq(fil_contact_find(w, c->x, c->y, c->n, h, exclude, radius, f.partner, f.dist,
                                      NULL, &err),
                     FIL_OK);
    ck_assert_int_eq(fil_contact_find_other(w, c->x, c->y, c->n, h, exclude, radius, f.partner,
                                            fast),
                     FIL_OK);
    other_brute(c, h, exclude, radius, f.partner, slow);
    *found = 0;
    for (size_t i = 0; i < c->n; i++) {
        ck_assert_msg(fast[i] == slow[i], "n %zu station %zu: other %d, brute %d", c->n, i,
                      fast[i], slow[i]);
        *found += fast[i] >= 0;
    }
    fil_contact_free(w);
    found_free(&f);
    free(slow);
    return fast;
}

START_TEST(test_other_brute)
{
    size_t found;
    for (size_t s = 0; s < NSIZES; s++) {
        size_t n = SIZES[s];
        struct cloud c = random_cloud(n, 11 + s, 1);
        double h = 1.0 / (double)(n - 1), spacing = 1 / sqrt((double)n);
        free(other_both(&c, h, 4 * EPS, 4 * spacing, &found));
        ck_assert_uint_gt(found, 0);
        cloud_free(&c);
        /* a smooth random curve, folded on itself many times */
        uint64_t st = 77 + s;
        double a[6], phi[6];
        for (int k = 0; k < 6; k++) {
            a[k] = 14 * (2 * uniform(&st) - 1) / (k + 1);
            phi[k] = 2 * PI * uniform(&st);
        }
        c = cloud_new(n);
        for (size_t i = 1; i < n; i++) {
            double sm = ((double)i - 0.5) * h, th = 0;
            for (int k = 0; k < 6; k++) th += a[k] * sin((k + 1) * PI * sm + phi[k]);
            c.x[i] = c.x[i - 1] + h * cos(th);
            c.y[i] = c.y[i - 1] + h * sin(th);
        }
        free(other_both(&c, h, 4 * EPS, 4 * EPS, &found));
        cloud_free(&c);
    }
}
END_TEST

/* In the stacked accordion every station of an inner leg far from the turns
 * has its partner on the leg below and, on the other side, the station of
 * the leg above that faces it, at exactly g; the outer legs have nothing on
 * their other side. */
START_TEST(test_other_accordion)
{
    const int K = 6;
    for (size_t s = 1; s < NSIZES; s++) {
        size_t m = SIZES[s], nl, first[16];
        double g = 2 * EPS, h = 1.0 / (double)(m - 1);
        struct cloud c = accordion(K, m, h, &nl, first);
        size_t found;
        int *other = other_both(&c, h, 4 * EPS, 4 * EPS, &found);
        size_t checked = 0;
        for (int k = 0; k < K; k++)
            for (size_t q = 0; q <= nl; q++) {
                double xq = (double)q * h;
                if (xq < 2 * g || xq > (double)nl * h - 2 * g) continue;
                size_t i = first[k] + (k % 2 ? nl - q : q);
                if (k == 0 || k == K - 1) {
                    ck_assert_msg(other[i] == -1, "m %zu leg %d station %zu: other %d", m, k, i,
                                  other[i]);
                    continue;
                }
                size_t j = first[k + 1] + ((k + 1) % 2 ? nl - q : q);
                ck_assert_msg(other[i] == (int)j, "m %zu leg %d station %zu: other %d, not %zu", m,
                              k, i, other[i], j);
                double dx = c.x[j] - c.x[i], dy = c.y[j] - c.y[i];
                ck_assert(sqrt(dx * dx + dy * dy) == g);
                checked++;
            }
        ck_assert_uint_gt(checked, c.n / 4); /* four inner legs of six */
        free(other);
        cloud_free(&c);
    }
}
END_TEST

/* The barrier (barrier.c) on a hairpin whose legs are (2 + gap) epsilon
 * apart, with noise of `noise` epsilon across, and the search's partners on
 * both sides, as a run has them. */
static void barrier_hairpin(size_t M, double eps, double gap, double noise, unsigned seed,
                            double *X, double *Y, int *partner, int *other)
{
    const double h = 1.0 / (double)M, R = 0.5 * (2.0 + gap) * eps;
    const double straight = 0.5 * (1.0 - M_PI * R);
    srand(seed);
    for (size_t k = 0; k <= M; k++) {
        double s = k * h, n = noise * eps * (2.0 * rand() / (double)RAND_MAX - 1.0);
        if (s < straight) {
            X[k] = s - straight;
            Y[k] = -R - n;
        } else if (s > 1.0 - straight) {
            X[k] = (1.0 - straight) - s;
            Y[k] = R + n;
        } else {
            double a = (s - straight) / R - 0.5 * M_PI;
            X[k] = (R + n) * cos(a);
            Y[k] = (R + n) * sin(a);
        }
    }
    fil_contact *ws = fil_contact_new(M + 1);
    double *dist = malloc((M + 1) * sizeof *dist), min_d;
    ck_assert(ws && dist);
    ck_assert_int_eq(fil_contact_find(ws, X, Y, M + 1, h, FIL_CONTACT_RANGE * eps, 8.0 * eps,
                                      partner, dist, &min_d, NULL), FIL_OK);
    ck_assert_int_eq(fil_contact_find_other(ws, X, Y, M + 1, h, FIL_CONTACT_RANGE * eps,
                                            FIL_CONTACT_RANGE * eps, partner, other), FIL_OK);
    free(dist);
    fil_contact_free(ws);
}

/* The net force and torque of per-station forces minus (gx, gy), and the
 * largest station's force */
static void net_of(size_t M, const double *X, const double *Y, const double *gx,
                   const double *gy, double *force, double *torque, double *scale)
{
    double fx = 0, fy = 0;
    *torque = *scale = 0.0;
    for (size_t k = 0; k <= M; k++) {
        fx -= gx[k];
        fy -= gy[k];
        *torque -= X[k] * gy[k] - Y[k] * gx[k];
        *scale = fmax(*scale, hypot(gx[k], gy[k]));
    }
    *force = hypot(fx, fy);
}

/* The barrier's forces -grad E on a noisy hairpin sum to zero in force and
 * torque to rounding (every term depends on distances alone), and each
 * component is minus the central difference of the energy computed apart. */
START_TEST(test_barrier_conserves_and_is_a_gradient)
{
    enum { M = 400 };
    const double eps = 0.01, h = 1.0 / M;
    double X[M + 1], Y[M + 1], gx[M + 1], gy[M + 1];
    int partner[M + 1], other[M + 1];
    fil_barrier b;
    fil_barrier_init(&b, eps, 2500.0, 0.5, 0.0, h);
    for (unsigned seed = 1; seed <= 5; seed++) {
        barrier_hairpin(M, eps, 0.2, 0.1, seed, X, Y, partner, other);
        memset(gx, 0, sizeof gx);
        memset(gy, 0, sizeof gy);
        double E = fil_barrier_energy(&b, X, Y, M, h, partner, other, gx, gy);
        ck_assert_msg(isfinite(E) && E > 0.0, "seed %u: energy %g", seed, E);
        double net, torque, scale;
        net_of(M, X, Y, gx, gy, &net, &torque, &scale);
        ck_assert(scale > 0.0);
        ck_assert_msg(net < 1e-12 * scale * M, "seed %u: net force %g of %g", seed, net, scale);
        ck_assert_msg(fabs(torque) < 1e-12 * scale * M, "seed %u: torque %g", seed, torque);
        const double step = 1e-6 * eps;
        for (size_t k = 0; k <= M; k += 7)
            for (int c = 0; c < 2; c++) {
                double *v = c ? &Y[k] : &X[k], keep = *v;
                *v = keep + step;
                double up = fil_barrier_energy(&b, X, Y, M, h, partner, other, NULL, NULL);
                *v = keep - step;
                double down = fil_barrier_energy(&b, X, Y, M, h, partner, other, NULL, NULL);
                *v = keep;
                double fd = (up - down) / (2.0 * step), g = c ? gy[k] : gx[k];
                ck_assert_msg(fabs(fd - g) < 1e-6 * scale, "seed %u station %zu: %g against %g",
                              seed, k, g, fd);
            }
    }
}
END_TEST

/* Beside a straight strand the energy is the barrier of the distance to
 * the strand, kappa h b(d - 2 epsilon), exactly, wherever along the strand
 * the station stands: the segments' terms that the vertices' cancel leave
 * no ripple as the nearest point passes from one segment to the next. */
START_TEST(test_barrier_slides_without_ripple)
{
    enum { M = 400 };
    const double eps = 0.01, h = 1.0 / M, w = 0.5 * eps;
    double X[M + 1], Y[M + 1];
    int partner[M + 1], other[M + 1];
    fil_barrier b;
    fil_barrier_init(&b, eps, 2500.0, 0.5, 0.0, h);
    for (size_t k = 0; k <= M; k++) { /* station 10 above the strand 100..400 */
        X[k] = k * h;
        Y[k] = 0.0;
        partner[k] = other[k] = -1;
    }
    for (double d = 2.05; d < 2.5; d += 0.1)
        for (int q = 0; q <= 20; q++) {
            double along = 0.6 + q * h / 20.0;
            X[10] = along;
            Y[10] = d * eps;
            partner[10] = (int)lround(along / h);
            double E = fil_barrier_energy(&b, X, Y, M, h, partner, other, NULL, NULL);
            double u = (d - 2.0) * eps / w, exact = b.kappa * h * w * w * -(u - 1) * (u - 1) * log(u);
            ck_assert_msg(fabs(E - exact) < 1e-12 * exact, "d %g epsilon, offset %d/20: %.15g "
                          "against %.15g", d, q, E, exact);
        }
}
END_TEST

/* The step bound keeps every pair out of the core along the whole update:
 * random updates of the noisy hairpin, sampled at 200 points along the
 * part the bound allows, never bring a station within 2 epsilon of a
 * segment of its pieces; an update that moves the legs apart is allowed
 * whole. */
START_TEST(test_barrier_step_bound)
{
    enum { M = 400 };
    const double eps = 0.01, h = 1.0 / M;
    double X[M + 1], Y[M + 1], dX[M + 1], dY[M + 1], Xw[M + 1], Yw[M + 1];
    int partner[M + 1], other[M + 1];
    fil_barrier b;
    fil_barrier_init(&b, eps, 2500.0, 0.5, 0.0, h);
    barrier_hairpin(M, eps, 0.2, 0.1, 7, X, Y, partner, other);
    for (size_t k = 0; k <= M; k++) { /* apart: each leg away from the axis */
        dX[k] = 0.0;
        dY[k] = Y[k] > 0.0 ? 0.1 * eps : -0.1 * eps;
    }
    ck_assert(fil_barrier_step_bound(&b, X, Y, dX, dY, M, partner, other, Xw, Yw) == 1.0);
    int capped = 0;
    for (int trial = 0; trial < 20; trial++) {
        for (size_t k = 0; k <= M; k++) {
            dX[k] = 2.0 * eps * (2.0 * rand() / (double)RAND_MAX - 1.0);
            dY[k] = 2.0 * eps * (2.0 * rand() / (double)RAND_MAX - 1.0);
        }
        double a = fil_barrier_step_bound(&b, X, Y, dX, dY, M, partner, other, Xw, Yw);
        ck_assert(a >= 0.0 && a <= 1.0);
        capped += a < 1.0;
        for (int q = 1; q <= 200; q++) {
            double t = a * q / 200.0;
            for (size_t k = 0; k <= M; k++) {
                Xw[k] = X[k] + t * dX[k];
                Yw[k] = Y[k] + t * dY[k];
            }
            double E = fil_barrier_energy(&b, Xw, Yw, M, h, partner, other, NULL, NULL);
            ck_assert_msg(isfinite(E), "trial %d: inside the core at %g of the update (bound %g)",
                          trial, t, a);
        }
    }
    ck_assert_msg(capped > 0, "no random update was capped");
}
END_TEST

/* The lubrication (fil_barrier_drag) on the noisy hairpin at random
 * velocities: its forces sum to zero in force and torque (each pair's two
 * forces are opposite, along the line between them), it does negative work
 * (the power sum f.v is minus a sum of squares), and a rigid motion of the
 * whole hairpin (translation and rotation) meets no resistance. */
START_TEST(test_lubrication_conserves_and_dissipates)
{
    enum { M = 400 };
    const double eps = 0.01, h = 1.0 / M;
    double X[M + 1], Y[M + 1], VX[M + 1], VY[M + 1], gx[M + 1], gy[M + 1];
    int partner[M + 1], other[M + 1];
    fil_barrier b;
    fil_barrier_init(&b, eps, 2500.0, 0.5, 2.0, h);
    for (unsigned seed = 1; seed <= 5; seed++) {
        barrier_hairpin(M, eps, 0.3, 0.1, seed, X, Y, partner, other);
        for (size_t k = 0; k <= M; k++) {
            VX[k] = 2.0 * rand() / (double)RAND_MAX - 1.0;
            VY[k] = 2.0 * rand() / (double)RAND_MAX - 1.0;
        }
        memset(gx, 0, sizeof gx);
        memset(gy, 0, sizeof gy);
        fil_barrier_drag(&b, X, Y, VX, VY, M, h, partner, other, gx, gy);
        double net, torque, scale, power = 0.0;
        net_of(M, X, Y, gx, gy, &net, &torque, &scale);
        for (size_t k = 0; k <= M; k++) power -= gx[k] * VX[k] + gy[k] * VY[k];
        ck_assert_msg(scale > 0.0, "seed %u: no pair within the lubrication's range", seed);
        ck_assert_msg(net < 1e-12 * scale * M, "seed %u: net force %g of %g", seed, net, scale);
        ck_assert_msg(fabs(torque) < 1e-12 * scale * M, "seed %u: torque %g", seed, torque);
        ck_assert_msg(power < 0.0, "seed %u: the drag's power %g", seed, power);
        const double ux = 0.3, uy = -0.7, spin = 5.0; /* a rigid motion about (0.1, 0.2) */
        for (size_t k = 0; k <= M; k++) {
            VX[k] = ux - spin * (Y[k] - 0.2);
            VY[k] = uy + spin * (X[k] - 0.1);
        }
        double rigid = 0.0;
        memset(gx, 0, sizeof gx);
        memset(gy, 0, sizeof gy);
        fil_barrier_drag(&b, X, Y, VX, VY, M, h, partner, other, gx, gy);
        for (size_t k = 0; k <= M; k++) rigid = fmax(rigid, hypot(gx[k], gy[k]));
        ck_assert_msg(rigid < 1e-12 * scale, "seed %u: a rigid motion met %g (the random %g)",
                      seed, rigid, scale);
    }
}
END_TEST

/* Two straight parallel strands at gap g closing at relative speed u: each
 * meets c (epsilon/g)^(3/2) (1 - g/epsilon)^2 u per length against the
 * motion (docs/model.md, "Lubrication"), and nothing beyond g = epsilon. */
START_TEST(test_lubrication_parallel_strands)
{
    enum { M = 400 };
    const double eps = 0.01, h = 1.0 / M, c = 3.0, u = 0.8;
    double X[M + 1], Y[M + 1], VX[M + 1], VY[M + 1], gx[M + 1], gy[M + 1];
    int partner[M + 1], other[M + 1];
    fil_barrier b;
    fil_barrier_init(&b, eps, 2500.0, 0.5, c, h);
    const double gaps[] = {0.05, 0.2, 0.5, 0.9, 1.1};
    for (size_t q = 0; q < sizeof gaps / sizeof *gaps; q++) {
        /* stations 0..200 along y = 0 and 201..400 back along y = d, moving
         * together at u; pairs only across, the search's partner the
         * station opposite */
        const double d = (2.0 + gaps[q]) * eps;
        for (size_t k = 0; k <= M; k++) {
            int top = k > M / 2;
            X[k] = top ? (double)(M - k) * h : (double)k * h;
            Y[k] = top ? d : 0.0;
            VX[k] = 0.0;
            VY[k] = top ? -0.5 * u : 0.5 * u;
            partner[k] = 2 * k == M ? -1 : (int)(M - k); /* the station opposite */
            other[k] = -1;
        }
        memset(gx, 0, sizeof gx);
        memset(gy, 0, sizeof gy);
        fil_barrier_drag(&b, X, Y, VX, VY, M, h, partner, other, gx, gy);
        const double g = gaps[q];
        const double expect = g < 1.0 ? c * pow(1.0 / g, 1.5) * (1.0 - g) * (1.0 - g) * u : 0.0;
        /* the bottom strand's stations 50..150, away from the ends and the
         * fold: the force per length there, -g/h */
        for (size_t k = 50; k <= 150; k++) {
            double per_length = gy[k] / h; /* minus the force: it pushes the strand back */
            ck_assert_msg(fabs(per_length - expect) <= 1e-12 * (expect + 1.0) &&
                              fabs(gx[k]) < 1e-12 * (expect + 1.0),
                          "gap %g epsilon, station %zu: %.15g against %.15g", g, k, per_length,
                          expect);
        }
    }
}
END_TEST

/* An end's push on the other strand (implicit.c) is spread over stations
 * by fil_spread_shares: the shares sum to one wherever the point lies, so
 * the strand takes the whole reaction, also where the spread runs past
 * station 0 or M (it dropped up to a third there); in the interior they
 * are the weights (1 - x^2)^2 themselves, symmetric about the point. */
START_TEST(test_spread_shares_take_the_whole_reaction)
{
    enum { M = 100 };
    double share[M + 1];
    long lo;
    const double width = 2.5, points[] = {0.0, 0.2, 1.7, 50.0, 50.3, 98.4, 99.6, 100.0};
    for (size_t q = 0; q < sizeof points / sizeof *points; q++) {
        const double at = points[q];
        int n = fil_spread_shares(at, width, M, &lo, share);
        ck_assert(n > 0 && lo >= 0 && lo + n - 1 <= M);
        double sum = 0.0;
        for (int k = 0; k < n; k++) {
            double x = ((double)(lo + k) - at) / width, v = 1.0 - x * x;
            ck_assert_msg(share[k] > 0.0 && fabs(x) < 1.0, "at %g: station %ld", at, lo + k);
            /* each share in proportion to its weight */
            ck_assert(fabs(share[k] / share[0] - v * v / pow(1.0 - pow((lo - at) / width, 2), 2)) <
                      1e-12 * share[k] / share[0]);
            sum += share[k];
        }
        ck_assert_msg(fabs(sum - 1.0) < 1e-14, "at %g: the shares sum to %.17g", at, sum);
    }
    ck_assert_int_eq(fil_spread_shares(50.0, width, M, &lo, share), 5);
    ck_assert(lo == 48 && share[0] == share[4] && share[1] == share[3]);
}
END_TEST

Suite *contact_suite(void)
{
    Suite *s = suite_create("contact");
    TCase *agree_tc = tcase_create("brute force");
    tcase_add_test(agree_tc, test_random_clouds);
    tcase_add_test(agree_tc, test_lattice_ties);
    tcase_add_test(agree_tc, test_smooth_curves);
    suite_add_tcase(s, agree_tc);
    TCase *shapes = tcase_create("analytic shapes");
    tcase_add_test(shapes, test_hairpin);
    tcase_add_test(shapes, test_accordion);
    tcase_add_test(shapes, test_circle_closure);
    suite_add_tcase(s, shapes);
    TCase *rules = tcase_create("rules and input");
    tcase_add_test(rules, test_exclusion_boundary);
    tcase_add_test(rules, test_bad_input);
    tcase_add_test(rules, test_few_stations);
    tcase_add_test(rules, test_one_point);
    tcase_add_test(rules, test_huge_box);
    tcase_add_test(rules, test_workspace_reuse);
    tcase_add_test(rules, test_spread_shares_take_the_whole_reaction);
    suite_add_tcase(s, rules);
    TCase *other = tcase_create("the other side");
    tcase_add_test(other, test_other_brute);
    tcase_add_test(other, test_other_accordion);
    suite_add_tcase(s, other);
    TCase *barrier = tcase_create("the barrier");
    tcase_add_test(barrier, test_barrier_conserves_and_is_a_gradient);
    tcase_add_test(barrier, test_barrier_slides_without_ripple);
    tcase_add_test(barrier, test_barrier_step_bound);
    tcase_add_test(barrier, test_lubrication_conserves_and_dissipates);
    tcase_add_test(barrier, test_lubrication_parallel_strands);
    suite_add_tcase(s, barrier);
    return s;
}
