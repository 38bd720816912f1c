/* The neural dual meshers SDC and NDC (sdc/sdcmesh.h): dual connectivity from the signs, the
 * sparse CNN at the active cells, vertex = cell + offset.
 *
 * Legend: d the dual connectivity (ncells active cells, sorted i slowest), K the number of 3^3
 * layers, offsets/verts [ncells][3] with row c = cell c of d (the plan's output cells are the
 * same sorted set, checked after the plan is built). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdcmesh.h"
#include "core/diag.h"
#include "sdcmesh/sdcmesh_internal.h"

size_t sdc_sdc_offsets_to_cell(const sdc_dual *d, const float *offsets, sdc_nn_head head,
                               int clip, float *verts)
{
    size_t clipped = 0;
    double lo = 0.0, hi = 1.0;
    if (head != SDC_NN_HEAD_LINEAR) lo = SDC_SDC_OFFSET_EPS, hi = 1.0 - SDC_SDC_OFFSET_EPS;
    for (size_t c = 0; c < d->ncells; c++) {
        int cl = 0;
        for (int a = 0; a < 3; a++) {
            double o = (double)offsets[3 * c + a];
            if (clip && (o < lo || o > hi)) {
                o = o < lo ? lo : hi;
                cl = 1;
            }
            verts[3 * c + a] = (float)((double)d->cells[3 * c + a] + o);
        }
        clipped += (size_t)cl;
    }
    return clipped;
}

void sdc_sdc_cell_to_world(const sdc_grid *g, const sdc_dual *d, const float *cell, int strict,
                           float *world)
{
    for (size_t c = 0; c < d->ncells; c++) {
        for (int a = 0; a < 3; a++) {
            double v = (double)cell[3 * c + a], o = g->origin[a], h = g->spacing[a];
            float x = (float)(o + h * v);
            double i = (double)d->cells[3 * c + a];
            double lo = o + h * i, hi = o + h * (i + 1.0);
            /* A few ulps at most; the cap only matters for cells narrower than a float step,
             * where no float lies strictly inside. */
            if (strict) {
                for (int s = 0; s < 16 && (double)x <= lo; s++) x = nextafterf(x, INFINITY);
                for (int s = 0; s < 16 && (double)x >= hi; s++) x = nextafterf(x, -INFINITY);
            } else if (v >= i && v <= i + 1.0) {
                for (int s = 0; s < 16 && (double)x < lo; s++) x = nextafterf(x, INFINITY);
                for (int s = 0; s < 16 && (double)x > hi; s++) x = nextafterf(x, -INFINITY);
            }
            world[3 * c + a] = x;
        }
    }
}

void sdc_sdc_frame_free(sdc_sdc_frame *f)
{
    if (!f) return;
    sdc_dual_free(&f->dual);
    sdc_nn_plan_free(&f->plan);
    free(f->offsets);
    free(f->verts);
    free(f->grad);
    free(f->base);
    memset(f, 0, sizeof *f);
}

static sdc_status check_model(const sdc_nn_model *m)
{
    if (!m || !m->params) return SDC_ERR_INVALID;
    if (sdc_nn_config_check(&m->cfg)) return SDC_ERR_INVALID;
    if (m->cfg.channels[m->cfg.nlayers] != 3) return SDC_ERR_INVALID;
    return SDC_OK;
}

/* The frame without its plan: scale, connectivity and the per-cell arrays (inference builds
 * its plans tile by tile). */
static sdc_status frame_alloc(sdc_sdc_frame *f, const sdc_nn_model *model, const sdc_grid *input,
                              int threads)
{
    memset(f, 0, sizeof *f);
    sdc_status st = check_model(model);
    if (st) return st;
    if (!input || !input->values) return SDC_ERR_INVALID;
    if (input->nx > SDC_NN_MAX_EXTENT || input->ny > SDC_NN_MAX_EXTENT ||
        input->nz > SDC_NN_MAX_EXTENT)
        return SDC_ERR_RANGE;
    f->scale = sdc_nn_grid_scale(input);
    if (!isfinite(f->scale) || !(f->scale > 0.0f)) return SDC_ERR_INVALID;
    st = sdc_dual_build(input, 0.0f, threads, &f->dual);
    if (st) return st;
    size_t n = f->dual.ncells;
    f->offsets = malloc((n ? n : 1) * 3 * sizeof(float));
    f->verts = malloc((n ? n : 1) * 3 * sizeof(float));
    f->grad = calloc((n ? n : 1) * 3, sizeof(float));
    if (model->cfg.head == SDC_NN_HEAD_RESIDUAL) {
        f->base = malloc((n ? n : 1) * 3 * sizeof(float));
        if (f->base && n) st = sdc_sdc_base_offsets(input, &f->dual, threads, f->base);
        if (st) goto fail;
    }
    if (!f->offsets || !f->verts || !f->grad ||
        (model->cfg.head == SDC_NN_HEAD_RESIDUAL && !f->base)) {
        st = SDC_ERR_NOMEM;
        goto fail;
    }
    return SDC_OK;
fail:
    sdc_sdc_frame_free(f);
    return st;
}

sdc_status sdc_sdc_frame_build(sdc_sdc_frame *f, const sdc_nn_model *model,
                               const sdc_grid *input, int for_training, int threads)
{
    if (!f) return SDC_ERR_INVALID;
    sdc_status st = frame_alloc(f, model, input, threads);
    if (st) return st;
    size_t n = f->dual.ncells;
    int K = sdc_nn_config_conv3_count(&model->cfg);
    st = sdc_nn_plan_build(&f->plan, K, input->nx, input->ny, input->nz, f->dual.cells, n,
                           for_training, threads);
    if (st) goto fail;
    /* Output row c must be cell c: both are the sorted, distinct active cells. */
    if (f->plan.n[K] != n) {
        st = SDC_ERR_INVALID;
        goto fail;
    }
    for (size_t i = 0; i < 3 * n; i++)
        if ((uint32_t)f->plan.coords[K][i] != f->dual.cells[i]) {
            st = SDC_ERR_INVALID;
            goto fail;
        }
    return SDC_OK;
fail:
    sdc_sdc_frame_free(f);
    return st;
}

/* After the network: non-finite outputs refused, the residual head's base added, and the
 * vertices in cell units. */
static sdc_status frame_finish(sdc_sdc_frame *f, const sdc_nn_model *model)
{
    size_t n = f->dual.ncells;
    for (size_t i = 0; i < 3 * n; i++)
        if (!isfinite(f->offsets[i])) return SDC_ERR_NUMERIC;
    if (model->cfg.head == SDC_NN_HEAD_RESIDUAL) {
        if (!f->base) return SDC_ERR_INVALID;
        sdc_sdc_residual_forward(f->base, f->offsets, model->cfg.head_scale, n, f->offsets);
    }
    sdc_sdc_offsets_to_cell(&f->dual, f->offsets, model->cfg.head, 0, f->verts);
    return SDC_OK;
}

sdc_status sdc_sdc_frame_forward(sdc_sdc_frame *f, const sdc_nn_model *model, sdc_nn_ws *ws,
                                 const sdc_grid *input, int threads)
{
    if (!f || !ws || !input) return SDC_ERR_INVALID;
    sdc_status st = check_model(model);
    if (st) return st;
    size_t n = f->dual.ncells;
    if (n == 0) return SDC_OK;
    if (!f->offsets || !f->verts) return SDC_ERR_INVALID;
    st = sdc_nn_forward(model, &f->plan, ws, input, f->scale, f->offsets, threads);
    if (st) return st;
    return frame_finish(f, model);
}

/* The smooth-region gate with its noise fade (sdc_sdc_options.gate_noise_lo/hi): the blend
 * with its weights moved toward the network by the fade t of the grid's noise estimate; t = 1
 * leaves the network's offsets untouched. */
static sdc_status gate_faded(const sdc_grid *g, const sdc_dual *d, const sdc_sdc_options *o,
                             int nt, float *offsets, size_t *gated, sdc_sdc_stats *stats)
{
    double t = 0.0;
    if (o->gate_noise_hi > 0.0) {
        if (!isfinite(o->gate_noise_lo) || !isfinite(o->gate_noise_hi) ||
            o->gate_noise_lo < 0.0 || !(o->gate_noise_hi > o->gate_noise_lo))
            return SDC_ERR_INVALID;
        sdc_grid_noise ne;
        sdc_status st = sdc_grid_noise_estimate(g, 0.0, nt, &ne);
        if (st) return st;
        t = sdc_sdc_gate_weight(ne.sigma, o->gate_noise_lo, o->gate_noise_hi);
        if (stats) stats->noise = ne.sigma, stats->gate_fade = t;
    }
    if (t >= 1.0) return SDC_OK;
    return sdc__sdc_gate_blend(g, d, o->gate_lo, o->gate_hi, o->gate_defect_lo,
                               o->gate_defect_hi, t, nt, offsets, gated);
}

void sdc_sdc_options_default(sdc_sdc_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->threads = 1;
    o->gate_lo = SDC_SDC_GATE_LO;
    o->gate_hi = SDC_SDC_GATE_HI;
    o->gate_defect_lo = SDC_SDC_GATE_DEFECT_LO;
    o->gate_defect_hi = SDC_SDC_GATE_DEFECT_HI;
    o->gate_noise_lo = SDC_SDC_GATE_NOISE_LO;
    o->gate_noise_hi = SDC_SDC_GATE_NOISE_HI;
}

/* Manifold connectivity for the network's vertices (sdc/sdcmesh.h, docs/manifold.md): the
 * sole patch of a cell takes the cell's vertex (world coordinates, cell_world); a patch of a cell
 * with several takes its loop's clamped QEF point (measured closer to the surface than the
 * network's offset moved by the patch's mass point, or the mass point itself); face vertices
 * are the segment midpoints. in: the grid at level 0 (f's). */
static sdc_status manifold_mesh(const sdc_grid *g, const sdc_grid *in, const sdc_sdc_frame *f,
                                const float *cell_world, int strict, int threads, sdc_mesh *out,
                                sdc_dual_manifold_stats *mstats)
{
    sdc_dual_manifold m;
    sdc_status st = sdc_dual_manifold_build(in, 0.0f, threads, &m);
    if (st) return st;
    size_t nv = sdc_dual_manifold_nverts(&m), n = m.dual.ncells;
    float *verts = malloc((nv ? nv : 1) * 3 * sizeof(float));
    float *pm = NULL;
    uint32_t *sub_cell = NULL;
    uint16_t *sub_edges = NULL;
    if (!verts) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    if (n != f->dual.ncells) {
        st = SDC_ERR_INVALID; /* the same signs give the same cells: not reached */
        goto done;
    }
    size_t k = 0; /* row of the next multi-patch patch in pm */
    if (m.multi_cells) {
        /* QEF points of the patches of multi-patch cells only: a view of m holding just them
         * (cell_first still says how many patches each cell has, so they are clamped). */
        size_t nm = 0;
        for (size_t p = 0; p < m.npatches; p++)
            nm += m.cell_first[m.patch_cell[p] + 1] - m.cell_first[m.patch_cell[p]] > 1;
        pm = malloc(nm * 3 * sizeof(float));
        sub_cell = malloc(nm * sizeof *sub_cell);
        sub_edges = malloc(nm * sizeof *sub_edges);
        if (!pm || !sub_cell || !sub_edges) {
            st = SDC_ERR_NOMEM;
            goto done;
        }
        for (size_t p = 0; p < m.npatches; p++)
            if (m.cell_first[m.patch_cell[p] + 1] - m.cell_first[m.patch_cell[p]] > 1) {
                sub_cell[k] = m.patch_cell[p];
                sub_edges[k++] = m.patch_edges[p];
            }
        sdc_dual_manifold view = m;
        view.npatches = nm;
        view.patch_cell = sub_cell;
        view.patch_edges = sub_edges;
        view.nface = 0;
        view.face = NULL;
        sdc_dc_options o = { 0.0f, 1, 0.0, threads };
        st = sdc_dc_solve_manifold(in, &view, &o, pm, NULL);
        if (st) goto done;
        k = 0;
    }
    for (size_t p = 0; p < m.npatches; p++) {
        uint32_t c = m.patch_cell[p];
        if (m.cell_first[c + 1] - m.cell_first[c] == 1) {
            memcpy(verts + 3 * p, cell_world + 3 * (size_t)c, 3 * sizeof(float));
            continue;
        }
        /* In cell units, kept inside the cell (strictly for the sigmoid heads, by
         * SDC_SDC_OFFSET_EPS). */
        double lo = strict ? SDC_SDC_OFFSET_EPS : 0.0, hi = 1.0 - lo;
        for (int a = 0; a < 3; a++) {
            double h = g->spacing[a], o0 = g->origin[a], i = (double)m.dual.cells[3 * c + a];
            double off = ((double)pm[3 * k + a] - o0) / h - i;
            off = off < lo ? lo : off > hi ? hi : off;
            verts[3 * p + a] = (float)(i + off);
        }
        /* cell units -> world, with the strict-inside rule of the head */
        sdc_dual view = { { 0, 0, 0 }, 0.0f, 1, m.dual.cells + 3 * (size_t)c, 0, NULL };
        sdc_sdc_cell_to_world(g, &view, verts + 3 * p, strict, verts + 3 * p);
        k++;
    }
    st = sdc_dual_manifold_face_points(in, &m, verts);
    if (!st) {
        /* the face points of `in` are in g's world frame already (same geometry) */
        st = sdc_dual_manifold_to_mesh(&m, verts, out);
    }
    if (!st && mstats) {
        mstats->cells = n;
        mstats->patches = m.npatches;
        mstats->multi_cells = m.multi_cells;
        mstats->face_vertices = m.nface;
    }
done:
    free(verts);
    free(pm);
    free(sub_cell);
    free(sub_edges);
    sdc_dual_manifold_free(&m);
    return st;
}

static sdc_status extract(const sdc_grid *g, const sdc_nn_model *model, const sdc_sdc_options *opt,
                          int manifold, sdc_mesh *out, sdc_sdc_stats *stats,
                          sdc_dual_manifold_stats *mstats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (mstats) memset(mstats, 0, sizeof *mstats);
    if (!out) return SDC_ERR_INVALID;
    sdc_mesh_free(out);
    if (!g || !g->values) return SDC_ERR_INVALID;
    sdc_status st = check_model(model);
    if (st) return st;
    sdc_sdc_options o;
    sdc_sdc_options_default(&o);
    if (opt) o = *opt;
    if (!isfinite(o.level)) return SDC_ERR_INVALID;
    int nt = o.threads > 0 ? o.threads : 1;
    for (int a = 0; a < 3; a++)
        if (!(g->spacing[a] > 0.0) || !isfinite(g->spacing[a]) || !isfinite(g->origin[a]))
            return SDC_ERR_INVALID;
    size_t nnodes = g->nx * g->ny * g->nz;
    for (size_t i = 0; i < nnodes; i++)
        if (!isfinite(g->values[i])) return SDC_ERR_NUMERIC;

    sdc_grid shifted = { 0 };
    const sdc_grid *in = g;
    sdc_sdc_frame f;
    memset(&f, 0, sizeof f);
    if (o.level != 0.0f) {
        /* The network sees value - level; float subtraction keeps every sign (it is 0 only
         * for value == level), so the connectivity is exactly that of g at the level. */
        shifted = *g;
        shifted.values = malloc(nnodes * sizeof(float));
        if (!shifted.values) return SDC_ERR_NOMEM;
        for (size_t i = 0; i < nnodes; i++) shifted.values[i] = g->values[i] - o.level;
        in = &shifted;
    }
    st = frame_alloc(&f, model, in, nt);
    if (st) goto done;
    size_t n = f.dual.ncells;
    size_t clipped = 0;
    if (n) {
        st = sdc__sdc_forward_tiled(model, in, &f.dual, f.scale,
                                    o.tile > 0 ? (size_t)o.tile : 0, nt, f.offsets);
        if (!st) st = frame_finish(&f, model);
        if (st) goto done;
        size_t gated = 0;
        if (o.gate_hi > 0.0 && model->cfg.head != SDC_NN_HEAD_LINEAR) {
            st = gate_faded(in, &f.dual, &o, nt, f.offsets, &gated, stats);
            if (st) goto done;
        }
        if (stats) stats->gated = gated;
        if (o.refine > 0) {
            /* the network's offsets, inside their cells, as the start of the refinement */
            sdc_refine_options ro;
            sdc_refine_options_default(&ro);
            ro.iters = o.refine;
            if (o.refine_lr > 0.0) ro.lr = o.refine_lr;
            ro.threads = nt;
            sdc_refine_stats rs;
            st = sdc_refine_offsets(in, &f.dual, &ro, f.offsets, &rs);
            if (st) goto done;
            if (stats) stats->loss_start = rs.loss_start, stats->loss_end = rs.loss_end;
        }
        /* Test-time rule of the head, then world coordinates (strictly inside for SDC). */
        clipped = sdc_sdc_offsets_to_cell(&f.dual, f.offsets, model->cfg.head, 1, f.verts);
        sdc_sdc_cell_to_world(g, &f.dual, f.verts, model->cfg.head != SDC_NN_HEAD_LINEAR,
                              f.verts);
    }
    if (manifold)
        st = manifold_mesh(g, in, &f, f.verts, model->cfg.head != SDC_NN_HEAD_LINEAR, nt, out,
                           mstats);
    else
        st = sdc_dual_to_mesh(&f.dual, f.verts, out);
    if (st) goto done;
    if (stats) {
        stats->cells = n;
        stats->quads = f.dual.nquads;
        stats->clipped = clipped;
    }
done:
    if (st) sdc_mesh_free(out);
    sdc_sdc_frame_free(&f);
    free(shifted.values);
    return st;
}

sdc_status sdc_sdc_extract(const sdc_grid *g, const sdc_nn_model *model,
                           const sdc_sdc_options *opt, sdc_mesh *out, sdc_sdc_stats *stats)
{
    return extract(g, model, opt, 0, out, stats, NULL);
}

sdc_status sdc_sdc_extract_manifold(const sdc_grid *g, const sdc_nn_model *model,
                                    const sdc_sdc_options *opt, sdc_mesh *out,
                                    sdc_sdc_stats *stats, sdc_dual_manifold_stats *mstats)
{
    return extract(g, model, opt, 1, out, stats, mstats);
}
