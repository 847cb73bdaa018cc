/* The command line's helpers, shared by filament, catalogue and sweep (only
 * the commands link this; the libraries never print). */
#include "base.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The command's name in its messages: set once by its main, so that each
 * call says only which subcommand failed. */
static const char *command_name = "?";

void cli_name(const char *command) { command_name = command; }

int cli_vfail(const char *sub, int code, const char *fmt, va_list ap)
{
    if (sub) fprintf(stderr, "%s %s: ", command_name, sub);
    else fprintf(stderr, "%s: ", command_name);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    return code;
}

int cli_fail(const char *sub, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    cli_vfail(sub, code, fmt, ap);
    va_end(ap);
    return code;
}

int cli_bad_option(const char *sub, int c, char **argv)
{
    if (c == ':') return cli_fail(sub, 2, "option %s needs a value", argv[optind - 1]);
    return cli_fail(sub, 2, "unknown option '%s' (try --help)", argv[optind - 1]);
}

int cli_number(const char *sub, const char *opt, const char *text, double lo, double hi,
               double *out)
{
    char *end = NULL;
    double v = text ? strtod(text, &end) : NAN;
    if (!text || end == text || *end != '\0' || !isfinite(v))
        return cli_fail(sub, 2, "%s: '%s' is not a number", opt, text ? text : "");
    if (v < lo || v > hi)
        return cli_fail(sub, 2, "%s: %s is out of range [%g, %g]", opt, text, lo, hi);
    *out = v;
    return 0;
}

int cli_print_json(json_t *value)
{
    /* one fwrite of the whole line: json_dumpf's write of each piece took
     * a fifth of `catalogue query` over 1e5 rows */
    const size_t flags = JSON_REAL_PRECISION(17) | JSON_COMPACT;
    char buf[16384];
    size_t n = json_dumpb(value, buf, sizeof buf - 1, flags);
    int rc;
    if (n && n < sizeof buf) {
        buf[n] = '\n';
        rc = fwrite(buf, 1, n + 1, stdout) == n + 1 ? 0 : 1;
    } else {
        rc = json_dumpf(value, stdout, flags) ? 1 : 0;
        fputc('\n', stdout);
    }
    json_decref(value);
    return rc;
}

int cli_main(const char *command, const char *usage, const cli_sub *subs, size_t nsubs,
             int argc, char **argv)
{
    cli_name(command);
    if (argc < 2) {
        fputs(usage, stderr);
        return 2;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(usage, stdout);
        return 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("%s %s\n", command, base_version());
        return 0;
    }
    for (size_t i = 0; i < nsubs; i++)
        if (!strcmp(argv[1], subs[i].name)) return subs[i].fn(argc - 1, argv + 1);
    return cli_fail(NULL, 2, "unknown subcommand '%s' (try %s --help)", argv[1], command);
}
