/* fil.h: the public API of the floating-filament solver (prefix fil_).
 *
 * Model (dimensionless, see docs/model.md and the paper's section III):
 *   x_t = -x_ssss + Omega c(s) x_s + Omega K[x](s) + (T x_s)_s      (eq. filpos)
 * for a filament x(s,t) in the plane, s in [0,1], with the tension T from
 * eq. filten and the end conditions of eqs. bcs0-bcs1. Linear theory of the
 * straight state: eq. dispersion.
 *
 * Conventions: functions return FIL_OK (0) or an error code and fill a
 * fil_error with a message; nothing here prints or exits. The one global is
 * the stop flag of fil_stop_on_signals. GSL's error handler, one per
 * process, is the program's and the library never sets it: a GSL failure
 * comes back as a status, which the library reports as its error, once the
 * program has turned GSL's aborting default off (gsl_set_error_handler_off
 * at the start of main, as the commands do). */
#ifndef FIL_H
#define FIL_H

#include <jansson.h>
#include <signal.h>
#include <stddef.h>

#include "base.h"

/* ---------------------------------------------------------------- errors */

/* The project's one error type and codes (base.h) under this module's prefix. */
enum fil_code {
    FIL_OK = BASE_OK,
    FIL_EINVAL = BASE_EINVAL,    /* bad input: a field or an option out of its domain */
    FIL_ENOMEM = BASE_ENOMEM,    /* allocation failed */
    FIL_EIO = BASE_EIO,          /* a file could not be read or written */
    FIL_ENUMERIC = BASE_ENUMERIC, /* a numerical routine (root finder, LAPACK) failed */
};

typedef base_error fil_error;
#define fil_error_set base_error_set

/* The code's version string (git describe at build time). */
#define fil_version base_version

/* ------------------------------------------------ linear theory (sec. IV) */

/* g(k) = 2[1 - cos k + gamma_E + log k - k Si(k) - Ci(k)] (appendix B), the
 * projection of the nonlocal operator K on e^{iks}; g(0) = 0, g(k) < 0 for
 * k > 0. Relative error a few eps for every k > 0 (measured: at most 3.5 eps
 * on [1e-8, 20]); its power series is used below k = 4, where the closed
 * form cancels (docs/linear.md).
 * NaN for k < 0 or NaN. */
double fil_linear_g(double k);
/* lambda_n of the free-free beam, cosh(l) cos(l) = 1, n >= 1 (4.7300, 7.8532,
 * ...): its modes decay at lambda_n^4 (linear.c). */
double fil_beam_lambda(int n);

/* sigma(k) = -k^4 + k^2 (Omega - 2F)/2 + Omega g(k) (eq. dispersion),
 * evaluated without the cancellations of small k. NaN for a negative or
 * non-finite Omega or F, or k < 0. */
double fil_linear_sigma(double k, double omega, double force);

/* Large-k estimates of the paper: k* ~ sqrt(Omega - 2F)/2 (eq. ks),
 * k_max ~ sqrt(2) k*. Return 0 when Omega <= 2F, NaN for bad input. */
double fil_linear_k_star_estimate(double omega, double force);
double fil_linear_k_max_estimate(double omega, double force);

typedef struct fil_linear {
    double omega, force;
    double omega_c;      /* critical Omega at this force: smallest Omega with some sigma(k>0) > 0 */
    int unstable;        /* 1 when some k > 0 has sigma > 0 */
    double k_star;       /* most unstable wavenumber (NaN when stable) */
    double sigma_star;   /* sigma(k_star) (NaN when stable) */
    double k_lo, k_hi;   /* the unstable band: sigma > 0 on (k_lo, k_hi); k_lo = 0
                            at F = 0 (NaN when stable) */
} fil_linear;

/* Critical Omega for end force 0 <= F <= 1e150 (Omega_c(0) = 144 exactly,
 * Omega_c(200) = 1138); FIL_EINVAL outside. */
int fil_linear_omega_c(double force, double *omega_c, fil_error *err);

/* Everything above for one (Omega, F), 0 <= Omega, F <= 1e150; FIL_EINVAL
 * outside. Marginal cases, Omega within rounding of Omega_c, are stable. */
int fil_linear_analyse(double omega, double force, fil_linear *out, fil_error *err);

/* ------------------------------------------------------ scenes (scene.c) */

#define FIL_MAX_PHASES 16
#define FIL_PATH_MAX 1024

/* Initial shapes, X(ID, "name"); the filament lies along x, perturbed in y,
 * unit length, parametrised by arc length. */
#define FIL_SHAPES(X)                                                               \
    X(STRAIGHT, "straight")     /* y = 0 */                                         \
    X(SINE, "sine")             /* y = A sin(n pi s + skew s) */                    \
    X(WAVENUMBER, "wavenumber") /* y = A sin(k s): the growth-rate protocol's seed */ \
    X(BEAM_MODE, "beam_mode")   /* y = A phi_n(s), free-free beam eigenfunction n */ \
    X(HAIRPIN, "hairpin")       /* two straight legs joined by a half circle */      \
    X(FILE, "file")             /* positions from a CSV (x,y per line) or a run file */

enum fil_shape {
#define FIL_X(id, name) FIL_SHAPE_##id,
    FIL_SHAPES(FIL_X)
#undef FIL_X
};
/* Counted outside the enum, so that a switch over the shapes stays complete. */
#define FIL_ONE(id, name) +1
#define FIL_NSHAPES (0 FIL_SHAPES(FIL_ONE))
/* "straight", "sine", ...; NULL outside the enum. */
const char *fil_shape_name(int shape);

/* The most sine modes the initial noise may take: mode m has wavenumber
 * m pi, and a long filament's fastest wavenumber k* (eq. dispersion,
 * `filament linear`) reaches 272 at Omega = 3e5 (configs/long), beyond the
 * 201 of the 64 modes that sufficed at epsilon = 0.01. */
#define FIL_MAX_NOISE_MODES 256

typedef struct fil_initial {
    enum fil_shape shape;
    int mode;          /* sine, beam_mode: n >= 1 */
    double amplitude;  /* sine, wavenumber, beam_mode */
    double skew;       /* sine: the paper's "+ 0.01 s" */
    double k;          /* wavenumber */
    double gap;        /* hairpin: distance between the legs (default 0.1) */
    double fold;       /* hairpin: arc length of the middle of the bend (default 0.5) */
    double noise;      /* amplitude of a random combination of sine modes 1..noise_modes */
    int noise_modes;   /* 1..FIL_MAX_NOISE_MODES */
    char path[FIL_PATH_MAX]; /* file */
} fil_initial;

/* End force F(t), piecewise constant: F = force[i] for t_start[i] <= t < t_start[i+1].
 * Symmetric pulling: F0 = -F e, F1 = F e, e the initial end-to-end direction. */
typedef struct fil_force_schedule {
    int n;
    double t_start[FIL_MAX_PHASES];
    double force[FIL_MAX_PHASES];
} fil_force_schedule;

double fil_force_at(const fil_force_schedule *f, double t);

/* How s' outside [0,1] enters the primed integral (docs/model.md). */
enum fil_kernel_domain {
    FIL_KERNEL_TANGENT = 0, /* [-delta, 1+delta], filament continued along its end tangents */
    FIL_KERNEL_UNIT = 1,    /* [0, 1] only */
};

/* The time step (docs/model.md): appendix A's IMEX step, bending implicit
 * and the rest explicit; or everything but the capillary kernel implicit
 * and solved by Newton's method, so that the error control alone sets the
 * step (resolution.integrator = "implicit", with a tolerance). */
enum fil_integrator {
    FIL_INTEGRATOR_IMEX = 0,
    FIL_INTEGRATOR_IMPLICIT = 1,
};

typedef struct fil_scene {
    double omega;               /* elastocapillary number Omega = gamma L^3 / B */
    fil_force_schedule force;   /* end force F(t); default 0 */
    double delta;               /* cut-off a/L; default 0.01 */
    double epsilon;             /* contact radius; default delta */
    double p;                   /* near-contact exponent; default 12 */
    double beta;                /* arc-length penalty; default from the resolution */
    enum fil_kernel_domain kernel_domain; /* default tangent */
    fil_initial initial;
    char preset[32];            /* resolution preset name, or "custom" */
    int M;                      /* grid intervals: s_i = i/M */
    double refine;              /* grid in contact: when two non-neighbouring stations come
                                   within 3 epsilon the grid is refined to h <= epsilon/refine,
                                   and coarsened back once they part (docs/scene.md); 0: M
                                   throughout. Default: the preset's (4 for all three) */
    int refine_bends;           /* 1: in contact the grid doubles again while a bend is
                                   tighter than the filament's radius (|x_ss| > 1/epsilon,
                                   docs/scene.md); 0 (default): the grid in contact at most */
    int contact_both_sides;     /* 1 ("contact_partners": "both_sides"): a station's rule sees its
                                   nearest partner and the nearest on its other side, as two
                                   rules added (docs/model.md, "A strand between two others");
                                   0 (default, "nearest"): the nearest alone (appendix A).
                                   The implicit integrator only */
    int contact_barrier;        /* 1 ("contact_force": "barrier"): the strands are tubes of
                                   radius epsilon with a barrier energy between them, whose
                                   forces are equal and opposite (docs/model.md, "A contact
                                   force with an energy"), the implicit integrator only and
                                   its default; 0 ("rule"): appendix A's correction of the
                                   station's own force, the IMEX integrator's default */
    double contact_width;       /* the barrier's width, in epsilon: it acts where two strands'
                                   centrelines are closer than (2 + contact_width) epsilon, and
                                   is infinite at 2 epsilon (docs/model.md). Default
                                   FIL_BARRIER_WIDTH; the barrier only */
    double contact_drag;        /* the lubrication between the barrier's tubes: a pair at gap g
                                   below epsilon resists its relative velocity along the line
                                   between them by c (epsilon/g)^(3/2) (1 - g/epsilon)^2 per
                                   length, in the strand's own drag (docs/model.md,
                                   "Lubrication"). 0 (default): none; the barrier only */
    double contact_step;        /* near contact a step is at most contact_step / rate, rate the
                                   regularised force's rate of change with the gap (appendix A:
                                   "the timestep size is decreased"). Default 0.25 (every
                                   preset, and a resolution set by M and dt or by tol); the
                                   IMEX step only */
    double dt;                  /* time step; with tol, the largest step */
    double tol;                 /* local error per step (resolution.tol; docs/scene.md); 0: the
                                   fixed step dt */
    double t_end;
    double output_every;        /* snapshot interval in time; 0: first and last only */
    long seed;                  /* random seed of the initial noise and of the thermal
                                   noise; default 0 */
    double kT;                  /* temperature, in B/L: the persistence length is 1/kT
                                   (docs/model.md, "Thermal noise"); default 0, no noise */
    long replica;               /* which of a scene's thermal trajectories: with seed, the
                                   noise's key; default 0 */
    double max_wall_s;          /* 0: no limit */
    long max_steps;             /* 0: no limit */
    int contact;                /* near-contact regularisation on (default 1) */
    int tension_implicit;       /* (S x_s)_s implicit with S extrapolated (1), or explicit as
                                   in the paper (0); default: the preset's */
    enum fil_integrator integrator; /* default: the preset's (draft, standard: implicit;
                                       paper: imex); imex for {"M", "dt"} and {"tol"} */
    double equilibrium_tol;     /* the rest stop (docs/scene.md, "Rest and stability"): a
                                   candidate rest is a state whose projected further change of
                                   shape (RMS, in lengths) is below tol; 0: no stop (default);
                                   1e-3 when the scene has an equilibrium object */
    double equilibrium_probe;   /* the stability probe's kick at each candidate rest, as a shape
                                   distance; 0: none, the run ends `rest`. Default 1e-3 */
    double equilibrium_window;  /* the rest test's time unit: shapes are compared every
                                   window, the probe kicks for a fifth of it and follows for
                                   at least one in contact. Default FIL_REST_WINDOW */
    int equilibrium_spectrum;   /* the spectrum at each candidate rest (docs/spectrum.md): a
                                   saddle is kicked along its unstable mode; default 0 */
} fil_scene;

/* The defaults of an equilibrium object: the rest tolerance and the probe's
 * kick, shape distances in filament lengths (docs/scene.md). */
#define FIL_REST_TOL 1e-3
/* A rise of the traced energy between two trace points counts against the
 * energy law above this fraction of |E| (docs/model.md, "The energy law") */
#define FIL_ENERGY_RISE_TOL 1e-5
/* The barrier's default width, in epsilon: near its hard-core limit at the
 * grid in contact (docs/model.md, "Why the barrier is the default";
 * docs/validation.md section 10: six of eight scenes with the limit's loops
 * at 0.125, two at 0.5, at about the same cost) */
#define FIL_BARRIER_WIDTH 0.125
#define FIL_REST_PROBE 1e-3
/* ... and the window, set on the folding of Omega <= 3e4, where every
 * certificate of the default and stress grids was measured; the Omega = 1e5
 * spiral relaxes at 70 times its inverse (docs/scene.md, "Rest and
 * stability") */
#define FIL_REST_WINDOW 5e-5

/* Whether new runs take the capillary kernel's AVX-512 build: where the CPU
 * has x86-64-v4 and the environment's FIL_KERNEL is not "portable". The two
 * builds agree within 1e-12 of max |K|, not to the last bit: records are
 * bit-identical across machines that run the same build (docs/performance.md,
 * "Portable builds"). */
int fil_kernel_wide(void);

/* Fills the defaults of every optional field. */
void fil_scene_defaults(fil_scene *scene);

/* Parses a scene object (docs/scene.md). Unknown keys, wrong types and
 * out-of-range values give FIL_EINVAL with the JSON path of the field in the
 * message, e.g. "initial.mode: -1 is not >= 1". */
int fil_scene_from_json(const json_t *json, fil_scene *scene, fil_error *err);
/* The same for the scene file at `path`, its messages after the path (JSON
 * syntax errors as path:line:column). With `text`, *text is the scene as
 * compact JSON with sorted keys and every digit, as a run file keeps it
 * (malloc'ed; NULL on failure). */
int fil_scene_load(const char *path, fil_scene *scene, char **text, fil_error *err);
/* A scene's "limits" object {"wall_s", "steps"} into scene->max_wall_s and
 * scene->max_steps; the sweep's limits are checked with it too. */
int fil_scene_limits(const json_t *limits, fil_scene *scene, fil_error *err);

/* The interval of the trace points (energy, tension, the rest test; the step
 * lands on them): ten a snapshot interval, and at least 1000 a run. */
double fil_scene_trace_interval(const fil_scene *scene);

/* The grid in contact: max(M, ceil(refine/epsilon)), or M when refine = 0 or
 * contact is off. */
int fil_scene_contact_M(const fil_scene *scene);
/* The finest grid a run may use: with refine_bends twice the grid in
 * contact (at most the largest M a scene may ask for, 20000), else the grid
 * in contact. */
int fil_scene_finest_M(const fil_scene *scene);

/* Resolution presets: fills M, dt, tol, integrator, beta, refine,
 * contact_step and tension for "draft", "standard", "paper", and the
 * contact model of the integrator: the barrier with the implicit step,
 * appendix A's rule with the IMEX step (paper). */
int fil_preset(const char *name, fil_scene *scene, fil_error *err);

/* The IMEX step at a fixed dt on M intervals, as resolution {"M", "dt"},
 * with appendix A's rule: what code that sets M and dt itself starts from
 * (the default scene is the standard preset, the implicit step under an
 * error tolerance, with the barrier). */
void fil_scene_fixed_step(fil_scene *scene, int M, double dt);

/* ---------------------------------------------------- runs (run.c, h5md.c) */

/* Where a run ended (docs/scene.md, "Rest and stability"). With the rest stop
 * on, a run reaching t_end is `evolving`; without it, `ok`. */
enum fil_status {
#define FIL_X(id, name) FIL_RUN_##id,
    BASE_RUN_STATUSES(FIL_X)
#undef FIL_X
};
#define FIL_NSTATUS (0 BASE_RUN_STATUSES(FIL_ONE))
/* FIL_RUN_OK: reached t_end, no rest stop asked for; STABLE: a rest that the
 * stability probe certified; REST: a rest, not probed (equilibrium.probe =
 * 0); EVOLVING: reached t_end with the rest stop on, not at a certified rest;
 * DIVERGED: NaN/Inf or exploding stretch (see reason); TIME_LIMIT:
 * limits.wall_s reached; STEP_LIMIT: limits.steps reached; INTERRUPTED:
 * stopped on request (fil_run_opts.stop) with a checkpoint to continue from,
 * also the status of every periodic checkpoint; SADDLE: reached t_end while
 * leaving a candidate rest that the spectrum found a saddle (equilibrium.
 * spectrum), not a final shape. */
const char *fil_status_name(int status);

/* A run's complete state between two steps (checkpoint.c): everything the
 * next step depends on, so that a run continued from it ends bit for bit
 * where the same run without the interruption ends (same binary, same
 * flags). Opaque; written into the run file by fil_write_run. */
typedef struct fil_checkpoint fil_checkpoint;
void fil_checkpoint_free(fil_checkpoint *ck);

typedef struct fil_result {
    int status;              /* enum fil_status */
    char reason[256];        /* why it stopped, for every status but ok */
    double t;                /* final time */
    long steps;
    long steps_rejected;     /* candidates refused by the error control (resolution.tol) */
    long newton_iterations;  /* implicit integrator: Newton iterations, Jacobians formed, */
    long jacobians;          /* and steps refused because Newton did not converge (they */
    long newton_failures;    /* are in steps_rejected too) */
    double wall_s;
    double energy_initial;   /* eq. Energy plus the work of the end forces at t = 0 */
    double energy, energy_bending, energy_capillary, energy_work; /* at the end */
    double max_stretch;      /* max over the run of max_i |1 - |x_s(s_i)|| */
    /* the energy law (docs/model.md, "The energy law"): the trace intervals
     * in which the traced energy rose by more than FIL_ENERGY_RISE_TOL |E|,
     * the intervals checked (those without a probe's kick or a change of
     * the end force, which do work), and the largest rise and the sum of
     * the rises, in B/L */
    long energy_rises, energy_checked;
    double energy_rise_max, energy_rise_sum;
    double t_rest;           /* stable, rest: time of the rest that ended the run; else NaN */
    long n_probes, n_escapes; /* stability probes made, and those the state escaped from */
    /* equilibrium.spectrum: the last candidate rest's leading growth rate and
     * eigenvalues above the margin (NaN, -1: no spectrum taken), and the
     * candidates found saddles */
    double growth;
    long unstable, n_saddles;
    /* the probes, one entry each: kick time, time followed, kick, final
     * distance from the rest, outcome (0 stable, 1 escaped, 2 open at the end) */
    size_t n_probe_log;
    double *probe_t, *probe_duration, *probe_amplitude, *probe_distance;
    int *probe_outcome;
    size_t cap_probes;
    size_t M;                /* snapshots hold M+1 stations: the finest grid the run used
                                (scene M, or the grid in contact once it refined) */
    /* snapshots: position (n_snap, M+1, 2), tension (n_snap, M+1); the last is the final state */
    size_t n_snap;
    long *snap_step;
    double *snap_t, *snap_xy, *snap_tension;
    /* observables, one entry per trace point */
    size_t n_trace;
    long *trace_step;
    double *trace_t, *trace_energy, *trace_bending, *trace_capillary, *trace_stretch, *trace_dt;
    /* adaptivity log: time, step size and grid after each change */
    size_t n_events;
    double *event_t, *event_dt;
    long *event_M;
    size_t cap_snap, cap_trace, cap_events;
    fil_checkpoint *checkpoint; /* interrupted: the state to continue from (owned); else NULL */
} fil_result;

void fil_result_free(fil_result *r);


/* What a run reports at each trace point (about 1000 times a run). */
typedef struct fil_progress {
    double t, t_end;   /* time reached, and the scene's final time */
    long steps;
    double dt;         /* the last step */
    double energy;     /* eq. Energy plus the work of the end forces, now */
    double stretch;    /* max |1 - |x_s|| now */
    double wall_s;     /* since the run began */
    int probing;       /* a stability probe is under way */
} fil_progress;
/* Called at every trace point (progress bars and lines, message polling);
 * may be NULL. */
typedef void (*fil_progress_fn)(const fil_progress *p, void *ctx);

/* Runs a scene to its end, its limits, equilibrium or divergence. A diverging
 * run is a result (status), not an error; errors are bad input or resources. */
int fil_run(const fil_scene *scene, fil_result *result, fil_progress_fn progress, void *ctx,
            fil_error *err);

/* What fil_run_with does beyond the scene. Zero-initialised: fil_run. */
typedef struct fil_run_opts {
    fil_progress_fn progress;  /* as for fil_run; may be NULL */
    void *ctx;
    /* when *stop becomes nonzero (a signal handler sets it) the run ends after
     * the step under way: status interrupted, result->checkpoint set; may be NULL */
    const volatile sig_atomic_t *stop;
    /* continue this state (fil_read_checkpoint) of the same scene instead of
     * starting from the initial shape; NULL: start */
    const fil_checkpoint *resume;
    /* every checkpoint_every seconds of wall time (0: never), save() gets the
     * result so far as an interrupted run with its checkpoint, a complete run
     * file's content (fil_write_run); a nonzero return ends the run with that
     * error. The run goes on exactly as without. */
    double checkpoint_every;
    int (*save)(const fil_result *so_far, void *ctx, fil_error *err);
    void *save_ctx;
} fil_run_opts;
int fil_run_with(const fil_scene *scene, fil_result *result, const fil_run_opts *opts,
                 fil_error *err);

/* For a command's main: SIGINT and SIGTERM from now on set the flag this
 * returns to the signal's number (for fil_run_opts.stop) instead of ending
 * the process; each handler is reset when it fires, so a second signal ends
 * the process as by default. Each call clears the flag and installs the
 * handlers again: a run started after a stopped one goes on. The one global
 * of the library: signals are the process's. */
volatile sig_atomic_t *fil_stop_on_signals(void);

/* Writes the run file (H5MD 1.1, docs/runfile.md) to a temporary name and
 * renames it; an existing `path` is kept unless `overwrite`. */
int fil_write_run(const char *path, const fil_scene *scene, const char *scene_json,
                  const fil_result *result, int overwrite, fil_error *err);
/* An output path checked before any work, as every command does: its folder
 * missing or not writable, a folder at the path, or an existing file unless
 * `force`, are FIL_EINVAL with the path and the reason. */
int fil_check_output(const char *path, int force, fil_error *err);

/* The same file as bytes (an HDF5 file image, malloc'ed), for a process that
 * does not write files itself (a sweep's worker). */
int fil_run_image(const fil_scene *scene, const char *scene_json, const fil_result *result,
                  void **image, size_t *len, fil_error *err);

/* The checkpoint of an interrupted run file at `path`, or of its image
 * (path NULL), with the scene text it belongs to (malloc'ed) and the code
 * version that wrote it (bit-identity needs the same binary). FIL_EINVAL for
 * a file that is no run file or has no checkpoint (its status named). */
int fil_read_checkpoint(const char *path, const void *image, size_t len, char **scene_json,
                        char code_version[64], fil_checkpoint **ck, fil_error *err);

/* ------------------------------------------- growth rates (growth.c, sec. IV A) */

typedef struct fil_growth {
    double omega, force, k, delta;
    int M, steps;
    double dt, amplitude;
    enum fil_kernel_domain kernel_domain;
    double sigma_numeric;  /* the protocol: log(a_n / a_0) / (n dt), a = 2 int sin(ks) y ds */
    double sigma_analytic; /* eq. dispersion */
    double sigma_linear;   /* <sin ks, L sin ks> / <sin ks, sin ks>, L linearised about the
                              straight state with T*(s) of eq. T0 and the actual delta */
} fil_growth;

/* Fills the protocol's defaults: M = 2000, dt = 1e-9, 10 steps, a0 = 1e-4, delta = 0.01. */
void fil_growth_defaults(fil_growth *g);
/* Measures all three rates for g->omega, g->force, g->k with g's settings. */
int fil_growth_measure(fil_growth *g, fil_error *err);
/* The exact instantaneous linear rate alone (adaptive quadrature, no grid). */
int fil_growth_linear(double omega, double force, double k, double delta,
                      enum fil_kernel_domain domain, double *sigma, fil_error *err);
/* Eq. T0: the tension of the straight filament under symmetric pulling F. */
double fil_straight_tension(double s, double omega, double force, double delta);

#endif
