/* catalogue stats: per-group summaries of the table. Each summary is a
 * reducer (rows of one group -> fields of its JSON object); the text table
 * renders whatever fields the reducers produced, so a new summary (ensemble
 * probabilities with confidence intervals, say) is one function and one line
 * in `reducers`. */
#define _GNU_SOURCE
#include "cat_cli.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: catalogue stats CAT.h5 [--by COL[,COL...]] [--where EXPR] [--json]\n"
    "\n"
    "Groups the runs by the values of the --by columns (one group when none)\n"
    "and prints per group: the number of runs, the count of each shape class,\n"
    "the histogram of loop counts, and the mean, standard deviation (n - 1),\n"
    "min and max of energy_final over its finite values.\n"
    "\n"
    "  --by COLS     comma-separated column names, e.g. omega,force\n"
    "  --where EXPR  only the rows for which EXPR holds (see query --help)\n"
    "  --json        one JSON object {\"by\", \"runs\", \"groups\": [{\"key\", \"runs\",\n"
    "                \"classes\", \"loops\", \"energy_final\"}]} instead of a table\n"
    "  -h, --help    this text\n";

#define MAX_KEYS 8

typedef struct group {
    const cat_row **rows;
    size_t n, cap;
} group;

typedef void (*reducer)(const cat_row *const *rows, size_t n, json_t *out);

static void reduce_classes(const cat_row *const *rows, size_t n, json_t *out)
{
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
}

static void reduce_loops(const cat_row *const *rows, size_t n, json_t *out)
{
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
}

static void reduce_energy(const cat_row *const *rows, size_t n, json_t *out)
{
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
}

static const reducer reducers[] = {reduce_classes, reduce_loops, reduce_energy};

/* Orders rows by the key columns: numbers numerically (NaN last), strings
 * by bytes. */
static int compare_keys(const cat_row *a, const cat_row *b, const cat_column *const *keys,
                        size_t nkeys)
{
    for (size_t k = 0; k < nkeys; k++) {
        int c;
        if (keys[k]->type == CAT_COL_STRING) {
            c = strcmp(cat_row_string(a, keys[k]), cat_row_string(b, keys[k]));
        } else {
            double x = cat_row_number(a, keys[k]), y = cat_row_number(b, keys[k]);
            c = isnan(x) || isnan(y) ? isnan(x) - isnan(y) : (x > y) - (x < y);
        }
        if (c) return c;
    }
    return 0;
}

/* Groups kept sorted by key: a binary search finds or places each row's. */
static int add_row(group **groups, size_t *ngroups, size_t *cap, const cat_row *row,
                   const cat_column *const *keys, size_t nkeys)
{
    size_t lo = 0, hi = *ngroups;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        int c = compare_keys((*groups)[mid].rows[0], row, keys, nkeys);
        if (!c) {
            lo = mid;
            break;
        }
        if (c < 0) lo = mid + 1;
        else hi = mid;
    }
    if (lo == *ngroups || compare_keys((*groups)[lo].rows[0], row, keys, nkeys)) {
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

static json_t *key_json(const cat_row *row, const cat_column *const *keys, size_t nkeys)
{
    json_t *o = json_object();
    for (size_t k = 0; k < nkeys; k++)
        json_object_set_new(o, keys[k]->name,
                            keys[k]->type == CAT_COL_STRING
                                ? json_string(cat_row_string(row, keys[k]))
                                : cli_real(cat_row_number(row, keys[k])));
    return o;
}

static void print_value(const json_t *v)
{
    if (json_is_string(v)) fputs(json_string_value(v), stdout);
    else if (json_is_integer(v)) printf("%lld", (long long)json_integer_value(v));
    else if (json_is_real(v)) printf("%.6g", json_real_value(v));
    else fputs("-", stdout);
}

/* "key: name value, name value" per field of a group, whatever the reducers made. */
static void print_group(const json_t *g)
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
        if (!json_is_object(v) || !strcmp(name, "key")) continue;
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
                                         {"json", no_argument, 0, 'j'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *where = NULL;
    const cat_column *keys[MAX_KEYS];
    size_t nkeys = 0;
    int json = 0, c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        switch (c) {
        case 'b':
            if (parse_keys(optarg, keys, &nkeys)) return 2;
            break;
        case 'w': where = optarg; break;
        case 'j': json = 1; break;
        case 'h': fputs(usage, stdout); return 0;
        default: return cli_bad_option("stats", c, argv);
        }
    }
    if (optind != argc - 1) return cli_fail("stats", 2, "expected one CAT.h5 (try --help)");
    cat_row *rows;
    size_t n, ngroups = 0, cap = 0;
    int rc = cli_load_rows("stats", argv[optind], where, &rows, &n);
    if (rc) return rc;
    group *groups = NULL;
    for (size_t i = 0; i < n && !rc; i++)
        if (add_row(&groups, &ngroups, &cap, &rows[i], keys, nkeys))
            rc = cli_fail("stats", 1, "out of memory");
    json_t *by = json_array(), *out_groups = json_array();
    for (size_t k = 0; k < nkeys; k++) json_array_append_new(by, json_string(keys[k]->name));
    for (size_t g = 0; g < ngroups && !rc; g++) {
        json_t *o = json_pack("{s:o s:I}", "key", key_json(groups[g].rows[0], keys, nkeys),
                              "runs", (json_int_t)groups[g].n);
        for (size_t r = 0; r < sizeof reducers / sizeof reducers[0]; r++)
            reducers[r](groups[g].rows, groups[g].n, o);
        json_array_append_new(out_groups, o);
    }
    json_t *result = json_pack("{s:o s:I s:o}", "by", by, "runs", (json_int_t)n, "groups",
                               out_groups);
    for (size_t g = 0; g < ngroups; g++) free(groups[g].rows);
    free(groups);
    free(rows);
    if (rc) {
        json_decref(result);
        return rc;
    }
    if (json) return cli_print_json(result);
    size_t i;
    json_t *g;
    json_array_foreach(out_groups, i, g) print_group(g);
    json_decref(result);
    return fflush(stdout) ? 1 : 0;
}
