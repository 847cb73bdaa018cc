/* The free ends' conditions (eqs. bcs0-bcs3) as both time steps write them:
 * the rows at stations 0, 1, M-1 and M replace the equation of motion there
 * by one-sided stencils (imex.c's band, implicit.c's residual), and an end
 * force enters through its part normal to the end's tangent. */
#include "fil_internal.h"

#include <math.h>

/* The end rows are scaled to the size of the interior rows: LU with partial
 * pivoting is backward stable relative to the whole matrix, so rows left at
 * O(1) beside O(h^-4) ones would be solved with a relative error of
 * eps h^-4 (1e-5 at M = 600), enough to tear the ends off. */
double fil_end_row_scale(const fil_sim *sim, int m, double a0)
{
    return (a0 + 6.0 / pow(sim->h, 4)) * pow(sim->h, m);
}

void fil_end_normal(double tx, double ty, const double e[2], double F, double out[2])
{
    double len = hypot(tx, ty);
    tx /= len;
    ty /= len;
    double te = tx * e[0] + ty * e[1];
    out[0] = F * (e[0] - te * tx);
    out[1] = F * (e[1] - te * ty);
}
