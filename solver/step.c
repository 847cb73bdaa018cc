/* One step of a run, in GSL's parts: the step size from the limits in force
 * (step control: the scene's step, the physical and contact times, growth
 * from the last step, the tension time, the PI controller), the arc-length
 * penalty that follows it, the stepper (IMEX or implicit) and the error
 * control's verdict on the candidate (evolve). run.c is the driver. */
#include "fil_internal.h"

#include <math.h>
#include <string.h>

/* Step growth per step: a fixed step recovers from the contact limit by at
 * most FIXED_GROWTH, the error control by at most CONTROL_GROWTH; both are
 * inside the zero-stability bound 1 + sqrt(2) of variable-step BDF2, and the
 * smaller one keeps the fixed presets' steps as they were measured. */
#define FIXED_GROWTH 1.2
#define CONTROL_GROWTH 1.5

/* The error controller (resolution.tol): a PI controller on E = (local
 * error) / tol with the exponents of Gustafsson's (0.7 and 0.4 over the
 * order of the local error, 3), a safety factor, a step cut by at most
 * CONTROL_SHRINK on rejection, and no growth right after one. */
#define CONTROL_SAFETY 0.9
#define CONTROL_SHRINK 0.2
#define CONTROL_ALPHA (0.7 / 3.0)
#define CONTROL_BETA (0.4 / 3.0)
/* the error control starts from this fraction of the largest step: the two
 * first steps (backward Euler, then BDF2 without a predictor) have no
 * estimate, and CONTROL_GROWTH reaches the largest step in 17 steps */
#define CONTROL_FIRST 1e-3

/* Its state is fil_loop's E_prev and after_reject. */
double fil_control_accept(fil_loop *c, double h, double E)
{
    E = fmax(E, 1e-10); /* an exact step gives no information on the next */
    double fac = CONTROL_SAFETY * pow(E, -CONTROL_ALPHA) * pow(c->E_prev, CONTROL_BETA);
    fac = fmin(fmax(fac, CONTROL_SHRINK), c->after_reject ? 1.0 : CONTROL_GROWTH);
    c->E_prev = E;
    c->after_reject = 0;
    return h * fac;
}

double fil_control_reject(fil_loop *c, double h, double E)
{
    c->after_reject = 1;
    double fac = E > 1.0 ? CONTROL_SAFETY * pow(E, -1.0 / 3.0) : CONTROL_SHRINK;
    return h * fmax(fac, CONTROL_SHRINK);
}

/* The step near contact (appendix A: "the timestep size is decreased"): the
 * regularised contact force is explicit and stiff, rate r = sim->contact_rate,
 * so dt <= scene.contact_step / r. It bounds every step, fixed or error
 * controlled. */
static double contact_step(const fil_sim *sim, const fil_scene *sc)
{
    return sim->contact_rate > 0 ? sc->contact_step / sim->contact_rate : INFINITY;
}

/* The scene's step, capped at a fifth of the fastest physical time: the
 * growth time 1/sigma* of the most unstable mode (eq. dispersion at F = 0,
 * the worst case) and the tension time 1/|T|^2 with |T| <= F + Omega/2 (a
 * boundary layer of width |T|^-1/2 turns on the bending time of its width,
 * |T|^-2). The tension and the end conditions are explicit in time: a step
 * longer than these tore the filament (F = 1e4 at dt = 2e-8, Omega = 2e4 at
 * 1e-8). */
#define PHYSICAL_STEP_FRACTION 0.2
static double physical_step(const fil_scene *sc)
{
    double rate = 0.0, Fmax = 0.0;
    fil_linear lin;
    if (sc->omega > 0 && fil_linear_analyse(sc->omega, 0.0, &lin, NULL) == FIL_OK && lin.unstable)
        rate = lin.sigma_star;
    for (int i = 0; i < sc->force.n; i++)
        if (sc->force.force[i] > Fmax) Fmax = sc->force.force[i];
    double T = Fmax + 0.5 * sc->omega;
    if (T * T > rate) rate = T * T;
    double cap = rate > 0 ? PHYSICAL_STEP_FRACTION / rate : INFINITY;
    return sc->dt < cap ? sc->dt : cap;
}

/* The step also resolves the tension time 1/|T|^2 of the tension the
 * filament has, which the scale F + Omega/2 of physical_step misses where
 * the shape itself makes it: a tight bend (T = 4600 on Fig. 5c's hairpin of
 * gap 0.1, 2e4 at gap 0.025; the hairpin of gap 0.05 tore at its first step
 * of 2e-8, the one of gap 0.1 stretched by 6%, 2.3% with this cap). */
double fil_step_tension_time(const fil_sim *sim)
{
    /* a comparison, not fmax: GCC keeps fmax a library call for its NaN
     * rule, 7% of a step in contact; a NaN tension is caught after the step */
    double T_max = 0.0;
    for (size_t i = 0; i <= sim->M; i++) {
        double a = fabs(sim->T[i]);
        if (a > T_max) T_max = a;
    }
    return T_max > 0 ? PHYSICAL_STEP_FRACTION / (T_max * T_max) : INFINITY;
}

/* With the barrier, after Newton failed at a step h, steps stay below
 * NEWTON_BACKOFF h and grow back by NEWTON_REGROW an accepted step: the
 * error control, growing by 1.5 a step, was back at the failing step within
 * four, and at rest on the grid h = epsilon/8 Newton failed every five to
 * ten steps. Fig. 5a at standard with the certified stop, refine 8: 84
 * failures in 616 steps and 112 s without, 18 in 542 and 51 s at (0.7,
 * 1.02), 11 in 564 at (0.5, 1.02), 10 in 605 and 35 s at (0.7, 1.01); at
 * refine 4, 4 in 527 against 5 in 303. The rule fails less (6 in 2117
 * steps on Fig. 5a) and the memory held its steps down after each contact
 * event: 6606 steps and 6.8 s against 2117 and 2.3 s, so it has none. */
#define NEWTON_BACKOFF 0.7
#define NEWTON_REGROW 1.01

static int implicit_run(const fil_scene *sc) { return sc->integrator == FIL_INTEGRATOR_IMPLICIT; }

double fil_step_base(const fil_scene *sc, double trace_dt)
{
    /* the implicit step has no stability bound: the error control and the
     * trace interval bound it */
    return implicit_run(sc) ? fmin(sc->dt, trace_dt) : physical_step(sc);
}

void fil_step_start(const fil_scene *sc, fil_loop *lp, double dt_base)
{
    lp->E_prev = 1.0;
    /* h_limit: the step the limits allow, the scene's step shortened near
     * contact; the penalty follows it. h: the step taken, h_limit or, under
     * error control, shorter. */
    lp->h = lp->h_limit_prev = dt_base;
    lp->h_tension = lp->h_newton = INFINITY;
    lp->h_want = sc->tol > 0 && sc->kT == 0.0 ? CONTROL_FIRST * dt_base : INFINITY;
}

void fil_step_limits(const fil_scene *sc, const fil_sim *sim, fil_loop *lp, double dt_base,
                     fil_step_size *s)
{
    const int implicit = implicit_run(sc);
    double h_limit = fmin(fmin(dt_base, implicit ? INFINITY : contact_step(sim, sc)),
                          FIXED_GROWTH * lp->h_limit_prev);
    /* the tension cap grows back as the step limits do, not at once; at
     * fixed steps the penalty follows it like the other limits, under error
     * control it does not: beta jumping with the tension from step to step
     * read as error (3% of the steps rejected) */
    lp->h_tension = implicit ? INFINITY : fmin(fil_step_tension_time(sim), FIXED_GROWTH * lp->h_tension);
    if (sc->tol == 0) h_limit = fmin(h_limit, lp->h_tension);
    /* In contact the error control stands aside: the zipped strands' chatter
     * keeps the estimate near the step's own displacement at any step, so
     * control would only shrink the step (docs/tradeoff.md). The step the
     * control wanted grows back from the last one taken. */
    /* A noisy run's step is fixed: a step refused after its noise was seen
     * biases the ensemble (docs/model.md, "Thermal noise") */
    s->controlled = sc->tol > 0 && sc->kT == 0.0 && (implicit || sim->contact_active == 0);
    s->h_limit = h_limit;
    s->h = lp->h = fmin(fmin(fmin(lp->h_want, h_limit), lp->h_tension), lp->h_newton);
}

void fil_step_land(const fil_scene *sc, const fil_sim *sim, fil_loop *lp, fil_step_size *s)
{
    /* an implicit step ends with the probe's kick, which is explicit, on its
     * end exactly, and a step that would end within 1e-6 of a step short of
     * it lands there too: a step of the kick's 5e-6 left ended 4e-19
     * (rounding) below it, with the kick still on, the next step was that
     * sliver and the controller, growing from it, could not reach the step
     * floor again (the default grid's hairpin at Omega = 3000, F = 0,
     * t = 2.69e-3) */
    const double until = sim->kick.until;
    if (implicit_run(sc) && sim->t < until && until - sim->t <= s->h * (1.0 + 1e-6)) {
        s->h = until - sim->t;
        while (sim->t + s->h < until) s->h = nextafter(s->h, INFINITY);
    }
    /* land on t_end, without leaving a sliver of rounding for one more step */
    if (s->h >= (sc->t_end - sim->t) * (1.0 - 1e-6)) s->h = lp->h = sc->t_end - sim->t;
}

/* The IMEX step's beta for a step under the limits' h_limit: a step
 * shortened near contact keeps beta h, the penalty's relaxation per step,
 * and in contact raises it to FIL_BETA_DT; the error control's shorter steps
 * keep beta. */
static double penalty(const fil_scene *sc, const fil_sim *sim, double h_limit)
{
    double beta_dt = sc->beta * sc->dt;
    if (fil_sim_in_contact(sim) && beta_dt < FIL_BETA_DT) beta_dt = FIL_BETA_DT;
    return beta_dt / h_limit;
}

/* The error control's verdict on the candidate of a step h: whether it is
 * accepted, and the step it wants next. The first two steps have no
 * estimate; they grow the wish as a fixed step would. */
static int control(const fil_scene *sc, const fil_sim *sim, fil_loop *lp, fil_result *r,
                   const fil_step_size *s)
{
    if (s->controlled && sim->history >= 2) {
        double E = fil_sim_local_error(sim, lp->x2, lp->y2, lp->dt2, s->h) / sc->tol;
        if (!(E <= 1.0)) {
            r->steps_rejected++;
            lp->h_want = fil_control_reject(lp, s->h, E);
            return 0;
        }
        lp->h_want = fil_control_accept(lp, s->h, E);
    } else if (sc->tol > 0 && sim->history >= 2) {
        lp->h_want = CONTROL_GROWTH * s->h;
    }
    return 1;
}

int fil_step_try(const fil_scene *sc, fil_sim *sim, fil_loop *lp, fil_result *r,
                 const fil_step_size *s, int *accepted, fil_error *err)
{
    *accepted = 0;
    int rc;
    if (implicit_run(sc)) {
        int converged;
        rc = fil_implicit_solve(sim, s->h, sc->tol, &converged, err);
        if (rc) return rc;
        if (!converged) {
            r->steps_rejected++;
            r->newton_failures++;
            lp->h_want = fil_control_reject(lp, s->h, NAN);
            if (sim->contact_barrier) lp->h_newton = NEWTON_BACKOFF * s->h;
            return FIL_OK;
        }
        lp->h_newton *= NEWTON_REGROW;
    } else {
        sim->beta = penalty(sc, sim, s->h_limit);
        rc = fil_sim_solve(sim, s->h, err);
        if (rc) return rc;
    }
    *accepted = control(sc, sim, lp, r, s);
    return FIL_OK;
}

void fil_step_commit(fil_sim *sim, fil_loop *lp, const fil_step_size *s)
{
    /* x^{n-1} becomes the error estimate's x^{n-2} */
    memcpy(lp->x2, sim->xo, (sim->M + 1) * sizeof(double));
    memcpy(lp->y2, sim->yo, (sim->M + 1) * sizeof(double));
    lp->dt2 = sim->dt_prev;
    fil_sim_commit(sim, s->h);
    lp->h_limit_prev = s->h_limit;
}
