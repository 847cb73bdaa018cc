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
    /* the drag of station i is h (unit drag per length, eq. filpos), so its
     * random force sqrt(2 kT h/dt) W is the density sqrt(2 kT/(h dt)) W;
     * the model's drag is isotropic, the same along and across the tangent */
    const double amp = sqrt(2.0 * sim->kT / (sim->h * dt));
    memset(sim->thermal_x, 0, (M + 1) * sizeof(double));
    memset(sim->thermal_y, 0, (M + 1) * sizeof(double));
    /* stations 0, 1, M-1 and M are placed by the end conditions, not moved
     * by forces: the drag, and so the noise, is on the others */
    for (size_t i = 2; i + 2 <= M; i++) {
        double g[2];
        fil_thermal_normals(sim->seed, sim->replica, sim->step, i, g);
        sim->thermal_x[i] = amp * g[0];
        sim->thermal_y[i] = amp * g[1];
    }
}
