/* Archetypes of the shape classes, for the tests and the figures of
 * docs/shapes.md: each is a chain of straight pieces and circular arcs of
 * total length 1 at filament radius epsilon = 0.01, integrated exactly, so a
 * contact gap of 2 epsilon is exactly 0.02. */
#include "cat.h"

#include <math.h>
#include <stdlib.h>

#define PI 3.14159265358979323846
#define EPS 0.01
#define GAP (2 * EPS)  /* zipped strands touch at twice the radius */
#define MAXP 16

typedef struct piece {
    double len, kappa;
} piece;

typedef struct chain {
    piece p[MAXP];
    int n;
} chain;

static void add(chain *c, double len, double kappa) { c->p[c->n++] = (piece){len, kappa}; }

/* A teardrop head between two strands `gap` apart, entered heading along the
 * left strand: a bulge outward of radius r, a turn of radius R round the
 * head, a bulge back. The bulge angle makes the head's centre lie on the
 * axis between the strands: cos(alpha) (R + r) = gap / 2 + r. */
static void head(chain *c, double gap, double r, double R)
{
    double alpha = acos((gap / 2 + r) / (R + r));
    add(c, r * alpha, 1 / r);
    add(c, R * (PI + 2 * alpha), -1 / R);
    add(c, r * alpha, 1 / r);
}

static double chain_length(const chain *c)
{
    double L = 0;
    for (int i = 0; i < c->n; i++) L += c->p[i].len;
    return L;
}

/* Pieces in `c` of known length plus two equal straight legs (at the ends)
 * that bring the total to 1. */
static void with_legs(chain *c)
{
    double leg = (1 - chain_length(c)) / 2;
    for (int i = c->n; i > 0; i--) c->p[i] = c->p[i - 1];
    c->p[0] = (piece){leg, 0};
    c->n++;
    add(c, leg, 0);
}

static void build(enum cat_class cls, chain *c, double *heading)
{
    c->n = 0;
    *heading = 0;
    switch (cls) {
    case CAT_STRAIGHT: add(c, 1, 0); break;
    case CAT_ARC: add(c, 1, 1.6); break;
    case CAT_WAVY: /* five half-waves turning 1.2 rad each, started at a crest */
        *heading = 0.6;
        for (int i = 0; i < 5; i++) add(c, 0.2, (i % 2 ? 6 : -6));
        break;
    case CAT_HAIRPIN: /* legs 0.2 apart: ten contact distances */
        add(c, PI * 0.1, 1 / 0.1);
        with_legs(c);
        break;
    case CAT_NEEDLE: /* legs zipped at 2 epsilon, the eye a half-turn */
        add(c, PI * EPS, 1 / EPS);
        with_legs(c);
        break;
    case CAT_RACQUET:
        head(c, GAP, 0.02, 0.06);
        with_legs(c);
        break;
    case CAT_LOOP: { /* an omega: a head on a short zipped neck, feet spread */
        double foot = 0.04, neck = 0.04;
        add(c, foot * PI / 2, 1 / foot);
        add(c, neck, 0);
        head(c, GAP, 0.02, 0.06);
        add(c, neck, 0);
        add(c, foot * PI / 2, 1 / foot);
        with_legs(c);
        break;
    }
    case CAT_ACCORDION: { /* five strands, four tight folds turning alternately */
        double strand = (1 - 4 * PI * EPS) / 5;
        for (int i = 0; i < 4; i++) {
            add(c, strand, 0);
            add(c, PI * EPS, (i % 2 ? -1 : 1) / EPS);
        }
        add(c, strand, 0);
        break;
    }
    case CAT_OTHER:
    case CAT_NCLASSES: break;
    }
}

int cat_archetype(enum cat_class cls, size_t n, double **x, double **y, cat_error *err)
{
    chain c;
    double th;
    if ((unsigned)cls >= CAT_OTHER)
        return cat_error_set(err, CAT_EINVAL, "class: %d has no archetype", (int)cls);
    if (n < 3) return cat_error_set(err, CAT_EINVAL, "n: %zu stations, at least 3 needed", n);
    build(cls, &c, &th);
    *x = malloc(n * sizeof **x);
    *y = malloc(n * sizeof **y);
    if (!*x || !*y) {
        free(*x), free(*y);
        return cat_error_set(err, CAT_ENOMEM, "out of memory (%zu stations)", n);
    }
    double L = chain_length(&c), px = 0, py = 0, s0 = 0;
    int k = 0;
    for (size_t i = 0; i < n; i++) {
        double s = L * (double)i / (double)(n - 1);
        /* Move the turtle to the start of the piece holding s. */
        while (k < c.n - 1 && s > s0 + c.p[k].len) {
            double l = c.p[k].len, q = c.p[k].kappa;
            px += q ? (sin(th + q * l) - sin(th)) / q : l * cos(th);
            py += q ? (cos(th) - cos(th + q * l)) / q : l * sin(th);
            th += q * l;
            s0 += l;
            k++;
        }
        double u = s - s0, q = c.p[k].kappa;
        (*x)[i] = px + (q ? (sin(th + q * u) - sin(th)) / q : u * cos(th));
        (*y)[i] = py + (q ? (cos(th) - cos(th + q * u)) / q : u * sin(th));
    }
    return CAT_OK;
}
