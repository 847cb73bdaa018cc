/* filament: the solver's command. `filament SUBCOMMAND [options]`. */
#include "cli.h"
#include "fil.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: filament SUBCOMMAND [options]\n"
    "\n"
    "Elastic filament on a fluid interface: capillary self-attraction, bending,\n"
    "tension and end forces (Evans, Spagnolie, Bartolo & Lauga).\n"
    "\n"
    "subcommands:\n"
    "  linear   linear stability of the straight filament: Omega_c, k*, the band\n"
    "  growth   measure the growth rate of a sine seed with the full solver\n"
    "  run      run a scene (JSON) and write its trajectory (H5MD)\n"
    "  movie    draw a run file's snapshots as a movie (MP4 or GIF)\n"
    "\n"
    "`filament SUBCOMMAND --help` explains its options. Results are JSON on\n"
    "stdout; exit 0 on success, 2 on bad input, 1 on other failures.\n";

int cli_fail(const char *sub, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "filament %s: ", sub);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return code;
}

int cli_check_output(const char *sub, const char *path, int force)
{
    fil_error err = {0};
    return fil_check_output(path, force, &err) ? cli_fail(sub, 2, "%s", err.msg) : 0;
}

int cli_number(const char *opt, const char *text, double lo, double hi, double *out)
{
    char *end = NULL;
    double v = text ? strtod(text, &end) : NAN;
    if (!text || end == text || *end != '\0' || !isfinite(v)) {
        fprintf(stderr, "filament: %s: '%s' is not a number\n", opt, text ? text : "");
        return 2;
    }
    if (v < lo || v > hi) {
        fprintf(stderr, "filament: %s: %s is out of range [%g, %g]\n", opt, text, lo, hi);
        return 2;
    }
    *out = v;
    return 0;
}

int cli_print_json(json_t *value)
{
    int rc = json_dumpf(value, stdout, JSON_REAL_PRECISION(17) | JSON_COMPACT) ? 1 : 0;
    fputc('\n', stdout);
    json_decref(value);
    return rc;
}

int main(int argc, char **argv)
{
    static const struct { const char *name; int (*fn)(int, char **); } subs[] = {
        {"linear", cli_linear},
        {"growth", cli_growth},
        {"run", cli_run},
        {"movie", cli_movie},
    };
    if (argc < 2) {
        fputs(usage, stderr);
        return 2;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(usage, stdout);
        return 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("filament %s\n", fil_version());
        return 0;
    }
    for (size_t i = 0; i < sizeof subs / sizeof subs[0]; i++)
        if (!strcmp(argv[1], subs[i].name)) return subs[i].fn(argc - 1, argv + 1);
    fprintf(stderr, "filament: unknown subcommand '%s' (try filament --help)\n", argv[1]);
    return 2;
}
