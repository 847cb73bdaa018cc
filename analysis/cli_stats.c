/* catalogue stats: per-group summaries of the table. Each summary is a
 * reducer (rows of one group -> fields of its JSON object); the text table
 * renders whatever fields the reducers produced, so a new summary is one
 * function and one line in `reducers`. */
#define _GNU_SOURCE
#include "cat_cli.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: catalogue stats CAT.h5 [--by COL[,COL...]] [--where EXPR] [--all]\n"
    "                       [--confidence C] [--json]\n"
    "\n"
    "Uses only the runs whose status is \"stable\" (a rest the stability probe\n"
    "certified), unless --all; first it prints the selection, the runs read,\n"
    "the runs used and the count of each status over the runs read, then per\n"
    "near-contact model (contact_force) among the runs read their number, the\n"
    "energy law's intervals in which the energy rose (energy_rises) of those\n"
    "checked, and the Newton failures.\n"
    "\n"
    "Groups the runs used by the values of the --by columns (one group when\n"
    "none) and prints per group: the number of runs, the count of each shape\n"
    "class, the histogram of loop counts, the mean, standard deviation (n - 1),\n"
    "min and max of energy_final over its finite values, and the probability\n"
    "of each final class and of each loop count with its Wilson score interval.\n"
    "\n"
    "The probabilities are those of an ensemble: runs that differ only in the\n"
    "seed of their initial noise (configs/ensemble.json, grouped --by\n"
    "omega,force) or in their thermal replica (configs/thermal-ensemble.json,\n"
    "grouped --by omega,force,kT), among the runs used; a thermal run never\n"
    "rests, so it ends \"ok\" and only --all uses it. Class probabilities are\n"
    "over all the group's runs used, the \"unclassified\" outcome (a final\n"
    "shape the classifier refused) included, so they sum to one; loop\n"
    "probabilities are over the runs with a class.\n"
    "A group whose runs differ in another input column (omega, force, delta,\n"
    "shape, mode, k, amplitude, kT, preset, M) lists them under \"varies\": its\n"
    "probabilities mix set-ups.\n"
    "\n"
    "  --by COLS       comma-separated column names, e.g. omega,force\n"
    "  --where EXPR    only the rows for which EXPR holds (see query --help)\n"
    "  --all           use every run with a final shape: rest, evolving, ok,\n"
    "                  time_limit, step_limit, interrupted and equilibrium\n"
    "                  too, not only\n"
    "                  stable (diverged and failed runs have none)\n"
    "  --confidence C  two-sided confidence level of the intervals, in (0, 1)\n"
    "                  (default 0.95)\n"
    "  --json          one JSON object {\"by\", \"confidence\", \"selection\"\n"
    "                  (\"stable\" or \"all\"), \"runs\" (read), \"rows_used\",\n"
    "                  \"statuses\" (the count of each over the runs read),\n"
    "                  \"contact_models\" ({\"rule\": {\"runs\", \"energy_rises\",\n"
    "                  \"energy_checked\", \"newton_failures\"}, \"barrier\": ...},\n"
    "                  the models present),\n"
    "                  \"groups\":\n"
    "                  [{\"key\", \"runs\", \"classes\", \"loops\", \"energy_final\",\n"
    "                  \"varies\", \"class_probability\", \"loops_probability\"}]}\n"
    "                  instead of a table; each probability is {\"k\", \"n\", \"p\",\n"
    "                  \"lo\", \"hi\"} (k of n runs, p = k/n, interval [lo, hi]),\n"
    "                  class_probability has every class and \"unclassified\",\n"
    "                  loops_probability every count from the least to the most\n"
    "  -h, --help      this text\n";

#define MAX_KEYS 8

typedef struct group {
    const cat_row **rows;
    size_t n, cap;
} group;

/* What every reducer may need besides its rows. */
typedef struct stats_opts {
    double confidence;
} stats_opts;

/* Adds the reducer's fields to `out`; 0, or the exit code of a failure. */
typedef int (*reducer)(const cat_row *const *rows, size_t n, const stats_opts *opts,
                       json_t *out);

static int reduce_classes(const cat_row *const *rows, size_t n, const stats_opts *opts,
                          json_t *out)
{
    (void)opts;
    size_t count[CAT_NCLASSES + 1] = {0};
    for (size_t i = 0; i < n; i++) {
        int c = cat_class_from_name(rows[i]->class_name);
        count[c < 0 ? CAT_NCLASSES : c]++;
    }
    json_t *o = json_object();
    for (int c = 0; c <= CAT_NCLASSES; c++)
        if (count[c])
            json_object_set_new(o, c < CAT_NCLASSES ? cat_class_name(c) : "unclassified",
                                json_integer((json_int_t)count[c]));
    json_object_set_new(out, "classes", o);
    return 0;
}

static int reduce_loops(const cat_row *const *rows, size_t n, const stats_opts *opts,
                        json_t *out)
{
    (void)opts;
    int lo = 0, hi = -1;
    for (size_t i = 0; i < n; i++) {
        if (hi < lo || rows[i]->loops < lo) lo = rows[i]->loops;
        if (rows[i]->loops > hi) hi = rows[i]->loops;
    }
    json_t *o = json_object();
    char key[16];
    for (int v = lo; v <= hi; v++) {
        size_t k = 0;
        for (size_t i = 0; i < n; i++) k += rows[i]->loops == v;
        snprintf(key, sizeof key, "%d", v);
        if (k) json_object_set_new(o, key, json_integer((json_int_t)k));
    }
    json_object_set_new(out, "loops", o);
    return 0;
}

static int reduce_energy(const cat_row *const *rows, size_t n, const stats_opts *opts,
                         json_t *out)
{
    (void)opts;
    size_t m = 0;
    double sum = 0, lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        double e = rows[i]->energy_final;
        if (!isfinite(e)) continue;
        m++;
        sum += e;
        lo = fmin(lo, e);
        hi = fmax(hi, e);
    }
    double mean = m ? sum / (double)m : NAN, ss = 0;
    for (size_t i = 0; i < n; i++)
        if (isfinite(rows[i]->energy_final))
            ss += (rows[i]->energy_final - mean) * (rows[i]->energy_final - mean);
    json_object_set_new(out, "energy_final",
                        json_pack("{s:I s:o s:o s:o s:o}", "n", (json_int_t)m, "mean",
                                  cli_real(mean), "std",
                                  cli_real(m > 1 ? sqrt(ss / (double)(m - 1)) : NAN), "min",
                                  cli_real(lo), "max", cli_real(hi)));
    return 0;
}

static json_t *proportion_json(const cat_proportion *p)
{
    return json_pack("{s:I s:I s:o s:o s:o}", "k", (json_int_t)p->k, "n", (json_int_t)p->n, "p",
                     cli_real(p->p), "lo", cli_real(p->lo), "hi", cli_real(p->hi));
}

/* The ensemble's outcome probabilities (cat_ensemble_stats). */
static int reduce_probabilities(const cat_row *const *rows, size_t n, const stats_opts *opts,
                                json_t *out)
{
    cat_ensemble e;
    cat_error err = {0};
    if (cat_ensemble_stats(rows, n, opts->confidence, &e, &err))
        return cli_fail("stats", base_exit_code(err.code), "%s", err.msg);
    json_t *varies = json_array(), *classes = json_object(), *loops = json_object();
    for (size_t v = 0; v < e.nvaries; v++)
        json_array_append_new(varies, json_string(e.varies[v]->name));
    for (int c = 0; c <= CAT_NCLASSES; c++)
        json_object_set_new(classes, c < CAT_NCLASSES ? cat_class_name(c) : "unclassified",
                            proportion_json(&e.classes[c]));
    char key[16];
    for (int v = 0; v < e.nloops; v++) {
        snprintf(key, sizeof key, "%d", e.loops_min + v);
        json_object_set_new(loops, key, proportion_json(&e.loops[v]));
    }
    cat_ensemble_free(&e);
    json_object_set_new(out, "varies", varies);
    json_object_set_new(out, "class_probability", classes);
    json_object_set_new(out, "loops_probability", loops);
    return 0;
}

static const reducer reducers[] = {reduce_classes, reduce_loops, reduce_energy,
                                   reduce_probabilities};

/* Groups kept sorted by key: a binary search finds or places each row's. */
static int add_row(group **groups, size_t *ngroups, size_t *cap, const cat_row *row,
                   const cat_column *const *keys, size_t nkeys)
{
    size_t lo = 0, hi = *ngroups;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        int c = cat_row_compare((*groups)[mid].rows[0], row, keys, nkeys);
        if (!c) {
            lo = mid;
            break;
        }
        if (c < 0) lo = mid + 1;
        else hi = mid;
    }
    if (lo == *ngroups || cat_row_compare((*groups)[lo].rows[0], row, keys, nkeys)) {
        if (*ngroups == *cap) {
            group *g = realloc(*groups, (*cap = *cap ? 2 * *cap : 16) * sizeof *g);
            if (!g) return -1;
            *groups = g;
        }
        memmove(*groups + lo + 1, *groups + lo, (*ngroups - lo) * sizeof **groups);
        (*groups)[lo] = (group){0};
        (*ngroups)++;
    }
    group *g = &(*groups)[lo];
    if (g->n == g->cap) {
        const cat_row **r = realloc(g->rows, (g->cap = g->cap ? 2 * g->cap : 8) * sizeof *r);
        if (!r) return -1;
        g->rows = r;
    }
    g->rows[g->n++] = row;
    return 0;
}

static void print_value(const json_t *v)
{
    if (json_is_string(v)) fputs(json_string_value(v), stdout);
    else if (json_is_integer(v)) printf("%lld", (long long)json_integer_value(v));
    else if (json_is_real(v)) printf("%.6g", json_real_value(v));
    else fputs("-", stdout);
}

/* Members of a probability field (reduce_probabilities) as rows "name k/n p
 * [lo, hi]"; the outcomes never seen share one row, as their intervals are
 * all the same. */
static void print_proportions(const char *name, const json_t *v, double confidence)
{
    printf("  %s (runs, p, %g%% Wilson score interval)\n", name, 100 * confidence);
    const char *field;
    json_t *f, *unseen = NULL;
    json_object_foreach((json_t *)v, field, f) {
        if (!json_integer_value(json_object_get(f, "k"))) {
            unseen = f;
            continue;
        }
        printf("    %-14s%5lld/%-5lld %6.3f  [%.3f, %.3f]\n", field,
               (long long)json_integer_value(json_object_get(f, "k")),
               (long long)json_integer_value(json_object_get(f, "n")),
               json_real_value(json_object_get(f, "p")), json_real_value(json_object_get(f, "lo")),
               json_real_value(json_object_get(f, "hi")));
    }
    if (unseen && json_integer_value(json_object_get(unseen, "n")))
        printf("    %-14s%5d/%-5lld %6.3f  [%.3f, %.3f]\n", "(any other)", 0,
               (long long)json_integer_value(json_object_get(unseen, "n")), 0.0, 0.0,
               json_real_value(json_object_get(unseen, "hi")));
}

/* "key: name value, name value" per field of a group, whatever the reducers
 * made; probability fields as tables, a non-empty "varies" as a warning. */
static void print_group(const json_t *g, double confidence)
{
    const char *name;
    json_t *v;
    json_object_foreach((json_t *)json_object_get(g, "key"), name, v) {
        printf("%s=", name);
        print_value(v);
        fputc(' ', stdout);
    }
    printf("runs %lld\n", (long long)json_integer_value(json_object_get(g, "runs")));
    json_object_foreach((json_t *)g, name, v) {
        if (json_is_array(v) && json_array_size(v)) {
            printf("  %-14s", name);
            size_t i;
            json_t *f;
            json_array_foreach(v, i, f) printf("%s%s", i ? ", " : "", json_string_value(f));
            fputs(" (not an ensemble of seeds: the probabilities mix set-ups)\n", stdout);
        }
        if (!json_is_object(v) || !strcmp(name, "key")) continue;
        json_t *first_member = json_object_iter_value(json_object_iter(v));
        if (json_is_object(first_member)) {
            print_proportions(name, v, confidence);
            continue;
        }
        printf("  %-14s", name);
        const char *field;
        json_t *f;
        int first = 1;
        json_object_foreach(v, field, f) {
            printf("%s%s ", first ? "" : ", ", field);
            print_value(f);
            first = 0;
        }
        fputc('\n', stdout);
    }
}

/* The count of each status over the rows read, in the catalogue's order of
 * statuses, zeros left out; a status another program wrote comes last. */
static json_t *status_counts(const cat_row *rows, size_t n)
{
    json_t *o = json_object(), *v;
    for (int s = 0; s < CAT_NSTATUS; s++)
        json_object_set_new(o, cat_status_name(s), json_integer(0));
    for (size_t i = 0; i < n; i++) {
        v = json_object_get(o, rows[i].status);
        json_object_set_new(o, rows[i].status, json_integer(v ? json_integer_value(v) + 1 : 1));
    }
    const char *name;
    void *tmp;
    json_object_foreach_safe(o, tmp, name, v) if (!json_integer_value(v)) json_object_del(o, name);
    return o;
}

/* Per near-contact model over the rows read: the runs, the energy law's
 * rises of the intervals checked, and the Newton failures, so that the
 * models' summaries stand side by side; "unrecorded" for the rows of a
 * catalogue written before the model was recorded. */
static json_t *contact_models(const cat_row *rows, size_t n)
{
    json_t *o = json_pack("{s:{} s:{}}", "rule", "barrier"), *m;
    static const char *const fields[] = {"runs", "energy_rises", "energy_checked",
                                         "newton_failures"};
    for (size_t i = 0; i < n; i++) {
        const char *name = rows[i].contact_force[0] ? rows[i].contact_force : "unrecorded";
        if (!(m = json_object_get(o, name))) json_object_set_new(o, name, m = json_object());
        const json_int_t add[] = {1, rows[i].energy_rises, rows[i].energy_checked,
                                  rows[i].newton_failures};
        for (size_t f = 0; f < sizeof fields / sizeof fields[0]; f++)
            json_object_set_new(
                m, fields[f],
                json_integer(json_integer_value(json_object_get(m, fields[f])) + add[f]));
    }
    const char *name;
    void *tmp;
    json_object_foreach_safe(o, tmp, name, m) if (!json_object_size(m)) json_object_del(o, name);
    return o;
}

static void print_contact_models(const json_t *models)
{
    const char *name;
    json_t *m;
    json_object_foreach((json_t *)models, name, m)
        printf("contact %s: %lld runs, energy rose in %lld of %lld intervals checked, %lld Newton "
               "failures\n",
               name, (long long)json_integer_value(json_object_get(m, "runs")),
               (long long)json_integer_value(json_object_get(m, "energy_rises")),
               (long long)json_integer_value(json_object_get(m, "energy_checked")),
               (long long)json_integer_value(json_object_get(m, "newton_failures")));
}

/* "selection: stable, 5 of 8 runs (stable 5, rest 2, diverged 1)", and what
 * to do when no run is stable. */
static void print_selection(const json_t *result, enum cat_selection sel)
{
    const json_t *statuses = json_object_get(result, "statuses");
    json_int_t used = json_integer_value(json_object_get(result, "rows_used")),
               runs = json_integer_value(json_object_get(result, "runs"));
    printf("selection: %s, %lld of %lld runs", cat_selection_name(sel), (long long)used,
           (long long)runs);
    const char *name;
    json_t *v;
    int first = 1;
    json_object_foreach((json_t *)statuses, name, v) {
        printf("%s%s %lld", first ? " (" : ", ", name, (long long)json_integer_value(v));
        first = 0;
    }
    puts(first ? "" : ")");
    if (!used && runs && sel == CAT_SELECT_STABLE)
        puts("no stable runs: --all uses every run with a final shape, certified or not");
}

static int parse_keys(const char *text, const cat_column **keys, size_t *nkeys)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", text);
    *nkeys = 0;
    for (char *save, *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
        const cat_column *c = cat_column_find(t);
        if (!c) return cli_fail("stats", 2, "--by: unknown column '%s' (see query --help)", t);
        if (*nkeys == MAX_KEYS) return cli_fail("stats", 2, "--by: more than %d columns", MAX_KEYS);
        keys[(*nkeys)++] = c;
    }
    return 0;
}

int cli_stats(int argc, char **argv)
{
    static const struct option opts[] = {{"by", required_argument, 0, 'b'},
                                         {"where", required_argument, 0, 'w'},
                                         {"confidence", required_argument, 0, 'c'},
                                         {"json", no_argument, 0, 'j'},
                                         {"all", no_argument, 0, 'a'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *where = NULL;
    const cat_column *keys[MAX_KEYS];
    size_t nkeys = 0;
    stats_opts sopts = {.confidence = 0.95};
    enum cat_selection sel = CAT_SELECT_STABLE;
    int json = 0, c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        switch (c) {
        case 'b':
            if (parse_keys(optarg, keys, &nkeys)) return 2;
            break;
        case 'w': where = optarg; break;
        case 'c':
            if (cli_number("stats", "--confidence", optarg, 0, 1, &sopts.confidence)) return 2;
            if (sopts.confidence == 0 || sopts.confidence == 1)
                return cli_fail("stats", 2, "--confidence: %s is not strictly between 0 and 1",
                                optarg);
            break;
        case 'j': json = 1; break;
        case 'a': sel = CAT_SELECT_SHAPED; break;
        case 'h': fputs(usage, stdout); return 0;
        default: return cli_bad_option("stats", c, argv);
        }
    }
    if (optind != argc - 1) return cli_fail("stats", 2, "expected one CAT.h5 (try --help)");
    cat_row *rows;
    size_t n, used = 0, ngroups = 0, cap = 0;
    int rc = cli_load_rows("stats", argv[optind], where, &rows, &n);
    if (rc) return rc;
    json_t *statuses = status_counts(rows, n), *models = contact_models(rows, n);
    for (size_t i = 0; i < n; i++)
        if (cat_row_selected(&rows[i], sel)) rows[used++] = rows[i];
    group *groups = NULL;
    for (size_t i = 0; i < used && !rc; i++)
        if (add_row(&groups, &ngroups, &cap, &rows[i], keys, nkeys))
            rc = cli_fail("stats", 1, "out of memory");
    json_t *by = json_array(), *out_groups = json_array();
    for (size_t k = 0; k < nkeys; k++) json_array_append_new(by, json_string(keys[k]->name));
    for (size_t g = 0; g < ngroups && !rc; g++) {
        json_t *o = json_pack("{s:o s:I}", "key",
                              cli_columns_json(groups[g].rows[0], keys, nkeys), "runs",
                              (json_int_t)groups[g].n);
        json_array_append_new(out_groups, o);
        for (size_t r = 0; r < sizeof reducers / sizeof reducers[0] && !rc; r++)
            rc = reducers[r](groups[g].rows, groups[g].n, &sopts, o);
    }
    json_t *result = json_pack("{s:o s:o s:s s:I s:I s:o s:o s:o}", "by", by, "confidence",
                               json_real(sopts.confidence), "selection", cat_selection_name(sel),
                               "runs", (json_int_t)n, "rows_used", (json_int_t)used, "statuses",
                               statuses, "contact_models", models, "groups", out_groups);
    for (size_t g = 0; g < ngroups; g++) free(groups[g].rows);
    free(groups);
    free(rows);
    if (rc) {
        json_decref(result);
        return rc;
    }
    if (json) return cli_print_json(result);
    print_selection(result, sel);
    print_contact_models(models);
    size_t i;
    json_t *g;
    json_array_foreach(out_groups, i, g) print_group(g, sopts.confidence);
    json_decref(result);
    return fflush(stdout) ? 1 : 0;
}
