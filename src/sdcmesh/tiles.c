/* The network's inference over tiles of cells (sdc_sdc_options.tile), so that a large grid is
 * meshed with the activations of one tile at a time rather than of every active cell at once.
 *
 * A site's outputs depend only on the grid values in its receptive field (the sparse plan
 * dilates its levels without bound, so every neighbour a site reads exists in the level below
 * whatever cells the plan was built for), so running the plan of each tile's cells gives each
 * cell the bits of the whole-grid plan. The price is the tiles' overlap: each tile's lower
 * levels reach K cells past its faces (K = the network's 3^3 layers), recomputed by the
 * neighbouring tile.
 *
 * Legend: d the dual connectivity (cells sorted i slowest), T the tile edge in cells, tile
 * (a, b, c) the cells with i / T = a, j / T = b, k / T = c; tiles are visited in (a, b, c)
 * order and a tile's cells keep d's order, which is the order of its plan's output rows. */
#include <stdlib.h>
#include <string.h>
#include "core/diag.h"
#include "sdcmesh/sdcmesh_internal.h"

/* One tile: the plan over its ncells cells (rows of `cells`, sorted), the forward pass into
 * out [ncells][3]. ws grows to the largest tile. */
static sdc_status tile_forward(const sdc_nn_model *m, const sdc_grid *in, const uint32_t *cells,
                               size_t ncells, float scale, int threads, sdc_nn_ws *ws,
                               float *out)
{
    int K = sdc_nn_config_conv3_count(&m->cfg);
    sdc_nn_plan plan;
    memset(&plan, 0, sizeof plan);
    sdc_status st = sdc_nn_plan_build(&plan, K, in->nx, in->ny, in->nz, cells, ncells, 0,
                                      threads);
    if (st) return st;
    /* Output row s must be cell s: both are the tile's sorted, distinct cells. */
    if (plan.n[K] != ncells) st = SDC_ERR_INVALID;
    for (size_t i = 0; !st && i < 3 * ncells; i++)
        if ((uint32_t)plan.coords[K][i] != cells[i]) st = SDC_ERR_INVALID;
    if (!st) st = sdc_nn_ws_reserve(ws, m, &plan);
    if (!st) st = sdc_nn_forward(m, &plan, ws, in, scale, out, threads);
    sdc_nn_plan_free(&plan);
    return st;
}

sdc_status sdc__sdc_forward_tiled(const sdc_nn_model *m, const sdc_grid *in, const sdc_dual *d,
                                  float scale, size_t tile, int threads, float *offsets)
{
    if (!m || !in || !d || !offsets || (d->ncells && !d->cells)) return SDC_ERR_INVALID;
    if (m->cfg.channels[m->cfg.nlayers] != 3) return SDC_ERR_INVALID;
    size_t n = d->ncells;
    if (n == 0) return SDC_OK;
    if (tile == 0) tile = SDC_SDC_TILE;
    size_t T[3] = { (in->nx - 2) / tile + 1, (in->ny - 2) / tile + 1, (in->nz - 2) / tile + 1 };
    size_t ntiles = T[0] * T[1] * T[2];
    sdc_nn_ws ws;
    memset(&ws, 0, sizeof ws);
    if (ntiles == 1) {
        sdc_status st = tile_forward(m, in, d->cells, n, scale, threads, &ws, offsets);
        sdc_nn_ws_free(&ws);
        return st;
    }
    /* Counting sort of the cells by tile; within a tile they keep d's (sorted) order. */
    size_t *first = calloc(ntiles + 1, sizeof *first);
    uint32_t *order = malloc(n * sizeof *order);
    uint32_t *tid = malloc(n * sizeof *tid);
    uint32_t *cells = NULL;
    float *out = NULL;
    sdc_status st = SDC_ERR_NOMEM;
    if (!first || !order || !tid || ntiles > UINT32_MAX) goto done;
    for (size_t c = 0; c < n; c++) {
        const uint32_t *p = d->cells + 3 * c;
        tid[c] = (uint32_t)(((p[0] / tile) * T[1] + p[1] / tile) * T[2] + p[2] / tile);
        first[tid[c] + 1]++;
    }
    size_t most = 0;
    for (size_t t = 0; t < ntiles; t++) {
        if (first[t + 1] > most) most = first[t + 1];
        first[t + 1] += first[t];
    }
    {
        size_t *fill = malloc(ntiles * sizeof *fill);
        if (!fill) goto done;
        memcpy(fill, first, ntiles * sizeof *fill);
        for (size_t c = 0; c < n; c++) order[fill[tid[c]]++] = (uint32_t)c;
        free(fill);
    }
    free(tid);
    tid = NULL;
    cells = malloc(most * 3 * sizeof *cells);
    out = malloc(most * 3 * sizeof *out);
    if (!cells || !out) goto done;
    st = SDC_OK;
    for (size_t t = 0; !st && t < ntiles; t++) {
        size_t cnt = first[t + 1] - first[t];
        if (cnt == 0) continue;
        const uint32_t *ord = order + first[t];
        for (size_t s = 0; s < cnt; s++) memcpy(cells + 3 * s, d->cells + 3 * (size_t)ord[s],
                                                3 * sizeof *cells);
        st = tile_forward(m, in, cells, cnt, scale, threads, &ws, out);
        for (size_t s = 0; !st && s < cnt; s++)
            memcpy(offsets + 3 * (size_t)ord[s], out + 3 * s, 3 * sizeof *out);
    }
done:
    sdc_nn_ws_free(&ws);
    free(first);
    free(order);
    free(tid);
    free(cells);
    free(out);
    return st;
}
