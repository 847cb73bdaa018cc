#include "cat.h"

#include <stdarg.h>
#include <stdio.h>

#ifndef FIL_VERSION
#define FIL_VERSION "unknown"
#endif

int cat_error_set(cat_error *err, int code, const char *fmt, ...)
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

/* The Makefile passes the same git describe to every folder. */
const char *cat_version(void) { return FIL_VERSION; }
