/* cat_cli.h: shared by the files of the `catalogue` command only (not the
 * library). Every verb returns the process exit code: 0 success, 2 bad input
 * (including a file that is not a readable catalogue), 1 any other failure.
 * Messages go to stderr, results to stdout; the helpers every command shares
 * (cli_fail, cli_number, cli_bad_option, ...) are in base.h. */
#ifndef CAT_CLI_H
#define CAT_CLI_H

#include "cat.h"

#include <jansson.h>

int cli_classify(int argc, char **argv);
int cli_archetype(int argc, char **argv);
int cli_query(int argc, char **argv);
int cli_stats(int argc, char **argv);
int cli_show(int argc, char **argv);
int cli_export(int argc, char **argv);
int cli_diff(int argc, char **argv);

/* A finite number, or null (JSON has no NaN). */
json_t *cli_real(double v);
/* JSON text written directly, for the rows of `query` (jansson's objects
 * took most of its time over 1e5 rows) and through json_loads for every
 * other verb, so that a row reads the same wherever it is printed. `failed`
 * is set when memory ran out. */
typedef struct cli_text {
    char *s;
    size_t len, cap;
    int failed;
} cli_text;
/* Appends n bytes. */
void cli_text_put(cli_text *t, const char *s, size_t n);
/* The columns `cols` of the row as an object, in that order (cols NULL:
 * every column in table order), appended to t: numbers as jansson prints
 * them at 17 digits, null when not finite. */
void cli_text_columns(cli_text *t, const cat_row *row, const cat_column *const *cols,
                      size_t ncols);
/* The same as a jansson object (NULL when out of memory). */
json_t *cli_columns_json(const cat_row *row, const cat_column *const *cols, size_t ncols);
/* Every column of the row, in table order. */
json_t *cli_row_json(const cat_row *row);
json_t *cli_band_json(const cat_band *band);
/* Opens the catalogue and reads the rows matching `where` (NULL: all);
 * prints the error and returns the exit code on failure. */
int cli_load_rows(const char *verb, const char *path, const char *where, cat_row **rows,
                  size_t *n);
#endif
