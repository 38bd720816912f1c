/* k-d tree over points: median split on the widest axis, nearest-neighbour queries.
 *
 * Legend: n points, slot = position in the tree's point order (pts, index). Leaves hold at
 * most LEAF points; a node's points are a contiguous slot range. The order is a total order
 * (coordinate, then original index), so the build is deterministic. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/geom.h"
#include "core/diag.h"

#define LEAF 8
#define KD_MAX_DEPTH 64

typedef struct kd_build {
    const double *src;
    uint32_t *order;
    sdc_kdtree_node *nodes;
    size_t n_nodes;
} kd_build;

static inline int kd_less(const double *src, uint32_t a, uint32_t b, int axis)
{
    double x = src[3 * (size_t)a + axis], y = src[3 * (size_t)b + axis];
    return x < y || (x == y && a < b);
}

/* Quickselect: puts the k-th smallest (by kd_less) of o[0, n) at position k, smaller ones
 * before it and larger after. Pivot = median of three, deterministic. */
static void kd_select(const double *src, uint32_t *o, size_t n, size_t k, int axis)
{
    size_t lo = 0, hi = n - 1;
    while (hi > lo) {
        size_t mid = lo + (hi - lo) / 2;
        /* Order o[lo], o[mid], o[hi]; the median goes to hi as the pivot. */
        if (kd_less(src, o[mid], o[lo], axis)) { uint32_t t = o[mid]; o[mid] = o[lo]; o[lo] = t; }
        if (kd_less(src, o[hi], o[lo], axis)) { uint32_t t = o[hi]; o[hi] = o[lo]; o[lo] = t; }
        if (kd_less(src, o[mid], o[hi], axis)) { uint32_t t = o[mid]; o[mid] = o[hi]; o[hi] = t; }
        uint32_t piv = o[hi];
        size_t st = lo;
        for (size_t i = lo; i < hi; i++)
            if (kd_less(src, o[i], piv, axis)) {
                uint32_t t = o[i];
                o[i] = o[st];
                o[st] = t;
                st++;
            }
        o[hi] = o[st];
        o[st] = piv;
        if (st == k) return;
        if (k < st) hi = st - 1;
        else lo = st + 1;
    }
}

sdc_status sdc_kdtree_build(sdc_kdtree *t, const double *pts, size_t n)
{
    if (!t) return SDC_ERR_INVALID;
    memset(t, 0, sizeof *t);
    if (!pts || n == 0) return SDC_ERR_INVALID;
    if (n >= UINT32_MAX / 2) return SDC_ERR_RANGE;
    for (size_t i = 0; i < 3 * n; i++)
        if (!isfinite(pts[i])) return SDC_ERR_NUMERIC;
    /* Leaves of a split node hold at least LEAF / 2 points, so there are at most n / 4 of
     * them and fewer than n / 2 + 1 nodes. */
    size_t cap = n / 2 + 3;
    kd_build b;
    b.src = pts;
    b.order = malloc(n * sizeof *b.order);
    b.nodes = malloc(cap * sizeof *b.nodes);
    t->pts = malloc(3 * n * sizeof(double));
    t->index = malloc(n * sizeof(uint32_t));
    if (!b.order || !b.nodes || !t->pts || !t->index) {
        free(b.order);
        free(b.nodes);
        sdc_kdtree_free(t);
        return SDC_ERR_NOMEM;
    }
    for (size_t i = 0; i < n; i++) b.order[i] = (uint32_t)i;
    typedef struct { size_t node, s, e; } task;
    task stack[2 * KD_MAX_DEPTH + 4];
    size_t sp = 0;
    b.n_nodes = 1;
    stack[sp++] = (task){ 0, 0, n };
    while (sp) {
        task tk = stack[--sp];
        sdc_kdtree_node *nd = &b.nodes[tk.node];
        size_t m = tk.e - tk.s;
        if (m <= LEAF) {
            nd->first = (uint32_t)tk.s;
            nd->count = (uint32_t)m;
            nd->axis = 0;
            nd->split = 0;
            continue;
        }
        double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
        for (size_t i = tk.s; i < tk.e; i++)
            for (int a = 0; a < 3; a++) {
                double x = pts[3 * (size_t)b.order[i] + a];
                if (x < lo[a]) lo[a] = x;
                if (x > hi[a]) hi[a] = x;
            }
        int axis = 0;
        for (int a = 1; a < 3; a++)
            if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
        /* Median split: left gets [s, s+m/2), right the rest; split = the right's minimum.
         * Halving keeps the depth at log2(n / LEAF) + 1 < KD_MAX_DEPTH. */
        size_t half = m / 2;
        kd_select(pts, b.order + tk.s, m, half, axis);
        nd->axis = axis;
        nd->split = pts[3 * (size_t)b.order[tk.s + half] + axis];
        nd->count = 0;
        size_t l = b.n_nodes;
        b.n_nodes += 2;
        nd->first = (uint32_t)l;
        stack[sp++] = (task){ l + 1, tk.s + half, tk.e };
        stack[sp++] = (task){ l, tk.s, tk.s + half };
    }
    for (size_t s = 0; s < n; s++) {
        t->index[s] = b.order[s];
        memcpy(t->pts + 3 * s, pts + 3 * (size_t)b.order[s], 3 * sizeof(double));
    }
    free(b.order);
    t->nodes = b.nodes;
    t->n_nodes = b.n_nodes;
    t->n = n;
    return SDC_OK;
}

void sdc_kdtree_free(sdc_kdtree *t)
{
    if (!t) return;
    free(t->nodes);
    free(t->pts);
    free(t->index);
    memset(t, 0, sizeof *t);
}

int sdc_kdtree_nearest(const sdc_kdtree *t, const double q[3], double max_dist, size_t *idx,
                       double *dist2)
{
    if (!t || !t->n_nodes || !q || isnan(max_dist)) return 0;
    double best = max_dist >= 0 ? max_dist * max_dist : -1;
    uint32_t bidx = UINT32_MAX;
    /* Each pending entry keeps a lower bound of its region's squared distance: the squared
     * distance to the splitting planes crossed to reach it (one per axis, the largest). */
    typedef struct { uint32_t node; double off[3]; double d2; } entry;
    entry stack[2 * KD_MAX_DEPTH + 4];
    size_t sp = 0;
    stack[sp++] = (entry){ 0, { 0, 0, 0 }, 0 };
    while (sp) {
        entry en = stack[--sp];
        if (en.d2 > best) continue;
        const sdc_kdtree_node *nd = &t->nodes[en.node];
        if (nd->count) {
            for (uint32_t s = nd->first; s < nd->first + nd->count; s++) {
                const double *x = t->pts + 3 * (size_t)s;
                double dx = x[0] - q[0], dy = x[1] - q[1], dz = x[2] - q[2];
                double d2 = dx * dx + dy * dy + dz * dz;
                if (d2 < best || (d2 == best && t->index[s] < bidx)) {
                    best = d2;
                    bidx = t->index[s];
                }
            }
            continue;
        }
        int a = nd->axis;
        double diff = q[a] - nd->split;
        uint32_t near = diff < 0 ? nd->first : nd->first + 1;
        uint32_t far = diff < 0 ? nd->first + 1 : nd->first;
        /* The far side: replace this axis' offset by the distance to the plane. Points equal
         * to the split may lie on either side, so the bound uses >= via d2 <= best. */
        entry ef = en;
        ef.node = far;
        ef.d2 = en.d2 - en.off[a] * en.off[a] + diff * diff;
        ef.off[a] = diff;
        if (ef.d2 <= best) stack[sp++] = ef;
        en.node = near;
        stack[sp++] = en;
    }
    if (bidx == UINT32_MAX) return 0;
    if (idx) *idx = bidx;
    if (dist2) *dist2 = best;
    return 1;
}

sdc_status sdc_kdtree_nearest_many(const sdc_kdtree *t, const double *q, size_t nq,
                                   double max_dist, int threads, size_t *idx, double *dist2)
{
    if (!t || !t->n_nodes || (nq && !q) || isnan(max_dist)) return SDC_ERR_INVALID;
    if (threads < 1) threads = 1;
    long long n = (long long)nq;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256)
    for (long long i = 0; i < n; i++) {
        size_t k;
        double d2;
        int found = sdc_kdtree_nearest(t, q + 3 * (size_t)i, max_dist, &k, &d2);
        if (idx) idx[i] = found ? k : SIZE_MAX;
        if (dist2) dist2[i] = found ? d2 : INFINITY;
    }
    return SDC_OK;
}
