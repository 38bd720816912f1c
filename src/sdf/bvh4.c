/* 4-wide BVH collapsed from the binary one, with SIMD box and triangle filters.
 *
 * Legend: lane = one of a node's four children; ref = child reference (node index, or leaf:
 * SDC__BVH4_LEAF | first block << 4 | (blocks - 1)); lb = lower bound of the squared distance
 * from the query to anything below a lane; best = the reference squared distance of the best
 * triangle so far, sbest = sqrt(best). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdf/bvh4.h"
#include "core/big_alloc.h"

#if defined(__GNUC__) && defined(__x86_64__)
#define SDC__HAVE_X86 1
#include <immintrin.h>
#endif

/* ---- build -------------------------------------------------------------------------------- */

typedef struct collapse_ctx {
    const sdc_bvh *bvh;
    sdc__bvh4 *t;
} collapse_ctx;

static double node_half_area(const sdc_bvh_node *n)
{
    double e0 = (double)n->hi[0] - n->lo[0], e1 = (double)n->hi[1] - n->lo[1],
           e2 = (double)n->hi[2] - n->lo[2];
    return e0 * e1 + e1 * e2 + e2 * e0;
}

static uint32_t leaf_ref(collapse_ctx *x, const sdc_bvh_node *n)
{
    size_t first = x->t->n_blocks, nb = (n->count + 3) / 4;
    for (size_t b = 0; b < nb; b++) {
        sdc__tri4 *blk = &x->t->blocks[first + b];
        sdc__tri4_clear(blk);
        for (uint32_t l = 0; l < 4 && 4 * b + l < n->count; l++) {
            uint32_t s = n->first + (uint32_t)(4 * b) + l;
            sdc__tri4_set(blk, (int)l, x->bvh->tri_verts + 9 * (size_t)s, s);
        }
    }
    x->t->n_blocks += nb;
    return SDC__BVH4_LEAF | (uint32_t)first << 4 | (uint32_t)(nb - 1);
}

static void set_lane(sdc__bvh4_node *o, int l, const sdc_bvh_qnode *q)
{
    for (int k = 0; k < 9; k++) o->axis[k][l] = (double)q->axis[k];
    for (int r = 0; r < 3; r++) {
        o->lo[r][l] = (double)q->lo[r];
        o->hi[r][l] = (double)q->hi[r];
    }
}

/* Makes the 4-wide node for binary node b (internal, or the root leaf) and returns its index.
 * Recursion depth is bounded by the binary depth (<= SDC_BVH_MAX_DEPTH). */
static uint32_t collapse(collapse_ctx *x, uint32_t b)
{
    const sdc_bvh_node *bn = x->bvh->nodes;
    uint32_t idx = (uint32_t)x->t->n_nodes++;
    uint32_t lanes[4];
    int n = 0;
    if (bn[b].count) {
        lanes[n++] = b;
    } else {
        lanes[n++] = bn[b].first;
        lanes[n++] = bn[b].first + 1;
        /* Open the internal lane with the largest box until there are four (first wins ties). */
        while (n < 4) {
            int pick = -1;
            double area = -1;
            for (int i = 0; i < n; i++)
                if (!bn[lanes[i]].count && node_half_area(&bn[lanes[i]]) > area) {
                    area = node_half_area(&bn[lanes[i]]);
                    pick = i;
                }
            if (pick < 0) break;
            uint32_t c = bn[lanes[pick]].first;
            for (int i = n; i > pick + 1; i--) lanes[i] = lanes[i - 1];
            lanes[pick] = c;
            lanes[pick + 1] = c + 1;
            n++;
        }
    }
    sdc__bvh4_node *o = &x->t->nodes[idx];
    memset(o, 0, sizeof *o);
    o->count = (uint32_t)n;
    o->valid = (1u << n) - 1;
    for (int l = 0; l < n; l++) set_lane(o, l, &x->bvh->qnodes[lanes[l]]);
    /* The node array is allocated up front, so o stays valid across the recursion. */
    for (int l = 0; l < n; l++)
        o->child[l] = bn[lanes[l]].count ? leaf_ref(x, &bn[lanes[l]]) : collapse(x, lanes[l]);
    return idx;
}

sdc_status sdc__bvh4_build(sdc__bvh4 *t, const sdc_bvh *bvh, int simd)
{
    if (!t) return SDC_ERR_INVALID;
    memset(t, 0, sizeof *t);
    if (!bvh || !bvh->n_nodes || !bvh->qnodes || !bvh->tri_verts) return SDC_ERR_INVALID;
    size_t nb = 0, ni = 0;
    for (size_t i = 0; i < bvh->n_nodes; i++) {
        if (bvh->nodes[i].count) nb += (bvh->nodes[i].count + 3) / 4;
        else ni++;
    }
    if (nb >= (size_t)1 << 27) return SDC_ERR_RANGE;
    size_t nn = ni ? ni : 1;
    t->nodes = sdc__big_alloc(nn, sizeof *t->nodes);
    t->blocks = sdc__big_alloc(nb ? nb : 1, sizeof *t->blocks);
    if (!t->nodes || !t->blocks) {
        sdc__bvh4_free(t);
        return SDC_ERR_NOMEM;
    }
    collapse_ctx x = { bvh, t };
    collapse(&x, 0);
    sdc__bvh4_node *shrunk = realloc(t->nodes, t->n_nodes * sizeof *t->nodes);
    if (shrunk) t->nodes = shrunk;
    t->tri_verts = bvh->tri_verts;
    t->tri_index = bvh->tri_index;
    t->n_tris = bvh->n_tris;
    t->simd = simd != 0 && sdc__geom_have_avx2();
    return SDC_OK;
}

void sdc__bvh4_free(sdc__bvh4 *t)
{
    if (!t) return;
    free(t->nodes);
    free(t->blocks);
    memset(t, 0, sizeof *t);
}

/* ---- query -------------------------------------------------------------------------------- */

/* The float frames are orthonormal to ~1e-7, so box distances are shrunk by 1e-6 to stay lower
 * bounds (as in sdc_bvh_nearest; harmless for the axis-aligned lanes). */
#define SHRINK (1 - 1e-6)

static inline double vmax(double a, double b) { return a > b ? a : b; }

/* Lower bounds lb[l] of the four lanes; returns the lanes with lb <= best as bits. */
static inline unsigned box4_scalar(const sdc__bvh4_node *n, const double p[3], double best,
                                   double lb[4])
{
    unsigned mask = 0;
    for (int l = 0; l < 4; l++) {
        double e2 = 0;
        for (int r = 0; r < 3; r++) {
            double x = n->axis[3 * r][l] * p[0] + n->axis[3 * r + 1][l] * p[1] +
                       n->axis[3 * r + 2][l] * p[2];
            double d = vmax(vmax(n->lo[r][l] - x, x - n->hi[r][l]), 0.0);
            e2 = r ? e2 + d * d : d * d;
        }
        lb[l] = e2 * SHRINK;
        mask |= (unsigned)(lb[l] <= best) << l;
    }
    return mask;
}

static inline unsigned tri4_scalar(const sdc__tri4 *b, const double p[3], double sbest,
                                   double d2f[4])
{
    return sdc__tri4_dist2_scalar(b, p, sbest, d2f);
}

#ifdef SDC__HAVE_X86
__attribute__((target("avx2,fma"), always_inline))
static inline unsigned box4_avx2(const sdc__bvh4_node *n, const double p[3], double best,
                                 double lb[4])
{
    __m256d p0 = _mm256_set1_pd(p[0]), p1 = _mm256_set1_pd(p[1]), p2 = _mm256_set1_pd(p[2]);
    __m256d zero = _mm256_setzero_pd(), e2 = zero;
    for (int r = 0; r < 3; r++) {
        __m256d x = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(n->axis[3 * r]), p0),
                                                _mm256_mul_pd(_mm256_loadu_pd(n->axis[3 * r + 1]), p1)),
                                  _mm256_mul_pd(_mm256_loadu_pd(n->axis[3 * r + 2]), p2));
        __m256d lo = _mm256_loadu_pd(n->lo[r]), hi = _mm256_loadu_pd(n->hi[r]);
        __m256d d = _mm256_max_pd(_mm256_max_pd(_mm256_sub_pd(lo, x), _mm256_sub_pd(x, hi)), zero);
        e2 = r ? _mm256_add_pd(e2, _mm256_mul_pd(d, d)) : _mm256_mul_pd(d, d);
    }
    __m256d b = _mm256_mul_pd(e2, _mm256_set1_pd(SHRINK));
    _mm256_storeu_pd(lb, b);
    return (unsigned)_mm256_movemask_pd(_mm256_cmp_pd(b, _mm256_set1_pd(best), _CMP_LE_OQ));
}

__attribute__((target("avx2,fma"), always_inline))
static inline unsigned tri4_avx2(const sdc__tri4 *b, const double p[3], double sbest,
                                 double d2f[4])
{
    return sdc__tri4_dist2_avx2(b, p, sbest, d2f);
}
#endif

typedef unsigned (*box4_fn)(const sdc__bvh4_node *, const double *, double, double *);

static inline int lowest_bit(unsigned m)
{
#ifdef __GNUC__
    return __builtin_ctz(m);
#else
    int l = 0;
    while (!(m >> l & 1)) l++;
    return l;
#endif
}
typedef unsigned (*tri4_fn)(const sdc__tri4 *, const double *, double, double *);

/* The traversal, instantiated once per kernel pair (box4 and tri4 are constants after
 * inlining). Ordered depth-first: lanes whose bound is <= best are pushed farthest first, so
 * the nearest is opened next; popped entries whose bound has fallen behind best are dropped.
 * Bounds equal to best are kept so the lowest index wins ties, as in sdc_bvh_nearest. */
__attribute__((always_inline))
static inline void nearest_impl(const sdc__bvh4 *t, const double p[3], uint32_t hint,
                                double bound2, uint32_t *slot, double *dist2, box4_fn box4,
                                tri4_fn tri4)
{
    const double *tv = t->tri_verts;
    /* best starts at the bound with no triangle: a triangle at exactly the bound still wins
       (d2 == best, index < UINT32_MAX), so the cut-off search misses nothing within it */
    double best = bound2;
    uint32_t bslot = UINT32_MAX, bidx = UINT32_MAX;
    if (hint < t->n_tris) {
        const double *v = tv + 9 * (size_t)hint;
        double d2 = sdc_tri_closest_point(p, v, v + 3, v + 6, NULL);
        if (d2 <= bound2) {
            best = d2;
            bslot = hint;
            bidx = t->tri_index[hint];
        }
    }
    double sbest = sqrt(best);
    uint32_t stack[4 * SDC_BVH_MAX_DEPTH + 8];
    double sdist[4 * SDC_BVH_MAX_DEPTH + 8];
    size_t sp = 0;
    stack[sp] = 0;
    sdist[sp++] = 0;
    while (sp) {
        sp--;
        if (sdist[sp] > best) continue;
        uint32_t ref = stack[sp];
        if (ref & SDC__BVH4_LEAF) {
            uint32_t first = (ref & ~SDC__BVH4_LEAF) >> 4, nb = (ref & 15) + 1;
            for (uint32_t k = 0; k < nb; k++) {
                const sdc__tri4 *blk = &t->blocks[first + k];
                double d2f[4];
                unsigned mask = tri4(blk, p, sbest, d2f);
                while (mask) {
                    uint32_t s = blk->slot[lowest_bit(mask)];
                    mask &= mask - 1;
                    if (s == bslot) continue;
                    const double *v = tv + 9 * (size_t)s;
                    double d2 = sdc_tri_closest_point(p, v, v + 3, v + 6, NULL);
                    uint32_t idx = t->tri_index[s];
                    if (d2 < best || (d2 == best && idx < bidx)) {
                        best = d2;
                        sbest = sqrt(best);
                        bslot = s;
                        bidx = idx;
                    }
                }
            }
            continue;
        }
        const sdc__bvh4_node *n = &t->nodes[ref];
        double lb[4];
        /* Kept lanes are inserted above the entries pushed so far for this node, farthest
         * at the bottom, so the nearest is popped next. */
        unsigned mask = box4(n, p, best, lb) & n->valid;
        size_t base = sp;
        while (mask) {
            int l = lowest_bit(mask);
            mask &= mask - 1;
            size_t i = sp++;
            while (i > base && sdist[i - 1] < lb[l]) {
                stack[i] = stack[i - 1];
                sdist[i] = sdist[i - 1];
                i--;
            }
            stack[i] = n->child[l];
            sdist[i] = lb[l];
        }
    }
    *slot = bslot;
    *dist2 = best;
}

static void nearest_scalar(const sdc__bvh4 *t, const double p[3], uint32_t hint, double bound2,
                           uint32_t *slot, double *dist2)
{
    nearest_impl(t, p, hint, bound2, slot, dist2, box4_scalar, tri4_scalar);
}

#ifdef SDC__HAVE_X86
__attribute__((target("avx2,fma")))
static void nearest_avx2(const sdc__bvh4 *t, const double p[3], uint32_t hint, double bound2,
                         uint32_t *slot, double *dist2)
{
    nearest_impl(t, p, hint, bound2, slot, dist2, box4_avx2, tri4_avx2);
}
#endif

void sdc__bvh4_nearest_within(const sdc__bvh4 *t, const double p[3], uint32_t hint,
                              double bound2, uint32_t *slot, double *dist2)
{
#ifdef SDC__HAVE_X86
    if (t->simd) {
        nearest_avx2(t, p, hint, bound2, slot, dist2);
        return;
    }
#endif
    nearest_scalar(t, p, hint, bound2, slot, dist2);
}

void sdc__bvh4_nearest(const sdc__bvh4 *t, const double p[3], uint32_t hint, uint32_t *slot,
                       double *dist2)
{
    sdc__bvh4_nearest_within(t, p, hint, INFINITY, slot, dist2);
}
