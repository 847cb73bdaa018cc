/* cli.h: shared by the files of the `filament` command only (not the library).
 * Every subcommand returns the process exit code: 0 success, 2 bad input,
 * 1 any other failure. Messages go to stderr, results to stdout as JSON; the
 * helpers every command shares (cli_fail, cli_number, ...) are in base.h. */
#ifndef FIL_CLI_H
#define FIL_CLI_H

#include "base.h"

int cli_linear(int argc, char **argv);
int cli_run(int argc, char **argv);
int cli_growth(int argc, char **argv);
int cli_movie(int argc, char **argv);

/* Refuses, before any work, an output path the end could not write: its
 * folder missing or not writable, a folder at the path, or an existing file
 * unless `force`. Prints one line naming the path and the reason and returns
 * 2; 0 when the path will do. */
int cli_check_output(const char *sub, const char *path, int force);

#endif
