/* A sum that does not depend on the thread count, internal and below every module (the
 * metrics' means): x is summed over fixed chunks of SDC__SUM_CHUNK items, each in order, and the
 * chunk sums are added in chunk order. */
#ifndef SDC__CORE_SUM_H
#define SDC__CORE_SUM_H

#include <stddef.h>

#define SDC__SUM_CHUNK 4096

/* The sum of x[0..n) in double, chunk by chunk (above) on up to `threads` threads; without
 * memory for the chunk sums the same order is taken on one thread. */
double sdc__sum(const double *x, size_t n, int threads);

#endif
