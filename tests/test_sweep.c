/* The MPI sweep (sweep/, docs/sweep.md): grid expansion and run ids; the same
 * records with 1, 2 and 3 ranks; kill -9 at a random moment and resume; bad
 * configs and foreign catalogues refused with exit 2, nothing touched;
 * diverging and failing runs recorded while the sweep completes; each
 * record's contact model and energy law. */
#include "sweep.h"
#include "testutil.h"

#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* Six runs of at most ~1 s at t_end = 1e-4 on the IMEX step at M = 100 (the
 * draft preset until it became the implicit step): two Omegas, a sine and a
 * hairpin, then a pulled one and one with a large step (the %s: more runs
 * before those). */
static const char tiny_grid[] =
    "{\"base\": {\"omega\": 500, \"resolution\": {\"M\": 100, \"dt\": 5e-8}, \"refine\": 0, \"t_end\": %g,\n"
    "          \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05, \"skew\": 0.01}},\n"
    " \"grid\": {\"omega\": [500, 2500],\n"
    "          \"initial\": [{\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05, \"skew\": 0.01},\n"
    "                      {\"shape\": \"hairpin\"}]},\n"
    " \"runs\": [%s{\"force\": 300},\n"
    "          {\"resolution\": {\"M\": 100, \"dt\": 2e-5}}],\n"
    " \"output\": \"cat.h5\"}\n";

static char *write_config(const char *dir, const char *name, const char *text)
{
    char *path = malloc(4096);
    snprintf(path, 4096, "%s/%s", dir, name);
    tu_write(path, text);
    return path;
}

static char *tiny_config(const char *dir, double t_end)
{
    char text[2048];
    snprintf(text, sizeof text, tiny_grid, t_end, "");
    return write_config(dir, "grid.json", text);
}

/* Runs `mpirun -np N sweep ARGS` in dir; returns the exit code. */
static int sweep(const char *dir, int np, const char *args, char **out, char **err)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "cd %s && mpirun --oversubscribe -np %d %s %s", dir, np,
             tu_bin("sweep"), args);
    return tu_run(cmd, out, err);
}

/* A sweep that must succeed; its stdout summary. */
static json_t *sweep_ok(const char *dir, int np, const char *args)
{
    char *out, *err;
    int rc = sweep(dir, np, args, &out, &err);
    ck_assert_msg(rc == 0, "np %d %s: exit %d: %s", np, args, rc, err);
    json_t *sum = tu_json(out);
    free(out);
    free(err);
    return sum;
}

static double frand_in(double lo, double hi) { return lo + (hi - lo) * rand() / (double)RAND_MAX; }

static long long field(const json_t *o, const char *key)
{
    return (long long)json_integer_value(json_object_get(o, key));
}

static cat_catalogue *open_cat(const char *dir, const char *name)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    cat_catalogue *cat = NULL;
    cat_error err = {0};
    ck_assert_msg(cat_open(path, 0, &cat, &err) == CAT_OK, "%s: %s", path, err.msg);
    return cat;
}

/* Each row of dir/name's catalogue with its run, to `check`; returns the
 * catalogue, open, for the caller's own checks. */
static cat_catalogue *check_each_run(const char *dir, const char *name,
                                     void (*check)(const cat_row *row, const cat_run *run))
{
    cat_catalogue *cat = open_cat(dir, name);
    cat_row *rows;
    size_t n;
    cat_error err = {0};
    ck_assert_int_eq(cat_read_table(cat, &rows, &n, &err), CAT_OK);
    for (size_t i = 0; i < n; i++) {
        cat_run r;
        ck_assert_int_eq(cat_read_run(cat, rows[i].run_id, &r, &err), CAT_OK);
        check(&rows[i], &r);
        cat_run_free(&r);
    }
    free(rows);
    return cat;
}

static int same_doubles(const double *a, const double *b, size_t n)
{
    return n == 0 || memcmp(a, b, n * sizeof *a) == 0;
}

/* Field by field: the struct has padding. */
static int same_band(const cat_band *a, const cat_band *b)
{
    return a->parallel == b->parallel && a->loop == b->loop && a->a0 == b->a0 && a->a1 == b->a1 &&
           a->b0 == b->b0 && a->b1 == b->b1 && a->length == b->length && a->eye == b->eye &&
           a->gap == b->gap && a->alignment == b->alignment;
}

/* Every column but wall_s and every array of every run, bit for bit. */
static void assert_same_records(const char *dir, const char *a, const char *b)
{
    cat_catalogue *ca = open_cat(dir, a), *cb = open_cat(dir, b);
    cat_row *ra, *rb;
    size_t na, nb, ncol;
    cat_error err = {0};
    ck_assert_int_eq(cat_read_table(ca, &ra, &na, &err), CAT_OK);
    ck_assert_int_eq(cat_read_table(cb, &rb, &nb, &err), CAT_OK);
    ck_assert_msg(na == nb, "%s has %zu runs, %s %zu", a, na, b, nb);
    const cat_column *col = cat_columns(&ncol);
    for (size_t i = 0; i < na; i++) {
        for (size_t c = 0; c < ncol; c++) {
            if (!strcmp(col[c].name, "wall_s")) continue; /* the one nondeterministic field */
            const char *pa = (const char *)&ra[i] + col[c].offset;
            const char *pb = (const char *)&rb[i] + col[c].offset;
            int same = col[c].type == CAT_COL_STRING ? !strcmp(pa, pb)
                                                     : !memcmp(pa, pb, col[c].size);
            ck_assert_msg(same, "row %zu column %s differs between %s and %s", i, col[c].name, a, b);
        }
        cat_run xa, xb;
        ck_assert_int_eq(cat_read_run(ca, ra[i].run_id, &xa, &err), CAT_OK);
        ck_assert_int_eq(cat_read_run(cb, ra[i].run_id, &xb, &err), CAT_OK);
        ck_assert(xa.n == xb.n && xa.nbands == xb.nbands && xa.nenergy == xb.nenergy &&
                  xa.nsnap == xb.nsnap);
        ck_assert(same_doubles(xa.x, xb.x, xa.n) && same_doubles(xa.y, xb.y, xa.n));
        ck_assert(same_doubles(xa.energy, xb.energy, xa.nenergy));
        ck_assert(same_doubles(xa.snap_xy, xb.snap_xy, 2 * xa.n * xa.nsnap));
        for (size_t k = 0; k < xa.nbands; k++) ck_assert(same_band(&xa.bands[k], &xb.bands[k]));
        cat_run_free(&xa);
        cat_run_free(&xb);
    }
    free(ra);
    free(rb);
    cat_close(ca, NULL);
    cat_close(cb, NULL);
}

static char *slurp_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    ck_assert_ptr_nonnull(f);
    fseek(f, 0, SEEK_END);
    *len = (size_t)ftell(f);
    rewind(f);
    char *buf = malloc(*len + 1);
    ck_assert_uint_eq(fread(buf, 1, *len, f), *len);
    fclose(f);
    return buf;
}

/* ---------------------------------------------------------------- tests */

/* The solver's statuses are the catalogue's: a row of any of them is taken. */
START_TEST(solver_statuses_are_catalogue_statuses)
{
    for (int i = 0; i < FIL_NSTATUS; i++)
        ck_assert_msg(cat_status_from_name(fil_status_name(i)) >= 0,
                      "fil status %d (%s) is not a catalogue status", i, fil_status_name(i));
}
END_TEST

START_TEST(grid_expansion_and_ids)
{
    char *dir = tu_tmpdir();
    char *cfg = write_config(dir, "g.json",
        "{\"base\": {\"omega\": 1, \"t_end\": 1e-6, \"initial\": {\"shape\": \"straight\"}},"
        " \"grid\": {\"omega\": {\"from\": 100, \"to\": 10000, \"count\": 3, \"log\": true},"
        "          \"seed\": {\"from\": 0, \"to\": 4, \"count\": 3}},"
        " \"runs\": [{\"initial\": {\"shape\": \"sine\", \"mode\": 3, \"amplitude\": 0.1}}],"
        " \"limits\": {\"steps\": 7}, \"output\": \"g.h5\"}");
    char cmd[8192], *out;
    snprintf(cmd, sizeof cmd, "%s --list %s", tu_bin("sweep"), cfg);
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    const double omega[] = {100, 1000, 10000};
    char *line = out;
    for (int i = 0; i < 10; i++) {
        char *nl = strchr(line, '\n');
        ck_assert_ptr_nonnull(nl);
        *nl = '\0';
        json_t *o = tu_json(line);
        ck_assert_int_eq(json_integer_value(json_object_get(o, "index")), i);
        json_t *sc = json_object_get(o, "scene");
        ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(sc, "limits"), "steps")), 7);
        if (i < 9) { /* omega slowest, seed fastest; integer ranges stay integers */
            ck_assert(fabs(json_number_value(json_object_get(sc, "omega")) - omega[i / 3]) <
                      1e-9 * omega[i / 3]);
            ck_assert(json_is_integer(json_object_get(sc, "seed")));
            ck_assert_int_eq(json_integer_value(json_object_get(sc, "seed")), 2 * (i % 3));
        } else { /* the explicit run is merged onto the base */
            ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(sc, "initial"), "mode")), 3);
            ck_assert_str_eq(json_string_value(json_object_get(o, "label")), "runs[0]");
        }
        /* the id is FNV-1a of the canonical scene */
        char *canon = json_dumps(sc, JSON_SORT_KEYS | JSON_COMPACT | JSON_REAL_PRECISION(17));
        char id[17];
        swp_hash(canon, id);
        ck_assert_str_eq(json_string_value(json_object_get(o, "run_id")), id);
        free(canon);
        json_decref(o);
        line = nl + 1;
    }
    ck_assert_str_eq(line, "");
    free(out);
    free(cfg);
    free(dir);
}
END_TEST

START_TEST(ranks_give_identical_records)
{
    char *dir = tu_tmpdir();
    char *cfg = tiny_config(dir, 1e-4);
    char args[4096];
    for (int np = 1; np <= 3; np++) {
        snprintf(args, sizeof args, "-q %s -o np%d.h5", cfg, np);
        json_t *sum = sweep_ok(dir, np, args);
        ck_assert_int_eq(field(sum, "runs"), 6);
        ck_assert_int_eq(field(sum, "finished"), 6);
        ck_assert_int_eq(field(sum, "ranks"), np);
        /* rank 0's time on the records it took in: some, and within the sweep */
        double record_s = json_real_value(json_object_get(sum, "rank0_record_s"));
        ck_assert_msg(record_s > 0 && record_s < json_real_value(json_object_get(sum, "wall_s")),
                      "np %d: rank 0 %g s on its records", np, record_s);
        json_decref(sum);
    }
    assert_same_records(dir, "np1.h5", "np2.h5");
    assert_same_records(dir, "np1.h5", "np3.h5");
    /* the table is in config order, whatever ran first */
    cat_catalogue *cat = open_cat(dir, "np3.h5");
    cat_row *rows;
    size_t n;
    ck_assert_int_eq(cat_read_table(cat, &rows, &n, NULL), CAT_OK);
    ck_assert_str_eq(rows[1].shape, "hairpin");
    ck_assert(rows[2].omega == 2500 && rows[4].force == 300);
    free(rows);
    cat_close(cat, NULL);
    free(cfg);
    free(dir);
}
END_TEST

/* Kills every process of the sweep's session (mpirun gives each rank its own
 * process group, so killing mpirun's group would leave the ranks running),
 * again until none is alive (the dead may stay zombies where init does not
 * reap). */
static void run_and_kill(const char *dir, const char *cfg, double delay)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd,
             "cd %s && { setsid mpirun -np 2 %s -q --checkpoint 0.2 %s >/dev/null 2>&1 & pid=$!; "
             "sleep %.3f; live() { ps -o stat= -s $pid | grep -vc '^Z'; }; "
             /* a rank forked between ps and kill escapes one round */
             "for k in $(seq 50); do ps -o pid= -s $pid | xargs -r kill -9; "
             "[ $(live) = 0 ] && break; sleep 0.1; done; wait $pid; live; }",
             dir, tu_bin("sweep"), cfg, delay);
    char *out;
    tu_run(cmd, &out, NULL);
    ck_assert_msg(atoi(out) == 0, "processes of the killed sweep left: %s", out);
    free(out);
}

START_TEST(kill_and_resume)
{
    char *dir = tu_tmpdir();
    char *cfg = tiny_config(dir, 1e-4);
    char args[4096];
    snprintf(args, sizeof args, "-q %s -o whole.h5", cfg);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    ck_assert_int_eq(sweep(dir, 2, args, NULL, NULL), 0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double whole = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    srand((unsigned)time(NULL) ^ (unsigned)getpid());
    for (int round = 0; round < 2; round++) {
        /* anywhere in the sweep, start-up and the final build included; the
         * second round resumes the first, so it has less left to do */
        double delay = 0.05 + (round ? 0.5 : 1.0) * whole * rand() / RAND_MAX;
        run_and_kill(dir, cfg, delay);
        /* whatever the moment, a catalogue that exists is readable */
        char path[4096];
        snprintf(path, sizeof path, "%s/cat.h5", dir);
        if (access(path, F_OK) == 0) cat_close(open_cat(dir, "cat.h5"), NULL);
        char cmd[4096], *bytes;
        snprintf(cmd, sizeof cmd, "stat -c %%s %s/cat.h5.parts/records.log 2>/dev/null", dir);
        tu_run(cmd, &bytes, NULL);
        fprintf(stderr, "kill_and_resume: killed after %.3f s, a log of %ld bytes\n", delay,
                atol(bytes));
        free(bytes);
    }
    snprintf(args, sizeof args, "-q %s", cfg);
    json_t *sum = sweep_ok(dir, 2, args);
    ck_assert_int_eq(field(sum, "finished"), 6);
    ck_assert_int_eq(field(sum, "resumed") + field(sum, "ran"), 6);
    json_decref(sum);
    assert_same_records(dir, "whole.h5", "cat.h5");
    /* a finished sweep run again runs nothing */
    sum = sweep_ok(dir, 1, args);
    ck_assert_int_eq(field(sum, "ran"), 0);
    json_decref(sum);
    free(cfg);
    free(dir);
}
END_TEST

/* Two hairpins folding (the IMEX step at M = 100), one per rank: Omega = 1500 certified at rest
 * in about 1 s, 2500 still folding at t_end after about 2.3 s (at t_end =
 * 1e-3 both took 0.6 s and a SIGTERM at 0.3 to 0.6 of the whole sweep came
 * after them) */
static const char two_long_runs[] =
    "{\"base\": {\"omega\": 2500, \"resolution\": {\"M\": 100, \"dt\": 5e-8}, \"refine\": 0, \"t_end\": 2e-3,"
    " \"initial\": {\"shape\": \"hairpin\"}, \"equilibrium\": {}},"
    " \"grid\": {\"omega\": [1500, 2500]}, \"output\": \"cat.h5\"}";

/* Runs the sweep on 2 ranks in dir and sends SIGTERM after `delay` s to
 * mpirun (which passes it to the ranks) or to one rank alone (a node's
 * preemption); the summary's count of runs checkpointed. */
static long long run_and_term(const char *dir, const char *cfg, double delay, int one_rank)
{
    char cmd[8192], *out;
    snprintf(cmd, sizeof cmd,
             "cd %s && { mpirun -np 2 %s -q %s > term.json 2>term.err & pid=$!; sleep %.3f; "
             "kill -TERM %s 2>/dev/null; wait $pid; echo $?; }",
             dir, tu_bin("sweep"), cfg, delay, one_rank ? "$(pgrep -P $pid | head -1)" : "$pid");
    tu_run(cmd, &out, NULL);
    int rc = atoi(out);
    free(out);
    char path[4096];
    snprintf(path, sizeof path, "%s/term.json", dir);
    FILE *f = fopen(path, "r");
    json_error_t jerr;
    json_t *sum = f ? json_loadf(f, 0, &jerr) : NULL;
    if (f) fclose(f);
    long long n = sum ? field(sum, "interrupted") : 0;
    fprintf(stderr, "sigterm: after %.2f s to %s: exit %d, %lld checkpointed\n", delay,
            one_rank ? "one rank" : "mpirun", rc, n);
    /* stopped with runs in flight: never a clean exit */
    if (n > 0) ck_assert_int_ne(rc, 0);
    json_decref(sum);
    return n;
}

START_TEST(sigterm_checkpoints_and_resume_continues)
{
    char *dir = tu_tmpdir(), *cfg = write_config(dir, "long.json", two_long_runs);
    char args[4096], cmd[8192], *out;
    snprintf(args, sizeof args, "-q %s -o whole.h5", cfg);
    json_t *sum = sweep_ok(dir, 2, args);
    double whole = json_real_value(json_object_get(sum, "wall_s"));
    json_decref(sum);
    srand((unsigned)time(NULL) ^ (unsigned)getpid());
    long long checkpointed = 0;
    for (int round = 0; round < 4 && checkpointed == 0; round++) {
        long long n = run_and_term(dir, cfg, frand_in(0.3, 0.6) * whole, round % 2);
        if (n == 0) continue;
        checkpointed = n;
        /* each run in flight left an interrupted run file beside the parts */
        snprintf(cmd, sizeof cmd, "ls %s/cat.h5.parts/*.run.h5", dir);
        ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
        int files = 0;
        for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n"), files++) {
            char *status = tu_read_string_attr(line, "/parameters", "status");
            ck_assert_msg(status && !strcmp(status, "interrupted"), "%s: %s", line, status);
            free(status);
        }
        free(out);
        ck_assert_int_eq(files, n);
    }
    ck_assert_msg(checkpointed > 0, "no SIGTERM came while runs were in flight");
    snprintf(args, sizeof args, "-q %s", cfg);
    sum = sweep_ok(dir, 2, args);
    ck_assert_int_eq(field(sum, "finished"), 2);
    ck_assert_int_eq(field(sum, "continued"), checkpointed);
    ck_assert_int_eq(field(sum, "interrupted"), 0);
    json_decref(sum);
    /* continued, they end as the runs of the uninterrupted sweep, to the bit */
    assert_same_records(dir, "whole.h5", "cat.h5");
    snprintf(cmd, sizeof cmd, "ls %s/cat.h5.parts/*.run.h5 2>/dev/null | wc -l", dir);
    tu_run(cmd, &out, NULL);
    ck_assert_int_eq(atoi(out), 0);
    free(out);
    free(cfg);
    free(dir);
}
END_TEST

/* A second sweep on the same output waits a few seconds for the first (a
 * run of minutes, stopped at the end), then names it. */
START_TEST(the_lock_names_its_holder)
{
    char *dir = tu_tmpdir(), *cfg = write_config(dir, "long.json",
                                                 "{\"base\": {\"omega\": 2500, \"resolution\": "
                                                 "{\"M\": 100, \"dt\": 5e-8}, \"refine\": 0, "
                                                 "\"t_end\": 0.01, \"initial\": "
                                                 "{\"shape\": \"hairpin\"}}, \"output\": \"cat.h5\"}");
    char cmd[8192], *out, *err;
    snprintf(cmd, sizeof cmd,
             "cd %s && { %s -q %s >/dev/null 2>&1 & pid=$!; sleep 0.5; "
             "%s -q %s; echo \"rc=$? pid=$pid\"; kill -TERM $pid; wait $pid; }",
             dir, tu_bin("sweep"), cfg, tu_bin("sweep"), cfg);
    tu_run(cmd, &out, &err);
    int rc = -1, pid = -1;
    char *tail = strstr(out, "rc=");
    ck_assert_ptr_nonnull(tail);
    ck_assert_int_eq(sscanf(tail, "rc=%d pid=%d", &rc, &pid), 2);
    ck_assert_int_eq(rc, 2);
    char want[64];
    snprintf(want, sizeof want, "(pid %d on host ", pid);
    ck_assert_msg(strstr(err, "another sweep is running on it") && strstr(err, want), "%s", err);
    free(out);
    free(err);
    free(cfg);
    free(dir);
}
END_TEST

/* Each bad config: exit 2, the message names the field, cat.h5 untouched. */
START_TEST(bad_configs_touch_nothing)
{
    char *dir = tu_tmpdir();
    char *cfg = tiny_config(dir, 2e-5);
    char args[4096], *err;
    snprintf(args, sizeof args, "-q %s", cfg);
    ck_assert_int_eq(sweep(dir, 1, args, NULL, NULL), 0);
    char path[4096];
    snprintf(path, sizeof path, "%s/cat.h5", dir);
    size_t len0, len1;
    char *before = slurp_file(path, &len0);
    static const struct {
        const char *grid, *runs, *extra, *expect;
    } cases[] = {
        {"\"omega\": [500]", "[]", ", \"grdi\": {}", "grdi: unknown field"},
        {"\"omega\": {\"from\": 1, \"to\": 2, \"count\": 0}", "[]", "", "grid.omega.count"},
        {"\"omega\": {\"from\": 1, \"to\": 2, \"count\": 3, \"step\": 1}", "[]", "", "grid.omega.step: unknown field"},
        {"\"omega\": {\"from\": -1, \"to\": 2, \"count\": 3, \"log\": true}", "[]", "", "grid.omega.log"},
        {"\"omega\": \"many\"", "[]", "", "grid.omega"},
        {"\"omega\": []", "[]", "", "grid.omega: empty"},
        {"\"initial.mode\": [1, 0]", "[]", "", "run 1 (initial.mode=0): initial.mode"},
        {"\"omega\": [500]", "[{\"resolution\": \"rough\"}]", "", "run 1 (runs[0]): resolution"},
        {"\"omega\": [500]", "[{\"omega\": 500}]", "", "run 1 (runs[0]): the same scene as run 0"},
        {"\"omega\": [500]", "[]", ", \"limits\": {\"wall_s\": -1}", "limits.wall_s"},
        {"\"resolution.M\": [50]", "[]", "", "grid.resolution.M: base.resolution is not an object"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        char text[2048];
        snprintf(text, sizeof text,
                 "{\"base\": {\"omega\": 500, \"resolution\": \"draft\", \"t_end\": 2e-5,"
                 " \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05}},"
                 " \"grid\": {%s}, \"runs\": %s, \"output\": \"cat.h5\"%s}",
                 cases[k].grid, cases[k].runs, cases[k].extra);
        char *bad = write_config(dir, "bad.json", text);
        snprintf(args, sizeof args, "%s", bad);
        int rc = sweep(dir, 1, args, NULL, &err);
        ck_assert_msg(rc == 2, "case %zu: exit %d, stderr %s", k, rc, err);
        ck_assert_msg(strstr(err, cases[k].expect), "case %zu: stderr lacks '%s': %s", k,
                      cases[k].expect, err);
        free(err);
        free(bad);
    }
    /* a valid config of another sweep is refused as well */
    char *other = tiny_config(dir, 3e-5);
    snprintf(args, sizeof args, "%s", other);
    ck_assert_int_eq(sweep(dir, 1, args, NULL, &err), 2);
    ck_assert_msg(strstr(err, "different config"), "%s", err);
    free(err);
    char *after = slurp_file(path, &len1);
    ck_assert(len0 == len1 && !memcmp(before, after, len0));
    free(before);
    free(after);
    free(other);
    free(cfg);
    free(dir);
}
END_TEST

START_TEST(diverged_and_failed_runs_are_records)
{
    char *dir = tu_tmpdir();
    char *cfg = write_config(dir, "d.json",
        "{\"base\": {\"omega\": 500, \"resolution\": {\"M\": 100, \"dt\": 5e-8}, \"refine\": 0, \"t_end\": 2e-4,"
        " \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05}},"
        " \"runs\": [{}, {\"omega\": 2500, \"contact\": false},"
        "          {\"initial\": {\"shape\": \"file\", \"path\": \"no/such/shape.csv\","
        "                       \"mode\": null, \"amplitude\": null}},"
        "          {\"omega\": 50, \"t_end\": 5e-4, \"equilibrium\": {}, \"initial\":"
        "           {\"shape\": \"straight\", \"mode\": null, \"amplitude\": null}},"
        "          {\"omega\": 50, \"t_end\": 5e-4, \"equilibrium\": {\"probe\": 0}, \"initial\":"
        "           {\"shape\": \"straight\", \"mode\": null, \"amplitude\": null}}],"
        " \"output\": \"d.h5\"}");
    json_t *sum = sweep_ok(dir, 2, cfg);
    json_t *st = json_object_get(sum, "status");
    ck_assert_int_eq(field(sum, "finished"), 5);
    /* a count for every status a row may have, zeros included */
    ck_assert_int_eq(json_object_size(st), CAT_NSTATUS);
    for (int s = 0; s < CAT_NSTATUS; s++)
        ck_assert_msg(json_is_integer(json_object_get(st, cat_status_name(s))), "no count of %s",
                      cat_status_name(s));
    ck_assert_int_eq(field(st, "ok"), 1);
    ck_assert_int_eq(field(st, "diverged"), 1);
    ck_assert_int_eq(field(st, "failed"), 1);
    ck_assert_int_eq(field(st, "rest"), 1);
    json_t *fails = json_object_get(sum, "failures");
    ck_assert_uint_eq(json_array_size(fails), 2);
    json_t *f = json_array_get(fails, 1);
    ck_assert_str_eq(json_string_value(json_object_get(f, "status")), "failed");
    ck_assert_msg(strstr(json_string_value(json_object_get(f, "reason")), "no/such/shape.csv"),
                  "%s", json_string_value(json_object_get(f, "reason")));
    json_decref(sum);
    cat_catalogue *cat = open_cat(dir, "d.h5");
    cat_row *rows;
    size_t n;
    ck_assert_int_eq(cat_read_table(cat, &rows, &n, NULL), CAT_OK);
    ck_assert_uint_eq(n, 5);
    ck_assert_str_eq(rows[0].status, "ok"); /* no rest stop: never probed */
    ck_assert(isnan(rows[0].t_rest) && rows[0].probes == 0 && rows[0].escapes == 0);
    ck_assert_str_eq(rows[1].status, "diverged");
    ck_assert_str_eq(rows[1].class_name, "");
    ck_assert(isnan(rows[1].t_rest));
    ck_assert_str_eq(rows[2].status, "failed");
    ck_assert(isnan(rows[2].t_rest) && isnan(rows[2].energy_final) && rows[2].probes == 0);
    ck_assert(isnan(rows[2].energy_rise_max) && rows[2].energy_checked == 0);
    /* the straight filament is at rest at once: not probed, the run ends there */
    ck_assert_str_eq(rows[4].status, "rest");
    ck_assert_msg(rows[4].t_rest > 0 && rows[4].t_rest <= rows[4].t_final, "t_rest %g, t_final %g",
                  rows[4].t_rest, rows[4].t_final);
    /* the rows of the runs with the rest stop are their results', probed or not */
    swp_config sc;
    swp_error serr = {0};
    size_t len;
    char *text = slurp_file(cfg, &len);
    ck_assert_msg(swp_config_parse(text, cfg, &sc, &serr) == SWP_OK, "%s", serr.msg);
    for (size_t i = 3; i < 5; i++) {
        fil_scene scene;
        fil_result res;
        fil_error ferr = {0};
        ck_assert_msg(fil_scene_from_json(sc.runs[i].scene, &scene, &ferr) == 0, "%s", ferr.msg);
        ck_assert_msg(fil_run(&scene, &res, NULL, NULL, &ferr) == 0, "%s", ferr.msg);
        ck_assert_str_eq(rows[i].status, fil_status_name(res.status));
        ck_assert_msg(isnan(res.t_rest) ? isnan(rows[i].t_rest) : rows[i].t_rest == res.t_rest,
                      "run %zu: t_rest %g, the result's %g", i, rows[i].t_rest, res.t_rest);
        ck_assert_int_eq(rows[i].probes, res.n_probes);
        ck_assert_int_eq(rows[i].escapes, res.n_escapes);
        ck_assert_str_eq(rows[i].contact_force, "rule");
        ck_assert(isnan(rows[i].contact_width));
        ck_assert(rows[i].energy_rises == res.energy_rises &&
                  rows[i].energy_checked == res.energy_checked && rows[i].energy_checked > 0);
        ck_assert(rows[i].energy_rise_max == res.energy_rise_max);
        ck_assert(rows[i].newton_failures == res.newton_failures);
        fil_result_free(&res);
    }
    swp_config_free(&sc);
    free(text);
    free(rows);
    cat_close(cat, NULL);
    free(cfg);
    free(dir);
}
END_TEST

/* A record has its scene's contact model and its result's energy law and
 * Newton failures, under the rule and the barrier alike; a record of a run
 * that could not run has no model. */
START_TEST(records_know_their_contact_model)
{
    static const char text[] =
        "{\"base\": {\"omega\": 2500, \"resolution\": \"draft\", \"t_end\": 2e-5,"
        "          \"initial\": {\"shape\": \"sine\", \"mode\": 2, \"amplitude\": 0.05}},"
        " \"runs\": [{}, {\"contact_force\": \"barrier\", \"contact_width\": 0.7,"
        "            \"contact_drag\": 3}, {\"contact_force\": \"rule\"}],"
        " \"output\": \"m.h5\"}";
    /* the implicit step's default is the barrier at its default width */
    static const char *const model[] = {"barrier", "barrier", "rule"};
    const double width[] = {0.125, 0.7, NAN}, drag[] = {0.0, 3.0, NAN};
    swp_config cfg;
    swp_error serr = {0};
    ck_assert_msg(swp_config_parse(text, "m.json", &cfg, &serr) == SWP_OK, "%s", serr.msg);
    ck_assert_uint_eq(cfg.n, 3);
    for (size_t i = 0; i < 3; i++) {
        swp_record rec;
        swp_run_opts opts = {0};
        void *image;
        size_t len;
        ck_assert_msg(swp_record_make(&cfg.runs[i], &opts, &rec, &image, &len, &serr) == SWP_OK,
                      "%s", serr.msg);
        fil_scene scene;
        fil_result res;
        fil_error ferr = {0};
        ck_assert_msg(fil_scene_from_json(cfg.runs[i].scene, &scene, &ferr) == 0, "%s", ferr.msg);
        ck_assert_msg(fil_run(&scene, &res, NULL, NULL, &ferr) == 0, "%s", ferr.msg);
        const cat_row *row = &rec.run.row;
        ck_assert_str_eq(row->contact_force, model[i]);
        ck_assert(isnan(width[i]) ? isnan(row->contact_width) : row->contact_width == width[i]);
        ck_assert(isnan(drag[i]) ? isnan(row->contact_drag) : row->contact_drag == drag[i]);
        ck_assert(row->energy_checked == res.energy_checked && row->energy_checked > 0);
        ck_assert(row->energy_rises == res.energy_rises);
        ck_assert(row->energy_rise_max == res.energy_rise_max);
        ck_assert(row->newton_failures == res.newton_failures);
        fil_result_free(&res);
        swp_record_free(&rec);
    }
    swp_record rec;
    swp_record_failed(&cfg.runs[1], "no memory", &rec);
    ck_assert_str_eq(rec.run.row.contact_force, "");
    ck_assert(isnan(rec.run.row.contact_width) && isnan(rec.run.row.energy_rise_max));
    swp_record_free(&rec);
    swp_config_free(&cfg);
}
END_TEST

static void summary_row(const cat_row *row, const cat_run *r)
{
    ck_assert(r->n == 0 && r->nenergy == 0 && r->nsnap == 0 && row->steps > 0);
    ck_assert_str_ne(r->row.class_name, "");
}

/* "summary_only": the rows without their arrays, in the log and in the
 * catalogue; on 3 ranks the parts folder holds the log, the stamp and the
 * lock, whatever the runs. */
START_TEST(summary_only_keeps_the_rows)
{
    char *dir = tu_tmpdir(), text[2048];
    snprintf(text, sizeof text, tiny_grid, 2e-5, "");
    char *p = strrchr(text, '}');
    snprintf(p, sizeof text - (size_t)(p - text), ", \"summary_only\": true}\n");
    char *cfg = write_config(dir, "summary.json", text), args[4096];
    snprintf(args, sizeof args, "-q %s", cfg);
    json_t *sum = sweep_ok(dir, 3, args);
    ck_assert_int_eq(field(sum, "finished"), 6);
    json_decref(sum);
    cat_catalogue *cat = check_each_run(dir, "cat.h5", summary_row);
    ck_assert_int_eq(cat_summary_only(cat), 1);
    ck_assert_int_eq(cat_count(cat), 6);
    cat_close(cat, NULL);
    char cmd[4096], *out;
    snprintf(cmd, sizeof cmd, "ls %s/cat.h5.parts | tr '\\n' ' '", dir);
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    ck_assert_str_eq(out, "lock records.log sweep.json ");
    free(out);
    free(cfg);
    free(dir);
}
END_TEST

static void final_row(const cat_row *row, const cat_run *r)
{
    (void)row;
    ck_assert(r->n > 0 && r->curvature && r->nenergy == 0 && r->nsnap == 0);
}

/* "final_only": each row with its final shape, curvature and bands, and
 * neither trace nor snapshots; it cannot be asked with summary_only. */
START_TEST(final_only_keeps_the_final_shapes)
{
    char *dir = tu_tmpdir(), text[2048];
    snprintf(text, sizeof text, tiny_grid, 2e-5, "");
    char *p = strrchr(text, '}');
    snprintf(p, sizeof text - (size_t)(p - text), ", \"final_only\": true, \"summary_only\": true}\n");
    swp_config cfg;
    swp_error serr = {0};
    ck_assert_int_eq(swp_config_parse(text, "final.json", &cfg, &serr), SWP_EINVAL);
    ck_assert_ptr_nonnull(strstr(serr.msg, "final_only"));
    snprintf(p, sizeof text - (size_t)(p - text), ", \"final_only\": true}\n");
    char *path = write_config(dir, "final.json", text), args[4096];
    snprintf(args, sizeof args, "-q %s", path);
    json_decref(sweep_ok(dir, 2, args));
    cat_catalogue *cat = check_each_run(dir, "cat.h5", final_row);
    ck_assert_int_eq(cat_final_only(cat), 1);
    ck_assert_int_eq(cat_count(cat), 6);
    cat_close(cat, NULL);
    free(path);
    free(dir);
}
END_TEST

/* --force keeps the runs two configs share; a catalogue whose parts are gone
 * is adopted instead of rerun. */
START_TEST(force_and_adoption_reuse_runs)
{
    char *dir = tu_tmpdir();
    char *cfg = tiny_config(dir, 2e-5);
    char args[4096];
    snprintf(args, sizeof args, "-q %s -o first.h5", cfg);
    json_decref(sweep_ok(dir, 1, args));
    char text[2048];
    snprintf(text, sizeof text, tiny_grid, 2e-5, "{\"force\": 100, \"seed\": 1}, ");
    char *grown = write_config(dir, "grown.json", text);
    snprintf(args, sizeof args, "-q %s", grown);
    ck_assert_int_eq(sweep(dir, 1, args, NULL, NULL), 0); /* cat.h5: its own output */
    snprintf(args, sizeof args, "-q %s -o first.h5", grown);
    ck_assert_int_eq(sweep(dir, 1, args, NULL, NULL), 2);
    snprintf(args, sizeof args, "-q --force %s -o first.h5", grown);
    json_t *sum = sweep_ok(dir, 2, args);
    ck_assert_int_eq(field(sum, "runs"), 7);
    ck_assert_int_eq(field(sum, "resumed"), 6);
    ck_assert_int_eq(field(sum, "ran"), 1);
    json_decref(sum);
    assert_same_records(dir, "first.h5", "cat.h5");
    /* the parts deleted, the catalogue alone is enough */
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "rm -r %s/cat.h5.parts && cp %s/cat.h5 %s/kept.h5", dir, dir, dir);
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
    snprintf(args, sizeof args, "-q %s", grown);
    sum = sweep_ok(dir, 1, args);
    ck_assert_int_eq(field(sum, "ran"), 0);
    ck_assert_int_eq(field(sum, "resumed"), 7);
    json_decref(sum);
    assert_same_records(dir, "kept.h5", "cat.h5");
    free(grown);
    free(cfg);
    free(dir);
}
END_TEST

/* The time left learns each run's cost from the finished ones (sweep/eta.c):
 * nothing before the first, the a-priori cost's shape scaled after it, and
 * no slope beyond the finished runs' Omega, after the grid less its
 * Omega = 1000 column, that column within 25% of a
 * law the a-priori cost does not have: wall ~ (1 + F/300) / Omega, where the
 * cost grows as Omega^1.5 and does not see F. Measured: 0.85 and 0.81 of the
 * law (the ridge, and the cost's 1 + (Omega/500)^1.5 against log(1 + Omega));
 * the scale from the first run alone gives 0.16 and 0.08; and a run under
 * way has what its longer finished peers took left, less its age, or, past
 * all of them, as long again as it has run. */
static double eta_law(const swp_run *r) { return 10 / r->omega * (1 + r->force / 300); }

START_TEST(time_left_learns_from_finished_runs)
{
    const char *text =
        "{\"base\": {\"omega\": 500, \"resolution\": {\"M\": 100, \"dt\": 5e-8}, \"refine\": 0, \"t_end\": 1e-3, \"equilibrium\": {},"
        "           \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05}},"
        " \"grid\": {\"omega\": [200, 400, 700, 1000, 1500, 2000, 2500, 3000], \"force\": [0, 300]},"
        " \"output\": \"eta.h5\"}";
    swp_config cfg;
    swp_error err = {0};
    ck_assert_msg(swp_config_parse(text, "eta.json", &cfg, &err) == SWP_OK, "%s", err.msg);
    ck_assert_int_eq(cfg.n, 16);
    swp_eta e;
    ck_assert_int_eq(swp_eta_init(&e, &cfg, &err), SWP_OK);
    ck_assert(swp_eta_left_s(&e, 0, 0) < 0);
    swp_eta_add(&e, 15, 0); /* a failed run: no wall time, no point */
    ck_assert(swp_eta_left_s(&e, 0, 0) < 0);
    swp_eta_add(&e, 15, eta_law(&cfg.runs[15]));
    for (size_t i = 0; i < cfg.n; i++) /* one point: the cost's shape, scaled */
        ck_assert_double_eq_tol(swp_eta_left_s(&e, i, 0) / eta_law(&cfg.runs[15]),
                                cfg.runs[i].cost / cfg.runs[15].cost, 1e-9);
    for (size_t i = 12; i < 15; i++) swp_eta_add(&e, i, eta_law(&cfg.runs[i]));
    /* Omega 2500 and 3000 only (the queue's first): Omega = 200 takes the
     * correction at 2500, with the cost's shape below it, not the slope */
    ck_assert_double_eq_tol(swp_eta_left_s(&e, 0, 0) / swp_eta_left_s(&e, 12, 0),
                            cfg.runs[0].cost / cfg.runs[12].cost, 1e-9);
    for (size_t i = 0; i < 12; i++)
        if (cfg.runs[i].omega != 1000) swp_eta_add(&e, i, eta_law(&cfg.runs[i]));
    for (size_t i = 6; i < 8; i++) {
        double ratio = swp_eta_left_s(&e, i, 0) / eta_law(&cfg.runs[i]);
        ck_assert_msg(fabs(ratio - 1) < 0.25, "run %zu (%s): %g of the law", i, cfg.runs[i].label, ratio);
    }
    /* a run under way: what is left of it, and past every finished run's
     * ratio to its fit, as long again as it has run */
    double full = swp_eta_left_s(&e, 6, 0);
    ck_assert(swp_eta_left_s(&e, 6, 0.1 * full) < full);
    ck_assert(swp_eta_left_s(&e, 6, 0.1 * full) > 0.5 * full);
    ck_assert_double_eq(swp_eta_left_s(&e, 6, 100 * full), 100 * full);
    swp_eta_free(&e);
    swp_config_free(&cfg);
}
END_TEST

/* The cost scatters at one (Omega, F) by whether the seed folds (Omega above
 * Omega_c(F) of the linear theory) and whether it starts in contact (a
 * hairpin): a law with both, wall = (unstable ? 20 : 1) (hairpin ? 4 : 1)
 * times the a-priori cost's Omega shape, is learnt from the grid less its
 * Omega = 1000 column and predicts that column, where F = 0 folds and
 * F = 300 (Omega_c = 1502) does not, within 30%. Without the two features
 * the fit, smooth in log(1 + Omega), cannot: the sine at F = 0 came out at
 * 2.46 times the law. */
static double shape_law(const swp_run *r)
{
    return (r->unstable ? 20.0 : 1.0) * (r->hairpin ? 4.0 : 1.0) * (1.0 + pow(r->omega / 500.0, 1.5));
}

START_TEST(time_left_learns_folding_and_contact)
{
    const char *text =
        "{\"base\": {\"omega\": 500, \"resolution\": \"draft\", \"t_end\": 1e-3, \"equilibrium\": {},"
        "           \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05}},"
        " \"grid\": {\"omega\": [100, 400, 700, 1000, 1500, 2000, 3000], \"force\": [0, 300],"
        "          \"initial\": [{\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05},"
        "                       {\"shape\": \"hairpin\"}]},"
        " \"output\": \"eta.h5\"}";
    swp_config cfg;
    swp_error err = {0};
    ck_assert_msg(swp_config_parse(text, "eta.json", &cfg, &err) == SWP_OK, "%s", err.msg);
    swp_eta e;
    ck_assert_int_eq(swp_eta_init(&e, &cfg, &err), SWP_OK);
    for (size_t i = 0; i < cfg.n; i++)
        if (cfg.runs[i].omega != 1000) swp_eta_add(&e, i, shape_law(&cfg.runs[i]));
    int checked = 0;
    for (size_t i = 0; i < cfg.n; i++) {
        if (cfg.runs[i].omega != 1000) continue;
        double ratio = swp_eta_left_s(&e, i, 0) / shape_law(&cfg.runs[i]);
        ck_assert_msg(fabs(ratio - 1) < 0.3, "run %zu (%s): %g of the law", i, cfg.runs[i].label, ratio);
        checked++;
    }
    ck_assert_int_eq(checked, 4);
    swp_eta_free(&e);
    swp_config_free(&cfg);
}
END_TEST

Suite *sweep_suite(void)
{
    Suite *s = suite_create("sweep");
    TCase *t = tcase_create("sweep");
    tcase_set_timeout(t, 300);
    tcase_add_test(t, solver_statuses_are_catalogue_statuses);
    tcase_add_test(t, grid_expansion_and_ids);
    tcase_add_test(t, ranks_give_identical_records);
    tcase_add_test(t, kill_and_resume);
    tcase_add_test(t, sigterm_checkpoints_and_resume_continues);
    tcase_add_test(t, the_lock_names_its_holder);
    tcase_add_test(t, bad_configs_touch_nothing);
    tcase_add_test(t, diverged_and_failed_runs_are_records);
    tcase_add_test(t, records_know_their_contact_model);
    tcase_add_test(t, force_and_adoption_reuse_runs);
    tcase_add_test(t, summary_only_keeps_the_rows);
    tcase_add_test(t, final_only_keeps_the_final_shapes);
    suite_add_tcase(s, t);
    TCase *eta = tcase_create("eta");
    tcase_add_test(eta, time_left_learns_from_finished_runs);
    tcase_add_test(eta, time_left_learns_folding_and_contact);
    suite_add_tcase(s, eta);
    return s;
}
