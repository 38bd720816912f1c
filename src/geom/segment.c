/* Segments against triangles: the crossing test, triangles in a box, segment queries on the
 * BVH (sdc/geom.h). Used for NDC's ground-truth Hermite data (src/ndc/targets.c).
 *
 * Legend: p, q segment endpoints, d = q - p; (a, b, c) a triangle; slot = a triangle's position
 * in the BVH's leaf order. */
#include <math.h>
#include <string.h>
#include "sdc/geom.h"

/* 1 if u < v lexicographically. */
static int lex_less(const double u[3], const double v[3])
{
    if (u[0] != v[0]) return u[0] < v[0];
    if (u[1] != v[1]) return u[1] < v[1];
    return u[2] < v[2];
}

/* d . ((u - p) x (v - p)), computed with (u, v) in lexicographic order and negated when
 * swapped, so the value for (v, u) is exactly minus the value for (u, v). */
static double edge_det(const double p[3], const double d[3], const double u[3], const double v[3])
{
    int swap = lex_less(v, u);
    const double *s = swap ? v : u, *e = swap ? u : v;
    double x[3] = { s[0] - p[0], s[1] - p[1], s[2] - p[2] };
    double y[3] = { e[0] - p[0], e[1] - p[1], e[2] - p[2] };
    double w = d[0] * (x[1] * y[2] - x[2] * y[1]) + d[1] * (x[2] * y[0] - x[0] * y[2]) +
               d[2] * (x[0] * y[1] - x[1] * y[0]);
    return swap ? -w : w;
}

int sdc_tri_segment_intersect(const double p[3], const double q[3], const double a[3],
                              const double b[3], const double c[3], sdc_tri_segment_hit *out)
{
    double d[3] = { q[0] - p[0], q[1] - p[1], q[2] - p[2] };
    if (d[0] == 0 && d[1] == 0 && d[2] == 0) return 0;
    /* The line p + t d meets the plane inside the triangle iff the three edge determinants
     * share a sign; their sum is d . n with n = (b - a) x (c - a), and each divided by the sum
     * is the barycentric coordinate of the vertex opposite its edge. */
    double wa = edge_det(p, d, b, c), wb = edge_det(p, d, c, a), wc = edge_det(p, d, a, b);
    int pos = wa >= 0 && wb >= 0 && wc >= 0, neg = wa <= 0 && wb <= 0 && wc <= 0;
    if (!pos && !neg) return 0;
    double W = wa + wb + wc;
    if (W == 0 || !isfinite(W)) return 0; /* parallel to the plane, or a degenerate triangle */
    /* The closed segment must reach the plane: signed heights of p and q above it. */
    double e1[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] };
    double e2[3] = { c[0] - a[0], c[1] - a[1], c[2] - a[2] };
    double n[3] = { e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                    e1[0] * e2[1] - e1[1] * e2[0] };
    double hp = n[0] * (p[0] - a[0]) + n[1] * (p[1] - a[1]) + n[2] * (p[2] - a[2]);
    double hq = n[0] * (q[0] - a[0]) + n[1] * (q[1] - a[1]) + n[2] * (q[2] - a[2]);
    if ((hp > 0 && hq > 0) || (hp < 0 && hq < 0) || hp == hq) return 0;
    if (out) {
        double t = hp / (hp - hq);
        if (t < 0) t = 0;
        if (t > 1) t = 1;
        out->t = t;
        for (int k = 0; k < 3; k++) out->point[k] = d[k] == 0 ? p[k] : p[k] + t * d[k];
        out->bary[0] = wa / W;
        out->bary[1] = wb / W;
        out->bary[2] = wc / W;
    }
    return 1;
}

/* The closed boxes [lo, hi] and [blo, bhi] (float, rounded outward) meet. */
static int box_meets(const double lo[3], const double hi[3], const float blo[3],
                     const float bhi[3])
{
    for (int k = 0; k < 3; k++)
        if (hi[k] < (double)blo[k] || lo[k] > (double)bhi[k]) return 0;
    return 1;
}

/* The triangle at slot s has a bounding box meeting [lo, hi]. */
static int tri_meets(const sdc_bvh *bvh, uint32_t s, const double lo[3], const double hi[3])
{
    const double *v = bvh->tri_verts + 9 * (size_t)s;
    for (int k = 0; k < 3; k++) {
        double mn = fmin(fmin(v[k], v[3 + k]), v[6 + k]), mx = fmax(fmax(v[k], v[3 + k]), v[6 + k]);
        if (hi[k] < mn || lo[k] > mx) return 0;
    }
    return 1;
}

/* Calls visit(ctx, s) for every slot s whose triangle's bounding box meets [lo, hi], in the
 * order of a depth-first walk that takes the first child first (the order both queries below
 * report in). */
static void walk_box(const sdc_bvh *bvh, const double lo[3], const double hi[3],
                     void (*visit)(void *ctx, uint32_t s), void *ctx)
{
    uint32_t stack[2 * SDC_BVH_MAX_DEPTH + 4];
    size_t sp = 0;
    stack[sp++] = 0;
    while (sp) {
        const sdc_bvh_node *n = &bvh->nodes[stack[--sp]];
        if (!box_meets(lo, hi, n->lo, n->hi)) continue;
        if (!n->count) {
            stack[sp++] = n->first + 1;
            stack[sp++] = n->first;
            continue;
        }
        for (uint32_t s = n->first, e = n->first + n->count; s < e; s++)
            if (tri_meets(bvh, s, lo, hi)) visit(ctx, s);
    }
}

typedef struct box_query { uint32_t *slots; size_t cap, count; } box_query;

static void box_visit(void *ctx, uint32_t s)
{
    box_query *b = ctx;
    if (b->count < b->cap) b->slots[b->count] = s;
    b->count++;
}

size_t sdc_bvh_box_triangles(const sdc_bvh *bvh, const double lo[3], const double hi[3],
                             uint32_t *slots, size_t cap)
{
    if (!bvh || !bvh->n_nodes || !lo || !hi) return 0;
    box_query b = { slots, cap, 0 };
    walk_box(bvh, lo, hi, box_visit, &b);
    return b.count;
}

/* Order of segment hits: by t, then by triangle index. */
static int hit_before(const sdc_bvh_segment_hit *x, const sdc_bvh_segment_hit *y)
{
    return x->hit.t < y->hit.t || (x->hit.t == y->hit.t && x->tri < y->tri);
}

typedef struct segment_query {
    const sdc_bvh *bvh;
    const double *p, *q;
    sdc_bvh_segment_hit *hits;
    size_t cap, count;
} segment_query;

static void segment_visit(void *ctx, uint32_t s)
{
    segment_query *sq = ctx;
    const double *v = sq->bvh->tri_verts + 9 * (size_t)s;
    sdc_bvh_segment_hit h;
    if (!sdc_tri_segment_intersect(sq->p, sq->q, v, v + 3, v + 6, &h.hit)) return;
    h.tri = sq->bvh->tri_index[s];
    h.slot = s;
    sq->count++;
    /* keep the first cap hits of the order: insertion into the sorted prefix */
    size_t cap = sq->cap, n_kept = sq->count - 1 < cap ? sq->count - 1 : cap;
    size_t pos = n_kept;
    while (pos > 0 && hit_before(&h, &sq->hits[pos - 1])) pos--;
    if (pos >= cap) return;
    size_t last = n_kept < cap ? n_kept : cap - 1;
    memmove(sq->hits + pos + 1, sq->hits + pos, (last - pos) * sizeof *sq->hits);
    sq->hits[pos] = h;
}

size_t sdc_bvh_segment_hits(const sdc_bvh *bvh, const double p[3], const double q[3],
                            sdc_bvh_segment_hit *hits, size_t cap)
{
    if (!bvh || !bvh->n_nodes || !p || !q) return 0;
    double lo[3], hi[3];
    for (int k = 0; k < 3; k++) lo[k] = fmin(p[k], q[k]), hi[k] = fmax(p[k], q[k]);
    segment_query sq = { bvh, p, q, hits, cap, 0 };
    walk_box(bvh, lo, hi, segment_visit, &sq);
    return sq.count;
}
