/* Ground-truth DC vertices from the original mesh, as NDC's preprocessing computes them
 * (sdc/ndc.h, docs/ndc.md).
 *
 * Legend: cell c = (i,j,k) of the dual, its frame is cell units with the cell's lowest node at
 * the origin (the cell is [0,1]^3); an edge of the cell runs along `axis` from corner `k0`
 * (bit 2: x, bit 1: y, bit 0: z, as src/dual/dc.c); lambda the Tikhonov weight. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/ndc.h"
#include "core/diag.h"
#include "core/qef.h"

/* Raises of lambda by 10x before falling back (1e-6 * 10^20 = 1e14), bisections after. */
#define NDC_RAISES 20
#define NDC_BISECTIONS 10

/* The 12 edges of a cell: lower corner and axis. */
static const int cell_edges[12][2] = {
    { 0, 0 }, { 1, 0 }, { 2, 0 }, { 3, 0 },  /* x-edges from corners with x = 0 */
    { 0, 1 }, { 1, 1 }, { 4, 1 }, { 5, 1 },  /* y-edges from corners with y = 0 */
    { 0, 2 }, { 2, 2 }, { 4, 2 }, { 6, 2 },  /* z-edges from corners with z = 0 */
};

/* x = m + (ata + lambda I)^-1 (atb - ata m) by Cholesky (the matrix is SPD for lambda > 0).
 * Returns 0 if the factorisation or the result is not finite. */
static int solve_reg(const sdc__qef *q, const double m[3], double lambda, double x[3])
{
    const double *A = q->ata; /* xx xy xz yy yz zz */
    double M[3][3] = { { A[0] + lambda, A[1], A[2] },
                       { A[1], A[3] + lambda, A[4] },
                       { A[2], A[4], A[5] + lambda } };
    double r[3];
    for (int a = 0; a < 3; a++) r[a] = q->atb[a] - (M[a][0] * m[0] + M[a][1] * m[1] + M[a][2] * m[2]) + lambda * m[a];
    /* M = L L^T */
    double L[3][3] = { { 0 } };
    for (int i = 0; i < 3; i++)
        for (int j = 0; j <= i; j++) {
            double s = M[i][j];
            for (int k = 0; k < j; k++) s -= L[i][k] * L[j][k];
            if (i == j) {
                if (!(s > 0)) return 0;
                L[i][i] = sqrt(s);
            } else {
                L[i][j] = s / L[j][j];
            }
        }
    double y[3];
    for (int i = 0; i < 3; i++) {
        double s = r[i];
        for (int k = 0; k < i; k++) s -= L[i][k] * y[k];
        y[i] = s / L[i][i];
    }
    for (int i = 2; i >= 0; i--) {
        double s = y[i];
        for (int k = i + 1; k < 3; k++) s -= L[k][i] * x[k];
        x[i] = s / L[i][i];
    }
    for (int a = 0; a < 3; a++) {
        x[a] += m[a];
        if (!isfinite(x[a])) return 0;
    }
    return 1;
}

static int in_cell(const double x[3])
{
    return x[0] >= 0 && x[0] <= 1 && x[1] >= 0 && x[1] <= 1 && x[2] >= 0 && x[2] <= 1;
}

/* The regularised solve with the raise-and-bisect rule. Returns 0 (inside at lambda0), 1
 * (raised), 2 (fallback: x = centre). */
static int solve_cell_qef(const sdc__qef *q, double lambda0, double x[3])
{
    double m[3];
    for (int a = 0; a < 3; a++) m[a] = q->psum[a] / (double)q->count;
    if (!solve_reg(q, m, lambda0, x)) goto centre;
    if (in_cell(x)) return 0;
    double lo = lambda0, hi = lambda0;
    int inside = 0;
    for (int r = 0; r < NDC_RAISES && !inside; r++) {
        lo = hi;
        hi *= 10.0;
        if (!solve_reg(q, m, hi, x)) goto centre;
        inside = in_cell(x);
    }
    if (!inside) goto centre;
    for (int b = 0; b < NDC_BISECTIONS; b++) {
        double mid = sqrt(lo * hi), xm[3];
        if (!solve_reg(q, m, mid, xm)) goto centre;
        if (in_cell(xm)) hi = mid;
        else lo = mid;
    }
    if (!solve_reg(q, m, hi, x) || !in_cell(x)) goto centre;
    return 1;
centre:
    x[0] = x[1] = x[2] = 0.5;
    return 2;
}

typedef struct cell_counts {
    size_t crossings;
    int target, raised, fallback;
} cell_counts;

/* One cell: candidates are the slots whose triangle box meets the cell (cand[0..nc)). */
static cell_counts do_cell(const sdc_grid *g, const sdc_bvh *bvh, const uint32_t cell[3],
                           const uint32_t *cand, size_t nc, double lambda0, float out[3])
{
    cell_counts r = { 0, 0, 0, 0 };
    sdc__qef q;
    memset(&q, 0, sizeof q);
    for (int e = 0; e < 12; e++) {
        int k0 = cell_edges[e][0], axis = cell_edges[e][1];
        int corner[3] = { (k0 >> 2) & 1, (k0 >> 1) & 1, k0 & 1 };
        /* endpoints from node indices, the same expression in every cell sharing the edge */
        double p[3], qq[3];
        for (int a = 0; a < 3; a++) {
            size_t idx = (size_t)cell[a] + (size_t)corner[a];
            p[a] = g->origin[a] + g->spacing[a] * (double)idx;
            qq[a] = a == axis ? g->origin[a] + g->spacing[a] * (double)(idx + 1) : p[a];
        }
        for (size_t t = 0; t < nc; t++) {
            const double *v = bvh->tri_verts + 9 * (size_t)cand[t];
            sdc_tri_segment_hit h;
            if (!sdc_tri_segment_intersect(p, qq, v, v + 3, v + 6, &h)) continue;
            /* face normal, mapped to cell units (a plane n . X = c becomes (n * s) . x = c') */
            double e1[3], e2[3], n[3], len2 = 0;
            for (int a = 0; a < 3; a++) e1[a] = v[3 + a] - v[a], e2[a] = v[6 + a] - v[a];
            n[0] = (e1[1] * e2[2] - e1[2] * e2[1]) * g->spacing[0];
            n[1] = (e1[2] * e2[0] - e1[0] * e2[2]) * g->spacing[1];
            n[2] = (e1[0] * e2[1] - e1[1] * e2[0]) * g->spacing[2];
            for (int a = 0; a < 3; a++) len2 += n[a] * n[a];
            if (!(len2 > 0) || !isfinite(len2)) continue;
            double inv = 1.0 / sqrt(len2);
            for (int a = 0; a < 3; a++) n[a] *= inv;
            /* the crossing in the cell's frame: corner coordinates, t along the edge */
            double x[3] = { (double)corner[0], (double)corner[1], (double)corner[2] };
            x[axis] = h.t;
            sdc__qef_add(&q, x, n);
            r.crossings++;
        }
    }
    if (q.count == 0) {
        out[0] = out[1] = out[2] = 0.5f;
        return r;
    }
    double x[3];
    int how = solve_cell_qef(&q, lambda0, x);
    r.target = 1;
    r.raised = how == 1;
    r.fallback = how == 2;
    for (int a = 0; a < 3; a++) {
        float f = (float)x[a];
        out[a] = f < 0.0f ? 0.0f : f > 1.0f ? 1.0f : f; /* rounding only: x is in [0,1] */
    }
    return r;
}

sdc_status sdc_ndc_targets(const sdc_grid *g, const sdc_dual *d, const sdc_bvh *bvh,
                           const sdc_ndc_options *opt, float *offsets, uint8_t *mask,
                           sdc_ndc_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!g || !g->values || !d || !bvh || !bvh->n_nodes || !bvh->tri_verts ||
        (d->ncells && (!d->cells || !offsets || !mask)))
        return SDC_ERR_INVALID;
    if (d->dims[0] != g->nx || d->dims[1] != g->ny || d->dims[2] != g->nz) return SDC_ERR_INVALID;
    for (int a = 0; a < 3; a++)
        if (!isfinite(g->origin[a]) || !(g->spacing[a] > 0) || !isfinite(g->spacing[a]))
            return SDC_ERR_INVALID;
    double lambda0 = opt && opt->reg > 0 ? opt->reg : SDC_NDC_DEFAULT_REG;
    int nt = opt && opt->threads > 0 ? opt->threads : 1;
    size_t crossings = 0, targets = 0, raised = 0, fallbacks = 0;
    int nomem = 0;
    long long n = (long long)d->ncells;
#pragma omp parallel num_threads(nt) reduction(+ : crossings, targets, raised, fallbacks) \
    reduction(| : nomem)
    {
        size_t cap = 256;
        uint32_t *cand = malloc(cap * sizeof *cand);
        if (!cand) nomem = 1;
#pragma omp for schedule(dynamic, 64)
        for (long long c = 0; c < n; c++) {
            if (!cand) continue;
            const uint32_t *cell = d->cells + 3 * (size_t)c;
            double lo[3], hi[3];
            for (int a = 0; a < 3; a++) {
                lo[a] = g->origin[a] + g->spacing[a] * (double)cell[a];
                hi[a] = g->origin[a] + g->spacing[a] * (double)(cell[a] + 1);
            }
            size_t nc = sdc_bvh_box_triangles(bvh, lo, hi, cand, cap);
            if (nc > cap) {
                /* a denser cell than any before on this thread: grow once, ask again */
                size_t ncap = nc + nc / 2;
                uint32_t *p = realloc(cand, ncap * sizeof *cand);
                if (!p) {
                    nomem = 1;
                    free(cand);
                    cand = NULL;
                    continue;
                }
                cand = p;
                cap = ncap;
                nc = sdc_bvh_box_triangles(bvh, lo, hi, cand, cap);
            }
            cell_counts r = do_cell(g, bvh, cell, cand, nc, lambda0, offsets + 3 * (size_t)c);
            mask[c] = (uint8_t)r.target;
            crossings += r.crossings;
            targets += (size_t)r.target;
            raised += (size_t)r.raised;
            fallbacks += (size_t)r.fallback;
        }
        free(cand);
    }
    if (nomem) return SDC_ERR_NOMEM;
    if (stats) {
        stats->cells = d->ncells;
        stats->targets = targets;
        stats->crossings = crossings;
        stats->raised = raised;
        stats->fallbacks = fallbacks;
    }
    return SDC_OK;
}

sdc_status sdc_ndc_targets_mesh(const sdc_grid *g, const sdc_dual *d, const sdc_mesh *m,
                                const sdc_sdf_transform *xf, const sdc_ndc_options *opt,
                                float *offsets, uint8_t *mask, sdc_ndc_stats *stats,
                                sdc_diag *diag)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!g || !d || !m) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    sdc_bvh bvh;
    sdc_status st = sdc_bvh_build_mesh(&bvh, m, xf ? xf->scale : 1.0, xf ? xf->translate : NULL,
                                       NULL, diag);
    if (st) return st;
    st = sdc_ndc_targets(g, d, &bvh, opt, offsets, mask, stats);
    sdc_bvh_free(&bvh);
    if (st) sdc__fail(diag, st, 0, -1, "ground-truth targets: %s", sdc_status_str(st));
    return st;
}

void sdc_ndc_options_default(sdc_ndc_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->reg = SDC_NDC_DEFAULT_REG;
    o->threads = 1;
}
