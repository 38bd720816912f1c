/* BVH over triangles: binned-SAH build, nearest-triangle queries, fast winding numbers.
 *
 * Legend: nt triangles, slot = position of a triangle in leaf order (tri_verts, tri_index),
 * node = entry of the flat node array (children of an internal node are a consecutive pair,
 * always at higher indices than their parent, so a reverse sweep visits children first). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/geom.h"
#include "core/diag.h"
#include "core/big_alloc.h"

#define PI 3.14159265358979323846

/* ---- build -------------------------------------------------------------------------------- */

typedef struct build_item {
    double lo[3], hi[3], c[3]; /* triangle box and centroid (box centre) */
} build_item;

typedef struct build_ctx {
    const build_item *items;
    uint32_t *order;     /* triangle ids, partitioned in place */
    sdc_bvh_node *nodes;
    uint32_t *range;     /* per node: first slot and end slot (2 entries) */
    size_t n_nodes, cap_nodes;
    int leaf_size, bins;
    size_t depth;
} build_ctx;

static float round_down(double x)
{
    float f = (float)x;
    if ((double)f > x) f = nextafterf(f, -INFINITY);
    return f;
}

static float round_up(double x)
{
    float f = (float)x;
    if ((double)f < x) f = nextafterf(f, INFINITY);
    return f;
}

static double half_area(const double lo[3], const double hi[3])
{
    double e0 = hi[0] - lo[0], e1 = hi[1] - lo[1], e2 = hi[2] - lo[2];
    if (e0 < 0) return 0; /* empty box */
    return e0 * e1 + e1 * e2 + e2 * e0;
}

static void box_empty(double lo[3], double hi[3])
{
    for (int a = 0; a < 3; a++) {
        lo[a] = INFINITY;
        hi[a] = -INFINITY;
    }
}

static void box_grow(double lo[3], double hi[3], const double blo[3], const double bhi[3])
{
    for (int a = 0; a < 3; a++) {
        if (blo[a] < lo[a]) lo[a] = blo[a];
        if (bhi[a] > hi[a]) hi[a] = bhi[a];
    }
}

/* c = (b - a) x (c - a) for the triangle v = (a, b, c) (9 doubles): twice its area vector. */
static void tri_cross(const double *v, double c[3])
{
    double u[3], w[3];
    for (int a = 0; a < 3; a++) {
        u[a] = v[3 + a] - v[a];
        w[a] = v[6 + a] - v[a];
    }
    c[0] = u[1] * w[2] - u[2] * w[1];
    c[1] = u[2] * w[0] - u[0] * w[2];
    c[2] = u[0] * w[1] - u[1] * w[0];
}

/* Chooses a split of order[s, e): returns the number of items going left (0 < nl < n), after
 * partitioning them in place. Binned SAH over the centroid bounds; falls back to halves of the
 * current order when all centroids coincide or the tree gets too deep. */
static size_t split_range(build_ctx *b, size_t s, size_t e, size_t depth)
{
    enum { MAXB = 64 };
    size_t n = e - s;
    double clo[3], chi[3];
    box_empty(clo, chi);
    for (size_t i = s; i < e; i++) box_grow(clo, chi, b->items[b->order[i]].c, b->items[b->order[i]].c);
    int axis = 0;
    for (int a = 1; a < 3; a++)
        if (chi[a] - clo[a] > chi[axis] - clo[axis]) axis = a;
    if (!(chi[axis] > clo[axis]) || depth + 8 >= SDC_BVH_MAX_DEPTH) return n / 2;

    int best_axis = -1, best_bin = 0;
    if (b->bins > 1) {
        int nb = b->bins;
        double best_cost = INFINITY;
        /* Only along the widest centroid axis: a third of the cost, nearly the same trees. */
        for (int a = axis; a == axis; a++) {
            double ext = chi[a] - clo[a];
            if (!(ext > 0)) continue;
            double k = nb / ext;
            size_t cnt[MAXB] = { 0 };
            double blo[MAXB][3], bhi[MAXB][3];
            for (int q = 0; q < nb; q++) box_empty(blo[q], bhi[q]);
            for (size_t i = s; i < e; i++) {
                const build_item *it = &b->items[b->order[i]];
                int q = (int)((it->c[a] - clo[a]) * k);
                if (q >= nb) q = nb - 1;
                if (q < 0) q = 0;
                cnt[q]++;
                box_grow(blo[q], bhi[q], it->lo, it->hi);
            }
            /* Sweep from the right to get suffix areas, then from the left. */
            double rarea[MAXB];
            size_t rcnt[MAXB];
            double lo[3], hi[3];
            box_empty(lo, hi);
            size_t c = 0;
            for (int q = nb - 1; q > 0; q--) {
                box_grow(lo, hi, blo[q], bhi[q]);
                c += cnt[q];
                rarea[q] = half_area(lo, hi);
                rcnt[q] = c;
            }
            box_empty(lo, hi);
            c = 0;
            for (int q = 0; q < nb - 1; q++) {
                box_grow(lo, hi, blo[q], bhi[q]);
                c += cnt[q];
                if (c == 0 || rcnt[q + 1] == 0) continue;
                double cost = half_area(lo, hi) * (double)c + rarea[q + 1] * (double)rcnt[q + 1];
                if (cost < best_cost) {
                    best_cost = cost;
                    best_axis = a;
                    best_bin = q;
                }
            }
        }
    }
    size_t i = s, j = e;
    if (best_axis >= 0) {
        double ext = chi[best_axis] - clo[best_axis], k = b->bins / ext;
        while (i < j) {
            const build_item *it = &b->items[b->order[i]];
            int q = (int)((it->c[best_axis] - clo[best_axis]) * k);
            if (q >= b->bins) q = b->bins - 1;
            if (q <= best_bin) {
                i++;
            } else {
                j--;
                uint32_t t = b->order[i];
                b->order[i] = b->order[j];
                b->order[j] = t;
            }
        }
    } else {
        /* Midpoint split of the widest centroid axis. */
        double mid = 0.5 * (clo[axis] + chi[axis]);
        while (i < j) {
            if (b->items[b->order[i]].c[axis] <= mid) {
                i++;
            } else {
                j--;
                uint32_t t = b->order[i];
                b->order[i] = b->order[j];
                b->order[j] = t;
            }
        }
    }
    size_t nl = i - s;
    if (nl == 0 || nl == n) return n / 2;
    return nl;
}

static void set_node_box(build_ctx *b, sdc_bvh_node *nd, size_t s, size_t e)
{
    double lo[3], hi[3];
    box_empty(lo, hi);
    for (size_t i = s; i < e; i++) box_grow(lo, hi, b->items[b->order[i]].lo, b->items[b->order[i]].hi);
    for (int a = 0; a < 3; a++) {
        nd->lo[a] = round_down(lo[a]);
        nd->hi[a] = round_up(hi[a]);
    }
}

static void build_tree(build_ctx *b, size_t nt)
{
    /* Explicit stack of (node, s, e, depth); depth-first, left child first. */
    typedef struct { size_t node, s, e, depth; } task;
    task stack[2 * SDC_BVH_MAX_DEPTH + 4];
    size_t sp = 0;
    b->n_nodes = 1;
    stack[sp++] = (task){ 0, 0, nt, 0 };
    while (sp) {
        task t = stack[--sp];
        sdc_bvh_node *nd = &b->nodes[t.node];
        b->range[2 * t.node] = (uint32_t)t.s;
        b->range[2 * t.node + 1] = (uint32_t)t.e;
        if (t.depth > b->depth) b->depth = t.depth;
        size_t n = t.e - t.s;
        if (n <= (size_t)b->leaf_size) {
            set_node_box(b, nd, t.s, t.e);
            nd->first = (uint32_t)t.s;
            nd->count = (uint32_t)n;
            continue;
        }
        size_t nl = split_range(b, t.s, t.e, t.depth);
        size_t l = b->n_nodes;
        b->n_nodes += 2;
        nd->first = (uint32_t)l;
        nd->count = 0;
        stack[sp++] = (task){ l + 1, t.s + nl, t.e, t.depth + 1 };
        stack[sp++] = (task){ l, t.s, t.s + nl, t.depth + 1 };
    }
    /* Internal boxes bottom-up (children follow their parent in the array). */
    for (size_t i = b->n_nodes; i-- > 0;) {
        sdc_bvh_node *nd = &b->nodes[i];
        if (nd->count) continue;
        const sdc_bvh_node *c0 = &b->nodes[nd->first], *c1 = c0 + 1;
        for (int a = 0; a < 3; a++) {
            nd->lo[a] = c0->lo[a] < c1->lo[a] ? c0->lo[a] : c1->lo[a];
            nd->hi[a] = c0->hi[a] > c1->hi[a] ? c0->hi[a] : c1->hi[a];
        }
    }
}

/* Oriented box of slots [s, e) (see sdc_bvh_qnode). The frame is rounded to float first and
 * the projections use the rounded axes, so lo/hi bound exactly what the query computes.
 * Returns 1 when it chose the identity frame (the caller then takes the node's axis-aligned
 * box), 0 for an oriented box, whose lo/hi are set here. A tilted frame can round to a float
 * matrix whose diagonal is exactly 1 (a normal within 2^-12 ~ 2.4e-4 rad of +x: the cosines
 * round to 1.0f, the sines do not vanish), so the caller must not guess the identity from the
 * entries (it once did, from four of them, and gave such nodes their axis-aligned box as the
 * bounds of the tilted frame: too large a lower bound, a missed nearest triangle). */
static int node_obb(const sdc_bvh *bvh, uint32_t s, uint32_t e, const double N[3], double A,
                    sdc_bvh_qnode *o)
{
    double ln = sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
    memset(o, 0, sizeof *o);
    /* Large nodes keep their axis-aligned box: projecting every vertex of every large flat
     * node would cost O(n log n) at build time for little pruning near the root. */
    if (!(A > 0) || !(ln >= 0.5 * A) || e - s > 256) {
        o->axis[0] = o->axis[4] = o->axis[8] = 1;
        return 1;
    }
    double ax[3][3];
    for (int a = 0; a < 3; a++) ax[0][a] = N[a] / ln;
    /* Second axis: the world axis least aligned with the normal, made orthogonal to it. */
    int k = 0;
    for (int a = 1; a < 3; a++)
        if (fabs(ax[0][a]) < fabs(ax[0][k])) k = a;
    double t[3] = { 0, 0, 0 };
    t[k] = 1;
    double dt = ax[0][k];
    for (int a = 0; a < 3; a++) t[a] -= dt * ax[0][a];
    double lt = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int a = 0; a < 3; a++) ax[1][a] = t[a] / lt;
    ax[2][0] = ax[0][1] * ax[1][2] - ax[0][2] * ax[1][1];
    ax[2][1] = ax[0][2] * ax[1][0] - ax[0][0] * ax[1][2];
    ax[2][2] = ax[0][0] * ax[1][1] - ax[0][1] * ax[1][0];
    for (int r = 0; r < 3; r++)
        for (int a = 0; a < 3; a++) o->axis[3 * r + a] = (float)ax[r][a];
    double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
    for (uint32_t q = s; q < e; q++) {
        const double *v = bvh->tri_verts + 9 * (size_t)q;
        for (int c = 0; c < 3; c++)
            for (int r = 0; r < 3; r++) {
                const float *f = o->axis + 3 * r;
                double x = (double)f[0] * v[3 * c] + (double)f[1] * v[3 * c + 1] + (double)f[2] * v[3 * c + 2];
                if (x < lo[r]) lo[r] = x;
                if (x > hi[r]) hi[r] = x;
            }
    }
    for (int r = 0; r < 3; r++) {
        /* Outward by a relative 1e-12 as well, for the rounding of the projection itself. */
        double pad = 1e-12 * (fabs(lo[r]) + fabs(hi[r]));
        o->lo[r] = round_down(lo[r] - pad);
        o->hi[r] = round_up(hi[r] + pad);
    }
    return 0;
}

sdc_status sdc_bvh_build(sdc_bvh *bvh, const double *verts, size_t nv, const uint32_t *tris,
                         size_t nt, const sdc_bvh_options *opt, sdc_diag *diag)
{
    if (!bvh) return SDC_ERR_INVALID;
    memset(bvh, 0, sizeof *bvh);
    if (!verts || !tris || nt == 0)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the mesh has no triangles");
    if (nt >= UINT32_MAX / 2)
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1, "too many triangles (%zu)", nt);
    int leaf = opt && opt->leaf_size > 0 ? opt->leaf_size : 4;
    int bins = opt && opt->sah_bins > 0 ? opt->sah_bins : 16;
    if (leaf > 64) leaf = 64;
    if (bins > 64) bins = 64;
    for (size_t t = 0; t < nt; t++) {
        for (int k = 0; k < 3; k++) {
            uint32_t v = tris[3 * t + k];
            if (v >= nv)
                return sdc__fail(diag, SDC_ERR_FORMAT, 0, -1,
                                 "triangle %zu uses vertex %u, but there are %zu vertices", t,
                                 (unsigned)v, nv);
            const double *x = verts + 3 * (size_t)v;
            if (!isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2]))
                return sdc__fail(diag, SDC_ERR_NUMERIC, 0, -1,
                                 "vertex %u (used by triangle %zu) is not finite", (unsigned)v, t);
        }
    }
    build_ctx b;
    memset(&b, 0, sizeof b);
    build_item *items = sdc__big_alloc(nt, sizeof *items);
    b.order = malloc(nt * sizeof *b.order);
    b.cap_nodes = 2 * nt;
    b.nodes = sdc__big_alloc(b.cap_nodes, sizeof *b.nodes);
    b.range = sdc__big_alloc(2 * b.cap_nodes, sizeof *b.range);
    bvh->tri_verts = sdc__big_alloc(nt * 9, sizeof(double));
    bvh->tri_index = malloc(nt * sizeof(uint32_t));
    if (!items || !b.order || !b.nodes || !b.range || !bvh->tri_verts || !bvh->tri_index) {
        free(items);
        free(b.order);
        free(b.nodes);
        free(b.range);
        sdc_bvh_free(bvh);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory building a BVH of %zu triangles", nt);
    }
    for (size_t t = 0; t < nt; t++) {
        build_item *it = &items[t];
        box_empty(it->lo, it->hi);
        for (int k = 0; k < 3; k++) {
            const double *x = verts + 3 * (size_t)tris[3 * t + k];
            box_grow(it->lo, it->hi, x, x);
        }
        for (int a = 0; a < 3; a++) it->c[a] = 0.5 * (it->lo[a] + it->hi[a]);
        b.order[t] = (uint32_t)t;
    }
    b.items = items;
    b.leaf_size = leaf;
    b.bins = bins;
    build_tree(&b, nt);
    for (size_t s = 0; s < nt; s++) {
        uint32_t t = b.order[s];
        bvh->tri_index[s] = t;
        for (int k = 0; k < 3; k++)
            memcpy(bvh->tri_verts + 9 * s + 3 * k, verts + 3 * (size_t)tris[3 * (size_t)t + k],
                   3 * sizeof(double));
    }
    free(items);
    free(b.order);
    sdc_bvh_node *shrunk = realloc(b.nodes, b.n_nodes * sizeof *b.nodes);
    bvh->nodes = shrunk ? shrunk : b.nodes;
    bvh->n_nodes = b.n_nodes;
    bvh->n_tris = nt;
    bvh->depth = b.depth;
    bvh->qnodes = sdc__big_alloc(b.n_nodes, sizeof *bvh->qnodes);
    if (!bvh->qnodes) {
        free(b.range);
        sdc_bvh_free(bvh);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory building a BVH of %zu triangles", nt);
    }
    /* Area vectors (twice) and total areas bottom-up, then the frames of the flat nodes. */
    double *na = malloc(4 * b.n_nodes * sizeof *na);
    if (!na) {
        free(b.range);
        sdc_bvh_free(bvh);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory building a BVH of %zu triangles", nt);
    }
    for (size_t i = b.n_nodes; i-- > 0;) {
        const sdc_bvh_node *nd = &bvh->nodes[i];
        double *x = na + 4 * i;
        x[0] = x[1] = x[2] = x[3] = 0;
        if (nd->count) {
            for (uint32_t q = nd->first; q < nd->first + nd->count; q++) {
                double c[3];
                tri_cross(bvh->tri_verts + 9 * (size_t)q, c);
                for (int a = 0; a < 3; a++) x[a] += c[a];
                x[3] += sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
            }
        } else {
            const double *c0 = na + 4 * (size_t)nd->first, *c1 = c0 + 4;
            for (int a = 0; a < 4; a++) x[a] = c0[a] + c1[a];
        }
    }
    for (size_t i = 0; i < b.n_nodes; i++) {
        sdc_bvh_qnode *q = &bvh->qnodes[i];
        const sdc_bvh_node *nd = &bvh->nodes[i];
        if (node_obb(bvh, b.range[2 * i], b.range[2 * i + 1], na + 4 * i, na[4 * i + 3], q)) {
            memcpy(q->lo, nd->lo, sizeof q->lo);
            memcpy(q->hi, nd->hi, sizeof q->hi);
        }
        q->first = nd->first;
        q->count = nd->count;
    }
    free(na);
    free(b.range);
    return SDC_OK;
}

sdc_status sdc_bvh_build_mesh(sdc_bvh *bvh, const sdc_mesh *m, double scale,
                              const double translate[3], const sdc_bvh_options *opt,
                              sdc_diag *diag)
{
    if (!bvh) return SDC_ERR_INVALID;
    memset(bvh, 0, sizeof *bvh);
    if (!m || m->nt == 0 || !m->tris || !m->verts)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the mesh has no triangles");
    if (!isfinite(scale) || !(scale > 0))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the scale %g is not a positive number", scale);
    size_t n3;
    if (!sdc__mul_ok(m->nv, 3 * sizeof(double), &n3))
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1, "too many vertices (%zu)", m->nv);
    double *v = malloc(n3 ? n3 : 1);
    if (!v) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory (%zu vertices)", m->nv);
    double t0 = translate ? translate[0] : 0, t1 = translate ? translate[1] : 0,
           t2 = translate ? translate[2] : 0;
    for (size_t i = 0; i < m->nv; i++) {
        v[3 * i + 0] = scale * (double)m->verts[3 * i + 0] + t0;
        v[3 * i + 1] = scale * (double)m->verts[3 * i + 1] + t1;
        v[3 * i + 2] = scale * (double)m->verts[3 * i + 2] + t2;
    }
    sdc_status st = sdc_bvh_build(bvh, v, m->nv, m->tris, m->nt, opt, diag);
    free(v);
    return st;
}

void sdc_bvh_free(sdc_bvh *bvh)
{
    if (!bvh) return;
    free(bvh->nodes);
    free(bvh->qnodes);
    free(bvh->tri_verts);
    free(bvh->tri_index);
    free(bvh->expansion);
    memset(bvh, 0, sizeof *bvh);
}

/* ---- nearest triangle --------------------------------------------------------------------- */

/* Squared distance from p to the axis-aligned box [blo, bhi] (0 inside). */
static inline double aabb_dist2(const float blo[3], const float bhi[3], const double p[3])
{
    double d2 = 0;
    for (int a = 0; a < 3; a++) {
        double lo = (double)blo[a], hi = (double)bhi[a], d = 0;
        if (p[a] < lo) d = lo - p[a];
        else if (p[a] > hi) d = p[a] - hi;
        d2 += d * d;
    }
    return d2;
}

static inline double box_dist2(const sdc_bvh_node *n, const double p[3])
{
    return aabb_dist2(n->lo, n->hi, p);
}

/* Lower bound of the squared distance from p to anything below a node: the distance to its
 * (oriented) box. The float frame is orthonormal to about 1e-7, so the bound is shrunk by
 * 1e-6 to stay a true lower bound. */
static inline double node_dist2(const sdc_bvh_qnode *o, const double p[3])
{
    double e2 = 0;
    const float *ax = o->axis;
    if (ax[0] == 1 && ax[4] == 1 && ax[8] == 1 && ax[1] == 0 && ax[2] == 0 && ax[3] == 0 &&
        ax[5] == 0 && ax[6] == 0 && ax[7] == 0) {
        /* Identity frame (exact in float): a plain axis-aligned box, no shrink needed. All
         * nine entries are tested: a frame tilted by less than ~2.4e-4 has a diagonal of 1.0f
         * but a non-zero sine, and its box is not axis-aligned. */
        return aabb_dist2(o->lo, o->hi, p);
    }
    for (int r = 0; r < 3; r++) {
        const float *f = o->axis + 3 * r;
        double x = (double)f[0] * p[0] + (double)f[1] * p[1] + (double)f[2] * p[2], d = 0;
        if (x < (double)o->lo[r]) d = (double)o->lo[r] - x;
        else if (x > (double)o->hi[r]) d = x - (double)o->hi[r];
        e2 += d * d;
    }
    return e2 * (1 - 1e-6);
}

static inline double slot_dist2(const sdc_bvh *bvh, uint32_t s, const double p[3])
{
    const double *v = bvh->tri_verts + 9 * (size_t)s;
    return sdc_tri_closest_point(p, v, v + 3, v + 6, NULL);
}

int sdc_bvh_nearest(const sdc_bvh *bvh, const double p[3], double max_dist, uint32_t hint,
                    sdc_bvh_hit *hit)
{
    if (!bvh || !bvh->n_nodes || !p) return 0;
    double best = max_dist >= 0 ? max_dist * max_dist : -1;
    if (isnan(max_dist)) return 0;
    uint32_t bslot = UINT32_MAX, bidx = UINT32_MAX;
    if (hint < bvh->n_tris) {
        double d2 = slot_dist2(bvh, hint, p);
        if (d2 <= best) {
            best = d2;
            bslot = hint;
            bidx = bvh->tri_index[hint];
        }
    }
    /* Ordered depth-first traversal: the nearer child is visited first; a pending entry keeps
     * its box distance so it can be dropped when the bound has shrunk past it. Boxes at exactly
     * the best distance are still opened so the lowest index wins ties. */
    uint32_t stack[2 * SDC_BVH_MAX_DEPTH + 4];
    double sdist[2 * SDC_BVH_MAX_DEPTH + 4];
    size_t sp = 0;
    const sdc_bvh_qnode *qn = bvh->qnodes;
    double d0 = node_dist2(&qn[0], p);
    if (d0 <= best) {
        stack[sp] = 0;
        sdist[sp++] = d0;
    }
    while (sp) {
        sp--;
        if (sdist[sp] > best) continue;
        const sdc_bvh_qnode *n = &qn[stack[sp]];
        if (n->count) {
            for (uint32_t s = n->first, e = n->first + n->count; s < e; s++) {
                double d2 = slot_dist2(bvh, s, p);
                if (d2 < best || (d2 == best && bvh->tri_index[s] < bidx)) {
                    best = d2;
                    bslot = s;
                    bidx = bvh->tri_index[s];
                }
            }
            continue;
        }
        uint32_t l = n->first, r = l + 1;
        double dl = node_dist2(&qn[l], p), dr = node_dist2(&qn[r], p);
        if (dl > dr) {
            uint32_t t = l;
            l = r;
            r = t;
            double td = dl;
            dl = dr;
            dr = td;
        }
        if (dr <= best) {
            stack[sp] = r;
            sdist[sp++] = dr;
        }
        if (dl <= best) {
            stack[sp] = l;
            sdist[sp++] = dl;
        }
    }
    if (bslot == UINT32_MAX) return 0;
    if (hit) {
        const double *v = bvh->tri_verts + 9 * (size_t)bslot;
        sdc_tri_closest_point(p, v, v + 3, v + 6, &hit->closest);
        hit->slot = bslot;
        hit->tri = bidx;
    }
    return 1;
}

sdc_status sdc_bvh_nearest_many(const sdc_bvh *bvh, const double *p, size_t nq, double max_dist,
                                int threads, double *dist2, size_t *tri, double *closest)
{
    if (!bvh || !bvh->n_nodes || (nq && !p) || isnan(max_dist)) return SDC_ERR_INVALID;
    if (threads < 1) threads = 1;
    /* Fixed chunks of consecutive queries, each chained through hints: the work split does not
     * depend on the thread count, so neither do the results. */
    const size_t chunk = 64;
    size_t nchunks = (nq + chunk - 1) / chunk;
    long long nc = (long long)nchunks;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4)
    for (long long c = 0; c < nc; c++) {
        size_t s = (size_t)c * chunk, e = s + chunk < nq ? s + chunk : nq;
        uint32_t hint = SDC_BVH_NO_HINT;
        for (size_t q = s; q < e; q++) {
            sdc_bvh_hit h;
            int found = sdc_bvh_nearest(bvh, p + 3 * q, max_dist, hint, &h);
            if (found) hint = h.slot;
            if (dist2) dist2[q] = found ? h.closest.dist2 : INFINITY;
            if (tri) tri[q] = found ? h.tri : SIZE_MAX;
            if (closest)
                for (int a = 0; a < 3; a++) closest[3 * q + a] = found ? h.closest.point[a] : NAN;
        }
    }
    return SDC_OK;
}

/* ---- fast winding number ------------------------------------------------------------------ */

/* jk index of the symmetric pair (j, k) in t2's order xx, yy, zz, xy, xz, yz. */
static const int SYM[3][3] = { { 0, 3, 4 }, { 3, 1, 5 }, { 4, 5, 2 } };

static void leaf_expansion(const sdc_bvh *bvh, const sdc_bvh_node *n, sdc_bvh_expansion *e)
{
    memset(e, 0, sizeof *e);
    double ac[3] = { 0, 0, 0 }, area = 0;
    for (uint32_t s = n->first; s < n->first + n->count; s++) {
        const double *v = bvh->tri_verts + 9 * (size_t)s;
        double c[3];
        tri_cross(v, c);
        double A = 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        area += A;
        for (int a = 0; a < 3; a++) ac[a] += A * (v[a] + v[3 + a] + v[6 + a]) / 3.0;
    }
    if (area > 0) {
        for (int a = 0; a < 3; a++) e->centre[a] = ac[a] / area;
    } else {
        for (int a = 0; a < 3; a++) e->centre[a] = 0.5 * ((double)n->lo[a] + (double)n->hi[a]);
    }
    e->area = area;
    double r2 = 0;
    for (uint32_t s = n->first; s < n->first + n->count; s++) {
        const double *v = bvh->tri_verts + 9 * (size_t)s;
        double N[3], d[3][3], sum[3] = { 0, 0, 0 };
        tri_cross(v, N);
        for (int a = 0; a < 3; a++) N[a] *= 0.5; /* the area vector */
        for (int k = 0; k < 3; k++) {
            double dd = 0;
            for (int a = 0; a < 3; a++) {
                d[k][a] = v[3 * k + a] - e->centre[a];
                sum[a] += d[k][a];
                dd += d[k][a] * d[k][a];
            }
            if (dd > r2) r2 = dd;
        }
        for (int i = 0; i < 3; i++) {
            e->n1[i] += N[i];
            for (int j = 0; j < 3; j++) e->m[3 * i + j] += N[i] * sum[j] / 3.0;
            for (int j = 0; j < 3; j++)
                for (int k = j; k < 3; k++) {
                    double s2 = d[0][j] * d[0][k] + d[1][j] * d[1][k] + d[2][j] * d[2][k] +
                                sum[j] * sum[k];
                    e->t2[6 * i + SYM[j][k]] += N[i] * s2 / 12.0;
                }
        }
    }
    e->radius = sqrt(r2);
}

/* Combines two children into e, shifting their moments to e's centre:
 * with delta = child centre - centre, m += n1 delta^T, t2_ijk += m_ij delta_k + m_ik delta_j
 * + n1_i delta_j delta_k (the child's m before the shift). */
static void combine_expansion(const sdc_bvh_expansion *c0, const sdc_bvh_expansion *c1,
                              const sdc_bvh_node *n, sdc_bvh_expansion *e)
{
    memset(e, 0, sizeof *e);
    const sdc_bvh_expansion *ch[2] = { c0, c1 };
    e->area = c0->area + c1->area;
    if (e->area > 0) {
        for (int a = 0; a < 3; a++)
            e->centre[a] = (c0->area * c0->centre[a] + c1->area * c1->centre[a]) / e->area;
    } else {
        for (int a = 0; a < 3; a++) e->centre[a] = 0.5 * ((double)n->lo[a] + (double)n->hi[a]);
    }
    double r = 0;
    for (int q = 0; q < 2; q++) {
        const sdc_bvh_expansion *c = ch[q];
        double dl[3], dd = 0;
        for (int a = 0; a < 3; a++) {
            dl[a] = c->centre[a] - e->centre[a];
            dd += dl[a] * dl[a];
        }
        double rq = sqrt(dd) + c->radius;
        if (rq > r) r = rq;
        for (int i = 0; i < 3; i++) {
            e->n1[i] += c->n1[i];
            for (int j = 0; j < 3; j++) e->m[3 * i + j] += c->m[3 * i + j] + c->n1[i] * dl[j];
            for (int j = 0; j < 3; j++)
                for (int k = j; k < 3; k++)
                    e->t2[6 * i + SYM[j][k]] += c->t2[6 * i + SYM[j][k]] +
                                                c->m[3 * i + j] * dl[k] + c->m[3 * i + k] * dl[j] +
                                                c->n1[i] * dl[j] * dl[k];
        }
    }
    e->radius = r;
}

sdc_status sdc_bvh_prepare_winding(sdc_bvh *bvh)
{
    if (!bvh || !bvh->n_nodes) return SDC_ERR_INVALID;
    if (bvh->expansion) return SDC_OK;
    sdc_bvh_expansion *ex = sdc__big_alloc(bvh->n_nodes, sizeof *ex);
    if (!ex) return SDC_ERR_NOMEM;
    /* Children have higher indices than their parent: sweep backwards. */
    for (size_t i = bvh->n_nodes; i-- > 0;) {
        const sdc_bvh_node *n = &bvh->nodes[i];
        if (n->count) leaf_expansion(bvh, n, &ex[i]);
        else combine_expansion(&ex[n->first], &ex[n->first + 1], n, &ex[i]);
    }
    bvh->expansion = ex;
    return SDC_OK;
}

/* Second-order far field of a node, r = centre - p (see the header for the moments):
 *   omega ~ n1.r/|r|^3 + tr(m)/|r|^3 - 3 r.m.r/|r|^5
 *         + 1/2 [ -3/|r|^5 (2 sum_ik T_iik r_k + sum_i (sum_j T_ijj) r_i) + 15/|r|^7 T_ijk r_i r_j r_k ]
 * the Taylor expansion of the dipole kernel (x - p)/|x - p|^3 about the centre, integrated
 * against the node's area vectors. */
static double far_field(const sdc_bvh_expansion *e, const double r[3], double r2)
{
    double inv = 1.0 / sqrt(r2), inv2 = inv * inv;
    double inv3 = inv * inv2, inv5 = inv3 * inv2, inv7 = inv5 * inv2;
    const double *m = e->m, *t = e->t2;
    double o0 = e->n1[0] * r[0] + e->n1[1] * r[1] + e->n1[2] * r[2];
    double tr = m[0] + m[4] + m[8];
    double rmr = 0;
    for (int i = 0; i < 3; i++)
        rmr += r[i] * (m[3 * i] * r[0] + m[3 * i + 1] * r[1] + m[3 * i + 2] * r[2]);
    double s1 = 0, s2 = 0, s3 = 0;
    for (int i = 0; i < 3; i++) {
        const double *ti = t + 6 * i;
        /* sum_k T_iik r_k */
        s1 += ti[SYM[i][0]] * r[0] + ti[SYM[i][1]] * r[1] + ti[SYM[i][2]] * r[2];
        s2 += (ti[0] + ti[1] + ti[2]) * r[i];
        double q = ti[0] * r[0] * r[0] + ti[1] * r[1] * r[1] + ti[2] * r[2] * r[2] +
                   2 * (ti[3] * r[0] * r[1] + ti[4] * r[0] * r[2] + ti[5] * r[1] * r[2]);
        s3 += r[i] * q;
    }
    return o0 * inv3 + tr * inv3 - 3 * rmr * inv5 +
           0.5 * (-3 * inv5 * (2 * s1 + s2) + 15 * inv7 * s3);
}

double sdc_bvh_winding(const sdc_bvh *bvh, const double p[3], double beta)
{
    if (!bvh || !bvh->n_nodes || !bvh->expansion || !p) return NAN;
    if (!(beta > 0)) beta = 2;
    double b2 = beta * beta;
    uint32_t stack[2 * SDC_BVH_MAX_DEPTH + 4];
    size_t sp = 0;
    stack[sp++] = 0;
    double sum = 0;
    while (sp) {
        uint32_t ni = stack[--sp];
        const sdc_bvh_node *n = &bvh->nodes[ni];
        const sdc_bvh_expansion *e = &bvh->expansion[ni];
        double r[3] = { e->centre[0] - p[0], e->centre[1] - p[1], e->centre[2] - p[2] };
        double r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        if (r2 > b2 * e->radius * e->radius && isfinite(beta)) {
            sum += far_field(e, r, r2);
        } else if (n->count) {
            for (uint32_t s = n->first; s < n->first + n->count; s++) {
                const double *v = bvh->tri_verts + 9 * (size_t)s;
                sum += sdc_tri_solid_angle(p, v, v + 3, v + 6);
            }
        } else {
            stack[sp++] = n->first + 1;
            stack[sp++] = n->first;
        }
    }
    return sum / (4 * PI);
}

void sdc_bvh_options_default(sdc_bvh_options *o)
{
    if (!o) return;
    o->leaf_size = 4;
    o->sah_bins = 16;
}
