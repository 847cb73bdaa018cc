/* catalogue diff A.h5 B.h5: the runs of two catalogues paired by their
 * inputs (cat_diff_rows), and the pairs whose final shapes differ. */
#define _GNU_SOURCE
#include "cat_cli.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static const char usage[] =
    "usage: catalogue diff A.h5 B.h5 [--all] [--table]\n"
    "\n"
    "Pairs the runs of two catalogues by their inputs: omega, force, delta,\n"
    "shape, mode, k, amplitude and seed (not the resolution, preset and M, nor\n"
    "the near-contact model, so that one sweep run under two contact models or\n"
    "at two resolutions pairs up run by run; inputs that occur twice in one\n"
    "catalogue are refused, exit 2). Prints the pairs whose class or loop count\n"
    "differ (loop counts only when both runs have a class) as JSON Lines, one\n"
    "object per pair: the inputs, class_differs, loops_differ, and \"a\" and \"b\"\n"
    "with each run's run_id, contact_force, contact_width, contact_drag, status,\n"
    "class, loops and energy_final; in the order of A's rows. Then one summary object\n"
    "{\"pairs\", \"differ\", \"class_differs\", \"loops_differ\", \"lower_energy_a\",\n"
    "\"lower_energy_b\", \"only_in_a\", \"only_in_b\"}: lower_energy_a counts the\n"
    "differing pairs whose energy_final is the lower in A (a NaN or a tie counts\n"
    "in neither), only_in_a the runs of A without a partner in B.\n"
    "\n"
    "  --all       every pair, not only the differing ones\n"
    "  --table     a Markdown table instead (omega, F, shape, mode, class/loops\n"
    "              and energy_final of each side; a run without a class shows\n"
    "              its status), then the summary as one line\n"
    "  -h, --help  this text\n";

/* What each side of a pair shows. */
static const char *const side_columns[] = {"run_id", "contact_force", "contact_width",
                                           "contact_drag", "status", "class", "loops",
                                           "energy_final"};
#define NSIDE (sizeof side_columns / sizeof side_columns[0])

static json_t *pair_json(const cat_diff *d, const cat_pair *p, const cat_row *a,
                         const cat_row *b)
{
    const cat_column *cols[NSIDE];
    for (size_t i = 0; i < NSIDE; i++) cols[i] = cat_column_find(side_columns[i]);
    json_t *o = cli_columns_json(a, d->keys, CAT_DIFF_KEYS);
    json_object_set_new(o, "class_differs", json_boolean(p->class_differs));
    json_object_set_new(o, "loops_differ", json_boolean(p->loops_differ));
    json_object_set_new(o, "a", cli_columns_json(a, cols, NSIDE));
    json_object_set_new(o, "b", cli_columns_json(b, cols, NSIDE));
    return o;
}

static json_t *summary_json(const cat_diff *d)
{
    return json_pack("{s:I s:I s:I s:I s:I s:I s:I s:I}", "pairs", (json_int_t)d->npairs,
                     "differ", (json_int_t)d->differ, "class_differs",
                     (json_int_t)d->class_differs, "loops_differ", (json_int_t)d->loops_differ,
                     "lower_energy_a", (json_int_t)d->lower_energy_a, "lower_energy_b",
                     (json_int_t)d->lower_energy_b, "only_in_a", (json_int_t)d->only_in_a,
                     "only_in_b", (json_int_t)d->only_in_b);
}

/* "accordion/2", or the status of a run without a class. */
static void print_outcome(const cat_row *r)
{
    if (r->class_name[0]) printf(" %s/%d |", r->class_name, (int)r->loops);
    else printf(" %s |", r->status);
}

static void print_energy(double e)
{
    if (isfinite(e)) printf(" %.6g |", e);
    else fputs(" - |", stdout);
}

static void print_table_row(const cat_row *a, const cat_row *b)
{
    printf("| %g | %g | %s | %d |", a->omega, a->force, a->shape, (int)a->mode);
    print_outcome(a);
    print_outcome(b);
    print_energy(a->energy_final);
    print_energy(b->energy_final);
    fputc('\n', stdout);
}

int cli_diff(int argc, char **argv)
{
    static const struct option opts[] = {{"all", no_argument, 0, 'a'},
                                         {"table", no_argument, 0, 't'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    int all = 0, table = 0, c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        switch (c) {
        case 'a': all = 1; break;
        case 't': table = 1; break;
        case 'h': fputs(usage, stdout); return 0;
        default: return cli_bad_option("diff", c, argv);
        }
    }
    if (optind != argc - 2) return cli_fail("diff", 2, "expected A.h5 B.h5 (try --help)");
    const char *path_a = argv[optind], *path_b = argv[optind + 1];
    cat_row *a = NULL, *b = NULL;
    size_t na, nb;
    int rc = cli_load_rows("diff", path_a, NULL, &a, &na);
    if (!rc) rc = cli_load_rows("diff", path_b, NULL, &b, &nb);
    cat_diff d;
    cat_error err = {0};
    if (!rc && cat_diff_rows(a, na, b, nb, path_a, path_b, &d, &err))
        rc = cli_fail("diff", base_exit_code(err.code), "%s", err.msg);
    if (rc) {
        free(a);
        free(b);
        return rc;
    }
    if (table) {
        puts("| omega | F | shape | mode | class/loops A | class/loops B | energy A | energy B |");
        puts("|---|---|---|---|---|---|---|---|");
    }
    for (size_t i = 0; i < d.npairs && !rc; i++) {
        const cat_pair *p = &d.pairs[i];
        if (!all && !p->class_differs && !p->loops_differ) continue;
        if (table) print_table_row(&a[p->a], &b[p->b]);
        else rc = cli_print_json(pair_json(&d, p, &a[p->a], &b[p->b]));
    }
    if (!rc && table)
        printf("\n%zu pairs, %zu differ (class %zu, loops %zu); of those, the lower energy in A "
               "%zu, in B %zu; only in A %zu, only in B %zu\n",
               d.npairs, d.differ, d.class_differs, d.loops_differ, d.lower_energy_a,
               d.lower_energy_b, d.only_in_a, d.only_in_b);
    else if (!rc)
        rc = cli_print_json(summary_json(&d));
    cat_diff_free(&d);
    free(a);
    free(b);
    return rc ? rc : fflush(stdout) ? 1 : 0;
}
