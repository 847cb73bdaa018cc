/* The check of an output path before any work, for filament run and movie
 * (kept apart from main so that the subcommands and main do not call each
 * other). */
#include "cli.h"
#include "fil.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int cli_check_output(const char *sub, const char *path, int force)
{
    if (!*path) return cli_fail(sub, 2, "-o: an empty path");
    char dir[FIL_PATH_MAX];
    if (strlen(path) >= sizeof dir)
        return cli_fail(sub, 2, "%.60s...: longer than %zu characters", path, sizeof dir - 1);
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (!slash) snprintf(dir, sizeof dir, ".");
    else if (slash == dir) slash[1] = '\0'; /* "/name" is in "/" */
    else *slash = '\0';
    struct stat sb;
    if (stat(dir, &sb))
        return cli_fail(sub, 2, "%s: its folder %s %s", path, dir,
                        errno == ENOENT ? "does not exist" : strerror(errno));
    if (!S_ISDIR(sb.st_mode)) return cli_fail(sub, 2, "%s: %s is not a folder", path, dir);
    if (access(dir, W_OK | X_OK))
        return cli_fail(sub, 2, "%s: its folder %s is not writable (%s)", path, dir,
                        strerror(errno));
    if (stat(path, &sb) == 0) {
        if (S_ISDIR(sb.st_mode)) return cli_fail(sub, 2, "%s: is a folder", path);
        if (!force) return cli_fail(sub, 2, "%s: exists (use --force to overwrite)", path);
    } else if (errno != ENOENT) {
        return cli_fail(sub, 2, "%s: %s", path, strerror(errno));
    }
    return 0;
}
