/* sdc_grid lifetime and geometry. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"
#include "core/diag.h"

sdc_status sdc_grid_init(sdc_grid *g, size_t nx, size_t ny, size_t nz)
{
    if (!g) return SDC_ERR_INVALID;
    memset(g, 0, sizeof *g);
    if (nx < 2 || ny < 2 || nz < 2) return SDC_ERR_INVALID;
    size_t n, bytes;
    if (!sdc__mul_ok(nx, ny, &n) || !sdc__mul_ok(n, nz, &n) || n > SDC_GRID_MAX_NODES)
        return SDC_ERR_RANGE;
    if (!sdc__mul_ok(n, sizeof(float), &bytes)) return SDC_ERR_RANGE;
    float *v = calloc(n, sizeof(float));
    if (!v) return SDC_ERR_NOMEM;
    g->nx = nx;
    g->ny = ny;
    g->nz = nz;
    g->values = v;
    size_t dims[3] = { nx, ny, nz };
    for (int a = 0; a < 3; a++) {
        g->origin[a] = -0.5;
        g->spacing[a] = 1.0 / (double)(dims[a] - 1);
    }
    g->has_geometry = 0;
    return SDC_OK;
}

void sdc_grid_free(sdc_grid *g)
{
    if (!g) return;
    free(g->values);
    memset(g, 0, sizeof *g);
}

sdc_status sdc_grid_set_bounds(sdc_grid *g, const double lo[3], const double hi[3])
{
    if (!g || !lo || !hi) return SDC_ERR_INVALID;
    size_t dims[3] = { g->nx, g->ny, g->nz };
    for (int a = 0; a < 3; a++)
        if (!(hi[a] > lo[a]) || !isfinite(lo[a]) || !isfinite(hi[a]) || dims[a] < 2)
            return SDC_ERR_INVALID;
    for (int a = 0; a < 3; a++) {
        g->origin[a] = lo[a];
        g->spacing[a] = (hi[a] - lo[a]) / (double)(dims[a] - 1);
    }
    g->has_geometry = 1;
    return SDC_OK;
}
