/* The gradient length of a grid at its level set (sdc/grid.h, sdc_grid_gradient_scale): the
 * median |grad f| by the steeper one-sided difference per axis over the interior nodes next to
 * a sign change (of every x-slab, or every stride-th one of a grid over 2^22 nodes), read from
 * a fixed-bin histogram (integer counts, one histogram per thread: the same result for any
 * thread count). For a signed distance field it is 1; a decoder's clamped prediction, a density
 * or a field in other units reads otherwise. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#else
static int omp_get_thread_num(void) { return 0; }
#endif
#include "sdc/grid.h"

#define GS_BINS 4096
#define GS_BIN_WIDTH (1.0 / 256.0) /* value units per world unit: the histogram covers < 16 */

sdc_status sdc_grid_gradient_scale(const sdc_grid *g, double level, int threads,
                                   sdc_grid_gradient *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!g || !g->values || !isfinite(level)) return SDC_ERR_INVALID;
    for (int a = 0; a < 3; a++)
        if (!(g->spacing[a] > 0.0) || !isfinite(g->spacing[a])) return SDC_ERR_INVALID;
    size_t nx = g->nx, ny = g->ny, nz = g->nz;
    if (nx < 3 || ny < 3 || nz < 3) return SDC_OK;
    int nt = threads > 0 ? threads : 1;
    if ((size_t)nt > nx) nt = (int)nx;
    uint64_t *hist = calloc((size_t)(GS_BINS + 1) * (size_t)nt, sizeof *hist);
    if (!hist) return SDC_ERR_NOMEM;
    const float *v = g->values;
    const size_t step[3] = { ny * nz, nz, 1 };
    const double invh[3] = { 1.0 / g->spacing[0], 1.0 / g->spacing[1], 1.0 / g->spacing[2] };
    /* at most about 2^22 nodes: every stride-th x-slab of a large grid (a warning's median
     * needs no more; at 513^3 the full pass cost 1.4 s, half of `sdc mesh`) */
    const size_t stride = (nx * ny * nz >> 22) + 1, slabs = (nx - 2 + stride - 1) / stride;
    int bad = 0;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(| : bad)
    for (size_t t = 0; t < slabs; t++) {
        const size_t i = 1 + t * stride;
        uint64_t *hs = hist + (size_t)(GS_BINS + 1) * (size_t)omp_get_thread_num();
        for (size_t j = 1; j < ny - 1; j++)
            for (size_t k = 1; k < nz - 1; k++) {
                size_t c = i * step[0] + j * step[1] + k;
                double f = (double)v[c] - level, s2 = 0;
                int cross = 0;
                for (int a = 0; a < 3; a++) {
                    double lo = (double)v[c - step[a]] - level, hi = (double)v[c + step[a]] - level;
                    if (!isfinite(lo) || !isfinite(hi) || !isfinite(f)) bad = 1;
                    cross |= (lo < 0) != (f < 0) || (hi < 0) != (f < 0);
                    /* the steeper one-sided difference: a central one across a wall thinner
                     * than two cells, or across the medial axis, reads far below 1 on an
                     * exact SDF; the steeper side does not (an SDF is 1-Lipschitz and has
                     * slope |n_a| on the side away from the kink) */
                    double d = fmax(fabs(hi - f), fabs(f - lo)) * invh[a];
                    s2 += d * d;
                }
                if (!cross) continue;
                double b = sqrt(s2) / GS_BIN_WIDTH;
                hs[b < GS_BINS ? (size_t)b : GS_BINS]++;
            }
    }
    if (bad) {
        free(hist);
        return SDC_ERR_NUMERIC;
    }
    for (int t = 1; t < nt; t++)
        for (size_t b = 0; b <= GS_BINS; b++) hist[b] += hist[(size_t)(GS_BINS + 1) * t + b];
    size_t n = 0;
    for (size_t b = 0; b <= GS_BINS; b++) n += hist[b];
    out->samples = n;
    if (n) {
        size_t half = (n + 1) / 2, acc = 0, b = 0;
        while (acc + hist[b] < half) acc += hist[b++];
        out->median = b < GS_BINS ? (b + 0.5) * GS_BIN_WIDTH : GS_BINS * GS_BIN_WIDTH;
    }
    free(hist);
    return SDC_OK;
}
