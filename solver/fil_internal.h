/* fil_internal.h: the solver library's internal modules, shared between its
 * files and its tests. Not part of the public API (fil.h). */
#ifndef FIL_INTERNAL_H
#define FIL_INTERNAL_H

#include "fil.h"

#include <stdint.h>

/* ---- finite differences (fd.c) ----
 * Second-order derivatives of order 1..4 of a grid function u_i = u(i h),
 * i = 0..M, h = 1/M: central stencils where they fit, and near the ends
 * one-sided windows of order+2 points (weights from Fornberg's algorithm),
 * so every node is second order. */
#define FIL_FD_MAXORDER 4
#define FIL_FD_MAXPTS 6
typedef struct fil_fd {
    size_t M;
    double h;
    /* edge[m][i][k]: weight of u_k for derivative m at node i (i = 0, 1),
     * already divided by h^m. The right end mirrors it. */
    double edge[FIL_FD_MAXORDER + 1][2][FIL_FD_MAXPTS];
} fil_fd;

/* Requires M >= 8. */
void fil_fd_init(fil_fd *fd, size_t M);
/* du = d^m u / ds^m at every node. */
void fil_fd_apply(const fil_fd *fd, int m, const double *u, double *du);
/* The stencil of derivative m at node i in column order: npts weights w for
 * columns first .. first+npts-1 (for the row-replaced end conditions). */
void fil_fd_stencil(const fil_fd *fd, int m, size_t i, size_t *first, size_t *npts,
                    double w[FIL_FD_MAXPTS]);

/* ---- capillary kernel (kernel.c) ----
 * The nonlocal terms of eq. filpos: c(s) = log((1+delta-s)/(s+delta)), its
 * antiderivative C(s) (the tension is solved for S = T + Omega C), and the
 * singularity-subtracted integral
 *   K[x](s) = int_D { (x(s')-x(s))/|x(s')-x(s)|^2 - x_s(s)/(s'-s) } ds'
 * by the trapezoid rule on the grid with the finite part on the diagonal.
 * D = [-delta, 1+delta] with the filament continued along its end tangents
 * (FIL_KERNEL_TANGENT, the paper's limits), or D = [0, 1] (FIL_KERNEL_UNIT). */
#define FIL_KERNEL_NQ 8 /* Gauss-Legendre points on each tangent extension */

/* How fil_kernel_apply sums the pairs: by the measured cost of each
 * (FIL_KERNEL_SUM_AUTO, the default), or always directly or by the tree
 * (the benchmarks' and tests' comparisons). */
enum fil_kernel_sum { FIL_KERNEL_SUM_AUTO, FIL_KERNEL_SUM_DIRECT, FIL_KERNEL_SUM_TREE };
typedef struct fil_tree fil_tree;

typedef struct fil_kernel {
    size_t M;
    double h, delta;
    enum fil_kernel_domain domain;
    double *W;  /* sum_{j != i} w_j / (s_j - s_i): the discrete subtraction */
    double *c;  /* c(s_i) */
    double *C;  /* C(s_i), C' = c */
    double *L;  /* int' log|s'-s| ds' at s_i (singular part of the energy) */
    double E_arc; /* the part of the energy's sum that depends on s alone (kernel.c) */
    double q_s[FIL_KERNEL_NQ], q_w[FIL_KERNEL_NQ]; /* Gauss rule on [-delta, 0] */
    /* fil_kernel_apply's workspace (kernel.c): padded, aligned arrays of np
     * entries, np = M + 1 rounded up to the vector width */
    size_t np;
    double *work;
    /* the fast summation (tree.c), NULL below FIL_TREE_MIN_POINTS stations */
    enum fil_kernel_sum sum;
    fil_tree *tree;
    int wide; /* kernel_pick.c: this kernel is the AVX-512 build's (kernel_build.h) */
} fil_kernel;

int fil_kernel_init(fil_kernel *k, size_t M, double delta, enum fil_kernel_domain domain,
                    fil_error *err);
void fil_kernel_free(fil_kernel *k);
double fil_kernel_c(double s, double delta);
double fil_kernel_C(double s, double delta);
/* K at every node from positions and their first two derivatives. Writes
 * k's workspace: one call at a time per kernel. */
void fil_kernel_apply(const fil_kernel *k, const double *x, const double *y, const double *xs,
                      const double *ys, const double *xss, const double *yss, double *Kx,
                      double *Ky);
/* The same by the plain O(M^2) loop, the benchmark's oracle: fil_kernel_apply
 * agrees with it within 1e-12 of max |K| (measured: docs/performance.md). */
void fil_kernel_apply_direct(const fil_kernel *k, const double *x, const double *y,
                             const double *xs, const double *ys, const double *xss,
                             const double *yss, double *Kx, double *Ky);
/* int_0^1 int' log R(s,s') ds' ds (the capillary energy without Omega/2).
 * Writes k's workspace, as fil_kernel_apply does. */
double fil_kernel_log_energy(const fil_kernel *k, const double *x, const double *y,
                             const double *xs, const double *ys);
/* The same by the plain O(M^2) loop with a log per pair: the benchmark's
 * measure of the speed-up, and the value of states the fast sum declines;
 * the two agree within 1e-12 (measured: docs/performance.md). */
double fil_kernel_log_energy_direct(const fil_kernel *k, const double *x, const double *y,
                                    const double *xs, const double *ys);

/* Whether the last fil_kernel_apply summed the pairs by the tree. */
int fil_kernel_used_tree(const fil_kernel *k);

/* ---- the fast summation of the kernel's pair sum (tree.c) ----
 * S_i = sum_{j != i} (x_j - x_i)/|x_j - x_i|^2 by a dual-tree multipole
 * method: a binary tree of consecutive stations in blocks of `block`, the
 * far field by expansions, the near field as a list of station ranges
 * summed directly by the kernel's tiles. Agrees with the direct sum within
 * 1e-10 of max |K| (measured: docs/performance.md). Below
 * FIL_TREE_MIN_POINTS stations the direct sum always wins (measured). */
#ifndef FIL_TREE_MIN_POINTS /* a side build may move it: -DFIL_TREE_MIN_POINTS=... */
#define FIL_TREE_MIN_POINTS 1200
#endif
/* NULL when out of memory or when block is not a multiple of tree.c's
 * vector width (the kernel's VW is). */
fil_tree *fil_tree_new(size_t n, size_t block);
void fil_tree_free(fil_tree *t);
/* Bounds the nodes at positions (x, y) (padded to a whole block) and plans
 * the sum: 1 when it is estimated cheaper than the direct sum or `force`,
 * 0 when not, -1 out of memory. */
int fil_tree_plan(fil_tree *t, const double *x, const double *y, int force);
/* The plan's near field: pairs of station ranges [r[0], r[1]) x [r[2], r[3]),
 * a range with itself when r[0] == r[2]. */
size_t fil_tree_near(const fil_tree *t, const size_t (**ranges)[4]);
/* The plan's near-field pairs, M2L interactions and expanded stations. */
void fil_tree_counts(const fil_tree *t, double *near_pairs, double *far, double *exp_points);
/* Adds the far field of the plan to (sx, sy), padded as (x, y). */
void fil_tree_far(fil_tree *t, const double *x, const double *y, double *sx, double *sy);
int fil_tree_last_used(const fil_tree *t);
void fil_tree_set_used(fil_tree *t, int used);

/* The shares of a point force at station position `at` (in stations)
 * spread over `width` stations each side with the weight (1 - x^2)^2,
 * normalised over the stations 0..M that exist (implicit.c, an end's
 * contact): share[0..n-1] for stations *lo.., n returned (at most M + 1). */
int fil_spread_shares(double at, double width, size_t M, long *lo, double *share);

/* ---- near contact with an energy (barrier.c; docs/model.md, "A contact
 * force with an energy") ---- */
/* kappa w^2, the barrier's energy per length (b = w^2 phi(g/w)), is this
 * many times pi max(Omega, 1/epsilon) whatever the width (barrier.c says
 * why that scale) */
#define FIL_BARRIER_LOAD 1.0
/* the fraction of the first time of contact a Newton update may go */
#define FIL_BARRIER_CCD_KEEP 0.9
typedef struct fil_barrier {
    double core;  /* the hard core, 2 epsilon: the strands' diameter */
    double width; /* the barrier acts for gaps below it: contact_width epsilon */
    double kappa; /* stiffness: energy per length per area */
    long exclude; /* stations this close along the arc are not paired: FIL_CONTACT_RANGE epsilon */
    long half;    /* stations of a piece each side of the partner */
    double h;     /* the grid's spacing */
    double drag;  /* the lubrication's coefficient c (contact_drag); 0: none */
    double drag_range; /* it acts for gaps below this: epsilon */
} fil_barrier;
void fil_barrier_init(fil_barrier *b, double epsilon, double omega, double width, double drag,
                      double h);
/* The pieces of the other strand station i of 0..M sees: the stations half
 * each side of its partner j and of its partner on the other side o (-1:
 * none), clipped to the grid and to exclude along the arc; one piece where
 * the two overlap on one side of i. Fills lo[], hi[]; returns their count. */
int fil_barrier_pieces(const fil_barrier *b, size_t M, size_t i, int j, int o, long lo[2],
                       long hi[2]);
/* Station i's energy with the piece [lo, hi], weighted by its length
 * `weight`; with gx, gy, its gradient added to theirs (per station).
 * INFINITY when a pair is inside the core. */
double fil_barrier_station(const fil_barrier *b, const double *X, const double *Y, size_t i,
                           long lo, long hi, double weight, double *gx, double *gy);
/* The whole energy for the search's partners, and its gradient added to gx,
 * gy unless they are NULL; INFINITY when a pair is inside the core. */
double fil_barrier_energy(const fil_barrier *b, const double *X, const double *Y, size_t M,
                          double h, const int *partner, const int *other, double *gx, double *gy);
/* The lubrication's force (contact_drag; docs/model.md, "Lubrication"):
 * each station against the nearest point of each piece it sees, resisting
 * their relative velocity along the line between them, for velocities
 * (VX, VY) per station: minus that force (per station, as the barrier's
 * gradient) added to gx, gy. */
void fil_barrier_drag(const fil_barrier *b, const double *X, const double *Y, const double *VX,
                      const double *VY, size_t M, double h, const int *partner, const int *other,
                      double *gx, double *gy);
/* The largest a in [0, 1] for which x + a dx keeps every pair the pieces
 * hold out of the core, as FIL_BARRIER_CCD_KEEP of the first time of
 * contact (1 when there is none); Xw, Yw are M+1 scratch each. */
double fil_barrier_step_bound(const fil_barrier *b, const double *X, const double *Y,
                              const double *dX, const double *dY, size_t M, const int *partner,
                              const int *other, double *Xw, double *Yw);

/* ---- the simulation (sim.c: state and forces; imex.c: time step) ---- */
/* The arc-length penalty's relaxation per step, beta dt, of the draft and
 * standard presets and of every run in contact: the stiffest that is safely
 * stable (the explicit penalty needs beta dt < 0.5). */
#define FIL_BETA_DT 0.25
/* Appendix A's range, in epsilon: partners are at least this far in arc
 * length, and the regularisation acts on pairs closer than this in the plane
 * (beyond it its factor differs from 1 by less than 2^-p). */
#define FIL_CONTACT_RANGE 4.0
#define FIL_KICK_MODES 8
/* The IMEX step's operator a0 I + D^4 (imex.c) in LAPACK's band storage:
 * the end rows' one-sided windows reach three stations off the diagonal, and
 * the LU's fill-in takes KL more rows. */
enum { FIL_IMEX_KL = 3, FIL_IMEX_KU = 3, FIL_IMEX_LDAB = 2 * FIL_IMEX_KL + FIL_IMEX_KU + 1 };
typedef struct fil_sim {
    /* parameters, from the scene */
    size_t M;
    double h, omega, delta, epsilon, p, beta;
    double e[2];                 /* pulling direction: initial end-to-end unit vector */
    double end_dir[2][2];        /* end forces per unit F: F0 = F end_dir[0], F1 = F end_dir[1];
                                    -e and e unless an end is near contact (sim.c) */
    fil_force_schedule force;
    int contact;
    int contact_both_sides;      /* the scene's: partner_other is searched */
    int contact_barrier;         /* the scene's: the implicit step's contact is a force with
                                    an energy (barrier.c), whose geometry is `barrier` */
    fil_barrier barrier;
    int tension_implicit;        /* the tension force is in the implicit operator */
    /* state: x^n, x^{n-1} and the explicit forces N^n, N^{n-1} */
    double t, dt_prev;
    long step;                   /* steps since the run began */
    long history;                /* steps since this state began (a remeshing restarts it):
                                    0 means no past state, so the next step is backward Euler */
    double *x, *y, *xo, *yo;
    double *Nx, *Ny, *Nxo, *Nyo;
    double *T;                   /* tension at x^n */
    double *So;                  /* S at x^{n-1} (implicit tension: extrapolation) */
    /* workspace, allocated once in `block` (the pointers above rotate in it) */
    double *block;
    double *xs, *ys, *xss, *yss, *xsss, *ysss, *xssss, *yssss;
    double *Kx, *Ky, *Kxs, *Kys, *S, *Ss, *rhs, *diag, *tri;
    double *bx, *by;             /* right-hand sides of the implicit solve */
    fil_fd fd;
    fil_kernel kernel;
    /* implicit operator a0 I + D^4 with end rows, LAPACK band LU (FIL_IMEX_LDAB
     * rows per station) */
    double *ab;
    int *ipiv;
    double a0_factored;
    /* near contact (appendix A): partner station and distance of each station */
    struct fil_contact *contact_ws;
    int *partner;
    int *partner_other;          /* the nearest station on the other side (implicit.c) */
    double *partner_dist;        /* then the distance to the (remapped) partner */
    double *contact_nx, *contact_ny, *contact_q; /* nu and (2 eps/d)^p; q = 0: no partner */
    double *contact_ab;          /* the tension's band matrix in contact */
    double *x_searched, *y_searched; /* positions at the last search */
    double contact_margin;       /* how much closer a pair may come before the next search */
    double contact_nearest;      /* nearest pair at the last search (INFINITY when none was
                                    within its reach); below FIL_CONTACT_RANGE epsilon the
                                    regularisation acts */
    /* diagnostics of the last force evaluation */
    int contact_active;          /* stations whose normal force was regularised */
    double contact_rate;         /* stiffness of the regularised contact force, 1/time */
    /* the stability probe's kick (rest.c): a normal body force
     * force * sum_k c[k] cos((k+1) pi s) while t < until */
    struct { double c[FIL_KICK_MODES], force, until; } kick;
    double *kick_fx, *kick_fy;
    /* thermal noise (thermal.c; docs/model.md, "Thermal noise"): the
     * scene's kT, the generator's key, the step's random force density */
    double kT;
    long seed, replica;
    double *thermal_x, *thermal_y;
    /* the implicit step's workspace (implicit.c), NULL for the IMEX step;
     * with it, N holds only the explicit force Omega K (and the kick) */
    struct fil_implicit *imp;
} fil_sim;

int fil_sim_init(fil_sim *sim, const fil_scene *scene, const double *x0, const double *y0,
                 size_t M, fil_error *err);
/* The same at time t with the pulling direction e (NULL: from x0), for a
 * state that continues a run (remeshing). */
int fil_sim_init_at(fil_sim *sim, const fil_scene *scene, const double *x0, const double *y0,
                    size_t M, double t, const double e[2], fil_error *err);
void fil_sim_free(fil_sim *sim);
/* The explicit force N = (S x_s)_s - Omega C x_ss + Omega K (eq. filpos without
 * -x_ssss, with T = S - Omega C) at (x, y), time t; the tension goes in sim->T. */
void fil_sim_forces(fil_sim *sim, const double *x, const double *y, double t, double *Nx,
                    double *Ny);
/* The derivatives of orders 1-4 of (x, y) into sim->xs .. sim->yssss. */
void fil_sim_derivatives(fil_sim *sim, const double *x, const double *y);
/* One IMEX step of size dt: backward Euler first, then variable-step BDF2.
 * fil_sim_step is fil_sim_solve, which leaves the candidate x^{n+1} in
 * sim->bx, sim->by and the state untouched, then fil_sim_commit, which makes
 * it the state and evaluates the forces there. */
int fil_sim_step(fil_sim *sim, double dt, fil_error *err);
int fil_sim_solve(fil_sim *sim, double dt, fil_error *err);
void fil_sim_commit(fil_sim *sim, double dt);
/* The local error of the candidate of a BDF2 step of size dt (sim->history >= 2):
 * the RMS over stations of the distance to the quadratic predictor through
 * x^{n-2} = (x2, y2), x^{n-1}, x^n, scaled by Milne's factor; dt2 is
 * t_{n-1} - t_{n-2}. */
double fil_sim_local_error(const fil_sim *sim, const double *x2, const double *y2, double dt2,
                           double dt);

/* Shared by the IMEX and implicit steps (ends.c): the scale of the end
 * rows, which brings them to the size of the interior rows, and
 * (I - t t^T) F e for the tangent (tx, ty), normalised here, and a
 * direction e. */
double fil_end_row_scale(const fil_sim *sim, int m, double a0);
void fil_end_normal(double tx, double ty, const double e[2], double F, double out[2]);
/* r^p, by squaring when p is a whole number (contact.c) */
double fil_contact_power(double r, double p);

/* ---- thermal noise (thermal.c; docs/model.md, "Thermal noise") ---- */
/* Two independent standard normals for (step, station), keyed by (seed,
 * replica): Philox4x64-10, so that they depend on nothing else. */
void fil_thermal_normals(long seed, long replica, long step, size_t station, double g[2]);
/* The random force of step sim->step, of size dt, per h, on every station,
 * into sim->thermal_x, thermal_y. */
void fil_thermal_force(fil_sim *sim, double dt);
/* The end conditions' map from stations 2, 3, 4 to the stations 0 and 1
 * they place: dx_e/dx_{2+k} = E[e][k] (mirrored at the other end). */
void fil_thermal_slaving(const fil_fd *fd, double E[2][3]);

/* ---- the implicit step (implicit.c; docs/model.md, "Implicit steps") ---- */
int fil_implicit_new(fil_sim *sim, fil_error *err);
void fil_implicit_free(fil_sim *sim);
/* The candidate x^{n+1} of a step of size dt into sim->bx, sim->by, by
 * Newton's method to tol * NEWTON_TOL (tol: the run's local error
 * tolerance); *converged = 0 when Newton did not converge (the caller
 * shortens the step). Errors: FIL_ENOMEM, FIL_ENUMERIC. */
int fil_implicit_solve(fil_sim *sim, double dt, double tol, int *converged, fil_error *err);
/* The colours the Jacobian's columns are grouped in (a residual each per
 * unknown of a station), after fil_implicit_pattern_leak or a step. */
int fil_implicit_colours(const fil_sim *sim);
/* The Jacobian's pattern against the residual's dependences, for the tests
 * (issue 33): at the predictor of a step of size dt, each unknown is
 * perturbed alone and every row's change measured; returns the largest
 * ratio, over the rows, of a change outside the row's pattern to the
 * largest inside it, with its row and column (NAN: out of memory). */
double fil_implicit_pattern_leak(fil_sim *sim, double dt, double tol, size_t *row, size_t *col);
/* The dynamics itself, for its spectrum (spectrum.c): the step's residual
 * with a0 = 0 and no history, so that its motion rows are -x_t (the
 * station's force, bending, tension, contact and Omega K) and its other rows
 * the constraints (eqs. bcs0-bcs1, eq. filten), with Omega K evaluated at z
 * rather than extrapolated, and no kick. fil_implicit_rest_setup fixes, at
 * the state about which the dynamics is linearised, what the step holds
 * fixed: the end force at sim->t, the ends' second partners, the penalty of
 * each tension row and the rule's lagged tension (the state's S). The
 * lubrication, a force on velocities, is zero there. Overwrites sim's
 * derivatives, Ss, bx and by. */
void fil_implicit_rest_setup(fil_sim *sim);
void fil_implicit_rest_residual(fil_sim *sim, const double *z, double *R);
/* ---- the spectrum of a rest (spectrum.c; docs/spectrum.md) ---- */
#define FIL_SPECTRUM_VECTORS 8
typedef struct fil_spectrum {
    size_t M;          /* the grid it was computed on */
    size_t n;          /* eigenvalues found (those nearest 0, spectrum.c), the rigid modes
                          set aside, by decreasing real part */
    double *re, *im;
    size_t n_vectors;  /* the first modes whose positions are kept (up to FIL_SPECTRUM_VECTORS) */
    double *vx, *vy;   /* mode k's at vx + k (M + 1): the real part, unit RMS displacement */
    int n_rigid;
    double rigid[3];   /* the rigid modes' computed eigenvalues, exact zeros: the error */
    double speed_state; /* the given state's largest station speed |x_t|: 0 at an exact rest */
    double speed;      /* the same at the rest converged from it, where the spectrum is
                          taken, in the frame that moves with it */
    double drift[3];   /* that rest's rigid velocity V_x, V_y and spin Omega about its
                          centroid: a rest can move and turn as a whole (docs/spectrum.md) */
    double rest_distance; /* RMS distance of that rest from the state */
    int rest_iterations; /* its Newton updates */
    double margin;     /* a real part within +-margin is not decided */
    double growth;     /* re[0], the leading rate */
    int unstable;      /* eigenvalues whose real part is above the margin */
    double seconds;    /* wall time */
} fil_spectrum;
/* The spectrum of the linearised dynamics about the rest nearest sim's
 * state (its positions and S: Newton on the residual, the rigid motions
 * pinned), with the implicit step's equations whatever sim's integrator; sim
 * is left as it was, its implicit workspace's scratch apart. FIL_ENOMEM,
 * FIL_ENUMERIC (LAPACK failed). */
int fil_spectrum_compute(fil_sim *sim, fil_spectrum *sp, fil_error *err);
void fil_spectrum_free(fil_spectrum *sp);

/* After fil_sim_commit's force evaluation: S from Newton, T, and N reduced
 * to the explicit force. */
void fil_implicit_commit(fil_sim *sim);
void fil_implicit_explicit_part(fil_sim *sim);
/* Newton iterations and Jacobians so far. */
void fil_implicit_stats(const fil_sim *sim, long *iterations, long *jacobians);
/* What of the implicit step outlives a step, for checkpoint.c, which names
 * each piece: pointers into the workspace. The kept Jacobian is its pattern,
 * given by the partner each station's rows hold and the ends' second
 * partners (have_pattern: there is
 * one), and its nnz values Ax on that pattern; a0_J (0: none kept) and
 * steps_J decide when Newton forms a new one. */
typedef struct fil_implicit_kept {
    size_t n; /* stations, the length of pattern_partner */
    int *pattern_partner, *have_pattern;
    int *pattern_second; /* the ends' second partners (implicit.c, second_partner): 2 */
    int *pattern_other;  /* with the barrier, the partners on the other side: n */
    double *a0_J;
    long *steps_J, *newton_iterations, *jacobians;
    double *Ax;
    size_t nnz;
} fil_implicit_kept;
void fil_implicit_kept_state(fil_sim *sim, fil_implicit_kept *k);
/* A restore, after pattern_partner and have_pattern: the pattern they give,
 * built as it was, not brought up to date with the partners now, which sets
 * the number of values Ax (fil_implicit_kept_state again); then, after Ax,
 * the kept Jacobian factorised again. Errors: FIL_EINVAL (a pattern partner
 * off the grid), FIL_ENOMEM, FIL_ENUMERIC. */
int fil_implicit_restore_pattern(fil_sim *sim, fil_error *err);
int fil_implicit_refactor(fil_sim *sim, fil_error *err);

typedef struct fil_energy {
    double total, bending, capillary, tension, work;
    double contact; /* the barrier's energy (barrier.c); 0 with the rule */
} fil_energy;
/* eq. Energy plus the work of the end forces, and the barrier's energy, at
 * the current state. */
void fil_sim_energy(fil_sim *sim, fil_energy *out);
/* max_i |1 - |x_s(s_i)|| at the current state. */
double fil_sim_stretch(fil_sim *sim);
/* max_i |x_ss(s_i)| of the current positions (x_ss and y_ss overwritten). */
double fil_sim_max_curvature(fil_sim *sim);

/* ---- remeshing near contact (remesh.c) ---- */
/* u sampled at s_i = i/M, i = 0..M, resampled at s_j = j/M_new by a natural
 * cubic spline in s (u_ss = 0 at the ends, as the free ends' x_ss = 0);
 * both M >= 2. FIL_ENOMEM or FIL_ENUMERIC from GSL. */
int fil_resample(const double *u, size_t M, double *out, size_t M_new, fil_error *err);
/* The state moved to the grid of M_new intervals at the same time, pulling
 * direction and arc-length parametrisation (positions resampled by
 * fil_resample). The past states are not carried over: the next step is
 * backward Euler. On failure sim is unchanged. */
int fil_sim_remesh(fil_sim *sim, const fil_scene *scene, size_t M_new, fil_error *err);

/* Whether a contact search found two stations close enough for the grid in
 * contact (remesh.c, REFINE_RANGE); also where the penalty stiffens. */
int fil_sim_in_contact(const fil_sim *sim);
/* A run's grids: the scene's, the grid in contact, and the finest, for bends
 * too tight for the grid in contact (fil_scene_finest_M). */
typedef struct fil_grids {
    size_t base, contact, finest;
} fil_grids;
/* The grid sim should be on: the contact grid in contact, back to the base
 * grid a while (COARSEN_AFTER) after the last contact at t_near; in contact,
 * the finest grid while a bend is too tight for the contact grid, back to
 * the contact grid once bends have been loose for BEND_CALM steps, which
 * *calm counts (remesh.c); else its own. */
size_t fil_grid_wanted(fil_sim *sim, const fil_grids *g, double t_near, long *calm);

/* The state restarted from the positions (x, y) on M_new intervals at the
 * same time and pulling direction; no past states, so the next step is
 * backward Euler. On failure sim is unchanged. */
int fil_sim_restart(fil_sim *sim, const fil_scene *scene, const double *x, const double *y,
                    size_t M_new, fil_error *err);

/* ---- certified rests (rest.c; docs/scene.md, "Rest and stability") ---- */
/* RMS distance between two shapes of n stations after the best rigid
 * superposition of the first on the second (2D Procrustes). */
double fil_shape_distance(const double *ax, const double *ay, const double *bx,
                          const double *by, size_t n);

enum fil_probe_outcome { FIL_PROBE_STABLE = 0, FIL_PROBE_ESCAPED = 1, FIL_PROBE_OPEN = 2 };
typedef struct fil_probe {
    double t, duration, amplitude, distance; /* kick time, time followed, kick, final distance */
    int outcome;                             /* enum fil_probe_outcome */
} fil_probe;

/* What fil_rest_check saw at this trace point. */
enum fil_rest_verdict {
    FIL_REST_NONE,    /* nothing decided */
    FIL_REST_FOUND,   /* a rest, and no probe asked for (equilibrium.probe = 0) */
    FIL_REST_PROBING, /* a candidate rest: kicked, now followed */
    FIL_REST_STABLE,  /* the probe came back: a certified rest */
    FIL_REST_ESCAPED, /* the probe left: the run goes on from the kicked state */
    FIL_REST_SADDLE,  /* the spectrum found a saddle: the state was kicked along its
                         unstable mode and restarted, the run goes on */
};

typedef struct fil_rest {
    double tol, kick, omega, window;
    long seed;
    double *buf;                  /* window start, rest shape, a remesh's copy: 6 n_max */
    size_t n_max, M;              /* M: the grid of the stored shapes */
    double t_win;                 /* start of the current window */
    double v0, W0, lambda0;       /* the last window's speed (< 0: none), length, and the
                                     relaxation rate it gave (0: none) */
    int probing, extended;
    double t_kick, d_kick, probe_len, probe_len0, d_check; /* d_kick: the kick achieved */
    double t_rest;                /* time of the last candidate rest */
    long n_probes, n_escapes;
    fil_probe last;               /* the probe that ended last */
    int spectrum;                 /* equilibrium.spectrum */
    double growth;                /* the last spectrum's leading rate (NaN: none) */
    long unstable, n_saddles;     /* its eigenvalues above the margin (-1: none), saddles */
    int at_saddle;                /* the last candidate was a saddle, kicked, not yet left
                                     for another candidate */
} fil_rest;

int fil_rest_init(fil_rest *r, const fil_scene *sc, size_t M_max, fil_error *err);
void fil_rest_free(fil_rest *r);
/* The windows start again from sim's state. */
void fil_rest_restart(fil_rest *r, const fil_sim *sim);
/* At the end of a run: a probe under way is ended, open, into r->last;
 * returns whether there was one. */
int fil_rest_close(fil_rest *r, const fil_sim *sim);
/* After a remesh: a probe's rest shape is resampled to sim's grid. */
int fil_rest_regrid(fil_rest *r, const fil_sim *sim, fil_error *err);
/* At a trace point: *verdict is an enum fil_rest_verdict. A candidate is
 * kicked here, through sim's kick force. FIL_OK or an error code. */
int fil_rest_check(fil_rest *r, fil_sim *sim, const fil_scene *sc, int in_contact,
                   int *verdict, fil_error *err);

/* ---- the run loop's state and its checkpoints (run.c, step.c, checkpoint.c) ---- */
/* The run loop's own state between two steps: with fil_sim, fil_rest and
 * the result so far, everything the next step depends on. */
typedef struct fil_loop {
    double *x2, *y2;       /* x^{n-2}, for the error estimate */
    size_t n_max;          /* room in x2, y2: the stations of the finest grid */
    double dt2;            /* t_{n-1} - t_{n-2} */
    double E_prev;         /* the error controller: E of the last accepted step */
    int after_reject;      /* the last candidate was rejected */
    double h;              /* the last step tried */
    double h_limit_prev;   /* the limits' last step, from which they grow back */
    double h_tension;      /* the tension cap, which grows back likewise */
    double h_want;         /* the step the error control wants */
    double h_newton;       /* the implicit step's Newton: below the last step it failed at,
                              growing back slowly (step.c) */
    double t_near;         /* the last time a contact search found a pair */
    long bend_calm;        /* accepted steps since a bend was last too tight for the
                              grid in contact (fil_grid_wanted) */
    double next_trace, next_snap; /* the output schedule */
    double dt_logged;      /* the step of the last adaptivity event */
    double stretch;        /* at the last step */
    double wall_s;         /* wall time of the run up to the checkpoint */
} fil_loop;

/* ---- one step (step.c): step control, stepper, evolve; run.c drives ---- */
/* The step to try and why: h_limit is the step the limits allow (the
 * scene's step shortened near contact and by the tension time, growing back
 * from the last), which the IMEX step's penalty follows; h is h_limit or,
 * under the error control, shorter; controlled: the control judges it. */
typedef struct fil_step_size {
    double h, h_limit;
    int controlled;
} fil_step_size;
/* The run's largest step: the scene's dt under the physical times (IMEX),
 * or under the trace interval trace_dt (implicit). */
double fil_step_base(const fil_scene *sc, double trace_dt);
/* The tension time, a fifth of 1/max|T|^2: it bounds the IMEX step. */
double fil_step_tension_time(const fil_sim *sim);
/* The step control's state at t = 0 for the largest step dt_base. */
void fil_step_start(const fil_scene *sc, fil_loop *lp, double dt_base);
/* The step the limits and the error control allow now (lp: h, h_tension). */
void fil_step_limits(const fil_scene *sc, const fil_sim *sim, fil_loop *lp, double dt_base,
                     fil_step_size *s);
/* s->h landed on the end of the probe's kick (implicit) and on t_end. */
void fil_step_land(const fil_scene *sc, const fil_sim *sim, fil_loop *lp, fil_step_size *s);
/* The candidate of a step s->h and the error control's verdict: *accepted,
 * or a rejection counted in r and a shorter step wished in lp. */
int fil_step_try(const fil_scene *sc, fil_sim *sim, fil_loop *lp, fil_result *r,
                 const fil_step_size *s, int *accepted, fil_error *err);
/* The accepted candidate becomes the state. */
void fil_step_commit(fil_sim *sim, fil_loop *lp, const fil_step_size *s);
/* The PI controller on the normalised error E of a step h (lp: E_prev,
 * after_reject): the next step after an accepted one (E <= 1), or the step
 * to retry after a rejected one (E > 1; NaN: a candidate that blew up). */
double fil_control_accept(fil_loop *c, double h, double E);
double fil_control_reject(fil_loop *c, double h, double E);

/* ---- the result as it grows (result.c) ---- */
/* The state as the next snapshot, on the run's finest grid r->M: when sim's
 * grid is finer, the snapshots before are resampled to it once; a coarser
 * state is resampled up. FIL_ENOMEM. */
int fil_result_add_snapshot(fil_result *r, const fil_sim *sim);
/* A trace point: energies of sim's state, the stretch and the step dt. */
int fil_result_add_trace(fil_result *r, fil_sim *sim, double stretch, double dt);
/* An adaptivity event: time, step and grid after a change. */
int fil_result_add_event(fil_result *r, double t, double dt, long M);
int fil_result_add_probe(fil_result *r, const fil_probe *p);

/* A copy of the whole state: sim, rest (skipped when rest->buf is NULL, no
 * rest stop), the loop and the result so far. FIL_ENOMEM. Every piece of
 * state is named once, in checkpoint.c's visit_* functions, for taking and
 * for restoring; a new state block is a new visit_ function there. */
int fil_checkpoint_take(const fil_sim *sim, const fil_rest *rest, const fil_loop *loop,
                        const fil_result *r, fil_checkpoint **out);
/* The state back: sim initialised from the scene on the checkpoint's grid
 * and overwritten, rest (fil_rest_init'ed by the caller, or with buf NULL),
 * the loop's values into loop (its x2, y2 allocated by the caller for the
 * scene's grid in contact) and the result's arrays into a zeroed r. */
int fil_checkpoint_restore(const fil_checkpoint *ck, const fil_scene *sc, fil_sim *sim,
                           fil_rest *rest, fil_loop *loop, fil_result *r, fil_error *err);
/* The result alone (a zeroed r), e.g. for a copy to save while the run goes
 * on; sc is the scene whose grids its counts are checked against. */
int fil_checkpoint_result(const fil_checkpoint *ck, const fil_scene *sc, fil_result *r,
                          fil_error *err);
/* The checkpoint as the group /checkpoint of an open HDF5 file (an hid_t),
 * and back: negative or an error code on failure. */
int fil_checkpoint_put_h5(int64_t file, const fil_checkpoint *ck);
int fil_checkpoint_get_h5(int64_t file, const char *name, fil_checkpoint **out, fil_error *err);

/* ---- initial shapes (initial.c) ---- */
/* Stations of the initial shape on s_i = i/M, unit length, uniform arc length. */
int fil_initial_shape(const fil_initial *init, long seed, size_t M, double *x, double *y,
                      fil_error *err);
/* The free-free beam eigenfunction n, normalised to int_0^1 phi^2 ds = 1. */
double fil_beam_mode(int n, double s);
/* initial.shape = file reads its stations with fil_read_positions
 * (fil_positions.h). */

/* ---- contact detection (contact.c) ----
 * Near-contact partners (appendix A) of stations (x[i], y[i]), i < n, at arc
 * length s_i = i h: for each station i, the station j nearest to it in the
 * plane among those with |s_j - s_i| > exclude (evaluated as |j - i| h >
 * exclude), kept only when that distance is below radius; ties go to the
 * smaller j. Outputs: partner[i] (or -1) and dist[i] (or INFINITY), and, when
 * min_dist is not NULL, the smallest dist[i] (INFINITY when no pair is within
 * radius: then no contact work is needed). h > 0, exclude >= 0 and radius > 0
 * (INFINITY allowed for both); every coordinate must be finite (FIL_EINVAL).
 * n < 2 is no error: nobody has a partner. */
typedef struct fil_contact fil_contact;

/* A workspace for up to max_stations stations; fil_contact_find grows it when
 * given more. NULL when out of memory. */
fil_contact *fil_contact_new(size_t max_stations);
void fil_contact_free(fil_contact *w);
/* O(M log M) per call for a filament folded into strands at least ~2 epsilon
 * apart (bounding boxes along the filament, see contact.c); no allocation
 * unless the workspace must grow (FIL_ENOMEM if that fails). */
int fil_contact_find(fil_contact *w, const double *x, const double *y, size_t n, double h,
                     double exclude, double radius, int *partner, double *dist,
                     double *min_dist, fil_error *err);
/* After fil_contact_find on the same positions: for each station i with a
 * partner j, the nearest station within radius, |k - i| h and |k - j| h
 * above exclude, on the other side of i from j ((x_k - x_i).(x_j - x_i) < 0),
 * or -1, into other[i]. */
int fil_contact_find_other(fil_contact *w, const double *x, const double *y, size_t n, double h,
                           double exclude, double radius, const int *partner, int *other);
/* The O(n^2) oracle of the tests and benchmark, identical results; w is
 * unused and may be NULL. */
int fil_contact_find_brute(fil_contact *w, const double *x, const double *y, size_t n, double h,
                           double exclude, double radius, int *partner, double *dist,
                           double *min_dist, fil_error *err);

#endif
