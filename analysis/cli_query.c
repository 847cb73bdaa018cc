/* catalogue query | show | export: reading the table. */
#define _GNU_SOURCE
#include "cat_cli.h"
#include "fil.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char query_usage[] =
    "usage: catalogue query CAT.h5 [--where EXPR]\n"
    "\n"
    "Prints the runs of the catalogue as JSON Lines (one object per run with\n"
    "every column of /runs), for jq. EXPR selects rows: comparisons\n"
    "== != < <= > >= between columns, numbers and double-quoted strings,\n"
    "combined with && || ! and parentheses, e.g.\n"
    "    --where 'omega >= 2000 && class == \"accordion\"'\n"
    "\n"
    "columns: run_id omega force delta shape mode k amplitude seed preset M\n"
    "         status class loops folds contacts energy_initial energy_final\n"
    "         energy_bending energy_capillary t_final steps wall_s max_stretch\n"
    "         t_rest probes escapes generations contact_force contact_width\n"
    "         contact_drag energy_rises energy_checked energy_rise_max\n"
    "         newton_failures growth unstable saddles kT replica\n"
    "A certified stable shape is a row of status \"stable\" (docs/catalogue.md).\n"
    "\n"
    "  --where EXPR  keep the rows for which EXPR holds\n"
    "  -h, --help    this text\n";

/* Options shared by query and export: --where, and export's own. */
typedef struct table_args {
    const char *where, *output;
    int csv, force;
} table_args;

static int parse_table_args(const char *verb, const char *usage, int argc, char **argv,
                            table_args *a)
{
    static const struct option opts[] = {{"where", required_argument, 0, 'w'},
                                         {"output", required_argument, 0, 'o'},
                                         {"csv", no_argument, 0, 'c'},
                                         {"force", no_argument, 0, 'f'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    int c, is_export = !strcmp(verb, "export");
    memset(a, 0, sizeof *a);
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, is_export ? ":ho:" : ":h", opts, NULL)) != -1) {
        if ((c == 'o' || c == 'c' || c == 'f') && !is_export)
            return cli_fail(verb, 2, "unknown option '%s' (try --help)", argv[optind - 1]);
        switch (c) {
        case 'w': a->where = optarg; break;
        case 'o': a->output = optarg; break;
        case 'c': a->csv = 1; break;
        case 'f': a->force = 1; break;
        case 'h': fputs(usage, stdout); return -1;
        default: return cli_bad_option(verb, c, argv);
        }
    }
    if (optind != argc - 1) return cli_fail(verb, 2, "expected one CAT.h5 (try --help)");
    return 0;
}

int cli_query(int argc, char **argv)
{
    table_args a;
    int rc = parse_table_args("query", query_usage, argc, argv, &a);
    if (rc) return rc < 0 ? 0 : rc;
    cat_row *rows;
    size_t n;
    if ((rc = cli_load_rows("query", argv[optind], a.where, &rows, &n))) return rc;
    cli_text t = {0};
    for (size_t i = 0; i < n && !rc; i++) {
        cli_text_columns(&t, &rows[i], NULL, 0);
        cli_text_put(&t, "\n", 1);
        /* written a megabyte at a time */
        if (t.failed) rc = cli_fail("query", 1, "out of memory");
        else if (t.len >= (1u << 20) || i + 1 == n) {
            if (fwrite(t.s, 1, t.len, stdout) != t.len)
                rc = cli_fail("query", 1, "stdout: write failed");
            t.len = 0;
        }
    }
    free(t.s);
    free(rows);
    return rc;
}

static const char export_usage[] =
    "usage: catalogue export CAT.h5 --csv [-o FILE] [--force] [--where EXPR]\n"
    "\n"
    "Writes the table of runs (every column of /runs, a header line first) as\n"
    "CSV, to stdout or to FILE. Numbers have 17 significant digits; non-finite\n"
    "values are empty fields.\n"
    "\n"
    "  --csv            the format (the only one so far; required)\n"
    "  -o, --output F   write F instead of stdout; checked before the table is\n"
    "                   read: refused (exit 2) if its folder is missing or not\n"
    "                   writable, if F is a folder, or if F exists\n"
    "  --force          overwrite F\n"
    "  --where EXPR     only the rows for which EXPR holds (see query --help)\n"
    "  -h, --help       this text\n";

static void csv_field(FILE *f, const char *s)
{
    if (!strpbrk(s, ",\"\n\r")) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"') fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

static void csv_write(FILE *f, const cat_row *rows, size_t n)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    for (size_t j = 0; j < ncol; j++) fprintf(f, "%s%s", j ? "," : "", col[j].name);
    fputc('\n', f);
    for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < ncol; j++) {
            if (j) fputc(',', f);
            const char *p = (const char *)&rows[i] + col[j].offset;
            if (col[j].type == CAT_COL_STRING) csv_field(f, p);
            else if (col[j].type == CAT_COL_INT) fprintf(f, "%d", (int)*(const int32_t *)p);
            else if (col[j].type == CAT_COL_INT64) fprintf(f, "%lld", (long long)*(const int64_t *)p);
            else if (isfinite(*(const double *)p)) fprintf(f, "%.17g", *(const double *)p);
        }
        fputc('\n', f);
    }
}

int cli_export(int argc, char **argv)
{
    table_args a;
    int rc = parse_table_args("export", export_usage, argc, argv, &a);
    if (rc) return rc < 0 ? 0 : rc;
    if (!a.csv) return cli_fail("export", 2, "no format: --csv is required (try --help)");
    /* before reading and filtering the table, however short that is */
    fil_error ferr = {0};
    if (a.output && fil_check_output(a.output, a.force, &ferr))
        return cli_fail("export", 2, "%s", ferr.msg);
    cat_row *rows;
    size_t n;
    if ((rc = cli_load_rows("export", argv[optind], a.where, &rows, &n))) return rc;
    FILE *f = stdout;
    /* "wx" fails if the file exists: no window between a check and the open. */
    if (a.output && !(f = fopen(a.output, a.force ? "w" : "wx"))) {
        free(rows);
        if (errno == EEXIST)
            return cli_fail("export", 2, "%s: exists (use --force to overwrite)", a.output);
        return cli_fail("export", 2, "%s: cannot write (%s)", a.output, strerror(errno));
    }
    csv_write(f, rows, n);
    free(rows);
    if ((f == stdout ? fflush(f) : fclose(f)) != 0)
        return cli_fail("export", 1, "%s: write failed", a.output ? a.output : "stdout");
    return 0;
}

static const char show_usage[] =
    "usage: catalogue show CAT.h5 RUN_ID\n"
    "\n"
    "Prints one run's record as JSON: every column of its row, its contact\n"
    "bands, and under \"arrays\" the sizes of the datasets in /run/RUN_ID\n"
    "(shape [N,2], curvature [N], bands [B], energy [T], snapshots [S,N,2]).\n"
    "\n"
    "  -h, --help  this text\n";

static json_t *dims(size_t a, size_t b, size_t c, int rank)
{
    json_t *d = json_pack("[I]", (json_int_t)a);
    if (rank > 1) json_array_append_new(d, json_integer((json_int_t)b));
    if (rank > 2) json_array_append_new(d, json_integer((json_int_t)c));
    return d;
}

int cli_show(int argc, char **argv)
{
    static const struct option opts[] = {{"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        if (c == 'h') {
            fputs(show_usage, stdout);
            return 0;
        }
        return cli_bad_option("show", c, argv);
    }
    if (optind != argc - 2) return cli_fail("show", 2, "expected CAT.h5 RUN_ID (try --help)");
    cat_error err = {0};
    cat_catalogue *cat;
    cat_run run;
    int rc = cat_open(argv[optind], 0, &cat, &err);
    if (!rc) {
        rc = cat_read_run(cat, argv[optind + 1], &run, &err);
        cat_close(cat, NULL);
    }
    if (rc) return cli_fail("show", base_exit_code(rc), "%s", err.msg);
    json_t *o = cli_row_json(&run.row), *bands = json_array();
    for (size_t i = 0; i < run.nbands; i++) json_array_append_new(bands, cli_band_json(&run.bands[i]));
    json_object_set_new(o, "bands", bands);
    json_object_set_new(o, "arrays",
                        json_pack("{s:o s:o s:o s:o s:o}", "shape", dims(run.n, 2, 0, 2),
                                  "curvature", dims(run.curvature ? run.n : 0, 0, 0, 1), "bands",
                                  dims(run.nbands, 0, 0, 1), "energy", dims(run.nenergy, 0, 0, 1),
                                  "snapshots", dims(run.nsnap, run.n, 2, 3)));
    cat_run_free(&run);
    return cli_print_json(o);
}
