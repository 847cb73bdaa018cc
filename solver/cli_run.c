/* filament run SCENE.json -o RUN.h5 [--json] [--force] [--progress-every S]
 *              [--checkpoint-every S] [-q];  filament run --resume RUN.h5 [...] */
#define _GNU_SOURCE
#include "cli.h"
#include "fil.h"

#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

static const char usage[] =
    "usage: filament run SCENE.json -o RUN.h5 [--json] [--force]\n"
    "                    [--progress-every SECONDS] [--checkpoint-every SECONDS] [-q]\n"
    "       filament run --resume RUN.h5 [-o OUT.h5] [options as above]\n"
    "\n"
    "Runs the scene (docs/scene.md) and writes its trajectory as an H5MD run file\n"
    "(docs/runfile.md): positions and tension at the output times, energy, stretch\n"
    "and step-size traces, every parameter and the scene text.\n"
    "\n"
    "  -o, --output FILE  the run file (required); written under a temporary name\n"
    "                     and renamed when complete. Checked before the first step:\n"
    "                     its folder must exist and be writable, and FILE must not\n"
    "                     exist (exit 2 otherwise)\n"
    "  --force            overwrite FILE if it exists\n"
    "  --json             print a summary object on stdout: status, t, steps,\n"
    "                     steps_rejected (error-controlled runs), energy,\n"
    "                     energy_initial, energy_bending, energy_capillary,\n"
    "                     max_stretch, wall_s, reason, output, t_rest, probes,\n"
    "                     escapes, energy_rises, energy_checked, energy_rise_max\n"
    "                     (the energy law, docs/model.md); with equilibrium.\n"
    "                     spectrum growth, unstable, saddles (docs/spectrum.md)\n"
    "  --progress-every S when stderr is not a terminal, a progress line every S\n"
    "                     seconds of wall time (default 10; 0: at every trace\n"
    "                     point, about 1000 a run)\n"
    "  --checkpoint-every S  every S seconds of wall time (default 60; 0: never)\n"
    "                     the run file is written as it stands, status\n"
    "                     \"interrupted\", with a checkpoint of the whole state\n"
    "  --resume RUN.h5    continue the interrupted run in RUN.h5 (its scene is in\n"
    "                     it), into RUN.h5 unless -o: it ends bit for bit as the\n"
    "                     run without the interruption would have\n"
    "  -q, --quiet        no progress at all\n"
    "  -h, --help         this text\n"
    "\n"
    "Progress goes to stderr: a bar on a terminal, else lines such as\n"
    "  filament run: t = 0.000393 (65.5% of 0.0006), 77976 steps, dt 4.41e-09,\n"
    "    energy -2735.9634, stretch 0.0046, probing, 1m05s elapsed, ~48s left\n"
    "(one line): the time reached and its fraction of t_end, the steps taken,\n"
    "the last step, the energy and the stretch max|1 - |x_s|| now, \"probing\"\n"
    "while a stability probe is under way, and the wall time left to t_end at\n"
    "the rate of simulated time per wall second over the last minute (\"time\n"
    "left unknown\" for the first 5 s). The step shrinks in contact, so the\n"
    "estimate can grow; with an equilibrium object the run may stop at a\n"
    "certified rest long before t_end.\n"
    "\n"
    "SIGINT (Ctrl-C) or SIGTERM: the step under way is finished, the run file\n"
    "written with status \"interrupted\" and its checkpoint, and the exit code is\n"
    "128 + the signal's number (130, 143); a second signal ends it at once.\n"
    "\n"
    "A diverging run is a result: status \"diverged\" with the time and reason,\n"
    "exit 0. Bad input exits 2.\n";

/* The time-left estimate: samples of (wall time, simulated time) at least
 * SAMPLE_S apart, enough of them to reach back over RATE_WINDOW_S; the rate
 * of the recent past, because the step shrinks by orders of magnitude once
 * the filament is in contact and the run's average would promise too much. */
#define RATE_WINDOW_S 60.0
#define RATE_MIN_S 5.0
#define SAMPLE_S 1.0
#define N_SAMPLES 64

struct progress {
    double every, next_line; /* lines: their spacing and the next one's wall time */
    double wall[N_SAMPLES], t[N_SAMPLES];
    int n, head;             /* samples held, and where the next goes */
};

/* Wall seconds to t_end, or -1 while the history is shorter than RATE_MIN_S
 * or the time has not moved. */
static double time_left(struct progress *pr, const fil_progress *p)
{
    int newest = (pr->head + N_SAMPLES - 1) % N_SAMPLES;
    if (pr->n == 0 || p->wall_s - pr->wall[newest] >= SAMPLE_S) {
        pr->wall[pr->head] = p->wall_s;
        pr->t[pr->head] = p->t;
        pr->head = (pr->head + 1) % N_SAMPLES;
        if (pr->n < N_SAMPLES) pr->n++;
    }
    /* the newest sample at least a window old, else the oldest there is */
    int ref = (pr->head + N_SAMPLES - pr->n) % N_SAMPLES;
    for (int k = 1; k <= pr->n; k++) {
        int i = (pr->head + N_SAMPLES - k) % N_SAMPLES;
        if (p->wall_s - pr->wall[i] >= RATE_WINDOW_S) {
            ref = i;
            break;
        }
    }
    double span = p->wall_s - pr->wall[ref], moved = p->t - pr->t[ref];
    if (span < RATE_MIN_S || moved <= 0) return -1;
    return fmax(p->t_end - p->t, 0) * span / moved;
}

/* "~7m40s left", or "time left unknown" */
static void describe_left(double eta, char *buf, size_t n)
{
    char d[32];
    if (eta < 0) {
        snprintf(buf, n, "time left unknown");
        return;
    }
    base_format_duration(eta, d, sizeof d);
    snprintf(buf, n, "~%s left", d);
}

static void progress_bar(const fil_progress *p, void *ctx)
{
    char left[48];
    describe_left(time_left(ctx, p), left, sizeof left);
    int width = 40, done = (int)(width * fmin(p->t / p->t_end, 1));
    /* \033[K clears what a longer previous line left */
    fprintf(stderr, "\r[%.*s%*s] t = %.4g / %.4g, %s%s\033[K", done,
            "########################################", width - done, "", p->t, p->t_end, left,
            p->probing ? ", probing" : "");
}

static void progress_line(const fil_progress *p, void *ctx)
{
    struct progress *pr = ctx;
    char left[48], elapsed[32];
    double eta = time_left(pr, p);
    if (p->wall_s < pr->next_line) return;
    pr->next_line = p->wall_s + pr->every;
    describe_left(eta, left, sizeof left);
    base_format_duration(p->wall_s, elapsed, sizeof elapsed);
    fprintf(stderr,
            "filament run: t = %.4g (%.1f%% of %.4g), %ld steps, dt %.3g, energy %.8g, "
            "stretch %.2g%s, %s elapsed, %s\n",
            p->t, 100 * p->t / p->t_end, p->t_end, p->steps, p->dt, p->energy, p->stretch,
            p->probing ? ", probing" : "", elapsed, left);
    fflush(stderr);
}

/* The periodic checkpoint: the run file as it stands. A failure is a
 * warning (once): the run goes on, and the final write will say more. */
struct saver {
    const char *out, *text;
    const fil_scene *scene;
    int warned;
};

static int save_run(const fil_result *so_far, void *ctx, fil_error *unused)
{
    (void)unused;
    struct saver *sv = ctx;
    fil_error err = {0};
    if (fil_write_run(sv->out, sv->scene, sv->text, so_far, 1, &err) && !sv->warned) {
        fprintf(stderr, "filament run: warning: checkpoint not written: %s\n", err.msg);
        sv->warned = 1;
    }
    return 0;
}

/* The scene and checkpoint of the interrupted run file `path`. */
static int load_resume(const char *path, fil_scene *scene, char **text, fil_checkpoint **ck)
{
    fil_error err = {0};
    char version[64];
    int rc = fil_read_checkpoint(path, NULL, 0, text, version, ck, &err);
    if (rc) return cli_fail("run", base_exit_code(rc), "--resume: %s", err.msg);
    json_error_t jerr;
    json_t *root = json_loads(*text, 0, &jerr);
    rc = !root || fil_scene_from_json(root, scene, &err);
    json_decref(root);
    if (rc) {
        free(*text);
        fil_checkpoint_free(*ck);
        return cli_fail("run", 2, "--resume: %s: its scene: %s", path, root ? err.msg : jerr.text);
    }
    if (strcmp(version, fil_version()))
        fprintf(stderr,
                "filament run: warning: %s was checkpointed by code %s, this is %s: the run "
                "goes on, but not bit for bit as it would have\n",
                path, version, fil_version());
    return 0;
}

struct args {
    const char *out, *resume;
    int json, force, quiet;
    double checkpoint_every;
    volatile sig_atomic_t *stop; /* the signal that stopped the run, or 0 */
};

/* The options into a and pr->every; -1 to go on, else the exit code. */
static int parse_args(int argc, char **argv, struct args *a, struct progress *pr)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'},
                                         {"json", no_argument, 0, 'j'},
                                         {"force", no_argument, 0, 'f'},
                                         {"progress-every", required_argument, 0, 'p'},
                                         {"checkpoint-every", required_argument, 0, 'c'},
                                         {"resume", required_argument, 0, 'r'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:qh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': a->out = optarg; break;
        case 'j': a->json = 1; break;
        case 'f': a->force = 1; break;
        case 'q': a->quiet = 1; break;
        case 'r': a->resume = optarg; break;
        case 'p':
            if (cli_number("run", "--progress-every", optarg, 0, 1e9, &pr->every)) return 2;
            break;
        case 'c':
            if (cli_number("run", "--checkpoint-every", optarg, 0, 1e9, &a->checkpoint_every))
                return 2;
            break;
        case 'h': fputs(usage, stdout); return 0;
        default: return cli_bad_option("run", c, argv);
        }
    }
    return -1;
}

/* The scene and its text, from SCENE.json or from the run file to resume
 * (with its checkpoint); the output checked. 0 or the exit code. */
static int load_scene(int argc, char **argv, struct args *a, fil_scene *scene, char **text,
                      fil_checkpoint **ck)
{
    if (a->resume) {
        if (optind != argc)
            return cli_fail("run", 2, "--resume takes its scene from %s: no SCENE.json",
                            a->resume);
        /* the run's own file is where it goes on, unless told otherwise */
        if (!a->out) a->out = a->resume;
        else if (strcmp(a->out, a->resume) && cli_check_output("run", a->out, a->force))
            return 2;
        return load_resume(a->resume, scene, text, ck) ? 2 : 0;
    }
    if (optind != argc - 1) return cli_fail("run", 2, "expected one SCENE.json (try --help)");
    if (!a->out) return cli_fail("run", 2, "-o/--output: missing (where to write the run file)");
    if (cli_check_output("run", a->out, a->force)) return 2;
    fil_error err = {0};
    int rc = fil_scene_load(argv[optind], scene, text, &err);
    return rc ? cli_fail("run", base_exit_code(rc), "%s", err.msg) : 0;
}

/* The run's summary object on stdout (--json). */
static int print_summary(const fil_result *res, const char *out)
{
    json_t *o = json_pack("{ss s:f s:I s:I s:f s:f s:f s:f s:f s:f s:ss:s}", "status",
                          fil_status_name(res->status), "t", res->t, "steps",
                          (json_int_t)res->steps, "steps_rejected",
                          (json_int_t)res->steps_rejected, "energy", res->energy,
                          "energy_initial", res->energy_initial, "energy_bending",
                          res->energy_bending, "energy_capillary", res->energy_capillary,
                          "max_stretch", res->max_stretch, "wall_s", res->wall_s, "reason",
                          res->reason, "output", out);
    json_object_set_new(o, "t_rest", isnan(res->t_rest) ? json_null() : json_real(res->t_rest));
    json_object_set_new(o, "probes", json_integer((json_int_t)res->n_probes));
    json_object_set_new(o, "escapes", json_integer((json_int_t)res->n_escapes));
    json_object_set_new(o, "energy_rises", json_integer((json_int_t)res->energy_rises));
    json_object_set_new(o, "energy_checked", json_integer((json_int_t)res->energy_checked));
    json_object_set_new(o, "energy_rise_max", json_real(res->energy_rise_max));
    if (res->unstable >= 0) { /* equilibrium.spectrum took one */
        json_object_set_new(o, "growth", json_real(res->growth));
        json_object_set_new(o, "unstable", json_integer((json_int_t)res->unstable));
        json_object_set_new(o, "saddles", json_integer((json_int_t)res->n_saddles));
    }
    if (res->newton_iterations > 0) {
        json_object_set_new(o, "newton_iterations", json_integer(res->newton_iterations));
        json_object_set_new(o, "jacobians", json_integer(res->jacobians));
        json_object_set_new(o, "newton_failures", json_integer(res->newton_failures));
    }
    return cli_print_json(o);
}

/* The run, with progress and checkpoints, into *res; 0 or the exit code. */
static int run_scene(const struct args *a, const fil_scene *scene, const char *text,
                     fil_checkpoint *ck, struct progress *pr, fil_result *res)
{
    int bar = !a->quiet && isatty(2);
    struct saver sv = {a->out, text, scene, 0};
    pr->next_line = pr->every;
    fil_run_opts ro = {.progress = a->quiet ? NULL : bar ? progress_bar : progress_line,
                       .ctx = pr,
                       .stop = a->stop,
                       .resume = ck,
                       .checkpoint_every = a->checkpoint_every,
                       .save = save_run,
                       .save_ctx = &sv};
    fil_error err = {0};
    int rc = fil_run_with(scene, res, &ro, &err);
    if (bar) fputc('\n', stderr);
    if (rc) return cli_fail("run", base_exit_code(rc), "%s", err.msg);
    /* the output was checked before the run, and checkpoints may have
     * written it since */
    rc = fil_write_run(a->out, scene, text, res, 1, &err);
    if (rc) {
        fil_result_free(res);
        return cli_fail("run", base_exit_code(rc), "%s", err.msg);
    }
    return 0;
}

int cli_run(int argc, char **argv)
{
    struct args a = {.checkpoint_every = 60};
    struct progress pr = {.every = 10};
    int rc = parse_args(argc, argv, &a, &pr);
    if (rc >= 0) return rc;
    fil_scene scene;
    fil_checkpoint *ck = NULL;
    char *text = NULL;
    if ((rc = load_scene(argc, argv, &a, &scene, &text, &ck))) return rc;
    fil_result res;
    a.stop = fil_stop_on_signals();
    rc = run_scene(&a, &scene, text, ck, &pr, &res);
    fil_checkpoint_free(ck);
    free(text);
    if (rc) return rc;
    if (res.status != FIL_RUN_OK)
        fprintf(stderr, "filament run: %s: %s\n", fil_status_name(res.status), res.reason);
    if (res.status == FIL_RUN_INTERRUPTED)
        fprintf(stderr, "filament run: continue with: filament run --resume %s\n", a.out);
    if (a.json) rc = print_summary(&res, a.out);
    /* interrupted: the shell's code of the signal, 128 + its number */
    if (!rc && res.status == FIL_RUN_INTERRUPTED) rc = 128 + *a.stop;
    fil_result_free(&res);
    return rc;
}
