/* The self-supervised SDC losses L_D and L_N and their gradients (sdc/loss.h,
 * docs/sdc-losses.md).
 *
 * Legend: nodes (nx,ny,nz), node linear index (i*ny + j)*nz + k; cells named by their lowest
 * node; P the scaled vertex positions s * verts (cell units; s = (1,1,1) on cubic cells);
 * quad q has triangles 2q = (q0,q1,q2) and 2q+1 = (q0,q2,q3). B the band nodes, E the edges
 * of L_N's mean.
 *
 * Nearest triangle (L_D). Quads are bucketed by the lower node n of their grid edge (the dual
 * builder sorts them by it). Every vertex of a quad lies in one of its 4 cells, all inside the
 * node box n + [-1, 1]^3, widened by the largest distance `excess` (cells, per axis) any vertex
 * has left its cell. A quad whose node n is at Chebyshev distance r from the query node g is
 * therefore at distance >= (r - 1 - excess) * smin. Shells r = 0, 1, 2, ... are scanned until,
 * after shell R, the unscanned quads' bound (R - excess) * smin exceeds the best distance found:
 * the result is the exact nearest triangle (lowest index among exact ties), whatever the
 * vertex positions. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/loss.h"
#include "sdc/geom.h"
#include "loss/loss_internal.h"
#include "core/diag.h"

typedef struct loss_ctx {
    const sdc_grid *in, *tg;
    const sdc_dual *d;
    const double *P;        /* ncells*3 scaled positions */
    size_t dim[3], stride[3];
    double s[3], smin;      /* frame scale per axis (spacing / h) and its minimum */
    double inv_h;           /* 1 / h: world values to cell units */
    double level;
    double excess;          /* largest vertex excursion outside its cell (cells, >= 0) */
    const uint32_t *qoff;   /* nnodes+1: quads with lower node index < idx start at qoff[idx] */
    const double *qbox;     /* nquads*6: each quad's vertex box, lo[3] then hi[3] (scaled) */
} loss_ctx;

/* Result of one band node. */
typedef struct node_res {
    double term;     /* (|f| - d)^2 */
    double coef;     /* dterm/dd / d = -2 (|f| - d) / d (0 at d = 0) */
    double dres;     /* dterm/d|f| = 2 (|f| - d) */
    double dir[3];   /* c - g (closest point minus node), scaled frame */
    double bary[3];
    uint32_t tri;    /* nearest triangle, UINT32_MAX if none */
    uint32_t radius; /* shells scanned */
} node_res;

/* Result of one quad of L_N. */
typedef struct quad_res {
    double term;     /* 1 - cos */
    double g[4][3];  /* dterm/dP of q0..q3 */
    int used;        /* 0: target normal vanishes, the edge is left out */
} quad_res;

static inline void cross3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static inline double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* The box of quad q's four vertices: box[0..2] = lo, box[3..5] = hi. Computed once per
 * evaluation (a quad is tested by every band node within the search radius of it). */
static void quad_box(const loss_ctx *c, const sdc_dual_quad *q, double box[6])
{
    for (int a = 0; a < 3; a++) {
        double lo = c->P[3 * (size_t)q->q[0] + a], hi = lo;
        for (int v = 1; v < 4; v++) {
            double x = c->P[3 * (size_t)q->q[v] + a];
            lo = x < lo ? x : lo;
            hi = x > hi ? x : hi;
        }
        box[a] = lo;
        box[3 + a] = hi;
    }
}

/* Squared distance from p to the vertex box of quad qi. */
static inline double quad_box_dist2(const loss_ctx *c, uint32_t qi, const double p[3])
{
    const double *b = c->qbox + 6 * (size_t)qi;
    double d2 = 0.0;
    for (int a = 0; a < 3; a++) {
        double lo = b[a], hi = b[3 + a];
        double e = p[a] < lo ? lo - p[a] : (p[a] > hi ? p[a] - hi : 0.0);
        d2 += e * e;
    }
    return d2;
}

typedef struct best_tri {
    double d2;
    uint32_t tri;
    sdc_tri_closest cl;
} best_tri;

/* Tests the quads whose lower node lies in row (i, j, k0..k1). */
static void scan_row(const loss_ctx *c, size_t i, size_t j, size_t k0, size_t k1,
                     const double p[3], best_tri *b)
{
    size_t base = i * c->stride[0] + j * c->stride[1];
    uint32_t q0 = c->qoff[base + k0], q1 = c->qoff[base + k1 + 1];
    for (uint32_t qi = q0; qi < q1; qi++) {
        if (quad_box_dist2(c, qi, p) > b->d2) continue;
        const sdc_dual_quad *q = &c->d->quads[qi];
        for (int h = 0; h < 2; h++) {
            const double *v0 = c->P + 3 * (size_t)q->q[0];
            const double *v1 = c->P + 3 * (size_t)q->q[h ? 2 : 1];
            const double *v2 = c->P + 3 * (size_t)q->q[h ? 3 : 2];
            sdc_tri_closest cl;
            double d2 = sdc_tri_closest_point(p, v0, v1, v2, &cl);
            uint32_t t = 2 * qi + (uint32_t)h;
            if (d2 < b->d2 || (d2 == b->d2 && t < b->tri)) {
                b->d2 = d2;
                b->tri = t;
                b->cl = cl;
            }
        }
    }
}

static inline int clampi(long long v, long long lo, long long hi, size_t *out)
{
    if (v < lo || v > hi) return 0;
    *out = (size_t)v;
    return 1;
}

/* Exact nearest triangle of M to node g (see the file comment). */
static void nearest_tri(const loss_ctx *c, const size_t g[3], best_tri *b, uint32_t *radius)
{
    double p[3];
    long long gi[3], n[3];
    long long rmax = 0;
    for (int a = 0; a < 3; a++) {
        p[a] = c->s[a] * (double)g[a];
        gi[a] = (long long)g[a];
        n[a] = (long long)c->dim[a];
        long long e = gi[a] > n[a] - 1 - gi[a] ? gi[a] : n[a] - 1 - gi[a];
        rmax = e > rmax ? e : rmax;
    }
    b->d2 = INFINITY;
    b->tri = UINT32_MAX;
    long long R = 0;
    for (;; R++) {
        long long ilo = gi[0] - R < 0 ? 0 : gi[0] - R, ihi = gi[0] + R > n[0] - 1 ? n[0] - 1 : gi[0] + R;
        long long jlo = gi[1] - R < 0 ? 0 : gi[1] - R, jhi = gi[1] + R > n[1] - 1 ? n[1] - 1 : gi[1] + R;
        long long klo = gi[2] - R < 0 ? 0 : gi[2] - R, khi = gi[2] + R > n[2] - 1 ? n[2] - 1 : gi[2] + R;
        for (long long i = ilo; i <= ihi; i++) {
            int iface = (i == gi[0] - R || i == gi[0] + R);
            for (long long j = jlo; j <= jhi; j++) {
                int jface = (j == gi[1] - R || j == gi[1] + R);
                if (iface || jface) {
                    scan_row(c, (size_t)i, (size_t)j, (size_t)klo, (size_t)khi, p, b);
                } else {
                    size_t k;
                    if (clampi(gi[2] - R, 0, n[2] - 1, &k)) scan_row(c, (size_t)i, (size_t)j, k, k, p, b);
                    if (R > 0 && clampi(gi[2] + R, 0, n[2] - 1, &k))
                        scan_row(c, (size_t)i, (size_t)j, k, k, p, b);
                }
            }
        }
        if (R >= rmax) break;
        if (b->tri != UINT32_MAX && ((double)R - c->excess) * c->smin > sqrt(b->d2)) break;
    }
    *radius = (uint32_t)R;
}

/* Unit gradient of the target at node idx (world units; zero where it vanishes): the paper's
 * five-point stencil where nodes +-2 exist, the central difference one node from the boundary,
 * one-sided differences on it. */
static void node_normal(const loss_ctx *c, const size_t idx[3], double n[3])
{
    const float *f = c->tg->values + idx[0] * c->stride[0] + idx[1] * c->stride[1] + idx[2];
    double len2 = 0.0;
    for (int a = 0; a < 3; a++) {
        ptrdiff_t st = (ptrdiff_t)c->stride[a];
        size_t i = idx[a], m = c->dim[a];
        double h = c->tg->spacing[a], v;
        if (i >= 2 && i + 2 < m)
            v = ((double)f[-2 * st] - 8.0 * (double)f[-st] + 8.0 * (double)f[st] -
                 (double)f[2 * st]) / (12.0 * h);
        else if (i >= 1 && i + 1 < m)
            v = ((double)f[st] - (double)f[-st]) / (2.0 * h);
        else if (i == 0)
            v = ((double)f[st] - (double)f[0]) / h;
        else
            v = ((double)f[0] - (double)f[-st]) / h;
        n[a] = v;
        len2 += v * v;
    }
    if (len2 > 0.0) {
        double s = 1.0 / sqrt(len2);
        for (int a = 0; a < 3; a++) n[a] *= s;
    } else {
        n[0] = n[1] = n[2] = 0.0;
    }
}

/* L_N term of one quad and its gradient w.r.t. the four scaled positions. */
static void quad_normal_term(const loss_ctx *c, const sdc_dual_quad *q, quad_res *r)
{
    memset(r, 0, sizeof *r);
    int ax = q->axis;
    size_t i0[3] = { q->node[0], q->node[1], q->node[2] }, i1[3] = { i0[0], i0[1], i0[2] };
    i1[ax]++;
    size_t l0 = i0[0] * c->stride[0] + i0[1] * c->stride[1] + i0[2];
    double f0 = (double)c->in->values[l0], f1 = (double)c->in->values[l0 + c->stride[ax]];
    /* f0 and f1 are on different sides of the level, so f1 != f0. */
    double t = (c->level - f0) / (f1 - f0);
    double n0[3], n1[3], m[3];
    node_normal(c, i0, n0);
    node_normal(c, i1, n1);
    for (int a = 0; a < 3; a++) m[a] = (1.0 - t) * n0[a] + t * n1[a];
    double ml = sqrt(dot3(m, m));
    if (!(ml > 0.0)) return;
    for (int a = 0; a < 3; a++) m[a] /= ml;
    r->used = 1;
    const double *p0 = c->P + 3 * (size_t)q->q[0], *p1 = c->P + 3 * (size_t)q->q[1];
    const double *p2 = c->P + 3 * (size_t)q->q[2], *p3 = c->P + 3 * (size_t)q->q[3];
    double D1[3], D2[3], N[3];
    for (int a = 0; a < 3; a++) {
        D1[a] = p2[a] - p0[a];
        D2[a] = p3[a] - p1[a];
    }
    cross3(D1, D2, N);
    double nl = sqrt(dot3(N, N));
    if (!(nl > 0.0)) {
        r->term = 1.0;
        return;
    }
    double cosv = dot3(N, m) / nl;
    r->term = 1.0 - cosv;
    /* G = d(1 - cos)/dN = -(m - cos N/|N|) / |N|; N = D1 x D2 gives dN.G = dD1.(D2 x G) +
     * dD2.(G x D1). */
    double G[3], a1[3], a2[3];
    for (int a = 0; a < 3; a++) G[a] = -(m[a] - cosv * N[a] / nl) / nl;
    cross3(D2, G, a1);
    cross3(G, D1, a2);
    for (int a = 0; a < 3; a++) {
        r->g[2][a] = a1[a];
        r->g[0][a] = -a1[a];
        r->g[3][a] = a2[a];
        r->g[1][a] = -a2[a];
    }
}

void sdc_loss_options_default(sdc_loss_options *opt)
{
    if (!opt) return;
    opt->band = SDC_LOSS_DEFAULT_BAND;
    opt->alpha_normal = SDC_LOSS_DEFAULT_ALPHA;
    opt->threads = 1;
}

static int same_geometry(const sdc_grid *a, const sdc_dual *d)
{
    return a && a->values && a->nx == d->dims[0] && a->ny == d->dims[1] && a->nz == d->dims[2];
}

/* The arguments' contract: grids of the dual's dims with the same positive spacing, a finite
 * level, storage behind the counts. */
static sdc_status check_args(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                             const double *verts, const sdc_loss_terms *out)
{
    if (!input || !target || !d || !out || (d->ncells && (!verts || !d->cells)) ||
        (d->nquads && !d->quads))
        return SDC_ERR_INVALID;
    if (!same_geometry(input, d) || !same_geometry(target, d)) return SDC_ERR_INVALID;
    for (int a = 0; a < 3; a++) {
        double h = target->spacing[a];
        if (!(h > 0.0) || !isfinite(h) || !(fabs(input->spacing[a] - h) <= 1e-9 * h))
            return SDC_ERR_INVALID;
    }
    if (!isfinite(d->level)) return SDC_ERR_INVALID;
    return SDC_OK;
}

/* The context's frame: dims, strides, level, h and the per-axis scale s (cell units). */
static void ctx_init(loss_ctx *c, const sdc_grid *input, const sdc_grid *target,
                     const sdc_dual *d)
{
    memset(c, 0, sizeof *c);
    c->in = input;
    c->tg = target;
    c->d = d;
    c->dim[0] = d->dims[0], c->dim[1] = d->dims[1], c->dim[2] = d->dims[2];
    c->stride[0] = c->dim[1] * c->dim[2], c->stride[1] = c->dim[2], c->stride[2] = 1;
    c->level = (double)d->level;
    /* h as sdc_nn_grid_scale: the spacing when it is the same on all axes, else the mean. */
    const double *sp = target->spacing;
    double hmean = (sp[0] + sp[1] + sp[2]) / 3.0, h = hmean;
    if (fabs(sp[1] - sp[0]) <= 1e-6 * sp[0] && fabs(sp[2] - sp[0]) <= 1e-6 * sp[0]) h = sp[0];
    c->inv_h = 1.0 / h;
    c->smin = INFINITY;
    for (int a = 0; a < 3; a++) {
        c->s[a] = sp[a] == h ? 1.0 : sp[a] / h;
        c->smin = c->s[a] < c->smin ? c->s[a] : c->smin;
    }
}

/* Sizes within the 32-bit indices (SDC_ERR_RANGE) and every quad well formed: an axis, cells
 * of the dual, a lower node inside the grid (SDC_ERR_INVALID). */
static sdc_status check_quads(const loss_ctx *c, const sdc_dual *d, size_t nnodes)
{
    if (nnodes >= (size_t)UINT32_MAX || d->nquads >= (size_t)UINT32_MAX / 2)
        return SDC_ERR_RANGE;
    for (size_t q = 0; q < d->nquads; q++) {
        const sdc_dual_quad *qq = &d->quads[q];
        if (qq->axis > 2) return SDC_ERR_INVALID;
        for (int v = 0; v < 4; v++)
            if (qq->q[v] >= d->ncells) return SDC_ERR_INVALID;
        for (int a = 0; a < 3; a++) {
            size_t lim = c->dim[a] - (a == qq->axis ? 1 : 0);
            if (qq->node[a] >= lim || (a != qq->axis && qq->node[a] == 0)) return SDC_ERR_INVALID;
        }
    }
    return SDC_OK;
}

/* Scaled positions P = s * verts and the largest excursion outside the cells (c->excess);
 * SDC_ERR_INVALID for a non-finite vertex. */
static sdc_status scaled_positions(loss_ctx *c, const double *verts, double *P)
{
    const sdc_dual *d = c->d;
    double excess = 0.0;
    for (size_t v = 0; v < d->ncells; v++) {
        for (int a = 0; a < 3; a++) {
            double x = verts[3 * v + a], lo = (double)d->cells[3 * v + a];
            if (!isfinite(x)) return SDC_ERR_INVALID;
            double e = x < lo ? lo - x : (x > lo + 1.0 ? x - lo - 1.0 : 0.0);
            excess = e > excess ? e : excess;
            P[3 * v + a] = c->s[a] * x;
        }
    }
    c->excess = excess;
    c->P = P;
    return SDC_OK;
}

/* Quad buckets by lower node (the quads are sorted by it): qoff[n] = the first quad of node
 * n, nnodes + 1 entries. SDC_ERR_INVALID if the quads are not sorted. */
static sdc_status bucket_quads(loss_ctx *c, size_t nnodes, uint32_t *qoff)
{
    const sdc_dual *d = c->d;
    memset(qoff, 0, (nnodes + 1) * sizeof *qoff);
    size_t prev = 0;
    for (size_t q = 0; q < d->nquads; q++) {
        const uint32_t *nd = d->quads[q].node;
        size_t lin = nd[0] * c->stride[0] + nd[1] * c->stride[1] + nd[2];
        if (lin < prev) return SDC_ERR_INVALID;
        prev = lin;
        qoff[lin + 1]++;
    }
    for (size_t i = 0; i < nnodes; i++) qoff[i + 1] += qoff[i];
    c->qoff = qoff;
    return SDC_OK;
}

/* Band nodes, pass 1: per x slab i, the nodes within band_cells of the level into
 * slab_count[i + 1], then the prefix sums. SDC_ERR_NUMERIC for a non-finite value. */
static sdc_status band_count(const loss_ctx *c, double band_cells, int nt, size_t *slab_count)
{
    int bad = 0;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(| : bad)
    for (size_t i = 0; i < c->dim[0]; i++) {
        size_t cnt = 0;
        const float *ft = c->tg->values + i * c->stride[0], *fi = c->in->values + i * c->stride[0];
        for (size_t t = 0; t < c->stride[0]; t++) {
            if (!isfinite(ft[t]) || !isfinite(fi[t])) bad = 1;
            if (fabs(((double)ft[t] - c->level) * c->inv_h) < band_cells) cnt++;
        }
        slab_count[i + 1] = cnt;
    }
    if (bad) return SDC_ERR_NUMERIC;
    for (size_t i = 0; i < c->dim[0]; i++) slab_count[i + 1] += slab_count[i];
    return SDC_OK;
}

/* Band nodes, pass 2: their linear indices, in increasing order. */
static void band_fill(const loss_ctx *c, double band_cells, int nt, const size_t *slab_count,
                      uint32_t *band)
{
#pragma omp parallel for num_threads(nt) schedule(static)
    for (size_t i = 0; i < c->dim[0]; i++) {
        size_t w = slab_count[i];
        const float *ft = c->tg->values + i * c->stride[0];
        for (size_t t = 0; t < c->stride[0]; t++)
            if (fabs(((double)ft[t] - c->level) * c->inv_h) < band_cells)
                band[w++] = (uint32_t)(i * c->stride[0] + t);
    }
}

/* Candidates of the mesh-distance band: every node within Chebyshev index distance r of an
 * active cell's box, r large enough that no node farther can be within band_cells of M (M lies
 * in the active cells widened by the vertices' excursion; distances in the scaled frame are at
 * least smin times index distances). Linear indices in increasing order into *out (malloc'd),
 * their count into *nb. */
static sdc_status mesh_band_candidates(const loss_ctx *c, double band_cells, size_t nnodes,
                                       uint32_t **out, size_t *nb)
{
    const sdc_dual *d = c->d;
    *out = NULL;
    *nb = 0;
    double rr = band_cells / c->smin + c->excess;
    if (!(rr < 1e6)) return SDC_ERR_RANGE;
    long long r = (long long)floor(rr) + 1;
    unsigned char *mask = calloc(nnodes ? nnodes : 1, 1);
    if (!mask) return SDC_ERR_NOMEM;
    for (size_t v = 0; v < d->ncells; v++) {
        size_t lo[3], hi[3];
        for (int a = 0; a < 3; a++) {
            long long cl = (long long)d->cells[3 * v + a];
            long long l = cl - r, h = cl + 1 + r, top = (long long)c->dim[a] - 1;
            lo[a] = (size_t)(l < 0 ? 0 : l);
            hi[a] = (size_t)(h > top ? top : h);
        }
        for (size_t i = lo[0]; i <= hi[0]; i++)
            for (size_t j = lo[1]; j <= hi[1]; j++)
                memset(mask + i * c->stride[0] + j * c->stride[1] + lo[2], 1, hi[2] - lo[2] + 1);
    }
    size_t n = 0;
    for (size_t i = 0; i < nnodes; i++) n += mask[i];
    uint32_t *b = malloc((n ? n : 1) * sizeof *b);
    if (!b) {
        free(mask);
        return SDC_ERR_NOMEM;
    }
    n = 0;
    for (size_t i = 0; i < nnodes; i++)
        if (mask[i]) b[n++] = (uint32_t)i;
    free(mask);
    *out = b;
    *nb = n;
    return SDC_OK;
}

/* Keeps the band nodes whose distance to M is below band_cells, in order (both arrays). */
static size_t mesh_band_filter(uint32_t *band, node_res *nres, size_t nb, double band_cells)
{
    size_t w = 0;
    for (size_t b = 0; b < nb; b++) {
        const double *u = nres[b].dir;
        if (nres[b].tri == UINT32_MAX || !(sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) < band_cells))
            continue;
        band[w] = band[b];
        nres[w] = nres[b];
        w++;
    }
    return w;
}

/* L_D: one independent search per band node. */
static void distance_terms(const loss_ctx *c, const uint32_t *band, size_t nb, int nt,
                           node_res *nres)
{
#pragma omp parallel for num_threads(nt) schedule(dynamic, 64)
    for (size_t b = 0; b < nb; b++) {
        size_t lin = band[b];
        size_t g[3] = { lin / c->stride[0], (lin / c->stride[1]) % c->dim[1], lin % c->dim[2] };
        best_tri bt;
        node_res *r = &nres[b];
        nearest_tri(c, g, &bt, &r->radius);
        double fa = fabs(((double)c->tg->values[lin] - c->level) * c->inv_h);
        double dist = sqrt(bt.d2), res = fa - dist;
        r->term = res * res;
        r->tri = bt.tri;
        r->coef = dist > 0.0 ? -2.0 * res / dist : 0.0;
        r->dres = 2.0 * res;
        for (int a = 0; a < 3; a++) {
            r->dir[a] = bt.cl.point[a] - c->s[a] * (double)g[a];
            r->bary[a] = bt.cl.bary[a];
        }
    }
}

/* The fixed-order reductions of the node and quad terms into *out; *ne = edges in L_N. */
static void reduce_terms(const node_res *nres, size_t nb, const quad_res *qres, size_t nquads,
                         double alpha, sdc_loss_terms *out, size_t *ne_out)
{
    double sum_d = 0.0, sum_n = 0.0, dmax = 0.0;
    uint32_t rmax = 0;
    for (size_t b = 0; b < nb; b++) {
        sum_d += nres[b].term;
        double e = sqrt(nres[b].term);
        dmax = e > dmax ? e : dmax;
        rmax = nres[b].radius > rmax ? nres[b].radius : rmax;
    }
    size_t ne = 0;
    for (size_t q = 0; q < nquads; q++) {
        if (!qres[q].used) continue;
        sum_n += qres[q].term;
        ne++;
    }
    out->band_nodes = nb;
    out->normal_edges = ne;
    out->dist = nb ? sum_d / (double)nb : 0.0;
    out->normal = ne ? sum_n / (double)ne : 0.0;
    out->total = out->dist + alpha * out->normal;
    out->dist_max = dmax;
    out->search_radius = (double)rmax;
    *ne_out = ne;
}

/* dL/dverts into grad from the terms, accumulated in gacc (ncells*3, zeroed) in a fixed
 * order: the band nodes', then the quads'. */
static void gradient(const loss_ctx *c, const node_res *nres, size_t nb, const quad_res *qres,
                     size_t ne, double alpha, double *gacc, double *grad)
{
    const sdc_dual *d = c->d;
    double wd = nb ? 1.0 / (double)nb : 0.0, wn = ne ? alpha / (double)ne : 0.0;
    /* dd/dP_v = bary_v (c - g) / d for the three vertices of the nearest triangle. */
    for (size_t b = 0; b < nb; b++) {
        const node_res *r = &nres[b];
        if (r->tri == UINT32_MAX || r->coef == 0.0) continue;
        const sdc_dual_quad *q = &d->quads[r->tri / 2];
        uint32_t tv[3] = { q->q[0], q->q[(r->tri & 1) ? 2 : 1], q->q[(r->tri & 1) ? 3 : 2] };
        for (int v = 0; v < 3; v++) {
            double w = wd * r->coef * r->bary[v];
            for (int a = 0; a < 3; a++) gacc[3 * (size_t)tv[v] + a] += w * r->dir[a];
        }
    }
    if (wn != 0.0) {
        for (size_t q = 0; q < d->nquads; q++) {
            if (!qres[q].used) continue;
            for (int v = 0; v < 4; v++)
                for (int a = 0; a < 3; a++)
                    gacc[3 * (size_t)d->quads[q].q[v] + a] += wn * qres[q].g[v][a];
        }
    }
    /* verts = P / s: dL/dverts = s * dL/dP. */
    for (size_t v = 0; v < d->ncells; v++)
        for (int a = 0; a < 3; a++) grad[3 * v + a] = c->s[a] * gacc[3 * v + a];
}

/* d L_D / d target values (world units of the values) into dtarget (nnodes, zeroed here):
 * 2 (|f_c| - d) sgn(f - level) / (h |B|) at each band node, 0 elsewhere. */
static void target_gradient(const loss_ctx *c, const uint32_t *band, const node_res *nres,
                            size_t nb, size_t nnodes, double *dtarget)
{
    memset(dtarget, 0, nnodes * sizeof *dtarget);
    double w = nb ? c->inv_h / (double)nb : 0.0;
    for (size_t b = 0; b < nb; b++) {
        size_t lin = band[b];
        double f = (double)c->tg->values[lin] - c->level;
        dtarget[lin] = f > 0 ? w * nres[b].dres : (f < 0 ? -w * nres[b].dres : 0.0);
    }
}

static sdc_status loss_eval_impl(const sdc_grid *input, const sdc_grid *target,
                                 const sdc_dual *d, const double *verts,
                                 const sdc_loss_options *opt, int with_normal, int mesh_band,
                                 sdc_loss_terms *out, double *grad, double *dtarget)
{
    sdc_status st = check_args(input, target, d, verts, out);
    if (st) return st;
    sdc_loss_options o;
    sdc_loss_options_default(&o);
    if (opt) {
        if (opt->band > 0.0 && isfinite(opt->band)) o.band = opt->band;
        if (opt->alpha_normal >= 0.0 && isfinite(opt->alpha_normal))
            o.alpha_normal = opt->alpha_normal;
        o.threads = opt->threads > 0 ? opt->threads : 1;
    }
    int nt = o.threads;
    memset(out, 0, sizeof *out);
    out->alpha = o.alpha_normal;

    loss_ctx c;
    ctx_init(&c, input, target, d);
    size_t nnodes = c.dim[0] * c.dim[1] * c.dim[2];
    if ((st = check_quads(&c, d, nnodes))) return st;

    double *P = NULL, *gacc = NULL, *qbox = NULL;
    uint32_t *qoff = NULL, *band = NULL;
    size_t *slab_count = NULL;
    node_res *nres = NULL;
    quad_res *qres = NULL;
    size_t nc = d->ncells;
    P = malloc((nc ? nc : 1) * 3 * sizeof *P);
    qoff = malloc((nnodes + 1) * sizeof *qoff);
    slab_count = calloc(c.dim[0] + 1, sizeof *slab_count);
    if (!P || !qoff || !slab_count) goto nomem;
    if ((st = scaled_positions(&c, verts, P))) goto done;
    if ((st = bucket_quads(&c, nnodes, qoff))) goto done;
    qbox = malloc((d->nquads ? d->nquads : 1) * 6 * sizeof *qbox);
    if (!qbox) goto nomem;
#pragma omp parallel for num_threads(nt) schedule(static, 1024)
    for (size_t q = 0; q < d->nquads; q++) quad_box(&c, &d->quads[q], qbox + 6 * q);
    c.qbox = qbox;

    /* Band nodes: count per x slab, scan, fill (node linear indices in increasing order). */
    if ((st = band_count(&c, o.band, nt, slab_count))) goto done;
    size_t nb = d->nquads ? slab_count[c.dim[0]] : 0;
    if (mesh_band && d->nquads) {
        if ((st = mesh_band_candidates(&c, o.band, nnodes, &band, &nb))) goto done;
    } else {
        band = malloc((nb ? nb : 1) * sizeof *band);
    }
    nres = malloc((nb ? nb : 1) * sizeof *nres);
    qres = malloc((d->nquads ? d->nquads : 1) * sizeof *qres);
    if (!band || !nres || !qres) goto nomem;
    if (nb && !mesh_band) band_fill(&c, o.band, nt, slab_count, band);

    distance_terms(&c, band, nb, nt, nres);
    if (mesh_band) nb = mesh_band_filter(band, nres, nb, o.band);
    /* L_N: one term per quad (left out entirely for L_D alone). */
    if (with_normal) {
#pragma omp parallel for num_threads(nt) schedule(static, 256)
        for (size_t q = 0; q < d->nquads; q++) quad_normal_term(&c, &d->quads[q], &qres[q]);
    } else {
        for (size_t q = 0; q < d->nquads; q++) qres[q].used = 0;
        o.alpha_normal = 0.0;
        out->alpha = 0.0;
    }

    size_t ne;
    reduce_terms(nres, nb, qres, d->nquads, o.alpha_normal, out, &ne);
    if (grad) {
        gacc = calloc((nc ? nc : 1) * 3, sizeof *gacc);
        if (!gacc) goto nomem;
        gradient(&c, nres, nb, qres, ne, o.alpha_normal, gacc, grad);
    }
    if (dtarget) target_gradient(&c, band, nres, nb, nnodes, dtarget);
    goto done;
nomem:
    st = SDC_ERR_NOMEM;
done:
    free(P);
    free(qbox);
    free(gacc);
    free(qoff);
    free(band);
    free(slab_count);
    free(nres);
    free(qres);
    return st;
}

sdc_status sdc__loss_eval_d(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                            const double *verts, const sdc_loss_options *opt,
                            sdc_loss_terms *out, double *grad)
{
    return loss_eval_impl(input, target, d, verts, opt, 1, 0, out, grad, NULL);
}

sdc_status sdc__loss_distance_d(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                                const double *verts, double band, int band_by_mesh, int threads,
                                sdc_loss_terms *out, double *grad, double *dtarget)
{
    sdc_loss_options o;
    sdc_loss_options_default(&o);
    o.band = band;
    o.alpha_normal = 0.0;
    o.threads = threads;
    return loss_eval_impl(input, target, d, verts, &o, 0, band_by_mesh != 0, out, grad, dtarget);
}

sdc_status sdc_loss_distance(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                             const float *verts, double band, int band_by_mesh, int threads,
                             sdc_loss_terms *out, float *grad, float *dtarget)
{
    if (!d || (d->ncells && !verts) || !target) return SDC_ERR_INVALID;
    size_t n = d->ncells * 3, nn = target->nx * target->ny * target->nz;
    double *v = calloc(n ? n : 1, sizeof *v), *g = grad ? malloc((n ? n : 1) * sizeof *g) : NULL;
    double *dt = dtarget ? malloc((nn ? nn : 1) * sizeof *dt) : NULL;
    if (!v || (grad && !g) || (dtarget && !dt)) {
        free(v);
        free(g);
        free(dt);
        return SDC_ERR_NOMEM;
    }
    for (size_t i = 0; i < n; i++) v[i] = (double)verts[i];
    sdc_status st = sdc__loss_distance_d(input, target, d, v, band, band_by_mesh, threads, out, g, dt);
    if (!st && grad)
        for (size_t i = 0; i < n; i++) grad[i] = (float)g[i];
    if (!st && dtarget)
        for (size_t i = 0; i < nn; i++) dtarget[i] = (float)dt[i];
    free(v);
    free(g);
    free(dt);
    return st;
}

sdc_status sdc_loss_eval(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                         const float *verts, const sdc_loss_options *opt, sdc_loss_terms *out,
                         float *grad)
{
    if (!d || (d->ncells && !verts)) return SDC_ERR_INVALID;
    size_t n = d->ncells * 3;
    double *v = calloc(n ? n : 1, sizeof *v), *g = grad ? malloc((n ? n : 1) * sizeof *g) : NULL;
    if (!v || (grad && !g)) {
        free(v);
        free(g);
        return SDC_ERR_NOMEM;
    }
    for (size_t i = 0; i < n; i++) v[i] = (double)verts[i];
    sdc_status st = sdc__loss_eval_d(input, target, d, v, opt, out, g);
    if (!st && grad)
        for (size_t i = 0; i < n; i++) grad[i] = (float)g[i];
    free(v);
    free(g);
    return st;
}

void sdc_loss_world_to_cell(const sdc_grid *g, const float *world, size_t n, float *cell)
{
    for (size_t i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            cell[3 * i + a] =
                (float)(((double)world[3 * i + a] - g->origin[a]) / g->spacing[a]);
}
