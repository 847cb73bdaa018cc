/* swp_error: the one way a sweep function reports failure. */
#include "sweep.h"

#include <stdarg.h>
#include <stdio.h>

int swp_error_set(swp_error *err, int code, const char *fmt, ...)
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
