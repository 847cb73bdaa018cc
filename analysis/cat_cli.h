/* cat_cli.h: shared by the files of the `catalogue` command only (not the
 * library). Every verb returns the process exit code: 0 success, 2 bad input
 * (including a file that is not a readable catalogue), 1 any other failure.
 * Messages go to stderr, results to stdout. */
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

/* Prints "catalogue <verb>: <message>" on stderr and returns `code`. */
int cli_fail(const char *verb, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* The exit code for a library error code. */
int cli_exit_code(int cat_code);
/* Parses a finite number in [lo, hi] for option `opt` (exit code 2 on failure). */
int cli_number(const char *verb, const char *opt, const char *text, double lo, double hi,
               double *out);
/* Prints `value` as one line of compact JSON on stdout and drops it. */
int cli_print_json(json_t *value);
/* A finite number, or null (JSON has no NaN). */
json_t *cli_real(double v);
/* Every column of the row, in table order. */
json_t *cli_row_json(const cat_row *row);
json_t *cli_band_json(const cat_band *band);
/* Opens the catalogue and reads the rows matching `where` (NULL: all);
 * prints the error and returns the exit code on failure. */
int cli_load_rows(const char *verb, const char *path, const char *where, cat_row **rows,
                  size_t *n);
/* The usual end of a getopt switch: the exit code for ':' and '?'. */
int cli_bad_option(const char *verb, int c, char **argv);
#endif
