/* Marching Cubes 33 (Lewiner et al. 2003) over an sdc_grid, as count / scan / fill passes.
 *
 * Legend: grid nodes (i, j, k), k fastest; a node row is (i, j) with its nz nodes, a cell row
 * (i, j) the nz-1 cells between node rows (i, j), (i, j+1), (i+1, j), (i+1, j+1). W is the
 * number of 64-bit words per row of sign bits. The cell frame of mc_tables.h has x = k, y = j,
 * z = i.
 *
 * Passes (each parallel over rows, owner-computes, so the output is the same for any thread
 * count and no atomics are needed):
 *  1. sign bits: bit k of row (i, j) is set when node (i, j, k) is strictly above the level;
 *  2. count: per node row the crossed grid edges it owns (edges to +i, +j, +k of its nodes),
 *     per cell row the triangles and interior vertices; active cells are found with word
 *     operations on the four node rows' bits, so rows without a sign change cost a few ops;
 *  3. exclusive scan of the counts (serial, one entry per row);
 *  4. fill: each row writes its vertices and triangles at its scanned offsets.
 * Vertex order: node rows in (i, j) order; within a row the crossed +i edges, then +j, then
 * +k edges, each by k, then the interior vertices of cell row (i, j) by k. A vertex's index
 * follows from its edge's position with a popcount over the row's crossing mask: no hashing. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#ifdef _OPENMP
#include <omp.h>
#endif
#include "sdc/mc.h"
#include "core/diag.h"
#include "core/bits.h"
#include "mc/mc_tables.h"
#include "mc/mc_internal.h"

/* FLT_EPSILON of Lewiner's code as skimage runs it: numpy's spacing(1.0), i.e. 2^-52. */
#define MC_EPS 2.220446049250313e-16

typedef struct mc_ctx {
    const float *v;
    size_t nx, ny, nz, W;
    float level;
    double dlevel;
    int compat;
    const uint64_t *bits;     /* sign bits, nx*ny*W words */
    size_t coff[8];           /* corner offsets in values from the cell's corner 0 */
    /* per cube edge: the owning node row (di, dj), +dk for the node, and the axis 0=i 1=j 2=k */
    unsigned char edi[12], edj[12], edk[12], eax[12];
} mc_ctx;


/* Sign bits of one row of n values: bit k of out[k / 64] is set when p[k] > level; bits past n
 * are zero. Returns 0 if no bit is set, 1 if all n are, 2 otherwise. The SSE2 path (baseline
 * on x86-64) compares 16 values per step; simd = 0 forces the scalar path (tests compare them). */
int sdc__mc_sign_bits(const float *p, size_t n, float level, uint64_t *out, int simd)
{
    size_t W = (n + 63) / 64, ones = 0;
    for (size_t w = 0; w < W; w++) {
        size_t lo = w * 64, hi = lo + 64 < n ? lo + 64 : n, k = lo;
        uint64_t m = 0;
#if defined(__SSE2__)
        if (simd) {
            __m128 lv = _mm_set1_ps(level);
            for (; k + 16 <= hi; k += 16) {
                uint64_t b0 = (uint64_t)_mm_movemask_ps(_mm_cmpgt_ps(_mm_loadu_ps(p + k), lv));
                uint64_t b1 = (uint64_t)_mm_movemask_ps(_mm_cmpgt_ps(_mm_loadu_ps(p + k + 4), lv));
                uint64_t b2 = (uint64_t)_mm_movemask_ps(_mm_cmpgt_ps(_mm_loadu_ps(p + k + 8), lv));
                uint64_t b3 = (uint64_t)_mm_movemask_ps(_mm_cmpgt_ps(_mm_loadu_ps(p + k + 12), lv));
                m |= (b0 | b1 << 4 | b2 << 8 | b3 << 12) << (k - lo);
            }
        }
#else
        (void)simd;
#endif
        for (; k < hi; k++) m |= (uint64_t)(p[k] > level) << (k - lo);
        out[w] = m;
        ones += m ? (size_t)sdc__popcount64(m) : 0;
    }
    return ones == 0 ? 0 : ones == n ? 1 : 2;
}

/* Lewiner's face test: is the face's pair of corners named by the sign of f joined? With
 * f > 0 the question is "are the positive corners joined", with f < 0 "are the non-positive
 * corners joined". The asymptotic decider: the diagonal pair containing A is joined iff
 * A*C - B*D > 0, whatever the sign of A; |A*C - B*D| < MC_EPS counts as the positive corners
 * joined. skimage evaluates sign(f)*A*(AC - BD) >= 0, which answers "yes" for both questions
 * when A equals the level exactly; compat keeps that, otherwise such a face gets the
 * decider's answer (positive corners joined) from both cells that share it. */
static int face_test(const double *v, int f, int compat)
{
    const unsigned char *c = sdc__mc_face_corners[f < 0 ? -f : f];
    double A = v[c[0]], B = v[c[1]], C = v[c[2]], D = v[c[3]];
    double acbd = A * C - B * D;
    if (acbd > -MC_EPS && acbd < MC_EPS) return f > 0;
    double p = A * acbd;
    if (compat && f < 0) return p <= 0;
    int posjoined = p >= 0;
    return f > 0 ? posjoined : !posjoined;
}

/* Lewiner's interior test on a plane section of the trilinear interpolant: the planes across
 * z at the extremum of the section's A*C - B*D (test 1, cases 4 and 10), or the plane
 * perpendicular to edge test-2 through that edge's crossing (A = 0 there). Returns s > 0
 * unless the section shows the positive region passing through, then s < 0. As in skimage,
 * the two ambiguous section patterns that do not return early answer 0. */
static int interior_test(const double *v, int test, int s)
{
    double At, Bt, Ct, Dt;
    if (test == 1) {
        double a = (v[4] - v[0]) * (v[6] - v[2]) - (v[7] - v[3]) * (v[5] - v[1]);
        double b = v[2] * (v[4] - v[0]) + v[0] * (v[6] - v[2]) - v[1] * (v[7] - v[3]) -
                   v[3] * (v[5] - v[1]);
        double t = -b / (2 * a + MC_EPS);
        if (t < 0 || t > 1) return s > 0;
        At = v[0] + (v[4] - v[0]) * t;
        Bt = v[3] + (v[7] - v[3]) * t;
        Ct = v[2] + (v[6] - v[2]) * t;
        Dt = v[1] + (v[5] - v[1]) * t;
    } else {
        int e = test - 2;
        const unsigned char *ec = sdc__mc_edge_corners[e];
        const unsigned char (*sec)[2] = sdc__mc_section[e];
        double t = v[ec[0]] / (v[ec[0]] - v[ec[1]] + MC_EPS);
        At = 0;
        Bt = v[sec[0][0]] + (v[sec[0][1]] - v[sec[0][0]]) * t;
        Ct = v[sec[1][0]] + (v[sec[1][1]] - v[sec[1][0]]) * t;
        Dt = v[sec[2][0]] + (v[sec[2][1]] - v[sec[2][0]]) * t;
    }
    int pat = (At >= 0) | (Bt >= 0) << 1 | (Ct >= 0) << 2 | (Dt >= 0) << 3;
    switch (pat) {
    case 5:
        if (At * Ct - Bt * Dt < MC_EPS) return s > 0;
        return 0;
    case 10:
        if (At * Ct - Bt * Dt >= MC_EPS) return s > 0;
        return 0;
    case 7: case 11: case 13: case 14: case 15:
        return s < 0;
    default:
        return s > 0;
    }
}

/* The tiling of a cell: sets *tri (first triangle) and returns the triangle count; *center
 * says whether the interior vertex is used. base is the value index of the cell's corner 0. */
static inline int cell_tiling(const mc_ctx *c, unsigned idx, size_t base, int *ambiguous,
                              const unsigned char (**tri)[3], int *center)
{
    const sdc__mc_config *cfg = &sdc__mc_configs[idx];
    const sdc__mc_state *st = &sdc__mc_states[cfg->state0];
    int o = 0;
    *ambiguous = 0;
    if (cfg->nfaces || st->test) {
        double v[8];
        for (int q = 0; q < 8; q++) v[q] = (double)c->v[base + c->coff[q]] - c->dlevel;
        unsigned b = 0;
        for (int f = 0; f < cfg->nfaces; f++) b |= (unsigned)face_test(v, cfg->faces[f], c->compat) << f;
        st = &sdc__mc_states[cfg->state0 + b];
        if (st->test) o = interior_test(v, st->test, st->s) ? 0 : 1;
        *ambiguous = 1;
        if (c->compat && st->impossible) {
            *tri = sdc__mc_tris;
            *center = 0;
            return 0;
        }
    }
    *tri = sdc__mc_tris + st->off[o];
    *center = (st->center >> o) & 1;
    return st->n[o];
}

/* Bits k and k+1 of a row. */
static inline unsigned pair_bits(const uint64_t *r, size_t k)
{
    size_t w = k >> 6;
    unsigned s = (unsigned)(k & 63);
    if (s < 63) return (unsigned)(r[w] >> s) & 3u;
    return (unsigned)(r[w] >> 63) | (unsigned)(r[w + 1] & 1) << 1;
}

/* Active cells of cell row (i, j): cells whose 8 corners are not all on one side. */
static void active_cells(const mc_ctx *c, size_t i, size_t j, uint64_t *act)
{
    size_t W = c->W, ny = c->ny;
    const uint64_t *r00 = c->bits + (i * ny + j) * W, *r01 = r00 + W;
    const uint64_t *r10 = r00 + ny * W, *r11 = r10 + W;
    size_t ncell = c->nz - 1;
    for (size_t w = 0; w < W; w++) {
        uint64_t a0 = r00[w] & r01[w] & r10[w] & r11[w];
        uint64_t o0 = r00[w] | r01[w] | r10[w] | r11[w];
        uint64_t a1 = 0, o1 = 0;
        if (w + 1 < W) {
            a1 = r00[w + 1] & r01[w + 1] & r10[w + 1] & r11[w + 1];
            o1 = r00[w + 1] | r01[w + 1] | r10[w + 1] | r11[w + 1];
        }
        uint64_t allone = a0 & (a0 >> 1 | a1 << 63);
        uint64_t allzero = ~o0 & ~(o0 >> 1 | o1 << 63);
        uint64_t m = ~(allone | allzero);
        size_t lo = w * 64;
        if (lo + 64 > ncell) m &= ncell > lo ? (~(uint64_t)0 >> (64 - (ncell - lo))) : 0;
        act[w] = m;
    }
}

static inline unsigned cube_index(const mc_ctx *c, size_t i, size_t j, size_t k)
{
    size_t W = c->W, ny = c->ny;
    const uint64_t *r00 = c->bits + (i * ny + j) * W, *r01 = r00 + W;
    const uint64_t *r10 = r00 + ny * W, *r11 = r10 + W;
    unsigned p00 = pair_bits(r00, k), p01 = pair_bits(r01, k);
    unsigned p10 = pair_bits(r10, k), p11 = pair_bits(r11, k);
    return p00 | (p01 & 1) << 3 | (p01 >> 1) << 2 | p10 << 4 | (p11 & 1) << 7 | (p11 >> 1) << 6;
}

/* Crossing masks of node row (i, j) for axis a (0: +i, 1: +j, 2: +k). */
static void edge_mask(const mc_ctx *c, size_t i, size_t j, int a, uint64_t *m)
{
    size_t W = c->W;
    const uint64_t *r = c->bits + (i * c->ny + j) * W;
    if (a == 0 || a == 1) {
        int has = a == 0 ? i + 1 < c->nx : j + 1 < c->ny;
        const uint64_t *s = r + (a == 0 ? c->ny * W : W);
        for (size_t w = 0; w < W; w++) m[w] = has ? r[w] ^ s[w] : 0;
        return;
    }
    size_t ne = c->nz - 1;
    for (size_t w = 0; w < W; w++) {
        uint64_t nxt = w + 1 < W ? r[w + 1] : 0;
        uint64_t x = r[w] ^ (r[w] >> 1 | nxt << 63);
        size_t lo = w * 64;
        if (lo + 64 > ne) x &= ne > lo ? (~(uint64_t)0 >> (64 - (ne - lo))) : 0;
        m[w] = x;
    }
}

static size_t mask_count(const uint64_t *m, size_t W)
{
    size_t n = 0;
    for (size_t w = 0; w < W; w++) n += m[w] ? (size_t)sdc__popcount64(m[w]) : 0;
    return n;
}

/* True when node rows (i, j), (i+1, j), (i, j+1), (i+1, j+1) (those inside the grid) are all
 * below or all above the level: then row (i, j) owns no crossed edge and its cells are empty. */
static int uniform_block(const unsigned char *rs, size_t nx, size_t ny, size_t i, size_t j)
{
    unsigned char s = rs[i * ny + j];
    if (s == 2) return 0;
    if (i + 1 < nx && rs[(i + 1) * ny + j] != s) return 0;
    if (j + 1 < ny && rs[i * ny + j + 1] != s) return 0;
    if (i + 1 < nx && j + 1 < ny && rs[(i + 1) * ny + j + 1] != s) return 0;
    return 1;
}

/* Per-thread scratch of the fill pass: for the 4 node rows around a cell row and 3 axes, the
 * crossing mask, the popcount before each word, and the first vertex index. */
typedef struct mc_rows {
    uint64_t *mask[4][3];
    uint32_t *pre[4][3];
    size_t base[4][3];
    uint64_t *act;
} mc_rows;

static inline uint32_t vert_index(const mc_rows *R, int q, int a, size_t k)
{
    size_t w = k >> 6;
    uint64_t below = R->mask[q][a][w] & (((uint64_t)1 << (k & 63)) - 1);
    return (uint32_t)(R->base[q][a] + R->pre[q][a][w] + (size_t)sdc__popcount64(below));
}

static void write_vertex(const sdc_grid *g, float *out, size_t i, size_t j, size_t k, int a,
                         double t)
{
    double p[3] = { (double)i, (double)j, (double)k };
    p[a] += t;
    for (int d = 0; d < 3; d++) out[d] = (float)(g->origin[d] + g->spacing[d] * p[d]);
}

/* The context of a grid: its dims, the level, the corner offsets and the per-edge owner
 * tables (from the cube's corner numbering). */
static void ctx_init(mc_ctx *c, const sdc_grid *g, float level, int compat)
{
    memset(c, 0, sizeof *c);
    c->v = g->values;
    c->nx = g->nx;
    c->ny = g->ny;
    c->nz = g->nz;
    c->W = (g->nz + 63) / 64;
    c->level = level;
    c->dlevel = (double)level;
    c->compat = compat != 0;
    const size_t ny = c->ny, nz = c->nz;
    for (int q = 0; q < 8; q++) {
        /* corner q at cell-frame (x, y, z) = (k, j, i) offsets */
        size_t x = (size_t)(((q & 1) ^ ((q >> 1) & 1))), y = (size_t)((q >> 1) & 1),
               z = (size_t)(q >> 2);
        c->coff[q] = (z * ny + y) * nz + x;
    }
    for (int e = 0; e < 12; e++) {
        int a = sdc__mc_edge_corners[e][0], b = sdc__mc_edge_corners[e][1];
        int ax = (a & 1) ^ ((a >> 1) & 1), ay = (a >> 1) & 1, az = a >> 2;
        int bx = (b & 1) ^ ((b >> 1) & 1), by = (b >> 1) & 1, bz = b >> 2;
        c->edi[e] = (unsigned char)(az < bz ? az : bz);
        c->edj[e] = (unsigned char)(ay < by ? ay : by);
        c->edk[e] = (unsigned char)(ax < bx ? ax : bx);
        c->eax[e] = (unsigned char)(ax != bx ? 2 : ay != by ? 1 : 0);
    }
}

/* Pass 1: sign bits, and per node row whether it is all below (0), all above (1) or mixed
 * (2), so rows far from the surface are skipped in O(1) below. */
static void pass_signs(const mc_ctx *c, int nth, uint64_t *bits, unsigned char *rstate)
{
    const float *v = c->v;
    const float lv = c->level;
    const size_t nz = c->nz, W = c->W;
    long long nr = (long long)(c->nx * c->ny);
#pragma omp parallel for schedule(static) num_threads(nth)
    for (long long r = 0; r < nr; r++)
        rstate[r] = (unsigned char)sdc__mc_sign_bits(v + (size_t)r * nz, nz, lv,
                                                     bits + (size_t)r * W, 1);
}

/* Pass 2: the vertices and triangles of each node row r into vbase[r + 1], tbase[r + 1];
 * the totals of active, ambiguous and centre-vertex cells into tot[0..2]. */
static void pass_count(const mc_ctx *c, const unsigned char *rstate, int nth, uint64_t *scratch,
                       size_t per_thread, size_t *vbase, size_t *tbase, size_t tot[3])
{
    const size_t nx = c->nx, ny = c->ny, nz = c->nz, W = c->W;
    size_t active_total = 0, ambiguous_total = 0, center_total = 0;
    long long nr = (long long)(nx * ny);
#pragma omp parallel num_threads(nth) reduction(+ : active_total, ambiguous_total, center_total)
    {
#ifdef _OPENMP
        uint64_t *act = scratch + (size_t)omp_get_thread_num() * per_thread;
#else
        uint64_t *act = scratch;
#endif
        uint64_t *m = act + W;
#pragma omp for schedule(dynamic, 16)
        for (long long r = 0; r < nr; r++) {
            size_t i = (size_t)r / ny, j = (size_t)r % ny;
            size_t nv = 0, nt = 0;
            vbase[r + 1] = tbase[r + 1] = 0;
            if (uniform_block(rstate, nx, ny, i, j)) continue;
            for (int a = 0; a < 3; a++) {
                edge_mask(c, i, j, a, m);
                nv += mask_count(m, W);
            }
            if (i + 1 < nx && j + 1 < ny) {
                active_cells(c, i, j, act);
                size_t rowbase = (i * ny + j) * nz;
                for (size_t w = 0; w < W; w++) {
                    uint64_t am = act[w];
                    while (am) {
                        size_t k = w * 64 + (size_t)sdc__ctz64(am);
                        am &= am - 1;
                        unsigned idx = cube_index(c, i, j, k);
                        const unsigned char(*tri)[3];
                        int center, amb;
                        nt += (size_t)cell_tiling(c, idx, rowbase + k, &amb, &tri, &center);
                        nv += (size_t)center;
                        center_total += (size_t)center;
                        ambiguous_total += (size_t)amb;
                        active_total++;
                    }
                }
            }
            vbase[r + 1] = nv;
            tbase[r + 1] = nt;
        }
    }
    tot[0] = active_total;
    tot[1] = ambiguous_total;
    tot[2] = center_total;
}

/* Pass 4, one node row r = (i, j): the masks of the (up to) four node rows around cell row
 * (i, j) into R, the vertices on the edges row r owns, then the triangles and interior
 * vertices of cell row (i, j). Returns 1 if a crossed edge has a non-finite end. */
static int fill_row(const mc_ctx *c, const sdc_grid *g, mc_rows *R, size_t r,
                    const size_t *vbase, const size_t *tbase, float *VV, uint32_t *TT)
{
    const size_t nx = c->nx, ny = c->ny, nz = c->nz, W = c->W;
    int numeric_bad = 0;
    size_t i = r / ny, j = r % ny;
    /* masks of the (up to) four node rows around cell row (i, j) */
    for (int q = 0; q < 4; q++) {
        size_t qi = i + (size_t)(q >> 1), qj = j + (size_t)(q & 1);
        int exists = qi < nx && qj < ny;
        size_t off = 0;
        for (int a = 0; a < 3; a++) {
            if (exists) edge_mask(c, qi, qj, a, R->mask[q][a]);
            else memset(R->mask[q][a], 0, W * sizeof(uint64_t));
            uint32_t acc = 0;
            for (size_t w = 0; w < W; w++) {
                R->pre[q][a][w] = acc;
                acc += R->mask[q][a][w] ? (uint32_t)sdc__popcount64(R->mask[q][a][w]) : 0;
            }
            R->base[q][a] = (exists ? vbase[qi * ny + qj] : 0) + off;
            off += acc;
        }
    }
    size_t cbase =
        R->base[0][2] + R->pre[0][2][W - 1] + (size_t)sdc__popcount64(R->mask[0][2][W - 1]);
    /* vertices on the edges this node row owns */
    float *vo = VV + 3 * vbase[r];
    const float *p0 = g->values + (i * ny + j) * nz;
    for (int a = 0; a < 3; a++) {
        size_t step = a == 0 ? ny * nz : a == 1 ? nz : 1;
        for (size_t w = 0; w < W; w++) {
            uint64_t mm = R->mask[0][a][w];
            while (mm) {
                size_t k = w * 64 + (size_t)sdc__ctz64(mm);
                mm &= mm - 1;
                double va = p0[k], vb = p0[k + step];
                if (!isfinite(va) || !isfinite(vb)) numeric_bad = 1;
                double t = (c->dlevel - va) / (vb - va);
                write_vertex(g, vo, i, j, k, a, t);
                vo += 3;
            }
        }
    }
    if (i + 1 >= nx || j + 1 >= ny) return numeric_bad;
    /* triangles and interior vertices of cell row (i, j) */
    active_cells(c, i, j, R->act);
    uint32_t *to = TT + 3 * tbase[r];
    size_t ncen = 0, rowbase = (i * ny + j) * nz;
    for (size_t w = 0; w < W; w++) {
        uint64_t am = R->act[w];
        while (am) {
            size_t k = w * 64 + (size_t)sdc__ctz64(am);
            am &= am - 1;
            unsigned idx = cube_index(c, i, j, k);
            const unsigned char(*tri)[3];
            int center, amb;
            int n = cell_tiling(c, idx, rowbase + k, &amb, &tri, &center);
            uint32_t local[13];
            unsigned emask = sdc__mc_configs[idx].edges;
            double cp[3] = { 0, 0, 0 };
            int ncross = 0;
            for (int e = 0; e < 12; e++) {
                if (!(emask >> e & 1)) continue;
                int q = c->edi[e] * 2 + c->edj[e], a = c->eax[e];
                local[e] = vert_index(R, q, a, k + c->edk[e]);
                if (center) {
                    /* the crossing point, recomputed here: its owner may be another thread's
                       row still being written */
                    int ca = sdc__mc_edge_corners[e][0], cb = sdc__mc_edge_corners[e][1];
                    double va = (double)c->v[rowbase + k + c->coff[ca]];
                    double vb = (double)c->v[rowbase + k + c->coff[cb]];
                    double t = (c->dlevel - va) / (vb - va);
                    int axr = (ca & 1) ^ ((ca >> 1) & 1), ayr = (ca >> 1) & 1, azr = ca >> 2;
                    int bxr = (cb & 1) ^ ((cb >> 1) & 1), byr = (cb >> 1) & 1, bzr = cb >> 2;
                    cp[0] += azr + (bzr - azr) * t;
                    cp[1] += ayr + (byr - ayr) * t;
                    cp[2] += axr + (bxr - axr) * t;
                    ncross++;
                }
            }
            if (center) {
                size_t vi = cbase + ncen++;
                local[12] = (uint32_t)vi;
                double p[3] = { (double)i + cp[0] / ncross, (double)j + cp[1] / ncross,
                                (double)k + cp[2] / ncross };
                float *dst = VV + 3 * vi;
                for (int d = 0; d < 3; d++) dst[d] = (float)(g->origin[d] + g->spacing[d] * p[d]);
            }
            /* the cell frame (x, y, z) = (k, j, i) is a reflection of the grid frame: reverse
               each triangle so it stays counter-clockwise seen from the positive side in world
               coordinates */
            for (int t = 0; t < n; t++) {
                to[0] = local[tri[t][0]];
                to[1] = local[tri[t][2]];
                to[2] = local[tri[t][1]];
                to += 3;
            }
        }
    }
    return numeric_bad;
}

/* Pass 4: fill out's vertices and triangles, each thread a node row at a time (fill_row) with
 * its part of scratch. Returns 1 if a crossed edge has a non-finite end. */
static int pass_fill(const mc_ctx *c, const sdc_grid *g, int nth, uint64_t *scratch,
                     size_t per_thread, const size_t *vbase, const size_t *tbase, sdc_mesh *out)
{
    const size_t W = c->W;
    int numeric_bad = 0;
    long long nr = (long long)(c->nx * c->ny);
    float *VV = out->verts;
    uint32_t *TT = out->tris;
#pragma omp parallel num_threads(nth) reduction(| : numeric_bad)
    {
#ifdef _OPENMP
        uint64_t *sc = scratch + (size_t)omp_get_thread_num() * per_thread;
#else
        uint64_t *sc = scratch;
#endif
        mc_rows R;
        for (int q = 0; q < 4; q++)
            for (int a = 0; a < 3; a++) {
                R.mask[q][a] = sc + (size_t)(q * 3 + a) * W;
                R.pre[q][a] = (uint32_t *)(sc + (size_t)(12 + q * 3 + a) * W);
            }
        R.act = sc + 24 * W;
#pragma omp for schedule(dynamic, 16)
        for (long long r = 0; r < nr; r++) {
            if (vbase[r + 1] == vbase[r] && tbase[r + 1] == tbase[r]) continue;
            numeric_bad |= fill_row(c, g, &R, (size_t)r, vbase, tbase, VV, TT);
        }
    }
    return numeric_bad;
}

sdc_status sdc__mc_extract(const sdc_grid *g, const sdc_mc_options *opt, int compat,
                           sdc_mesh *out, sdc_mc_stats *stats)
{
    if (!out) return SDC_ERR_INVALID;
    if (stats) memset(stats, 0, sizeof *stats);
    sdc_mc_options o = { 0.0f, 1 };
    if (opt) o = *opt;
    if (!g || !g->values || g->nx < 2 || g->ny < 2 || g->nz < 2 || !isfinite(o.level)) {
        sdc_mesh_free(out);
        return SDC_ERR_INVALID;
    }
    /* A node beyond the float32 range would make infinite vertices. */
    sdc_status gs = sdc_grid_check_geometry(g, NULL);
    if (gs) {
        sdc_mesh_free(out);
        return gs;
    }
    int nth = o.threads > 0 ? o.threads : 1;

    mc_ctx c;
    ctx_init(&c, g, o.level, compat);
    const size_t W = c.W;

    sdc_status st = SDC_ERR_NOMEM;
    size_t nrows = c.nx * c.ny, nwords;
    uint64_t *bits = NULL;
    unsigned char *rstate = NULL;
    size_t *vbase = NULL, *tbase = NULL;
    uint64_t *scratch = NULL;
    if (!sdc__mul_ok(nrows, W, &nwords)) {
        sdc_mesh_free(out);
        return SDC_ERR_RANGE;
    }
    bits = malloc(nwords * sizeof *bits);
    rstate = malloc(nrows);
    vbase = malloc((nrows + 1) * sizeof *vbase);
    tbase = malloc((nrows + 1) * sizeof *tbase);
    /* scratch per thread: 12 crossing masks, 12 prefix-count arrays, the active mask */
    size_t per_thread = (12 + 12 + 1) * W;
    scratch = malloc((size_t)nth * per_thread * sizeof *scratch);
    if (!bits || !rstate || !vbase || !tbase || !scratch) goto fail;
    c.bits = bits;

    pass_signs(&c, nth, bits, rstate);
    size_t tot[3];
    pass_count(&c, rstate, nth, scratch, per_thread, vbase, tbase, tot);

    /* Pass 3: exclusive scan. */
    vbase[0] = tbase[0] = 0;
    for (size_t r = 0; r < nrows; r++) {
        vbase[r + 1] += vbase[r];
        tbase[r + 1] += tbase[r];
    }
    size_t NV = vbase[nrows], NT = tbase[nrows];
    if (NV > (size_t)UINT32_MAX) {
        st = SDC_ERR_RANGE;
        goto fail;
    }
    {
        size_t nf;
        if (!sdc__mul_ok(NT, 3, &nf)) goto fail;
    }
    /* out's storage is reused when it is large enough (repeated extraction then touches no
       new pages); otherwise it is replaced */
    out->nv = out->nt = 0;
    if (out->cap_v < NV || out->cap_t < NT) {
        sdc_mesh_free(out);
        if (sdc_mesh_reserve(out, NV, NT)) goto fail;
    }

    if (pass_fill(&c, g, nth, scratch, per_thread, vbase, tbase, out)) {
        st = SDC_ERR_NUMERIC;
        goto fail;
    }
    out->nv = NV;
    out->nt = NT;
    if (stats) {
        stats->cells_active = tot[0];
        stats->interior_vertices = tot[2];
        stats->ambiguous_cells = tot[1];
    }
    free(bits);
    free(rstate);
    free(vbase);
    free(tbase);
    free(scratch);
    return SDC_OK;
fail:
    sdc_mesh_free(out);
    free(bits);
    free(rstate);
    free(vbase);
    free(tbase);
    free(scratch);
    return st;
}

sdc_status sdc_mc_extract(const sdc_grid *g, const sdc_mc_options *opt, sdc_mesh *out,
                          sdc_mc_stats *stats)
{
    return sdc__mc_extract(g, opt, 0, out, stats);
}

void sdc_mc_options_default(sdc_mc_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->threads = 1;
}
