/* The catalogue reader (analysis/store.c): the table, every run's arrays,
 * and the catalogue verbs that read them, in this process (query, stats,
 * show). */
#include "cat_cli.h"
#include "fuzz.h"

#include <stdlib.h>

/* Runs read per input: a table of many rows is read once whole. */
#define RUNS 8

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    fuzz_quiet("catalogue");
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_path("cat.h5");
    fuzz_write(path, data, size);
    cat_catalogue *cat;
    cat_error err = {0};
    if (cat_open(path, 0, &cat, &err)) return 0;
    cat_row *rows = NULL;
    size_t n = 0;
    if (cat_read_table(cat, &rows, &n, &err) == CAT_OK)
        for (size_t i = 0; i < n && i < RUNS; i++) {
            cat_run run;
            if (cat_read_run(cat, rows[i].run_id, &run, &err) == CAT_OK) cat_run_free(&run);
        }
    cat_close(cat, NULL);
    char *query[] = {"query", (char *)path, NULL}, *stats[] = {"stats", (char *)path, "--all", NULL};
    cli_query(2, query);
    cli_stats(3, stats);
    if (n) {
        char *show[] = {"show", (char *)path, rows[0].run_id, NULL};
        cli_show(3, show);
    }
    free(rows);
    return 0;
}
