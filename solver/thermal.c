/* Thermal noise (docs/model.md, "Thermal noise"): the random force of a
 * step, which balances the drag at temperature kT. The implicit step
 * (implicit.c) adds it to the force density its tension rows project,
 * beside the barrier's. */
#include "fil_internal.h"

#include <Random123/philox.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* The generator's counter holds (step, station, purpose, 0): the random
 * force is purpose 0. */
#define PURPOSE_FORCE 0

void fil_thermal_normals(long seed, long replica, long step, size_t station, double g[2])
{
    philox4x64_ctr_t c = {{(uint64_t)step, (uint64_t)station, PURPOSE_FORCE, 0}};
    philox4x64_key_t k = {{(uint64_t)seed, (uint64_t)replica}};
    philox4x64_ctr_t r = philox4x64(c, k);
    /* 53-bit uniforms, u1 in (0, 1] for the logarithm; Box-Muller */
    double u1 = ((double)(r.v[0] >> 11) + 1.0) * 0x1p-53, u2 = (double)(r.v[1] >> 11) * 0x1p-53;
    double rad = sqrt(-2.0 * log(u1)), phi = 2.0 * M_PI * u2;
    g[0] = rad * cos(phi);
    g[1] = rad * sin(phi);
}

void fil_thermal_force(fil_sim *sim, double dt)
{
    const size_t M = sim->M;
    /* the drag of station i is h w_i (unit drag per length, eq. filpos, by
     * the trapezoidal weights w_i: 1/2 at the ends), so its random force
     * sqrt(2 kT h w_i/dt) W is, per h, sqrt(w_i) sqrt(2 kT/(h dt)) W; the
     * model's drag is isotropic, the same along and across the tangent. The
     * end stations carry theirs too: the implicit step hands their share to
     * the stations that place them (fil_thermal_slaving) */
    const double amp = sqrt(2.0 * sim->kT / (sim->h * dt));
    for (size_t i = 0; i <= M; i++) {
        double g[2], a = (i == 0 || i == M) ? amp * M_SQRT1_2 : amp;
        fil_thermal_normals(sim->seed, sim->replica, sim->step, i, g);
        sim->thermal_x[i] = a * g[0];
        sim->thermal_y[i] = a * g[1];
    }
}

void fil_thermal_slaving(const fil_fd *fd, double E[2][3])
{
    /* x_ss(0) = 0 on stations 0..3 and x_sss(0) = b on 0..4 solved for
     * x_0 and x_1 (b, the end force's part, does not depend on x_2..x_4 at
     * a fixed tangent) */
    const double *w2 = fd->edge[2][0], *w3 = fd->edge[3][0];
    const double det = w2[0] * w3[1] - w2[1] * w3[0];
    for (int k = 0; k < 3; k++) {
        double r2 = k < 2 ? -w2[k + 2] : 0.0, r3 = -w3[k + 2];
        E[0][k] = (w3[1] * r2 - w2[1] * r3) / det;
        E[1][k] = (w2[0] * r3 - w3[0] * r2) / det;
    }
}
