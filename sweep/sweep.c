/* sweep CONFIG.json: a grid of scenes run across MPI ranks into a catalogue.
 * The command layer: options, messages, progress and the summary; exit 0
 * when every run has its record, 2 on bad input, 1 on other failures. */
#define _GNU_SOURCE
#include "sweep.h"

#include <errno.h>
#include <getopt.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char usage[] =
    "usage: [mpirun -np N] sweep CONFIG.json [-o CAT.h5] [--force] [--checkpoint S]\n"
    "                                   [--quiet] [--list]\n"
    "\n"
    "Runs every scene of the sweep config (docs/sweep.md) - the cartesian product\n"
    "of its grid over the base scene, then its explicit runs - classifies each\n"
    "final shape and writes the shape catalogue (docs/catalogue.md). Rank 0 hands\n"
    "out runs one at a time and runs simulations too; any number of ranks gives\n"
    "the same records.\n"
    "\n"
    "Resumable: each finished run is kept in CAT.h5.parts/ at once; run the same\n"
    "command again after a crash or a kill and only the unfinished runs run.\n"
    "SIGTERM or SIGINT (to any rank or to mpirun): every rank ends its run after\n"
    "the step under way with a checkpoint (CAT.h5.parts/<run_id>.run.h5), the\n"
    "catalogue of the finished runs is built, and the exit code is 128 + the\n"
    "signal's number; the same command continues the checkpointed runs, bit for\n"
    "bit as they would have gone on.\n"
    "\n"
    "  -o, --output FILE   the catalogue (default: the config's \"output\"). Checked\n"
    "                      before the first run (exit 2): not a folder, and the\n"
    "                      nearest existing folder above it (the missing ones are\n"
    "                      made) a writable folder\n"
    "  --force             reuse a catalogue or parts directory of a different\n"
    "                      config (its runs shared with this one are kept)\n"
    "  --checkpoint S      rebuild the catalogue every S seconds while running\n"
    "                      (default 60; 0: only at the end)\n"
    "  -q, --quiet         no line per finished run on stderr\n"
    "  --list              print the expanded runs as JSON lines and exit\n"
    "  -h, --help          this text\n"
    "  --version           the code's version\n"
    "\n"
    "stdout: one JSON summary object (runs, statuses, classes, failures, and\n"
    "rank0_record_s, rank 0's seconds on storing the records and reporting).\n";

struct cli {
    int rank, size, force, quiet, list;
    double checkpoint_s;
    const char *config, *output;
};

static int fail(const struct cli *c, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Only rank 0 speaks: the other ranks hold the same config and would say
 * the same thing once each. */
static int fail(const struct cli *c, int code, const char *fmt, ...)
{
    if (c->rank != 0) return code;
    va_list ap;
    va_start(ap, fmt);
    cli_vfail(NULL, code, fmt, ap);
    va_end(ap);
    return code;
}

/* Options; returns -1 to go on, else the exit code. */
static int parse_options(int argc, char **argv, struct cli *c)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'},
                                         {"force", no_argument, 0, 'f'},
                                         {"checkpoint", required_argument, 0, 'c'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"list", no_argument, 0, 'l'},
                                         {"help", no_argument, 0, 'h'},
                                         {"version", no_argument, 0, 'v'},
                                         {0, 0, 0, 0}};
    c->checkpoint_s = 60;
    opterr = 0;
    int o;
    while ((o = getopt_long(argc, argv, ":o:qh", opts, NULL)) != -1) {
        switch (o) {
        case 'o': c->output = optarg; break;
        case 'f': c->force = 1; break;
        case 'q': c->quiet = 1; break;
        case 'l': c->list = 1; break;
        case 'c': {
            char *end = NULL;
            c->checkpoint_s = strtod(optarg, &end);
            if (end == optarg || *end || !isfinite(c->checkpoint_s) || c->checkpoint_s < 0)
                return fail(c, 2, "--checkpoint: '%s' is not a number of seconds >= 0", optarg);
            break;
        }
        case 'h':
            if (c->rank == 0) fputs(usage, stdout);
            return 0;
        case 'v':
            if (c->rank == 0) printf("sweep %s\n", fil_version());
            return 0;
        case ':': return fail(c, 2, "option %s needs a value", argv[optind - 1]);
        default: return fail(c, 2, "unknown option '%s' (try --help)", argv[optind - 1]);
        }
    }
    if (optind != argc - 1) return fail(c, 2, "expected one CONFIG.json (try --help)");
    c->config = argv[optind];
    return -1;
}

static char *read_file(const char *path, swp_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        swp_error_set(err, SWP_EINVAL, "%s: cannot read", path);
        return NULL;
    }
    size_t cap = 1 << 16, len = 0, got;
    char *buf = malloc(cap);
    while (buf && (got = fread(buf + len, 1, cap - len - 1, f)) > 0) {
        len += got;
        if (cap - len < 2) {
            char *bigger = realloc(buf, cap *= 2);
            if (!bigger) free(buf);
            buf = bigger;
        }
    }
    fclose(f);
    if (!buf) swp_error_set(err, SWP_ENOMEM, "%s: out of memory", path);
    else buf[len] = '\0';
    return buf;
}

static int list_runs(const swp_config *cfg)
{
    for (size_t i = 0; i < cfg->n; i++) {
        const swp_run *r = &cfg->runs[i];
        json_t *o = json_pack("{sI ss ss sf sO}", "index", (json_int_t)i, "run_id", r->id, "label",
                              r->label, "cost", r->cost, "scene", r->scene);
        if (!o || json_dumpf(o, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17))) return 1;
        fputc('\n', stdout);
        json_decref(o);
    }
    return 0;
}

struct report {
    const swp_config *cfg;
    int quiet;
};

static void report(const swp_progress *p, void *ctx)
{
    const struct report *r = ctx;
    if (r->quiet) return;
    const cat_row *row = &p->rec->run.row;
    char eta[32];
    base_format_duration(p->eta_s, eta, sizeof eta);
    fprintf(stderr,
            "sweep: [%zu/%zu] run %zu (%s) %s%s%s, %.2f s on rank %d | %zu running, %zu failed, "
            "%zu diverged, ~%s left\n",
            p->finished, p->total, p->index, r->cfg->runs[p->index].label, row->status,
            row->class_name[0] ? " " : "", row->class_name, row->wall_s, p->rank, p->running,
            p->failed, p->diverged, eta);
}

struct failures {
    const swp_config *cfg;
    json_t *list;
};

static void note_failure(size_t i, const char *status, const char *reason, void *ctx)
{
    struct failures *f = ctx;
    const swp_run *r = &f->cfg->runs[i];
    json_array_append_new(f->list, json_pack("{sI ss ss ss ss}", "run", (json_int_t)i, "run_id",
                                             r->id, "label", r->label, "status", status, "reason",
                                             reason));
}

/* SIGTERM (a cluster's preemption) and SIGINT stop the sweep: each rank's
 * run ends after its step with a checkpoint (swp_farm_opts.stop). */
static volatile sig_atomic_t *stop_signal;

/* What the farm did besides finishing runs. */
struct farm_counts {
    size_t resumed, interrupted, continued;
    double record_s; /* rank 0's time on the records (swp_farm_opts) */
};

/* The summary: human lines on stderr, one JSON object on stdout. */
static int summarise(const struct cli *c, const swp_config *cfg, const swp_summary *sum,
                     const struct farm_counts *n, double wall_s, json_t *failures)
{
    size_t resumed = n->resumed;
    char took[32];
    base_format_duration(wall_s, took, sizeof took);
    fprintf(stderr, "sweep: %zu/%zu runs in %s (%zu resumed) in %s on %d rank%s\n",
            sum->finished, sum->total, cfg->output, resumed, took, c->size,
            c->size == 1 ? "" : "s");
    json_t *status = json_object(), *cls = json_object();
    fputs("sweep: status:", stderr);
    for (int s = 0; s < CAT_NSTATUS; s++) {
        json_object_set_new(status, cat_status_name(s), json_integer((json_int_t)sum->status[s]));
        if (sum->status[s]) fprintf(stderr, " %s %zu", cat_status_name(s), sum->status[s]);
    }
    fputs("\nsweep: class:", stderr);
    for (int k = 0; k <= CAT_NCLASSES; k++) {
        const char *name = k < CAT_NCLASSES ? cat_class_name((enum cat_class)k) : "none";
        json_object_set_new(cls, name, json_integer((json_int_t)sum->cls[k]));
        if (sum->cls[k]) fprintf(stderr, " %s %zu", name, sum->cls[k]);
    }
    fputc('\n', stderr);
    if (n->continued)
        fprintf(stderr, "sweep: %zu run%s continued from %s checkpoint\n", n->continued,
                n->continued == 1 ? "" : "s", n->continued == 1 ? "its" : "their");
    if (n->interrupted || *stop_signal)
        fprintf(stderr,
                "sweep: stopped by a signal: %zu run%s checkpointed in %s.parts; the same "
                "command continues %s\n",
                n->interrupted, n->interrupted == 1 ? "" : "s", cfg->output,
                n->interrupted == 1 ? "it" : "them");
    for (size_t i = 0; i < json_array_size(failures); i++) {
        json_t *f = json_array_get(failures, i);
        fprintf(stderr, "sweep: run %lld (%s) %s: %s\n",
                (long long)json_integer_value(json_object_get(f, "run")),
                json_string_value(json_object_get(f, "label")),
                json_string_value(json_object_get(f, "status")),
                json_string_value(json_object_get(f, "reason")));
    }
    json_t *o = json_pack("{ss sI sI sI sI sI sI si sf sf so so sO}", "output", cfg->output, "runs",
                          (json_int_t)sum->total, "finished", (json_int_t)sum->finished, "ran",
                          (json_int_t)(sum->finished - resumed), "resumed", (json_int_t)resumed,
                          "interrupted", (json_int_t)n->interrupted, "continued",
                          (json_int_t)n->continued, "ranks", c->size, "wall_s", wall_s,
                          "rank0_record_s", n->record_s, "status", status, "class", cls,
                          "failures", failures);
    int rc = !o || json_dumpf(o, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17));
    fputc('\n', stdout);
    json_decref(o);
    return rc ? 1 : 0;
}

/* An output the end could not write, refused (exit 2) before any run: the
 * catalogue is built from the parts only once every run is done, hours
 * later. The store makes the folders above it (mkdir -p), so the nearest one
 * that exists must be a writable folder; the path itself must not be a
 * folder, nor an existing parts directory unwritable. Whether an existing
 * catalogue may be resumed or replaced is the store's to say. */
static int check_output(const struct cli *c, const char *out)
{
    struct stat sb;
    char dir[FIL_PATH_MAX], parts[FIL_PATH_MAX + 8];
    if (!*out) return fail(c, 2, "-o: an empty path");
    if (stat(out, &sb) == 0 && S_ISDIR(sb.st_mode))
        return fail(c, 2, "%s: is a folder, not a catalogue", out);
    snprintf(parts, sizeof parts, "%s.parts", out);
    if (stat(parts, &sb) == 0 && S_ISDIR(sb.st_mode) && access(parts, W_OK | X_OK))
        return fail(c, 2, "%s: its parts directory %s is not writable (%s)", out, parts,
                    strerror(errno));
    snprintf(dir, sizeof dir, "%s", out);
    for (;;) {
        char *slash = strrchr(dir, '/');
        if (!slash) snprintf(dir, sizeof dir, ".");
        else if (slash == dir) slash[1] = '\0'; /* "/name" is in "/" */
        else *slash = '\0';
        if (stat(dir, &sb) == 0) break;
        if ((errno != ENOENT && errno != ENOTDIR) || !slash || slash == dir)
            return fail(c, 2, "%s: its folder %s: %s", out, dir, strerror(errno));
    }
    if (!S_ISDIR(sb.st_mode)) return fail(c, 2, "%s: %s is not a folder", out, dir);
    if (access(dir, W_OK | X_OK))
        return fail(c, 2, "%s: its folder %s is not writable (%s)", out, dir, strerror(errno));
    return -1;
}

/* Rank 0: the config, the store; the code every rank exits with (-1: go on). */
static int prepare(const struct cli *c, char **text, swp_config *cfg, swp_store **st)
{
    swp_error err = {0};
    if (!(*text = read_file(c->config, &err))) return fail(c, err.code, "%s", err.msg);
    if (swp_config_parse(*text, c->config, cfg, &err))
        return fail(c, base_exit_code(err.code), "%s: %s", c->config, err.msg);
    if (c->output && strlen(c->output) >= sizeof cfg->output - 16)
        return fail(c, 2, "-o: longer than %zu characters", sizeof cfg->output - 17);
    if (c->output) snprintf(cfg->output, sizeof cfg->output, "%s", c->output);
    if (c->list) return list_runs(cfg);
    int code = check_output(c, cfg->output);
    if (code != -1) return code;
    if (swp_store_open(cfg, c->force, st, &err))
        return fail(c, base_exit_code(err.code), "%s", err.msg);
    if (swp_store_dropped(*st))
        fprintf(stderr,
                "sweep: %s.parts/records.log: a torn last record (%llu bytes, a write the "
                "sweep was killed in) cut off; its run runs again\n",
                cfg->output, (unsigned long long)swp_store_dropped(*st));
    if (swp_store_count(*st) && strcmp(swp_store_started_by(*st), fil_version()))
        fprintf(stderr,
                "sweep: warning: this sweep was started by code %s, this is %s: the "
                "catalogue will mix the records of both\n",
                swp_store_started_by(*st), fil_version());
    return -1;
}

static int sweep(struct cli *c)
{
    char *text = NULL;
    swp_config cfg;
    memset(&cfg, 0, sizeof cfg);
    swp_store *st = NULL;
    swp_error err = {0};
    int code = c->rank == 0 ? prepare(c, &text, &cfg, &st) : -1;
    if (swp_mpi_share(&code, &text, &err)) code = fail(c, 1, "%s", err.msg);
    if (code == -1 && c->rank != 0 && swp_config_parse(text, c->config, &cfg, &err))
        code = fail(c, 1, "rank %d: %s", c->rank, err.msg);
    if (code != -1) {
        free(text);
        swp_config_free(&cfg);
        swp_store_close(st);
        return code;
    }
    struct farm_counts n = {st ? swp_store_count(st) : 0, 0, 0, 0.0};
    struct report rep = {&cfg, c->quiet};
    swp_farm_opts opts = {c->checkpoint_s, report, &rep, stop_signal, &n.interrupted,
                          &n.continued, &n.record_s};
    double t0 = base_now_s();
    code = 0;
    if (swp_farm_run(&cfg, st, &opts, &err)) code = fail(c, 1, "%s", err.msg);
    if (c->rank == 0) {
        swp_summary sum;
        struct failures f = {&cfg, json_array()};
        if (swp_store_build(st, &sum, note_failure, &f, &err))
            code = fail(c, base_exit_code(err.code), "%s", err.msg);
        else if (summarise(c, &cfg, &sum, &n, base_now_s() - t0, f.list))
            code = fail(c, 1, "stdout: cannot write the summary");
        json_decref(f.list);
    }
    /* stopped: the shell's code of the signal, 128 + its number (a rank
     * that rank 0 told to stop, flag 1, and rank 0 when only a worker was
     * signalled, say SIGTERM's: the preemption's) */
    if (!code && (*stop_signal || n.interrupted))
        code = 128 + (*stop_signal > 1 ? *stop_signal : SIGTERM);
    free(text);
    swp_config_free(&cfg);
    swp_store_close(st);
    return code;
}

int main(int argc, char **argv)
{
    struct cli c;
    memset(&c, 0, sizeof c);
    swp_error err = {0};
    cli_name("sweep");
    if (swp_mpi_init(&argc, &argv, &c.rank, &c.size, &err)) return cli_fail(NULL, 1, "%s", err.msg);
    stop_signal = fil_stop_on_signals();
    /* GSL's failures as statuses, which the runs report as errors, not
     * GSL's abort: its handler is the process's, set here once (fil.h) */
    gsl_set_error_handler_off();
    int code = parse_options(argc, argv, &c);
    if (code == -1) code = sweep(&c);
    swp_mpi_finalize();
    return code;
}
