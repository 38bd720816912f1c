/* Helpers shared by the benchmark programs (header-only: the Makefile builds each bench/ .c file
 * as its own program, linked only with libsdc.a). Timing is wall clock (CLOCK_MONOTONIC). */
#ifndef SDC_BENCH_UTIL_H
#define SDC_BENCH_UTIL_H

#include <stdlib.h>
#include <time.h>

/* Monotonic wall clock in milliseconds. */
static inline double bench_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

/* Monotonic wall clock in seconds. */
static inline double bench_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* qsort comparator for doubles, ascending (for medians). */
static inline int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Parses a comma-separated list of positive integers ("64,128,256") into out[0..max). Returns
 * the count, or -1 if an entry is not a positive integer. */
static inline int bench_parse_ints(const char *s, int *out, int max)
{
    int n = 0;
    while (*s && n < max) {
        char *end;
        long v = strtol(s, &end, 10);
        if (end == s || v <= 0 || (*end && *end != ',')) return -1;
        out[n++] = (int)v;
        s = *end ? end + 1 : end;
    }
    return n;
}

#endif
