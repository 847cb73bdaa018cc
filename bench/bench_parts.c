/* Each part of a step and of a trace point, CPU time per call at M = 600,
 * 2000, 4000, 8000 in one run, in the folded state of a long filament (a
 * 10-leg accordion at 3 epsilon (zipped within the contact range),
 * delta = epsilon = 2e-3, Omega = 3e4,
 * the implicit step of the standard preset), with each part's ratio to one
 * kernel call of the same run:
 *   kernel    fil_kernel_apply as the solver calls it: the direct sum or the
 *             tree, whichever its cost model picks (solver/tree.c)
 *   direct    fil_kernel_apply with the direct sum forced
 *   energy    fil_kernel_log_energy, every trace point; its plain loop
 *             (fil_kernel_log_energy_direct) once, for the speed-up, and
 *             their relative disagreement
 *   contact   fil_contact_find with the solver's arguments (sim.c), a search
 *   newton    fil_implicit_solve: the implicit step's Newton iterations
 *             (Jacobian when it forms one, sparse LU, residuals), the
 *             candidate only, on the same state
 *   step      a whole step as run.c takes it: fil_implicit_solve, then
 *             fil_sim_commit (the forces at the new state: the kernel, the
 *             contact search when the margin is used up, the tension)
 *   imex      a whole IMEX step (fil_sim_step: the band LU of its
 *             operator, which a run redoes as the step changes, its solve,
 *             and the commit's forces) on the same accordion, at the step
 *             a run takes in contact (imex_step) and beta = FIL_BETA_DT/dt
 * Newton and the step are means over all their calls, which a Jacobian
 * formed now and then makes uneven; the others the best batch.
 * at a fixed step dt = 1e-8, or its largest half that Newton converges at
 * from the state. Times are the best of ten interleaved
 * rounds (five at M = 8000). Plain text on stdout; exit 1 if the energies
 * disagree beyond 1e-12 or a Newton solve fails. */
#include "bench.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static const double TOLERANCE = 1e-12; /* relative, as tests/test_solver.c */
static const double EPS = 2e-3;        /* delta = epsilon of the long filaments' scenes */
/* ... on grids fine enough for it in contact, h <= epsilon/4 (the refine
 * rule, docs/scene.md): at M = 600 the accordion zipped at 2e-3 has bends
 * of 4 stations and Newton converged at no step down to 1e-12, so M = 600
 * takes epsilon = 4/M */
static double eps_at(size_t M) { return fmax(EPS, 4.0 / (double)M); }
static const double DT = 1e-8; /* the largest step (below) */
enum { LEGS = 10, WARMUP = 60 };

static void die(const char *what, const fil_error *err)
{
    fprintf(stderr, "bench_parts: %s%s%s\n", what, err ? ": " : "", err ? err->msg : "");
    exit(1);
}

typedef struct state {
    size_t M;
    fil_sim sim, imex;
    fil_contact *contact;
    double *x, *y, *Kx, *Ky, *dist;
    int *partner;
    double energy; /* the last fil_kernel_log_energy */
    double dt;     /* the step */
    double imex_dt; /* the IMEX step's last step */
    double contact_step; /* the IMEX scene's */
    double spent[2]; /* newton, step: CPU time over every call */
    long calls[2], solves;
    double eps;    /* delta = epsilon */
} state;

enum part { KERNEL, DIRECT, ENERGY, CONTACT, NEWTON, STEP, IMEX, NPARTS };

static int newton(fil_sim *sim, double dt)
{
    fil_error err;
    int converged;
    if (fil_implicit_solve(sim, dt, 1e-5, &converged, &err)) die("newton", &err);
    return converged;
}

/* The IMEX step in contact, as step.c bounds it: by the contact limit
 * (the scene's contact_step over the contact force's rate), by the tension
 * time and by growth of at most 1.2 a step; its penalty follows the step. */
static void imex_step(fil_sim *sim, double contact_step, double *dt)
{
    fil_error err;
    *dt = fmin(fmin(DT, contact_step / sim->contact_rate),
               fmin(fil_step_tension_time(sim), 1.2 * *dt));
    sim->beta = FIL_BETA_DT / *dt;
    if (fil_sim_step(sim, *dt, &err)) die("imex", &err);
}

static void call(void *arg, int which)
{
    state *p = arg;
    fil_sim *sim = &p->sim;
    fil_kernel *k = &sim->kernel;
    fil_error err;
    switch ((enum part)which) {
    case KERNEL:
    case DIRECT:
        k->sum = which == DIRECT ? FIL_KERNEL_SUM_DIRECT : FIL_KERNEL_SUM_AUTO;
        fil_kernel_apply(k, sim->x, sim->y, sim->xs, sim->ys, sim->xss, sim->yss, p->Kx, p->Ky);
        k->sum = FIL_KERNEL_SUM_AUTO;
        break;
    case ENERGY: p->energy = fil_kernel_log_energy(k, sim->x, sim->y, sim->xs, sim->ys); break;
    case CONTACT:
        /* sim.c's search: partners beyond FIL_CONTACT_RANGE epsilon of arc
         * length, within its CONTACT_REACH = 8 epsilon */
        if (fil_contact_find(p->contact, sim->x, sim->y, p->M + 1, 1.0 / (double)p->M,
                             FIL_CONTACT_RANGE * p->eps, 8 * p->eps, p->partner, p->dist, NULL, &err))
            die("contact", &err);
        break;
    case NEWTON:
    case STEP: {
        /* a failed solve is part of the cost, as in a run */
        double t0 = bench_now();
        while (p->solves++, !newton(sim, p->dt))
            if ((p->dt *= 0.5) < 1e-16) die("Newton did not converge", NULL);
        if (which == STEP) fil_sim_commit(sim, p->dt);
        p->spent[which - NEWTON] += bench_now() - t0;
        p->calls[which - NEWTON]++;
        break;
    }
    case IMEX: imex_step(&p->imex, p->contact_step, &p->imex_dt); break;
    case NPARTS: break;
    }
}

/* The long filaments' scene at the implicit standard resolution; the grid
 * of the state is M, whatever the scene's (the scene's check wants
 * h <= epsilon, which M = 600 is not; a run refines to 2000 in contact). */
static void scene(fil_scene *sc, double eps, const char *resolution)
{
    fil_error err;
    json_error_t jerr;
    char text[512];
    snprintf(text, sizeof text,
             "{\"omega\": 3e4, \"delta\": %.17g, \"initial\": {\"shape\": \"straight\"},"
             " \"resolution\": %s, \"t_end\": 1}",
             eps, resolution);
    json_t *v = json_loads(text, 0, &jerr);
    if (!v) die(jerr.text, NULL);
    if (fil_scene_from_json(v, sc, &err)) die("scene", &err);
    json_decref(v);
}

static void state_init(state *p, size_t M)
{
    fil_scene sc, sc_imex;
    scene(&sc, p->eps = eps_at(M), "{\"tol\": 1e-5, \"M\": 2000, \"integrator\": \"implicit\"}");
    scene(&sc_imex, p->eps, "{\"tol\": 1e-9, \"M\": 2000}");
    fil_error err;
    const size_t n = M + 1;
    p->M = M;
    double **arrays[] = {&p->x, &p->y, &p->Kx, &p->Ky, &p->dist};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++)
        if (!(*arrays[a] = malloc(n * sizeof(double)))) die("out of memory", NULL);
    if (!(p->partner = malloc(n * sizeof(int))) || !(p->contact = fil_contact_new(n)))
        die("out of memory", NULL);
    accordion(M, LEGS, 3 * p->eps, p->x, p->y);
    if (fil_sim_init(&p->sim, &sc, p->x, p->y, M, &err)) die("sim", &err);
    if (fil_sim_init(&p->imex, &sc_imex, p->x, p->y, M, &err)) die("imex sim", &err);
    p->imex_dt = INFINITY;
    p->contact_step = sc_imex.contact_step;
    for (int s = 0; s < WARMUP; s++) imex_step(&p->imex, p->contact_step, &p->imex_dt);
    if (!(fil_sim_stretch(&p->imex) < 0.05)) die("the IMEX step tore the accordion", NULL);
    /* from the accordion, whose bends are no discrete equilibrium (Newton
     * converged first at dt ~ 1e-14 at M = 2000), WARMUP steps as a run's
     * controller takes them: the step grows by 1.3 after a converged solve
     * up to DT and halves after a failed one */
    p->dt = 1e-10;
    for (int s = 0; s < WARMUP;) {
        if (newton(&p->sim, p->dt)) {
            fil_sim_commit(&p->sim, p->dt);
            p->dt = fmin(DT, 1.3 * p->dt);
            s++;
        } else if ((p->dt *= 0.5) < 1e-16) {
            die("Newton did not converge from the accordion", NULL);
        }
    }
}

static void state_free(state *p)
{
    fil_sim_free(&p->sim);
    fil_sim_free(&p->imex);
    fil_contact_free(p->contact);
    double *arrays[] = {p->x, p->y, p->Kx, p->Ky, p->dist};
    for (size_t a = 0; a < sizeof arrays / sizeof arrays[0]; a++) free(arrays[a]);
    free(p->partner);
}

int main(void)
{
    const size_t Ms[] = {600, 2000, 4000, 8000};
    printf("CPU microseconds per call, best of 10 rounds (5 at M = 8000), newton and step\n"
           "the mean of all calls; accordion of %d legs at 3 epsilon, delta = epsilon = %g (%g at M = 600), Omega = 3e4, implicit step;\n"
           "x/K: the part over one kernel call (the solver's choice, column 'sum'); its: Newton\n"
           "iterations a solve, jac: Jacobians formed a solve or step; imex: a whole IMEX step\n"
           "at its step in contact idt;\n"
           "plain = fil_kernel_log_energy_direct (one call); diff = |fast - plain| / |plain|\n",
           LEGS, EPS, eps_at(600));
    printf("%6s %7s %5s %9s %9s %9s %6s %9s %6s %9s %6s %9s %6s %5s %5s %7s %9s %6s %9s %8s\n", "M",
           "dt", "sum", "kernel", "direct", "energy", "E/K", "contact", "C/K", "newton", "N/K",
           "step", "S/K", "its", "jac", "idt", "imex", "I/K", "plain", "diff");
    double worst = 0;
    for (size_t m = 0; m < sizeof Ms / sizeof Ms[0]; m++) {
        state p = {0};
        state_init(&p, Ms[m]);
        /* the best of the interleaved batches: other work on the machine
         * slows every part alike, and the best batch is the one it spared */
        double t[NPARTS];
        for (int k = 0; k < NPARTS; k++) t[k] = INFINITY;
        long it0, it1, jac0, jac1;
        p.solves = 0;
        fil_implicit_stats(&p.sim, &it0, &jac0);
        const int rounds = Ms[m] >= 8000 ? 5 : 10;
        for (int r = 0; r < rounds; r++)
            for (int k = 0; k < NPARTS; k++) t[k] = fmin(t[k], bench_batch(call, &p, k));
        fil_implicit_stats(&p.sim, &it1, &jac1);
        t[NEWTON] = p.spent[0] / (double)p.calls[0];
        t[STEP] = p.spent[1] / (double)p.calls[1];
        call(&p, KERNEL);
        const int tree = fil_kernel_used_tree(&p.sim.kernel);
        call(&p, ENERGY);
        double t0 = bench_now();
        fil_sim *s = &p.sim;
        double plain = fil_kernel_log_energy_direct(&s->kernel, s->x, s->y, s->xs, s->ys);
        double tp = bench_now() - t0, diff = fabs(p.energy - plain) / fabs(plain);
        if (!(diff <= worst)) worst = diff; /* NaN counts as the worst */
        /* Newton iterations per solve and Jacobians per step, over every
         * solve of the batches (the newton part's and the steps') */
        const double its = (double)(it1 - it0) / (double)p.solves;
        const double jacs = (double)(jac1 - jac0) / (double)(p.calls[0] + p.calls[1]);
        printf("%6zu %7.1e %5s %9.1f %9.1f %9.1f %6.2f %9.1f %6.2f %9.1f %6.2f %9.1f %6.2f %5.1f %5.2f "
               "%7.1e %9.1f %6.2f %9.1f %8.1e\n",
               Ms[m], p.dt, tree ? "tree" : "dir", 1e6 * t[KERNEL], 1e6 * t[DIRECT], 1e6 * t[ENERGY],
               t[ENERGY] / t[KERNEL], 1e6 * t[CONTACT], t[CONTACT] / t[KERNEL], 1e6 * t[NEWTON],
               t[NEWTON] / t[KERNEL], 1e6 * t[STEP], t[STEP] / t[KERNEL], its, jacs,
               p.imex_dt, 1e6 * t[IMEX], t[IMEX] / t[KERNEL], 1e6 * tp, diff);
        if (!(fil_sim_stretch(&p.imex) < 0.05)) die("the IMEX step tore the accordion", NULL);
        state_free(&p);
    }
    printf("worst energy disagreement: %.2e (tolerance %.0e)\n", worst, TOLERANCE);
    if (!(worst <= TOLERANCE)) {
        fprintf(stderr, "bench_parts: fil_kernel_log_energy disagrees with the plain loop\n");
        return 1;
    }
    return 0;
}
