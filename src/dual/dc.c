/* Dual Contouring on SDF grids: Hermite data from the grid, one QEF per active cell
 * (sdc/dual.h, docs/dc.md).
 *
 * Legend: g the grid (nx,ny,nz nodes, spacing h), d its dual connectivity; a cell's corner c
 * (0..7) is at offset ((c>>2)&1, (c>>1)&1, c&1) from its lowest node. Positions inside the solve
 * are local world offsets from the cell's lowest node (x - origin - h*index), so the numbers
 * stay of the order of one cell and the QEF keeps its precision far from the origin. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/dual.h"
#include "core/qef.h"
#include "core/diag.h"

/* The 12 cell edges as (lower corner, axis); the upper corner is lower + e_axis, i.e. corner
 * index + (4, 2, 1)[axis]. */
static const unsigned char cell_edges[12][2] = {
    { 0, 0 }, { 1, 0 }, { 2, 0 }, { 3, 0 },
    { 0, 1 }, { 1, 1 }, { 4, 1 }, { 5, 1 },
    { 0, 2 }, { 2, 2 }, { 4, 2 }, { 6, 2 },
};

typedef struct dc_ctx {
    const sdc_grid *g;
    size_t dim[3], stride[3];
    size_t coff[8];     /* value offset of corner k from the cell's lowest node */
    double h[3], inv_h[3], inv_2h[3];
    double level, cutoff;
    int clamp, mass_only;
    int spread_only;    /* only the spread and defect: no QEF (sdc_dc_normal_spread) */
} dc_ctx;

/* n /= |n| given len2 = |n|^2; n = 0 where len2 is 0 (a vanishing gradient). */
static void normalise_or_zero(double n[3], double len2)
{
    if (len2 > 0.0) {
        double s = 1.0 / sqrt(len2);
        for (int a = 0; a < 3; a++) n[a] *= s;
    } else {
        n[0] = n[1] = n[2] = 0.0;
    }
}

/* Finite-difference gradient at node (i,j,k) (f its value pointer): central differences
 * (f+ - f-) / 2h inside, one-sided (f1 - f0) / h at the grid boundary. Returns |g|^2. */
static double node_gradient(const dc_ctx *c, const size_t idx[3], const float *f, double n[3])
{
    double len2 = 0.0;
    for (int a = 0; a < 3; a++) {
        size_t st = c->stride[a];
        if (idx[a] > 0 && idx[a] + 1 < c->dim[a]) {
            n[a] = ((double)f[st] - (double)f[-(ptrdiff_t)st]) * c->inv_2h[a];
        } else if (idx[a] == 0) {
            n[a] = ((double)f[st] - (double)f[0]) * c->inv_h[a];
        } else {
            n[a] = ((double)f[0] - (double)f[-(ptrdiff_t)st]) * c->inv_h[a];
        }
        len2 += n[a] * n[a];
    }
    return len2;
}

/* The spread where no plane can be trusted (pi). */
#define SPREAD_NONE 3.14159265358979323846f

typedef struct cell_result {
    int fallback, left;
} cell_result;

/* The vertex of the cell's crossings on the local edges in `mask` (0xfff: all; a manifold
 * patch: its loop's), clamped into the cell when `clamp`. */
/* The cell's vertex (out, unless c->spread_only) and, when sd is not NULL, its normal spread
 * sd[0] (the largest angle in radians between a crossing normal and their normalised mean; 0
 * where the crossings see one plane, SPREAD_NONE where a crossing normal or the mean vanishes)
 * and gradient defect sd[1] (the largest | |grad| - 1 | over the nodes used; 1 where a crossing
 * normal vanishes), from the same Hermite data. */
static cell_result solve_cell(const dc_ctx *c, const uint32_t cell[3], unsigned mask, int clamp,
                              float out[3], float sd[2])
{
    double dmax = 0.0, ne[12][3], mean[3] = { 0.0, 0.0, 0.0 };
    int ne_count = 0, vanished = 0;
    const sdc_grid *g = c->g;
    const double *h = c->h;
    const float *f0 = g->values + sdc_grid_index(g, cell[0], cell[1], cell[2]);
    const size_t *coff = c->coff;
    double f[8], nrm[8][3];
    int inside[8], have_n[8] = { 0 };
    for (int k = 0; k < 8; k++) {
        f[k] = (double)f0[coff[k]];
        inside[k] = f[k] < c->level;
    }
    sdc__qef q;
    memset(&q, 0, sizeof q);
    for (int e = 0; e < 12; e++) {
        int k0 = cell_edges[e][0], axis = cell_edges[e][1], k1 = k0 + (4 >> axis);
        if (inside[k0] == inside[k1] || !(mask >> e & 1)) continue;
        /* Linear zero crossing: f0 + t (f1 - f0) = level; f0 != f1 since exactly one side is
         * < level, and t = 1 exactly when f1 == level (a node on the level is outside). */
        double t = (c->level - f[k0]) / (f[k1] - f[k0]);
        double p[3] = { ((k0 >> 2) & 1) * h[0], ((k0 >> 1) & 1) * h[1], (k0 & 1) * h[2] };
        p[axis] = t * h[axis];
        if (c->mass_only) {
            for (int a = 0; a < 3; a++) q.psum[a] += p[a];
            q.count++;
            continue;
        }
        for (int s = 0; s < 2; s++) {
            int k = s ? k1 : k0;
            if (have_n[k]) continue;
            size_t idx[3] = { cell[0] + ((k >> 2) & 1), cell[1] + ((k >> 1) & 1),
                              cell[2] + (k & 1) };
            double len2k = node_gradient(c, idx, f0 + coff[k], nrm[k]);
            if (sd && !vanished) {
                double dk = fabs(sqrt(len2k) - 1.0);
                if (!(dk <= dmax)) dmax = dk; /* also a NaN, which finite values never give */
            }
            normalise_or_zero(nrm[k], len2k);
            have_n[k] = 1;
        }
        double n[3], len2 = 0.0;
        for (int a = 0; a < 3; a++) {
            n[a] = (1.0 - t) * nrm[k0][a] + t * nrm[k1][a];
            len2 += n[a] * n[a];
        }
        normalise_or_zero(n, len2);
        if (sd && !vanished) {
            if (!(len2 > 0.0)) {
                vanished = 1; /* a vanishing gradient: no plane to trust */
            } else {
                for (int a = 0; a < 3; a++) ne[ne_count][a] = n[a], mean[a] += n[a];
                ne_count++;
            }
        }
        if (!c->spread_only) sdc__qef_add(&q, p, n);
    }
    if (sd) {
        double mlen2 = mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2];
        sd[1] = vanished ? 1.0f : (float)dmax;
        if (vanished || ne_count == 0 || !(mlen2 > 1e-24)) {
            sd[0] = SPREAD_NONE;
        } else {
            normalise_or_zero(mean, mlen2);
            double cmin = 1.0;
            for (int e = 0; e < ne_count; e++) {
                double dd = ne[e][0] * mean[0] + ne[e][1] * mean[1] + ne[e][2] * mean[2];
                if (dd < cmin) cmin = dd;
            }
            sd[0] = (float)acos(cmin < -1.0 ? -1.0 : cmin);
        }
    }
    cell_result r = { 0, 0 };
    if (c->spread_only) return r;
    double x[3];
    if (q.count == 0) {
        /* Only when d does not match g's values (a contract violation): the cell centre. */
        for (int a = 0; a < 3; a++) x[a] = 0.5 * h[a];
        r.fallback = 1;
    } else if (c->mass_only) {
        for (int a = 0; a < 3; a++) x[a] = q.psum[a] / (double)q.count;
    } else {
        r.fallback = sdc__qef_solve(&q, c->cutoff, x);
    }
    for (int a = 0; a < 3; a++) {
        if (x[a] < 0.0 || x[a] > h[a]) {
            /* A mass point is a convex combination of points in the cell: outside only by
             * rounding, which is clamped silently. */
            r.left = !c->mass_only;
            if (clamp || c->mass_only) x[a] = x[a] < 0.0 ? 0.0 : h[a];
        }
    }
    for (int a = 0; a < 3; a++)
        out[a] = (float)(g->origin[a] + h[a] * (double)cell[a] + x[a]);
    return r;
}

/* The grid's part of the context: strides, corner offsets, spacings; the rest zeroed. */
static void ctx_fill(dc_ctx *c, const sdc_grid *g, double level)
{
    memset(c, 0, sizeof *c);
    c->g = g;
    c->dim[0] = g->nx, c->dim[1] = g->ny, c->dim[2] = g->nz;
    c->stride[0] = g->ny * g->nz, c->stride[1] = g->nz, c->stride[2] = 1;
    for (int k = 0; k < 8; k++)
        c->coff[k] = ((k >> 2) & 1) * c->stride[0] + ((k >> 1) & 1) * c->stride[1] + (k & 1);
    for (int a = 0; a < 3; a++) {
        c->h[a] = g->spacing[a];
        c->inv_h[a] = 1.0 / g->spacing[a];
        c->inv_2h[a] = 0.5 / g->spacing[a];
    }
    c->level = level;
}


sdc_status sdc_dc_normal_spread(const sdc_grid *g, const sdc_dual *d, float level, int threads,
                                float *spread, float *defect)
{
    if (!g || !g->values || !d || (d->ncells && (!spread || !d->cells))) return SDC_ERR_INVALID;
    if (d->dims[0] != g->nx || d->dims[1] != g->ny || d->dims[2] != g->nz ||
        !(d->level == level))
        return SDC_ERR_INVALID;
    sdc_status gs = sdc_grid_check_geometry(g, NULL);
    if (gs) return gs;
    dc_ctx c;
    ctx_fill(&c, g, (double)level);
    int nt = threads > 0 ? threads : 1;
    long long n = (long long)d->ncells;
    c.spread_only = 1;
#pragma omp parallel for num_threads(nt) schedule(static, 1024)
    for (long long i = 0; i < n; i++) {
        float sd[2];
        solve_cell(&c, d->cells + 3 * i, 0xfffu, 0, NULL, sd);
        spread[i] = sd[0];
        if (defect) defect[i] = sd[1];
    }
    return SDC_OK;
}

/* Checks g, d and opt and fills the solver's context. */
static sdc_status solve_setup(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                              int mass_only, dc_ctx *ctx)
{
    if (!g || !g->values || !d || !opt || (d->ncells && !d->cells)) return SDC_ERR_INVALID;
    if (d->dims[0] != g->nx || d->dims[1] != g->ny || d->dims[2] != g->nz ||
        !(d->level == opt->level))
        return SDC_ERR_INVALID;
    /* Finite origin, spacing >= FLT_MIN (so 1/h is finite), nodes within the float32 range. */
    sdc_status gs = sdc_grid_check_geometry(g, NULL);
    if (gs) return gs;
    dc_ctx c;
    ctx_fill(&c, g, (double)opt->level);
    c.cutoff = opt->cutoff > 0.0 ? opt->cutoff : SDC_DC_DEFAULT_CUTOFF;
    c.clamp = opt->clamp;
    c.mass_only = mass_only;
    *ctx = c;
    return SDC_OK;
}

static sdc_status solve_all(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                            int mass_only, float *cell_verts, float *spread, float *defect,
                            sdc_dc_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (d && d->ncells && !cell_verts) return SDC_ERR_INVALID;
    dc_ctx c;
    sdc_status st = solve_setup(g, d, opt, mass_only, &c);
    if (st) return st;
    int nt = opt->threads > 0 ? opt->threads : 1;
    long long n = (long long)d->ncells;
    size_t fallbacks = 0, clamped = 0;
    /* Each cell is independent and written by its owner; integer counts are exact in any
     * reduction order. */
#pragma omp parallel for num_threads(nt) schedule(static, 1024) \
    reduction(+ : fallbacks, clamped)
    for (long long i = 0; i < n; i++) {
        float sd[2];
        cell_result r = solve_cell(&c, d->cells + 3 * i, 0xfffu, c.clamp, cell_verts + 3 * i,
                                   spread ? sd : NULL);
        if (spread) spread[i] = sd[0], defect[i] = sd[1];
        fallbacks += (size_t)r.fallback;
        clamped += (size_t)r.left;
    }
    if (stats) {
        stats->cells = d->ncells;
        stats->quads = d->nquads;
        stats->fallbacks = fallbacks;
        stats->clamped = clamped;
    }
    return SDC_OK;
}

/* Patch vertices of a manifold connectivity: a sole patch as its cell (opt->clamp), the patches
 * of a cell with several always clamped; then the face vertices. */
static sdc_status solve_manifold(const sdc_grid *g, const sdc_dual_manifold *m,
                                 const sdc_dc_options *opt, int mass_only, float *verts,
                                 sdc_dc_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!m || (sdc_dual_manifold_nverts(m) && !verts) ||
        (m->npatches && (!m->patch_cell || !m->patch_edges || !m->cell_first)))
        return SDC_ERR_INVALID;
    const sdc_dual *d = &m->dual;
    dc_ctx c;
    sdc_status st = solve_setup(g, d, opt, mass_only, &c);
    if (st) return st;
    int nt = opt->threads > 0 ? opt->threads : 1;
    long long n = (long long)m->npatches;
    size_t fallbacks = 0, clamped = 0;
    int bad = 0;
#pragma omp parallel for num_threads(nt) schedule(static, 1024) \
    reduction(+ : fallbacks, clamped) reduction(| : bad)
    for (long long p = 0; p < n; p++) {
        uint32_t cell = m->patch_cell[p];
        if (cell >= d->ncells) {
            bad = 1;
            continue;
        }
        int sole = m->cell_first[cell + 1] - m->cell_first[cell] == 1;
        cell_result r = solve_cell(&c, d->cells + 3 * (size_t)cell, m->patch_edges[p],
                                   sole ? c.clamp : 1, verts + 3 * p, NULL);
        fallbacks += (size_t)r.fallback;
        clamped += (size_t)r.left;
    }
    if (bad) return SDC_ERR_INVALID;
    st = sdc_dual_manifold_face_points(g, m, verts);
    if (st) return st;
    if (stats) {
        stats->cells = m->npatches;
        stats->quads = d->nquads;
        stats->fallbacks = fallbacks;
        stats->clamped = clamped;
    }
    return SDC_OK;
}

sdc_status sdc_dc_solve_manifold(const sdc_grid *g, const sdc_dual_manifold *m,
                                 const sdc_dc_options *opt, float *verts, sdc_dc_stats *stats)
{
    return solve_manifold(g, m, opt, 0, verts, stats);
}

sdc_status sdc_dc_mass_points_manifold(const sdc_grid *g, const sdc_dual_manifold *m,
                                       const sdc_dc_options *opt, float *verts,
                                       sdc_dc_stats *stats)
{
    return solve_manifold(g, m, opt, 1, verts, stats);
}

/* sdc_dc_extract_manifold (mass = 0) and sdc_dmc_extract (mass = 1). */
static sdc_status extract_manifold(const sdc_grid *g, const sdc_dc_options *opt, int mass,
                                   sdc_mesh *out, sdc_dc_stats *stats,
                                   sdc_dual_manifold_stats *mstats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (mstats) memset(mstats, 0, sizeof *mstats);
    if (!out) return SDC_ERR_INVALID;
    sdc_mesh_free(out);
    sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
    if (opt) o = *opt;
    sdc_dual_manifold m;
    sdc_status st = sdc_dual_manifold_build(g, o.level, o.threads, &m);
    if (st) return st;
    size_t nv = sdc_dual_manifold_nverts(&m);
    float *verts = malloc((nv ? nv : 1) * 3 * sizeof(float));
    if (!verts) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    st = mass ? sdc_dc_mass_points_manifold(g, &m, &o, verts, stats)
              : sdc_dc_solve_manifold(g, &m, &o, verts, stats);
    if (st) goto done;
    st = sdc_dual_manifold_to_mesh(&m, verts, out);
    if (!st && mstats) {
        mstats->cells = m.dual.ncells;
        mstats->patches = m.npatches;
        mstats->multi_cells = m.multi_cells;
        mstats->face_vertices = m.nface;
    }
done:
    if (st && stats) memset(stats, 0, sizeof *stats);
    free(verts);
    sdc_dual_manifold_free(&m);
    return st;
}

sdc_status sdc_dc_extract_manifold(const sdc_grid *g, const sdc_dc_options *opt, sdc_mesh *out,
                                   sdc_dc_stats *stats, sdc_dual_manifold_stats *mstats)
{
    return extract_manifold(g, opt, 0, out, stats, mstats);
}

sdc_status sdc_dmc_extract(const sdc_grid *g, const sdc_dc_options *opt, sdc_mesh *out,
                           sdc_dc_stats *stats, sdc_dual_manifold_stats *mstats)
{
    return extract_manifold(g, opt, 1, out, stats, mstats);
}

sdc_status sdc_dc_solve(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                        float *cell_verts, sdc_dc_stats *stats)
{
    return solve_all(g, d, opt, 0, cell_verts, NULL, NULL, stats);
}

sdc_status sdc_dc_solve_spread(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                               float *cell_verts, float *spread, float *defect,
                               sdc_dc_stats *stats)
{
    if (d && d->ncells && (!spread || !defect)) return SDC_ERR_INVALID;
    return solve_all(g, d, opt, 0, cell_verts, spread, defect, stats);
}

sdc_status sdc_dc_mass_points(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                              float *cell_verts, sdc_dc_stats *stats)
{
    return solve_all(g, d, opt, 1, cell_verts, NULL, NULL, stats);
}

sdc_status sdc_dc_extract(const sdc_grid *g, const sdc_dc_options *opt, sdc_mesh *out,
                          sdc_dc_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!out) return SDC_ERR_INVALID;
    sdc_mesh_free(out);
    sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
    if (opt) o = *opt;
    sdc_dual d;
    sdc_status st = sdc_dual_build(g, o.level, o.threads, &d);
    if (st) return st;
    float *verts = malloc((d.ncells ? d.ncells : 1) * 3 * sizeof(float));
    if (!verts) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    st = sdc_dc_solve(g, &d, &o, verts, stats);
    if (st) goto done;
    st = sdc_dual_to_mesh(&d, verts, out);
done:
    if (st && stats) memset(stats, 0, sizeof *stats);
    free(verts);
    sdc_dual_free(&d);
    return st;
}

void sdc_dc_options_default(sdc_dc_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->cutoff = SDC_DC_DEFAULT_CUTOFF;
    o->threads = 1;
}
