/* The helpers shared by the grid readers and writers (grid/grid_io.h): dimension and value
 * checks, the writers' front ends, the float32 little-endian writer. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"
#include "core/diag.h"
#include "grid/grid_io.h"

sdc_status sdc__grid_check_dims(const size_t dims[3], size_t *nodes, const char *what,
                                sdc_diag *diag)
{
    static const char axis[3] = { 'x', 'y', 'z' };
    for (int a = 0; a < 3; a++)
        if (dims[a] < 2)
            return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, -1,
                             "%s grid has %zu node%s along %c; a grid needs at least 2 per axis",
                             what, dims[a], dims[a] == 1 ? "" : "s", axis[a]);
    size_t n;
    if (!sdc__mul_ok(dims[0], dims[1], &n) || !sdc__mul_ok(n, dims[2], &n))
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1,
                         "%s grid of %zu x %zu x %zu nodes overflows the node count", what,
                         dims[0], dims[1], dims[2]);
    if (n > SDC_GRID_MAX_NODES)
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1,
                         "%s grid of %zu x %zu x %zu nodes has more than the limit of %zu nodes",
                         what, dims[0], dims[1], dims[2], (size_t)SDC_GRID_MAX_NODES);
    *nodes = n;
    return SDC_OK;
}

sdc_status sdc__grid_check_writable(const sdc_grid *g, size_t *bad)
{
    *bad = (size_t)-1;
    if (!g || !g->values || g->nx < 2 || g->ny < 2 || g->nz < 2) return SDC_ERR_INVALID;
    size_t n;
    if (!sdc__mul_ok(g->nx, g->ny, &n) || !sdc__mul_ok(n, g->nz, &n) || n > SDC_GRID_MAX_NODES)
        return SDC_ERR_INVALID;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(g->values[i])) {
            *bad = i;
            return SDC_ERR_NUMERIC;
        }
    return SDC_OK;
}

sdc_status sdc__grid_write_fail(const sdc_grid *g, sdc_status st, size_t bad, const char *path,
                                sdc_diag *diag)
{
    if (st == SDC_ERR_NUMERIC && bad != (size_t)-1) {
        size_t i, j, k;
        sdc__grid_node(g->ny, g->nz, bad, &i, &j, &k);
        return sdc__fail(diag, st, 0, -1,
                         "cannot write '%s': non-finite value at node (%zu,%zu,%zu)", path, i, j,
                         k);
    }
    return sdc__fail(diag, st, 0, -1, "cannot write '%s': %s", path,
                     st == SDC_ERR_INVALID ? "not a valid grid (needs values and >= 2 nodes per "
                                             "axis)"
                                           : sdc_status_str(st));
}

sdc_status sdc__grid_write_f32le(const sdc_grid *g, sdc_sink *sink)
{
    enum { CHUNK = 2048 };
    unsigned char buf[CHUNK * 4];
    size_t n = g->nx * g->ny * g->nz;
    for (size_t base = 0; base < n; base += CHUNK) {
        size_t m = n - base < CHUNK ? n - base : CHUNK;
        for (size_t t = 0; t < m; t++) {
            uint32_t u;
            memcpy(&u, &g->values[base + t], sizeof u);
            unsigned char *q = buf + 4 * t;
            q[0] = (unsigned char)(u & 0xff);
            q[1] = (unsigned char)(u >> 8 & 0xff);
            q[2] = (unsigned char)(u >> 16 & 0xff);
            q[3] = (unsigned char)(u >> 24 & 0xff);
        }
        sdc_status st = sink->write(sink->ctx, buf, 4 * m);
        if (st) return st;
    }
    return SDC_OK;
}

sdc_status sdc__grid_write_begin(const sdc_grid *g, const sdc_sink *sink)
{
    size_t bad;
    sdc_status st = sdc__grid_check_writable(g, &bad);
    if (st) return st;
    if (!sink || !sink->write) return SDC_ERR_INVALID;
    return SDC_OK;
}

typedef struct grid_emit {
    const sdc_grid *g;
    sdc_status (*write_sink)(const sdc_grid *g, sdc_sink *sink);
} grid_emit;

static sdc_status grid_emit_sink(sdc_sink *sink, const void *ctx)
{
    const grid_emit *e = ctx;
    return e->write_sink(e->g, sink);
}

sdc_status sdc__grid_write_path(const sdc_grid *g, const char *path,
                                sdc_status (*write_sink)(const sdc_grid *g, sdc_sink *sink),
                                sdc_diag *diag)
{
    grid_emit e = { g, write_sink };
    sdc_status st = sdc_write_atomic(path, grid_emit_sink, &e, diag);
    if (st == SDC_ERR_INVALID || st == SDC_ERR_NUMERIC) {
        size_t bad;
        sdc_status c = sdc__grid_check_writable(g, &bad);
        if (c) return sdc__grid_write_fail(g, c, bad, path ? path : "(null)", diag);
    }
    return st;
}

sdc_status sdc__grid_read_begin(sdc_grid *g, const void *data, size_t size, sdc_diag *diag)
{
    if (!g) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid given");
    memset(g, 0, sizeof *g);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no input given");
    return SDC_OK;
}
