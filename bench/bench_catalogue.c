/* The sweep's store and the catalogue at scale (issue 36; docs/sweep.md,
 * "Sweeps of 1e5 runs"): N records of a near-empty run appended to the log
 * as rank 0 appends them, the log read back as a restart reads it, the
 * catalogue built from it with the arrays and summary-only, and `catalogue
 * query` over it. The records are one real run's (the draft preset to
 * t = 1e-6: 101 stations, the energy trace, two snapshots) with the last
 * bits of every value changed from record to record, so that no record
 * compresses against another better than different runs would. N is
 * BENCH_CATALOGUE_ROWS (default 10000); wall-clock times. */
#include "sweep.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static double wall(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double file_bytes(const char *path)
{
    struct stat sb;
    return stat(path, &sb) ? 0 : (double)sb.st_size;
}

static void die(const char *what, const char *msg)
{
    fprintf(stderr, "bench_catalogue: %s: %s\n", what, msg);
    exit(1);
}

/* The config of n near-empty runs, one a seed, into `out`; `keep` is a
 * config key set true ("summary_only", "final_only"), or "" for none. */
static void config(size_t n, const char *output, const char *keep, swp_config *cfg)
{
    char text[2048];
    snprintf(text, sizeof text,
             "{\"base\": {\"omega\": 200, \"resolution\": \"draft\", \"t_end\": 1e-6, "
             "\"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05, \"skew\": "
             "0.01}}, \"grid\": {\"seed\": {\"from\": 0, \"to\": %zu, \"count\": %zu}}, "
             "%s%s%s\"output\": \"%s\"}",
             n - 1, n, *keep ? "\"" : "", keep, *keep ? "\": true, " : "", output);
    swp_error err = {0};
    if (swp_config_parse(text, "bench", cfg, &err)) die("config", err.msg);
}

/* Every value of the arrays changed in its last bits, as record i's. */
static void vary(cat_run *r, const cat_run *base, size_t i)
{
    struct {
        double *to;
        const double *from;
        size_t n;
    } a[] = {{r->x, base->x, base->n},
             {r->y, base->y, base->n},
             {r->curvature, base->curvature, base->curvature ? base->n : 0},
             {r->energy, base->energy, base->nenergy},
             {r->energy_time, base->energy_time, base->nenergy},
             {r->snap_xy, base->snap_xy, 2 * base->n * base->nsnap}};
    for (size_t k = 0; k < sizeof a / sizeof a[0]; k++)
        for (size_t j = 0; j < a[k].n; j++)
            a[k].to[j] = a[k].from[j] * (1 + 1e-13 * (double)((i * 2654435761u + j) % 1000));
}

/* Appends records 0 .. n-1 to the store of cfg; the seconds it took. */
static double put_all(const swp_config *cfg, swp_store *st, const swp_record *base,
                      swp_record *rec, size_t from, size_t to)
{
    swp_error err = {0};
    double t0 = wall();
    for (size_t i = from; i < to; i++) {
        vary(&rec->run, &base->run, i);
        snprintf(rec->run.row.run_id, sizeof rec->run.row.run_id, "%s", cfg->runs[i].id);
        if (swp_store_put(st, i, rec, &err)) die("put", err.msg);
    }
    return wall() - t0;
}

/* A log no longer needed (2.2 GB at 1e5 rows), out of the page cache that
 * the next build reads and writes through. */
static void remove_parts(const char *output)
{
    char cmd[FIL_PATH_MAX + 16];
    snprintf(cmd, sizeof cmd, "rm -rf %s.parts", output);
    if (system(cmd)) die("cleanup", cmd);
}

static double build(swp_store *st)
{
    swp_error err = {0};
    double t0 = wall();
    if (swp_store_build(st, NULL, NULL, NULL, &err)) die("build", err.msg);
    return wall() - t0;
}

int main(void)
{
    const char *rows = getenv("BENCH_CATALOGUE_ROWS"), *bin = getenv("BIN");
    size_t n = rows ? strtoul(rows, NULL, 10) : 10000;
    if (n < 10) n = 10;
    char dir[] = "/tmp/bench-catalogue-XXXXXX", full[256], summary[256], final[256], cmd[1024];
    if (!mkdtemp(dir)) die("mkdtemp", "failed");
    snprintf(full, sizeof full, "%s/cat.h5", dir);
    snprintf(summary, sizeof summary, "%s/summary.h5", dir);
    snprintf(final, sizeof final, "%s/final.h5", dir);
    swp_config cfg, cfg_s, cfg_f;
    config(n, full, "", &cfg);
    config(n, summary, "summary_only", &cfg_s);
    config(n, final, "final_only", &cfg_f);

    swp_record base, rec;
    swp_run_opts ro = {0};
    void *image;
    size_t len;
    swp_error err = {0};
    if (swp_record_make(&cfg.runs[0], &ro, &base, &image, &len, &err)) die("run", err.msg);
    /* a copy whose arrays vary() rewrites */
    char *packed;
    if (swp_record_pack(&base, &packed, &len, &err) ||
        swp_record_unpack(packed, len, &rec, &err))
        die("pack", err.msg);
    printf("catalogue: %zu records of a near-empty run (%zu stations, %zu trace points, %zu "
           "snapshots; a %zu-byte record image)\n",
           n, base.run.n, base.run.nenergy, base.run.nsnap, len);

    /* rank 0's receiving of a record: its image unpacked */
    double t0 = wall();
    size_t reps = 0;
    do {
        swp_record r;
        if (swp_record_unpack(packed, len, &r, &err)) die("unpack", err.msg);
        swp_record_free(&r);
        reps++;
    } while (wall() - t0 < 0.2);
    double unpack_s = (wall() - t0) / (double)reps;
    free(packed);

    swp_store *st;
    if (swp_store_open(&cfg, 0, &st, &err)) die("store", err.msg);
    double put_s = put_all(&cfg, st, &base, &rec, 0, n / 10);
    double small_s = build(st);
    put_s += put_all(&cfg, st, &base, &rec, n / 10, n);
    double build_s = build(st);
    swp_store_close(st);
    t0 = wall();
    if (swp_store_open(&cfg, 0, &st, &err)) die("reopen", err.msg);
    double reopen_s = wall() - t0;
    swp_store_close(st);
    snprintf(cmd, sizeof cmd, "%s/cat.h5.parts/records.log", dir);
    double log_bytes = file_bytes(cmd), cat_bytes = file_bytes(full);
    remove_parts(full);

    double trimmed_s[2], trimmed_bytes[2];
    const swp_config *trimmed[2] = {&cfg_s, &cfg_f};
    for (int k = 0; k < 2; k++) {
        if (swp_store_open(trimmed[k], 0, &st, &err)) die("store", err.msg);
        put_all(trimmed[k], st, &base, &rec, 0, n);
        trimmed_s[k] = build(st);
        swp_store_close(st);
        trimmed_bytes[k] = file_bytes(trimmed[k]->output);
        remove_parts(trimmed[k]->output);
    }

    cat_catalogue *cat;
    cat_error cerr = {0};
    cat_row *table;
    size_t got;
    t0 = wall();
    if (cat_open(full, 0, &cat, &cerr) || cat_read_table(cat, &table, &got, &cerr))
        die("open", cerr.msg);
    double open_s = wall() - t0;
    free(table);
    cat_close(cat, NULL);
    snprintf(cmd, sizeof cmd, "%s/catalogue query %s > /dev/null", bin ? bin : "bin", full);
    t0 = wall();
    if (system(cmd)) die("query", cmd);
    double query_s = wall() - t0;

    const double per_row = build_s / (double)n, per_small = small_s / (double)(n / 10);
    printf("  log: %.0f records/s appended (rank 0's store), %.0f records/s unpacked (its "
           "receive); %.1f kB a record; read back (every checksum) in %.2f s\n",
           (double)n / put_s, 1 / unpack_s, log_bytes / (double)n / 1e3, reopen_s);
    printf("  catalogue: built in %.2f s, %.0f rows/s; %zu rows in %.3f s: ratio %.2f (1: "
           "linear in the rows)\n",
           build_s, 1 / per_row, n / 10, small_s, per_row / per_small);
    printf("  size: %.2f kB a row with the arrays (%.1f MB), %.3f kB final-only (%.2f MB, built "
           "in %.2f s), %.3f kB summary-only (%.2f MB, built in %.2f s); at 1e5 rows %.0f MB, "
           "%.0f MB and %.1f MB\n",
           cat_bytes / (double)n / 1e3, cat_bytes / 1e6, trimmed_bytes[1] / (double)n / 1e3,
           trimmed_bytes[1] / 1e6, trimmed_s[1], trimmed_bytes[0] / (double)n / 1e3,
           trimmed_bytes[0] / 1e6, trimmed_s[0], cat_bytes / (double)n * 1e5 / 1e6,
           trimmed_bytes[1] / (double)n * 1e5 / 1e6, trimmed_bytes[0] / (double)n * 1e5 / 1e6);
    printf("  read: cat_open and cat_read_table %.3f s, `catalogue query` %.2f s\n", open_s,
           query_s);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd)) die("cleanup", dir);
    swp_record_free(&base);
    swp_record_free(&rec);
    swp_config_free(&cfg);
    swp_config_free(&cfg_s);
    swp_config_free(&cfg_f);
    return 0;
}
