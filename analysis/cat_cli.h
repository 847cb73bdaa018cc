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
/* A column's value: a string, an integer, or a number or null. */
json_t *cli_value_json(const cat_row *row, const cat_column *col);
/* The columns `cols` of the row as an object, in that order. */
json_t *cli_columns_json(const cat_row *row, const cat_column *const *cols, size_t ncols);
/* Every column of the row, in table order. */
json_t *cli_row_json(const cat_row *row);
json_t *cli_band_json(const cat_band *band);
/* Opens the catalogue and reads the rows matching `where` (NULL: all);
 * prints the error and returns the exit code on failure. */
int cli_load_rows(const char *verb, const char *path, const char *where, cat_row **rows,
                  size_t *n);
#endif
