/* catalogue: classify shapes, and query the HDF5 shape catalogue of a sweep.
 * `catalogue VERB [options]`. */
#include "cat_cli.h"

#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: catalogue VERB [options]\n"
    "\n"
    "Shape analysis of a floating filament and the HDF5 catalogue of a sweep\n"
    "(docs/shapes.md, docs/catalogue.md).\n"
    "\n"
    "verbs:\n"
    "  classify FILE           class, loop and fold counts and descriptors of a shape\n"
    "                          (CSV of x,y or the last snapshot of an H5MD run file)\n"
    "  query CAT [--where E]   the runs as JSON Lines, one per line\n"
    "  stats CAT [--by COLS]   class counts, loop histograms, energy summaries per group\n"
    "  show CAT RUN_ID         one run's record and the sizes of its arrays\n"
    "  export CAT --csv        the table as CSV\n"
    "  archetype CLASS         the synthetic archetype of a class as CSV\n"
    "\n"
    "`catalogue VERB --help` explains its options. Exit 0 on success, 2 on bad\n"
    "input (including a file that is not a readable catalogue), 1 otherwise.\n";

int cli_fail(const char *verb, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "catalogue %s: ", verb);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return code;
}

int cli_exit_code(int cat_code)
{
    return cat_code == CAT_EINVAL || cat_code == CAT_EFORMAT || cat_code == CAT_ENOTFOUND ? 2 : 1;
}

int cli_bad_option(const char *verb, int c, char **argv)
{
    if (c == ':') return cli_fail(verb, 2, "option %s needs a value", argv[optind - 1]);
    return cli_fail(verb, 2, "unknown option '%s' (try --help)", argv[optind - 1]);
}

int cli_number(const char *verb, const char *opt, const char *text, double lo, double hi,
               double *out)
{
    char *end = NULL;
    double v = text ? strtod(text, &end) : NAN;
    if (!text || end == text || *end != '\0' || !isfinite(v))
        return cli_fail(verb, 2, "%s: '%s' is not a number", opt, text ? text : "");
    if (v < lo || v > hi)
        return cli_fail(verb, 2, "%s: %s is out of range [%g, %g]", opt, text, lo, hi);
    *out = v;
    return 0;
}

int cli_print_json(json_t *value)
{
    int rc = json_dumpf(value, stdout, JSON_REAL_PRECISION(17) | JSON_COMPACT) ? 1 : 0;
    fputc('\n', stdout);
    json_decref(value);
    return rc;
}

json_t *cli_real(double v) { return isfinite(v) ? json_real(v) : json_null(); }

json_t *cli_row_json(const cat_row *row)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    json_t *o = json_object();
    for (size_t i = 0; i < ncol; i++) {
        json_t *v;
        if (col[i].type == CAT_COL_STRING) v = json_string(cat_row_string(row, &col[i]));
        else if (col[i].type == CAT_COL_DOUBLE) v = cli_real(cat_row_number(row, &col[i]));
        else if (col[i].type == CAT_COL_INT) v = json_integer(*(const int32_t *)((const char *)row + col[i].offset));
        else v = json_integer(*(const int64_t *)((const char *)row + col[i].offset));
        json_object_set_new(o, col[i].name, v);
    }
    return o;
}

json_t *cli_band_json(const cat_band *b)
{
    return json_pack("{s:s s:[o,o] s:[o,o] s:o s:o s:o s:o s:b}", "type",
                     b->parallel ? "parallel" : "antiparallel", "s_a", cli_real(b->a0),
                     cli_real(b->a1), "s_b", cli_real(b->b0), cli_real(b->b1), "length",
                     cli_real(b->length), "eye", cli_real(b->eye), "gap", cli_real(b->gap),
                     "alignment", cli_real(b->alignment), "loop", b->loop);
}

int cli_load_rows(const char *verb, const char *path, const char *where, cat_row **rows,
                  size_t *n)
{
    cat_error err = {0};
    cat_where *w = NULL;
    cat_catalogue *cat = NULL;
    *rows = NULL;
    *n = 0;
    int rc = where ? cat_where_parse(where, &w, &err) : CAT_OK;
    if (!rc) rc = cat_open(path, 0, &cat, &err);
    if (!rc) rc = cat_read_table(cat, rows, n, &err);
    cat_close(cat, NULL);
    if (!rc && w) {
        size_t kept = 0;
        for (size_t i = 0; i < *n; i++)
            if (cat_where_match(w, &(*rows)[i])) (*rows)[kept++] = (*rows)[i];
        *n = kept;
    }
    cat_where_free(w);
    if (rc) {
        free(*rows);
        *rows = NULL;
        return cli_fail(verb, cli_exit_code(rc), "%s", err.msg);
    }
    return 0;
}

int main(int argc, char **argv)
{
    static const struct { const char *name; int (*fn)(int, char **); } verbs[] = {
        {"classify", cli_classify}, {"query", cli_query},   {"stats", cli_stats},
        {"show", cli_show},         {"export", cli_export}, {"archetype", cli_archetype},
    };
    if (argc < 2) {
        fputs(usage, stderr);
        return 2;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(usage, stdout);
        return 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("catalogue %s\n", cat_version());
        return 0;
    }
    for (size_t i = 0; i < sizeof verbs / sizeof verbs[0]; i++)
        if (!strcmp(argv[1], verbs[i].name)) return verbs[i].fn(argc - 1, argv + 1);
    fprintf(stderr, "catalogue: unknown verb '%s' (try catalogue --help)\n", argv[1]);
    return 2;
}
