/* A distance estimate from a field that is not a distance (sdc/grid.h,
 * sdc_grid_distance_estimate): d = (v - level) / |grad v|, the first-order distance to the level
 * set, which turns a density or any smooth monotone function of the distance into an SDF near
 * the surface, where the meshers read it.
 *
 * Legend: v the input value at a node, g = grad v by central differences (one-sided at the
 * grid's faces, as DC's normals), cap = SDC_GRID_DISTANCE_CAP cells. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"

/* d/dx_a of v at node (i,j,k) along axis a (stride s, index i of n nodes, spacing h). */
static double diff(const float *p, size_t s, size_t i, size_t n, double h)
{
    if (n < 2) return 0.0;
    if (i == 0) return ((double)p[s] - (double)p[0]) / h;
    if (i + 1 == n) return ((double)p[0] - (double)p[-(ptrdiff_t)s]) / h;
    return ((double)p[s] - (double)p[-(ptrdiff_t)s]) / (2.0 * h);
}

sdc_status sdc_grid_distance_estimate(const sdc_grid *g, double level, int threads,
                                      sdc_grid *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!g || !g->values || !isfinite(level)) return SDC_ERR_INVALID;
    sdc_status st = sdc_grid_check_geometry(g, NULL);
    if (st) return st;
    size_t nx = g->nx, ny = g->ny, nz = g->nz, n = nx * ny * nz;
    for (size_t t = 0; t < n; t++)
        if (!isfinite(g->values[t])) return SDC_ERR_NUMERIC;
    st = sdc_grid_init(out, nx, ny, nz);
    if (st) return st;
    for (int a = 0; a < 3; a++) out->origin[a] = g->origin[a], out->spacing[a] = g->spacing[a];
    out->has_geometry = g->has_geometry;
    double hmin = fmin(g->spacing[0], fmin(g->spacing[1], g->spacing[2]));
    double cap = SDC_GRID_DISTANCE_CAP * hmin;
    int nt = threads > 0 ? threads : 1;
    const size_t sx = ny * nz, sy = nz;
    /* Each node is written by its owner from the input alone: any thread count, same bytes. */
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long i = 0; i < (long long)nx; i++)
        for (size_t j = 0; j < ny; j++)
            for (size_t k = 0; k < nz; k++) {
                size_t t = (size_t)i * sx + j * sy + k;
                const float *p = g->values + t;
                double gx = diff(p, sx, (size_t)i, nx, g->spacing[0]);
                double gy = diff(p, sy, j, ny, g->spacing[1]);
                double gz = diff(p, 1, k, nz, g->spacing[2]);
                double len = sqrt(gx * gx + gy * gy + gz * gz), v = (double)p[0] - level;
                double d = len > 0.0 ? v / len : (v > 0.0 ? cap : v < 0.0 ? -cap : 0.0);
                if (d > cap) d = cap;
                if (d < -cap) d = -cap;
                /* keep the sign exactly (the connectivity must not change): a value on the
                 * level stays 0, and a tiny nonzero one stays nonzero */
                float f = (float)d;
                if (v > 0.0 && !(f > 0.0f)) f = nextafterf(0.0f, 1.0f);
                if (v < 0.0 && !(f < 0.0f)) f = -nextafterf(0.0f, 1.0f);
                out->values[t] = f;
            }
    return SDC_OK;
}
