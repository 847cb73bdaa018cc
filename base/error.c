/* The error type, the exit codes, the version, the clock, durations and name tables. */
#include "base.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#ifndef FIL_VERSION
#define FIL_VERSION "unknown"
#endif

int base_error_set(base_error *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
        err->code = code;
    }
    return code;
}

int base_error_prefix(base_error *err, int code, const char *fmt, ...)
{
    if (err) {
        char old[sizeof err->msg];
        memcpy(old, err->msg, sizeof old);
        old[sizeof old - 1] = '\0';
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
        size_t at = n < 0 ? 0 : (size_t)n < sizeof err->msg ? (size_t)n : sizeof err->msg - 1;
        /* the message is cut at the buffer's end, as vsnprintf cuts */
        const char *parts[2] = {": ", old};
        for (int p = 0; p < 2; p++)
            for (const char *c = parts[p]; *c && at + 1 < sizeof err->msg; c++)
                err->msg[at++] = *c;
        err->msg[at] = '\0';
        err->code = code;
    }
    return code;
}

int base_exit_code(int code)
{
    if (code == BASE_OK) return 0;
    return code == BASE_EINVAL || code == BASE_EFORMAT || code == BASE_ENOTFOUND ? 2 : 1;
}

/* The Makefile passes the same git describe to every folder. */
const char *base_version(void) { return FIL_VERSION; }

double base_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void base_format_duration(double s, char *buf, size_t n)
{
    double r = round(s);
    if (!(s >= 0)) snprintf(buf, n, "?");
    else if (s < 10) snprintf(buf, n, "%.1fs", s);
    else if (r < 60) snprintf(buf, n, "%.0fs", r);
    else if (r < 3600) snprintf(buf, n, "%.0fm%02.0fs", floor(r / 60), fmod(r, 60));
    else if (r < 864000) snprintf(buf, n, "%.0fh%02.0fm", floor(r / 3600), floor(fmod(r, 3600) / 60));
    else snprintf(buf, n, "%.0f days", r / 86400);
}

int base_name_find(const char *const *names, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (names[i] && !strcmp(name, names[i])) return i;
    return -1;
}
