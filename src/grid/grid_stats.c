/* Grid summary for `sdc info`: value range, inside nodes and sign-changing cells.
 *
 * Shape legend: nx, ny, nz node counts; a cell (i,j,k) has corners (i..i+1, j..j+1, k..k+1).
 * A node is inside when value < level (NaN is outside). A cell changes sign when its 8 corners
 * are not all inside and not all outside, the cells a mesher emits geometry in.
 * Parallel over x slabs with integer counts and min/max reductions, so the result is exactly
 * the same for any thread count. */
#include <math.h>
#include <string.h>
#include "sdc/grid.h"
#include "core/diag.h"

sdc_status sdc_grid_stats(const sdc_grid *g, double level, sdc_grid_summary *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!g || !g->values || g->nx < 2 || g->ny < 2 || g->nz < 2 || !isfinite(level))
        return SDC_ERR_INVALID;
    size_t nx = g->nx, ny = g->ny, nz = g->nz, n;
    if (!sdc__mul_ok(nx, ny, &n) || !sdc__mul_ok(n, nz, &n)) return SDC_ERR_INVALID;
    const float *v = g->values;
    double mn = INFINITY, mx = -INFINITY;
    size_t inside = 0, nonfinite = 0, changing = 0;

    /* Pass 1: nodes. */
#pragma omp parallel for schedule(static) reduction(min : mn) reduction(max : mx) \
    reduction(+ : inside, nonfinite)
    for (size_t i = 0; i < nx; i++) {
        const float *slab = v + i * ny * nz;
        for (size_t t = 0; t < ny * nz; t++) {
            double x = slab[t];
            if (!isfinite(x)) {
                nonfinite++;
                continue;
            }
            mn = x < mn ? x : mn;
            mx = x > mx ? x : mx;
            inside += x < level;
        }
    }

    /* Pass 2: cells. in(i,j,k) for the 4 corners of each (i,j)-(i+1,j+1) column pair,
     * combined along k: the cell is mixed when some corner differs from corner 0. */
#pragma omp parallel for schedule(static) reduction(+ : changing)
    for (size_t i = 0; i < nx - 1; i++)
        for (size_t j = 0; j + 1 < ny; j++) {
            const float *r00 = v + (i * ny + j) * nz, *r01 = r00 + nz;
            const float *r10 = r00 + ny * nz, *r11 = r10 + nz;
            /* bits of corner column k: 4 flags, one per row */
            unsigned prev = (unsigned)(r00[0] < level) | (unsigned)(r01[0] < level) << 1 |
                            (unsigned)(r10[0] < level) << 2 | (unsigned)(r11[0] < level) << 3;
            for (size_t k = 0; k + 1 < nz; k++) {
                unsigned cur = (unsigned)(r00[k + 1] < level) | (unsigned)(r01[k + 1] < level) << 1 |
                               (unsigned)(r10[k + 1] < level) << 2 |
                               (unsigned)(r11[k + 1] < level) << 3;
                unsigned all = prev | cur << 4;
                changing += all != 0 && all != 0xffu;
                prev = cur;
            }
        }

    out->nodes = n;
    out->cells = (nx - 1) * (ny - 1) * (nz - 1);
    out->min = nonfinite == n ? 0 : mn;
    out->max = nonfinite == n ? 0 : mx;
    out->nonfinite = nonfinite;
    out->inside = inside;
    out->sign_change_cells = changing;
    return SDC_OK;
}
