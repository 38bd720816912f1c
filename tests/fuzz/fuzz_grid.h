/* What the grid harnesses do with a grid a reader returned: the checks every reader promises
 * (dims >= 2, finite values and geometry), the statistics `sdc info` prints, the orientation
 * check, and a .npy round trip to memory that must give back the same values. */
#ifndef SDC_FUZZ_GRID_H
#define SDC_FUZZ_GRID_H

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"

static void fuzz_use_grid(const sdc_grid *g)
{
    if (g->nx < 2 || g->ny < 2 || g->nz < 2 || !g->values) abort();
    size_t n = g->nx * g->ny * g->nz;
    for (size_t t = 0; t < n; t++)
        if (!isfinite(g->values[t])) abort();
    if (sdc_grid_check_geometry(g, NULL) != SDC_OK) abort();
    sdc_grid_summary s;
    if (sdc_grid_stats(g, 0.0, &s) != SDC_OK || s.nodes != n || s.nonfinite) abort();
    sdc_grid_orient o;
    (void)sdc_grid_orientation(g, 0.0, &o);
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    if (sdc_grid_write_npy_sink(g, &sink) == SDC_OK) {
        sdc_grid back = { 0 };
        if (sdc_grid_read_npy_mem(&back, mb.data, mb.size, NULL) != SDC_OK) abort();
        if (back.nx != g->nx || back.ny != g->ny || back.nz != g->nz ||
            memcmp(back.values, g->values, n * sizeof *g->values) != 0)
            abort();
        sdc_grid_free(&back);
    }
    sdc_membuf_free(&mb);
}

#endif
