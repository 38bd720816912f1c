/* The deterministic chunked sum (core/sum.h). */
#include <stdlib.h>
#include "core/sum.h"

double sdc__sum(const double *x, size_t n, int threads)
{
    size_t nc = (n + SDC__SUM_CHUNK - 1) / SDC__SUM_CHUNK;
    if (nc <= 1) {
        double s = 0;
        for (size_t i = 0; i < n; i++) s += x[i];
        return s;
    }
    double stackbuf[64], *part = nc <= 64 ? stackbuf : malloc(nc * sizeof *part);
    if (!part) { /* no memory for the partials: the same chunked order, sequentially */
        double s = 0;
        for (size_t c = 0; c < nc; c++) {
            double p = 0;
            for (size_t i = c * SDC__SUM_CHUNK; i < n && i < (c + 1) * SDC__SUM_CHUNK; i++) p += x[i];
            s += p;
        }
        return s;
    }
#pragma omp parallel for num_threads(threads > 0 ? threads : 1) schedule(static)
    for (long long c = 0; c < (long long)nc; c++) {
        double p = 0;
        size_t end = ((size_t)c + 1) * SDC__SUM_CHUNK;
        if (end > n) end = n;
        for (size_t i = (size_t)c * SDC__SUM_CHUNK; i < end; i++) p += x[i];
        part[c] = p;
    }
    double s = 0;
    for (size_t c = 0; c < nc; c++) s += part[c];
    if (part != stackbuf) free(part);
    return s;
}
