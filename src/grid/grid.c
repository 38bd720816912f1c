/* sdc_grid lifetime and geometry. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"
#include "core/diag.h"
#include "grid/grid_io.h"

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
    if (g->mapping) sdc__grid_unmap(g->mapping, g->mapping_bytes);
    else free(g->values);
    memset(g, 0, sizeof *g);
}

sdc_status sdc_grid_check_geometry(const sdc_grid *g, sdc_diag *diag)
{
    static const char axis[3] = { 'x', 'y', 'z' };
    if (!g) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid given");
    size_t dims[3] = { g->nx, g->ny, g->nz };
    for (int a = 0; a < 3; a++) {
        double o = g->origin[a], h = g->spacing[a];
        if (dims[a] < 2)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "the grid has %zu node%s along %c; it needs at least 2", dims[a],
                             dims[a] == 1 ? "" : "s", axis[a]);
        if (!isfinite(o))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "origin %c = %g is not finite",
                             axis[a], o);
        if (!(h > 0.0) || !isfinite(h))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "spacing along %c = %g must be positive and finite", axis[a], h);
        /* Below FLT_MIN a spacing is not even a normal float32, and 1 / spacing (the meshers'
         * world -> cell-unit factor) heads for the double range's end. */
        if (h < FLT_MIN)
            return sdc__fail(diag, SDC_ERR_RANGE, 0, -1,
                             "spacing along %c = %g is below the smallest normal float32 (%.9g)",
                             axis[a], h, (double)FLT_MIN);
        /* The nodes span [o, last] (h > 0); every vertex of a mesh lies within a cell. */
        double last = o + h * (double)(dims[a] - 1);
        if (!(fabs(o) <= FLT_MAX && fabs(last) <= FLT_MAX))
            return sdc__fail(diag, SDC_ERR_RANGE, 0, -1,
                             "nodes along %c span [%g, %g], beyond the float32 range "
                             "(|x| <= %.9g) of mesh coordinates", axis[a], o, last,
                             (double)FLT_MAX);
    }
    return SDC_OK;
}

sdc_status sdc_grid_check_bounds(const sdc_grid *g, const double lo[3], const double hi[3],
                                 sdc_diag *diag)
{
    static const char axis[3] = { 'x', 'y', 'z' };
    if (!g || !lo || !hi) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid or bounds given");
    sdc_grid probe = *g; /* geometry only: values are neither read nor owned */
    size_t dims[3] = { g->nx, g->ny, g->nz };
    for (int a = 0; a < 3; a++) {
        if (!isfinite(lo[a]) || !isfinite(hi[a]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "bounds along %c (%g, %g) are not finite", axis[a], lo[a], hi[a]);
        if (!(hi[a] > lo[a]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "bounds along %c: max %g must exceed min %g", axis[a], hi[a], lo[a]);
        if (dims[a] < 2) break; /* sdc_grid_check_geometry says so */
        probe.origin[a] = lo[a];
        probe.spacing[a] = (hi[a] - lo[a]) / (double)(dims[a] - 1);
    }
    return sdc_grid_check_geometry(&probe, diag);
}

sdc_status sdc_grid_set_bounds(sdc_grid *g, const double lo[3], const double hi[3])
{
    sdc_status st = sdc_grid_check_bounds(g, lo, hi, NULL);
    if (st) return st;
    size_t dims[3] = { g->nx, g->ny, g->nz };
    for (int a = 0; a < 3; a++) {
        g->origin[a] = lo[a];
        g->spacing[a] = (hi[a] - lo[a]) / (double)(dims[a] - 1);
    }
    g->has_geometry = 1;
    return SDC_OK;
}
