/* sdc_grid_orientation: does a grid look inside out, or like an occupancy grid, at a level? */
#include <math.h>
#include <string.h>
#include "sdc/grid.h"

typedef struct orient_acc {
    double level;
    size_t inside;
    int unit; /* every boundary value seen lies in [0, 1] */
} orient_acc;

static void visit(orient_acc *a, float v)
{
    if ((double)v < a->level) a->inside++;
    if (!(v >= 0.0f && v <= 1.0f)) a->unit = 0;
}

sdc_status sdc_grid_orientation(const sdc_grid *g, double level, sdc_grid_orient *out)
{
    if (out) memset(out, 0, sizeof *out);
    if (!g || !out || !g->values || g->nx < 2 || g->ny < 2 || g->nz < 2 || !isfinite(level))
        return SDC_ERR_INVALID;
    const size_t nx = g->nx, ny = g->ny, nz = g->nz;
    const float *v = g->values;
    orient_acc a = { level, 0, 1 };
    /* Every node of the six boundary faces once: the x faces whole, the y faces without the
     * x faces' rows, the z faces without both. */
    for (size_t i = 0; i < nx; i += nx - 1) /* x = 0 and x = nx-1 */
        for (size_t j = 0; j < ny; j++)
            for (size_t k = 0; k < nz; k++) visit(&a, v[sdc_grid_index(g, i, j, k)]);
    for (size_t i = 1; i + 1 < nx; i++) {
        for (size_t j = 0; j < ny; j += ny - 1)
            for (size_t k = 0; k < nz; k++) visit(&a, v[sdc_grid_index(g, i, j, k)]);
        for (size_t j = 1; j + 1 < ny; j++) {
            visit(&a, v[sdc_grid_index(g, i, j, 0)]);
            visit(&a, v[sdc_grid_index(g, i, j, nz - 1)]);
        }
    }
    const size_t total = nx * ny * nz, interior = (nx - 2) * (ny - 2) * (nz - 2);
    out->boundary = total - interior;
    out->boundary_inside = a.inside;
    /* > 90% inside, in integers: 10 * inside > 9 * boundary. */
    if (interior && 10 * a.inside > 9 * out->boundary) { /* > 90% inside (total <= 2^31) */
        /* Confirm with an interior node outside the level. */
        for (size_t i = 1; i + 1 < nx && !out->interior_outside; i++)
            for (size_t j = 1; j + 1 < ny && !out->interior_outside; j++)
                for (size_t k = 1; k + 1 < nz; k++)
                    if (!((double)v[sdc_grid_index(g, i, j, k)] < level)) {
                        out->interior_outside = 1;
                        break;
                    }
    }
    out->inside_out = out->interior_outside;
    if (level == 0.0 && a.unit) {
        int unit = 1, positive = 0;
        for (size_t n = 0; n < total && unit; n++) {
            float x = v[n];
            if (!(x >= 0.0f && x <= 1.0f)) unit = 0;
            if (x > 0.0f) positive = 1;
        }
        out->unit_range = unit;
        out->occupancy = unit && positive;
    }
    return SDC_OK;
}
