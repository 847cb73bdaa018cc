/* The check of an output path before any work, for filament run and movie
 * (kept apart from main so that the subcommands and main do not call each
 * other); the rules are fil_check_output's (h5md.c). */
#include "cli.h"
#include "fil.h"

int cli_check_output(const char *sub, const char *path, int force)
{
    fil_error err = {0};
    return fil_check_output(path, force, &err) ? cli_fail(sub, 2, "%s", err.msg) : 0;
}
