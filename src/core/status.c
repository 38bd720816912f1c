#include <stdarg.h>
#include <stdio.h>
#include "core/diag.h"

const char *sdc_status_str(sdc_status st)
{
    switch (st) {
    case SDC_OK: return "ok";
    case SDC_ERR_NOMEM: return "out of memory";
    case SDC_ERR_IO: return "input/output error";
    case SDC_ERR_FORMAT: return "malformed input";
    case SDC_ERR_INVALID: return "invalid argument";
    case SDC_ERR_NUMERIC: return "non-finite or numerically unusable values";
    case SDC_ERR_UNSUPPORTED: return "unsupported input";
    case SDC_ERR_RANGE: return "size out of range";
    }
    return "unknown status";
}

sdc_status sdc__fail(sdc_diag *diag, sdc_status st, long line, long long offset,
                     const char *fmt, ...)
{
    if (diag) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(diag->msg, sizeof diag->msg, fmt, ap);
        va_end(ap);
        diag->line = line;
        diag->offset = offset;
    }
    return st;
}
