/* cli.h: shared by the files of the `filament` command only (not the library).
 * Every subcommand returns the process exit code: 0 success, 2 bad input,
 * 1 any other failure. Messages go to stderr, results to stdout as JSON. */
#ifndef FIL_CLI_H
#define FIL_CLI_H

#include <jansson.h>

int cli_linear(int argc, char **argv);
int cli_run(int argc, char **argv);
int cli_growth(int argc, char **argv);
int cli_movie(int argc, char **argv);

/* Parses `text` as a finite number in [lo, hi] for option `opt`; on failure
 * prints one line naming the option and the value and returns 2. */
int cli_number(const char *opt, const char *text, double lo, double hi, double *out);

/* Prints `value` as one line of JSON on stdout (keys in insertion order,
 * 17 significant digits) and drops the reference. Returns 0, or 1 on error. */
int cli_print_json(json_t *value);

/* Refuses, before any work, an output path the end could not write: its
 * folder missing or not writable, a folder at the path, or an existing file
 * unless `force`. Prints one line naming the path and the reason and returns
 * 2; 0 when the path will do. */
int cli_check_output(const char *sub, const char *path, int force);

/* Prints "filament <sub>: <message>" on stderr and returns `code`. */
int cli_fail(const char *sub, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
#endif
