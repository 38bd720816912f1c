/* Internal: filling an sdc_diag. */
#ifndef SDC__DIAG_H
#define SDC__DIAG_H

#include "sdc/status.h"

#if defined(__GNUC__)
#define SDC__PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define SDC__PRINTF(a, b)
#endif

/* Sets diag (if non-NULL) and returns st, so parsers can write `return sdc__fail(...)`. */
sdc_status sdc__fail(sdc_diag *diag, sdc_status st, long line, long long offset,
                     const char *fmt, ...) SDC__PRINTF(5, 6);

/* Overflow-checked size arithmetic: return 0 on overflow. */
static inline int sdc__mul_ok(size_t a, size_t b, size_t *out)
{
    if (a != 0 && b > (size_t)-1 / a) return 0;
    *out = a * b;
    return 1;
}
static inline int sdc__add_ok(size_t a, size_t b, size_t *out)
{
    if (b > (size_t)-1 - a) return 0;
    *out = a + b;
    return 1;
}

#endif
