/* Checkpoints and bit-exact restart (solver/checkpoint.c, docs/runfile.md):
 * `filament run` stopped by SIGINT or SIGTERM at a random moment writes a
 * readable run file with status `interrupted`, and `filament run --resume`
 * ends bit for bit where the same run without the interruption ends - the
 * independent truth here is that uninterrupted run. At draft (with the
 * stability probe under way), at standard interrupted on the grid refined
 * in contact, under error control, under the implicit integrator (with the
 * contact search skipped, and in contact with a kept Jacobian), and from
 * the periodic checkpoint of a run killed with SIGKILL. In process, without
 * the clock: a run stopped at a chosen trace point, written, read and
 * resumed; the same file with a count, an index or a type that does not
 * hold, refused by name; and a run after a stopped one. */
#include "fil_positions.h"
#include "testutil.h"

#include <check.h>
#include <hdf5.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* Fig. 5a's seed at draft to its first folds, with the rest stop: about
 * 27000 steps, 4 s of one core. */
static const char draft_scene[] =
    "{\"omega\": 2500, \"force\": 0, \"initial\": {\"shape\": \"sine\", \"mode\": 1,"
    " \"amplitude\": 0.05}, \"resolution\": \"draft\", \"t_end\": 1.6e-4,"
    " \"output\": {\"every\": 2e-5}, \"equilibrium\": {}}";

/* A hairpin zipping at standard, pulled apart from t = 4e-5: refined to
 * M = 400 from t = 1.1e-5 to 6.6e-5 (steps 645 to 3989 of 4902), so most of
 * its 6 s of one core are on the refined grid. */
static const char standard_scene[] =
    "{\"omega\": 1000, \"force\": [{\"t\": 0, \"F\": 0}, {\"t\": 4e-5, \"F\": 3000}],"
    " \"initial\": {\"shape\": \"hairpin\"}, \"resolution\": \"standard\", \"t_end\": 8e-5,"
    " \"output\": {\"every\": 1e-5}}";

/* Under error control (3327 steps, 8 rejected, 0.3 s) with the rest stop. */
static const char tol_scene[] =
    "{\"omega\": 800, \"force\": 100, \"initial\": {\"shape\": \"sine\", \"mode\": 3,"
    " \"amplitude\": 0.05}, \"resolution\": {\"tol\": 1e-9, \"M\": 100}, \"t_end\": 6e-4,"
    " \"equilibrium\": {}}";

/* Fig. 5a's seed under the implicit integrator, approaching contact at
 * M = 200 (1018 steps, 0.42 s): at 940 of the steps the contact search was
 * skipped (the nearest pair, stations just beyond the search's 4 epsilon of
 * arc length, 4.2 to 4.5 epsilon apart, could not have come within 4), so
 * the step's rule had no partners. */
static const char implicit_approach_scene[] =
    "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
    " \"resolution\": {\"tol\": 1e-5, \"M\": 200, \"integrator\": \"implicit\"}, \"t_end\": 7e-5}";

/* The same to its first contact (1018 steps, 0.5 s): refined to M = 400 at
 * step 797 (t = 7.8e-5), where most of the wall time goes and Newton's kept
 * Jacobian holds pairs. */
static const char implicit_contact_scene[] =
    "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
    " \"resolution\": {\"tol\": 1e-5, \"M\": 100, \"integrator\": \"implicit\"}, \"t_end\": 1e-4}";

/* The same with the barrier on both sides (1039 steps, 2 s): in contact
 * from t = 7.8e-5 on M = 400, its pattern holding the reaction's rows. */
static const char implicit_barrier_scene[] =
    "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
    " \"resolution\": {\"tol\": 1e-5, \"M\": 100, \"integrator\": \"implicit\"}, \"t_end\": 1.3e-4,"
    " \"contact_force\": \"barrier\", \"contact_partners\": \"both_sides\"}";

/* Everything a run's file says about its trajectory, which a resumed run
 * must reproduce to the bit. */
static const char *const trajectory[] = {
    "/particles/filament/position/value", "/particles/filament/position/step",
    "/particles/filament/position/time",  "/observables/tension/value",
    "/observables/energy/value",          "/observables/energy/step",
    "/observables/energy/time",           "/observables/energy_bending/value",
    "/observables/energy_capillary/value", "/observables/stretch/value",
    "/observables/dt/value",              "/observables/adaptivity/time",
    "/observables/adaptivity/dt",         "/observables/adaptivity/M",
    "/observables/probes/time",           "/observables/probes/distance",
    "/observables/probes/outcome"};

static void assert_same_trajectory(const char *ref, const char *got)
{
    for (size_t k = 0; k < sizeof trajectory / sizeof trajectory[0]; k++) {
        size_t na, nb;
        void *a = tu_read_dataset(ref, trajectory[k], &na), *b = tu_read_dataset(got, trajectory[k], &nb);
        ck_assert_msg(na == nb, "%s: %zu bytes, the uninterrupted run's %zu", trajectory[k], nb, na);
        ck_assert_msg(na == 0 || memcmp(a, b, na) == 0, "%s differs from the uninterrupted run",
                      trajectory[k]);
        free(a);
        free(b);
    }
    char *sa = tu_read_string_attr(ref, "/parameters", "status");
    char *sb = tu_read_string_attr(got, "/parameters", "status");
    ck_assert_ptr_nonnull(sa);
    ck_assert_ptr_nonnull(sb);
    ck_assert_str_eq(sa, sb);
    free(sa);
    free(sb);
}

static double frand(double lo, double hi) { return lo + (hi - lo) * rand() / (double)RAND_MAX; }

/* Runs `cmd` in the background, sends it `sig` after `delay` seconds, and
 * returns its exit code (its stderr goes to dir/leg.log). */
static int run_signalled(const char *dir, const char *cmd, const char *sig, double delay)
{
    char full[20000], *out;
    snprintf(full, sizeof full,
             "%s 2>>%s/leg.log & p=$!; sleep %.3f; kill -%s $p 2>/dev/null; wait $p; echo $?", cmd,
             dir, delay, sig);
    tu_run(full, &out, NULL);
    int rc = atoi(out);
    free(out);
    return rc;
}

/* A test's folder with the scene and the uninterrupted run, ref.h5: its
 * wall time and what it printed. */
struct setup {
    char *dir, scene[4200], run[4200], ref[4200];
    double wall;
    json_t *ref_json;
};

static void set_up(struct setup *c, const char *scene_text)
{
    srand((unsigned)time(NULL) ^ (unsigned)getpid());
    c->dir = tu_tmpdir();
    snprintf(c->scene, sizeof c->scene, "%s/scene.json", c->dir);
    snprintf(c->run, sizeof c->run, "%s/run.h5", c->dir);
    snprintf(c->ref, sizeof c->ref, "%s/ref.h5", c->dir);
    tu_write(c->scene, scene_text);
    char cmd[16384], *out, *err;
    snprintf(cmd, sizeof cmd, "%s run %s -o %s -q --json", tu_bin("filament"), c->scene, c->ref);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 0);
    c->ref_json = tu_json(out);
    c->wall = json_real_value(json_object_get(c->ref_json, "wall_s"));
    free(out);
    free(err);
}

static void tear_down(struct setup *c)
{
    json_decref(c->ref_json);
    free(c->dir);
}

/* After an interruption: a readable run file, status interrupted. */
static void check_interrupted(const char *path)
{
    char *status = tu_read_string_attr(path, "/parameters", "status");
    ck_assert_ptr_nonnull(status);
    ck_assert_str_eq(status, "interrupted");
    free(status);
    fil_positions pos;
    fil_error err;
    ck_assert_msg(fil_read_positions(path, -1, &pos, &err) == FIL_OK, "%s", err.msg);
    ck_assert_uint_ge(pos.n, 101);
    fil_positions_free(&pos);
}

/* The piece /checkpoint/NAME of an interrupted run file, malloc'ed: *n
 * values of `size` bytes. */
static void *checkpoint_item(const char *path, const char *name, size_t size, size_t *n)
{
    char full[200];
    snprintf(full, sizeof full, "/checkpoint/%s", name);
    size_t bytes;
    void *v = tu_read_dataset(path, full, &bytes);
    ck_assert_msg(v && bytes % size == 0, "%s: no %s", path, full);
    *n = bytes / size;
    return v;
}

/* Where an interruption is to land, judged on its run file. */
typedef int landing(const char *path);

/* on the grid in contact, M = 400 in the scenes here */
static int on_refined_grid(const char *path)
{
    size_t n;
    long *M = checkpoint_item(path, "sim/M", sizeof *M, &n);
    int yes = *M == 400;
    free(M);
    return yes;
}

/* with the implicit step's Jacobian kept for the next step */
static int jacobian_kept(const char *path)
{
    size_t n;
    double *a0_J = checkpoint_item(path, "implicit/a0_J", sizeof *a0_J, &n);
    int yes = *a0_J > 0;
    free(a0_J);
    return yes;
}

/* with a kept Jacobian, away from contact, where the search is skipped
 * while nothing moves enough to make a pair (sim.c, contact_possible) */
static int partners_not_searched(const char *path)
{
    size_t n;
    double *margin = checkpoint_item(path, "sim/contact_margin", sizeof *margin, &n);
    int yes = *margin > 0.0 && jacobian_kept(path);
    free(margin);
    return yes;
}

/* in contact, with a kept Jacobian whose pattern holds pairs */
static int in_contact_with_a_kept_jacobian(const char *path)
{
    size_t n;
    int *partner = checkpoint_item(path, "implicit/pattern_partner", sizeof *partner, &n);
    int pairs = 0;
    for (size_t i = 0; i < n; i++) pairs += partner[i] >= 0;
    free(partner);
    return pairs > 0 && on_refined_grid(path) && jacobian_kept(path);
}

/* The last leg: --resume to the end, which prints what the uninterrupted
 * run printed, but for its wall time and file name. */
static void resume_to_end(const char *path, json_t *ref)
{
    char cmd[16384], *out, *err;
    snprintf(cmd, sizeof cmd, "%s run --resume %s -q --json", tu_bin("filament"), path);
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == 0, "--resume: exit %d: %s", rc, err);
    json_t *o = tu_json(out);
    const char *key;
    json_t *v;
    json_object_foreach(ref, key, v) {
        if (!strcmp(key, "wall_s") || !strcmp(key, "output")) continue;
        ck_assert_msg(json_equal(v, json_object_get(o, key)), "--resume printed another %s: %s",
                      key, out);
    }
    json_decref(o);
    free(out);
    free(err);
}

/* The scene interrupted `legs` times by `sig` at random moments, each
 * resumed; when `where` is given, one interruption must land there (an
 * attempt whose interruptions all miss is made again). */
static void interrupt_and_resume(const char *scene_text, int legs, const char *sig, int sig_code,
                                 landing *where, double lo, double hi)
{
    struct setup c;
    set_up(&c, scene_text);
    char *dir = c.dir, *scene = c.scene, *run = c.run, cmd[16384];
    const double wall = c.wall;
    int done = 0;
    for (int attempt = 0; attempt < 4 && !done; attempt++) {
        remove(run);
        int ok = 1, landed = !where;
        for (int leg = 0; leg < legs && ok; leg++) {
            if (leg == 0)
                snprintf(cmd, sizeof cmd, "%s run %s -o %s -q", tu_bin("filament"), scene, run);
            else snprintf(cmd, sizeof cmd, "%s run --resume %s -q", tu_bin("filament"), run);
            double delay = frand(lo, hi) * wall;
            int rc = run_signalled(dir, cmd, sig, delay);
            fprintf(stderr, "checkpoint: %s after %.2f s of a %.2f s run: exit %d\n", sig, delay,
                    wall, rc);
            /* done before the signal: the machine ran faster than the reference */
            if (rc == 0) {
                ok = 0;
                break;
            }
            ck_assert_int_eq(rc, sig_code);
            check_interrupted(run);
            landed |= where && where(run);
        }
        if (!ok || !landed) continue;
        resume_to_end(run, c.ref_json);
        assert_same_trajectory(c.ref, run);
        done = 1;
    }
    ck_assert_msg(done, "no attempt interrupted the run as asked");
    tear_down(&c);
}

START_TEST(sigint_at_draft_twice_then_resume_is_bit_identical)
{
    interrupt_and_resume(draft_scene, 2, "INT", 130, NULL, 0.1, 0.35);
}
END_TEST

START_TEST(sigint_at_standard_refined_in_contact_then_resume_is_bit_identical)
{
    interrupt_and_resume(standard_scene, 1, "INT", 130, on_refined_grid, 0.2, 0.6);
}
END_TEST

START_TEST(sigterm_under_error_control_then_resume_is_bit_identical)
{
    interrupt_and_resume(tol_scene, 1, "TERM", 143, NULL, 0.2, 0.6);
}
END_TEST

/* The implicit step reads what its last step left: the partners and
 * whether the search ran, and the Jacobian Newton kept (its pattern, its
 * values, its a0 and age). */
START_TEST(sigint_under_the_implicit_integrator_then_resume_is_bit_identical)
{
    interrupt_and_resume(implicit_approach_scene, 1, "INT", 130, partners_not_searched, 0.3, 0.7);
    interrupt_and_resume(implicit_contact_scene, 1, "INT", 130, in_contact_with_a_kept_jacobian,
                         0.5, 0.85);
}
END_TEST

/* The barrier's pattern (its reaction's rows, the partners on the other
 * side) is rebuilt from the checkpoint as it was. */
START_TEST(sigint_with_the_barrier_then_resume_is_bit_identical)
{
    interrupt_and_resume(implicit_barrier_scene, 1, "INT", 130, in_contact_with_a_kept_jacobian,
                         0.65, 0.9);
}
END_TEST

/* kill -9 leaves the last periodic checkpoint, which goes on exactly; the
 * checkpoints written before did not disturb the run either. */
START_TEST(sigkill_resumes_from_the_periodic_checkpoint)
{
    struct setup c;
    set_up(&c, tol_scene);
    char *dir = c.dir, *scene = c.scene, *run = c.run, cmd[16384];
    const double wall = c.wall;
    int done = 0;
    for (int attempt = 0; attempt < 4 && !done; attempt++) {
        remove(run);
        snprintf(cmd, sizeof cmd, "%s run %s -o %s -q --checkpoint-every 0.03", tu_bin("filament"),
                 scene, run);
        double delay = frand(0.4, 0.7) * wall;
        int rc = run_signalled(dir, cmd, "KILL", delay);
        fprintf(stderr, "checkpoint: KILL after %.2f s of a %.2f s run: exit %d\n", delay, wall,
                rc);
        if (rc == 0 || access(run, F_OK)) continue; /* finished, or killed before any checkpoint */
        ck_assert_int_eq(rc, 137);
        check_interrupted(run);
        char *reason = tu_read_string_attr(run, "/parameters", "reason");
        ck_assert_ptr_nonnull(strstr(reason, "checkpoint at t = "));
        free(reason);
        resume_to_end(run, c.ref_json);
        assert_same_trajectory(c.ref, run);
        done = 1;
    }
    ck_assert_msg(done, "no attempt was killed after a checkpoint and before the end");
    tear_down(&c);
}
END_TEST

START_TEST(resume_refuses_what_it_cannot_continue)
{
    char *dir = tu_tmpdir(), scene[4200], cmd[16384], *out, *err;
    snprintf(scene, sizeof scene, "%s/scene.json", dir);
    tu_write(scene, "{\"omega\": 50, \"initial\": {\"shape\": \"straight\"}, \"resolution\": \"draft\", \"t_end\": 1e-5}");
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/done.h5 -q", tu_bin("filament"), scene, dir);
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
    /* a finished run has no checkpoint */
    snprintf(cmd, sizeof cmd, "%s run --resume %s/done.h5", tu_bin("filament"), dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_msg(strstr(err, "status ok, no checkpoint"), "%s", err);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s run --resume %s/missing.h5", tu_bin("filament"), dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_msg(strstr(err, "missing.h5"), "%s", err);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s run --resume %s/done.h5 %s", tu_bin("filament"), dir, scene);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_msg(strstr(err, "no SCENE.json"), "%s", err);
    free(out);
    free(err);
    snprintf(cmd, sizeof cmd, "%s run %s -o %s/x.h5 --checkpoint-every -1", tu_bin("filament"),
             scene, dir);
    ck_assert_int_eq(tu_run(cmd, &out, &err), 2);
    ck_assert_msg(strstr(err, "--checkpoint-every"), "%s", err);
    free(out);
    free(err);
    free(dir);
}
END_TEST


/* ---- in process: interrupted at a chosen trace point, not by the clock ---- */

/* Fig. 5a's seed at draft with the rest stop, to t = 2e-5 (about 3000
 * steps, 0.3 s): the rest detector's state and the result's arrays are in
 * every checkpoint. */
static const char small_scene[] =
    "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
    " \"resolution\": \"draft\", \"t_end\": 2e-5, \"output\": {\"every\": 5e-6},"
    " \"equilibrium\": {}}";

static void parse_scene(const char *text, fil_scene *sc)
{
    json_t *root = tu_json(text);
    fil_error err = {0};
    ck_assert_msg(fil_scene_from_json(root, sc, &err) == FIL_OK, "%s", err.msg);
    json_decref(root);
}

/* A stop request at the trace point `at`, as a signal handler would set it. */
struct stop_at {
    long traces, at;
    volatile sig_atomic_t stop;
};

static void count_traces(const fil_progress *p, void *ctx)
{
    (void)p;
    struct stop_at *s = ctx;
    if (++s->traces == s->at) s->stop = 1;
}

/* The scene run until the stop at trace point `at` into the run file `path`. */
static void run_interrupted(const char *text, long at, const char *path)
{
    fil_scene sc;
    parse_scene(text, &sc);
    struct stop_at s = {0, at, 0};
    fil_run_opts o = {.progress = count_traces, .ctx = &s, .stop = &s.stop};
    fil_result r;
    fil_error err = {0};
    ck_assert_msg(fil_run_with(&sc, &r, &o, &err) == FIL_OK, "%s", err.msg);
    ck_assert_int_eq(r.status, FIL_RUN_INTERRUPTED);
    ck_assert_ptr_nonnull(r.checkpoint);
    ck_assert_msg(fil_write_run(path, &sc, text, &r, 1, &err) == FIL_OK, "%s", err.msg);
    fil_result_free(&r);
}

#define SAME_ARRAY(a, b, field, n)                                                               \
    ck_assert_msg((n) == 0 || memcmp((a)->field, (b)->field, (n) * sizeof *(a)->field) == 0,      \
                  #field " differs from the uninterrupted run")

static void assert_same_result(const fil_result *a, const fil_result *b)
{
    ck_assert_int_eq(a->status, b->status);
    ck_assert_int_eq(a->steps, b->steps);
    ck_assert(memcmp(&a->t, &b->t, sizeof a->t) == 0);
    ck_assert(memcmp(&a->energy, &b->energy, sizeof a->energy) == 0);
    ck_assert_uint_eq(a->M, b->M);
    ck_assert_uint_eq(a->n_snap, b->n_snap);
    ck_assert_uint_eq(a->n_trace, b->n_trace);
    ck_assert_uint_eq(a->n_events, b->n_events);
    ck_assert_uint_eq(a->n_probe_log, b->n_probe_log);
    const size_t ns = a->n_snap, nst = a->M + 1, nt = a->n_trace;
    SAME_ARRAY(a, b, snap_step, ns);
    SAME_ARRAY(a, b, snap_t, ns);
    SAME_ARRAY(a, b, snap_xy, 2 * ns * nst);
    SAME_ARRAY(a, b, snap_tension, ns * nst);
    SAME_ARRAY(a, b, trace_step, nt);
    SAME_ARRAY(a, b, trace_t, nt);
    SAME_ARRAY(a, b, trace_energy, nt);
    SAME_ARRAY(a, b, trace_stretch, nt);
    SAME_ARRAY(a, b, trace_dt, nt);
    SAME_ARRAY(a, b, event_t, a->n_events);
    SAME_ARRAY(a, b, event_M, a->n_events);
    SAME_ARRAY(a, b, probe_t, a->n_probe_log);
    SAME_ARRAY(a, b, probe_outcome, a->n_probe_log);
}

/* Interrupted at the 300th trace point, written, read back and resumed in
 * this process: the result is the uninterrupted run's to the bit. */
START_TEST(checkpoint_written_read_and_resumed_in_process_is_bit_identical)
{
    char *dir = tu_tmpdir(), path[4200];
    snprintf(path, sizeof path, "%s/run.h5", dir);
    fil_scene sc;
    parse_scene(small_scene, &sc);
    fil_result ref, got;
    fil_error err = {0};
    ck_assert_msg(fil_run(&sc, &ref, NULL, NULL, &err) == FIL_OK, "%s", err.msg);
    run_interrupted(small_scene, 300, path);
    char *text, version[64];
    fil_checkpoint *ck;
    ck_assert_msg(fil_read_checkpoint(path, NULL, 0, &text, version, &ck, &err) == FIL_OK, "%s",
                  err.msg);
    ck_assert_str_eq(text, small_scene);
    fil_run_opts o = {.resume = ck};
    ck_assert_msg(fil_run_with(&sc, &got, &o, &err) == FIL_OK, "%s", err.msg);
    ck_assert_int_gt(got.steps, 0);
    assert_same_result(&ref, &got);
    fil_result_free(&ref);
    fil_result_free(&got);
    fil_checkpoint_free(ck);
    free(text);
    free(dir);
}
END_TEST

/* Sets element `at` of /checkpoint/NAME in the run file `path` to v. */
static void set_checkpoint_value(const char *path, const char *name, size_t at, long v)
{
    char full[200];
    snprintf(full, sizeof full, "/checkpoint/%s", name);
    hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    ck_assert_int_ge(f, 0);
    hid_t ds = H5Dopen2(f, full, H5P_DEFAULT);
    ck_assert_msg(ds >= 0, "%s: no %s", path, full);
    hid_t space = H5Dget_space(ds), one = H5Screate(H5S_SCALAR);
    hsize_t coord = at;
    ck_assert_int_ge(H5Sselect_elements(space, H5S_SELECT_SET, 1, &coord), 0);
    ck_assert_int_ge(H5Dwrite(ds, H5T_NATIVE_LONG, one, space, H5P_DEFAULT, &v), 0);
    H5Sclose(one);
    H5Sclose(space);
    H5Dclose(ds);
    H5Fclose(f);
}

/* Counts and indices a checkpoint must not be trusted with: each names an
 * array's length or a station, and sizes or indexes what a resume
 * allocates (rest.c copies rest/M + 1 values into a scratch of the finest
 * grid's; run.c reads the last trace point; result/M with an even n_snap
 * made 2 n_snap (M + 1) wrap to 0). */
static const struct corruption {
    const char *item;
    size_t at;
    long value;
    const char *named; /* what the refusal says */
} corruptions[] = {
    {"rest/M", 0, 100000, "rest/M: 100000"},
    {"result/n_trace", 0, 0, "result/n_trace: 0"},
    {"result/n_snap", 0, 1L << 60, "result/n_snap: 1152921504606846976"},
    {"result/M", 0, LONG_MAX, "result/M: 9223372036854775807"},
    {"sim/partner", 7, 100000, "sim/partner: station 7's partner 100000"},
};

START_TEST(resume_refuses_a_checkpoint_whose_counts_do_not_hold)
{
    const struct corruption *c = &corruptions[_i];
    char *dir = tu_tmpdir(), path[4200], cmd[16384], *out, *err;
    snprintf(path, sizeof path, "%s/run.h5", dir);
    run_interrupted(small_scene, 300, path);
    set_checkpoint_value(path, c->item, c->at, c->value);
    snprintf(cmd, sizeof cmd, "%s run --resume %s -o %s/resumed.h5 -q", tu_bin("filament"), path,
             dir);
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == 2 && strstr(err, c->named), "%s = %ld: exit %d: %s", c->item, c->value,
                  rc, err);
    free(out);
    free(err);
    free(dir);
}
END_TEST

/* A piece of another type, here the trace's times as a string: refused as
 * bad input, by its name, before its size is allocated. */
START_TEST(resume_refuses_a_piece_of_another_type)
{
    char *dir = tu_tmpdir(), path[4200], cmd[16384], *out, *err;
    snprintf(path, sizeof path, "%s/run.h5", dir);
    run_interrupted(small_scene, 300, path);
    hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_int_ge(H5Ldelete(f, "/checkpoint/result/trace_t", H5P_DEFAULT), 0);
    hid_t str = H5Tcopy(H5T_C_S1), space = H5Screate(H5S_SCALAR);
    H5Tset_size(str, 8);
    hid_t ds = H5Dcreate2(f, "/checkpoint/result/trace_t", str, space, H5P_DEFAULT, H5P_DEFAULT,
                          H5P_DEFAULT);
    ck_assert_int_ge(ds, 0);
    ck_assert_int_ge(H5Dwrite(ds, str, H5S_ALL, H5S_ALL, H5P_DEFAULT, "seconds"), 0);
    H5Dclose(ds);
    H5Sclose(space);
    H5Tclose(str);
    H5Fclose(f);
    snprintf(cmd, sizeof cmd, "%s run --resume %s -o %s/resumed.h5 -q", tu_bin("filament"), path,
             dir);
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == 2 && strstr(err, "/checkpoint/result/trace_t: strings, not numbers"), "exit %d: %s",
                  rc, err);
    free(out);
    free(err);
    free(dir);
}
END_TEST

/* fil_stop_on_signals arms the flag afresh: a run started after a stopped
 * one in the same process (a sweep's records, one after another) goes on. */
START_TEST(a_run_after_a_stopped_one_goes_on)
{
    fil_scene sc;
    parse_scene(small_scene, &sc);
    fil_run_opts o = {.stop = fil_stop_on_signals()};
    ck_assert_int_eq(raise(SIGINT), 0);
    ck_assert_int_eq(*o.stop, SIGINT);
    fil_result r;
    fil_error err = {0};
    ck_assert_msg(fil_run_with(&sc, &r, &o, &err) == FIL_OK, "%s", err.msg);
    ck_assert_int_eq(r.status, FIL_RUN_INTERRUPTED);
    fil_result_free(&r);
    o.stop = fil_stop_on_signals();
    ck_assert_msg(fil_run_with(&sc, &r, &o, &err) == FIL_OK, "%s", err.msg);
    /* to t_end, still changing (the rest stop is on) */
    ck_assert_msg(r.status == FIL_RUN_EVOLVING, "%s: %s", fil_status_name(r.status), r.reason);
    fil_result_free(&r);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
}
END_TEST

Suite *checkpoint_suite(void)
{
    Suite *s = suite_create("checkpoint");
    TCase *tc = tcase_create("checkpoint");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, resume_refuses_what_it_cannot_continue);
    suite_add_tcase(s, tc);
    TCase *in_process = tcase_create("in_process");
    tcase_set_timeout(in_process, 600);
    tcase_add_test(in_process, checkpoint_written_read_and_resumed_in_process_is_bit_identical);
    tcase_add_loop_test(in_process, resume_refuses_a_checkpoint_whose_counts_do_not_hold, 0,
                        sizeof corruptions / sizeof corruptions[0]);
    tcase_add_test(in_process, resume_refuses_a_piece_of_another_type);
    tcase_add_test(in_process, a_run_after_a_stopped_one_goes_on);
    suite_add_tcase(s, in_process);
    tc = tcase_create("signals");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, sigint_at_draft_twice_then_resume_is_bit_identical);
    tcase_add_test(tc, sigint_at_standard_refined_in_contact_then_resume_is_bit_identical);
    tcase_add_test(tc, sigterm_under_error_control_then_resume_is_bit_identical);
    tcase_add_test(tc, sigint_under_the_implicit_integrator_then_resume_is_bit_identical);
    tcase_add_test(tc, sigint_with_the_barrier_then_resume_is_bit_identical);
    tcase_add_test(tc, sigkill_resumes_from_the_periodic_checkpoint);
    suite_add_tcase(s, tc);
    return s;
}
