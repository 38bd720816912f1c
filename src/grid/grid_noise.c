/* Noise level of a grid (sdc/grid.h, sdc_grid_noise_estimate): the median absolute second
 * difference near the level set, read from a fixed-bin histogram.
 *
 * Legend: h_a the spacing along axis a; d2 = (f[+1] - 2 f + f[-1]) / h_a, a node's second
 * difference along a in cell units. A signed distance field is linear along every line away
 * from its kinks (sharp edges, the medial axis), so d2 is about the curvature of the level sets
 * times a cell (0.05 for a radius of 20 cells) at most nodes; i.i.d. noise of std s adds
 * s * sqrt(6) to it. The median is robust to the kinks. Integer histogram counts, one histogram
 * per thread: the result is the same for any thread count. */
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
#include "core/diag.h"

#define NOISE_BINS 4096
#define NOISE_BIN_WIDTH (1.0 / 1024.0) /* cells: the histogram covers |d2| < 4 cells */

sdc_status sdc_grid_noise_estimate(const sdc_grid *g, double level, int threads,
                                   sdc_grid_noise *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!g || !g->values || !isfinite(level)) return SDC_ERR_INVALID;
    for (int a = 0; a < 3; a++)
        if (!(g->spacing[a] > 0.0) || !isfinite(g->spacing[a])) return SDC_ERR_INVALID;
    size_t nx = g->nx, ny = g->ny, nz = g->nz;
    if (nx < 3 || ny < 3 || nz < 3) return SDC_OK; /* no interior node: samples = 0 */
    int nt = threads > 0 ? threads : 1;
    if ((size_t)nt > nx) nt = (int)nx;
    uint64_t *hist = calloc((size_t)(NOISE_BINS + 1) * (size_t)nt, sizeof *hist);
    if (!hist) return SDC_ERR_NOMEM;
    const float *v = g->values;
    const size_t sx = ny * nz, sy = nz;
    const double h = (g->spacing[0] + g->spacing[1] + g->spacing[2]) / 3.0;
    const double band = 2.0 * h;
    const double inv[3] = { 1.0 / g->spacing[0], 1.0 / g->spacing[1], 1.0 / g->spacing[2] };
    const size_t step[3] = { sx, sy, 1 };
    int bad = 0;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(| : bad)
    for (size_t i = 1; i < nx - 1; i++) {
        uint64_t *hs = hist + (size_t)(NOISE_BINS + 1) * (size_t)omp_get_thread_num();
        for (size_t j = 1; j < ny - 1; j++)
            for (size_t k = 1; k < nz - 1; k++) {
                size_t c = i * sx + j * sy + k;
                double f = (double)v[c];
                if (!isfinite(f)) {
                    bad = 1;
                    continue;
                }
                if (!(fabs(f - level) < band)) continue;
                for (int a = 0; a < 3; a++) {
                    double d2 = ((double)v[c + step[a]] - 2.0 * f + (double)v[c - step[a]]) * inv[a];
                    double b = fabs(d2) / NOISE_BIN_WIDTH;
                    size_t bin = isfinite(b) && b < NOISE_BINS ? (size_t)b : NOISE_BINS;
                    hs[bin]++;
                }
            }
    }
    if (bad) {
        free(hist);
        return SDC_ERR_NUMERIC;
    }
    /* merge the threads' counts (integers: the sum does not depend on the grouping), then the
     * median bin (its centre) */
    for (size_t i = 1; i < (size_t)nt; i++)
        for (size_t b = 0; b <= NOISE_BINS; b++) hist[b] += hist[(size_t)(NOISE_BINS + 1) * i + b];
    uint64_t n = 0;
    for (size_t b = 0; b <= NOISE_BINS; b++) n += hist[b];
    out->samples = (size_t)n;
    if (n) {
        uint64_t half = (n + 1) / 2, acc = 0;
        size_t b = 0;
        for (; b < NOISE_BINS; b++) {
            acc += hist[b];
            if (acc >= half) break;
        }
        out->median_d2 = ((double)b + 0.5) * NOISE_BIN_WIDTH;
        out->sigma = out->median_d2 / (0.6744897501960817 * sqrt(6.0));
    }
    free(hist);
    return SDC_OK;
}
