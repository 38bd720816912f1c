/* Dual connectivity: active cells and one quad per interior sign-changing edge (sdc/dual.h,
 * docs/dc.md).
 *
 * Legend: nx,ny,nz node counts; cx,cy,cz = nx-1,ny-1,nz-1 cell counts; a "row" is the run of
 * nodes (or cells) with fixed (i,j), k varying. Rows are stored as 64-bit words:
 *   W  = ceil(nz/64) words per node row, Wc = ceil(cz/64) words per cell row;
 *   nbits[(i*ny + j)*W  + k/64] bit k%64: node (i,j,k) is inside (value < level);
 *   cbits[(i*cy + j)*Wc + k/64] bit k%64: cell (i,j,k) is active;
 *   cpre[same index]: active cells before this word within cell slab i;
 *   cbase[i]: active cells in slabs < i (exclusive scan); qbase[i]: quads whose edge's lower
 *   endpoint lies in node slab i' < i.
 * The index of active cell (i,j,k) is then cbase[i] + cpre[w] + popcount(cbits[w] below bit k):
 * a rank query in O(1) without a dense per-cell map.
 *
 * Passes (each parallel over x-slabs, owner-computes, so the result is the same for any
 * thread count): 1 sign bits; 2 active-cell bits, their per-slab rank prefix, per-slab cell and
 * quad counts; exclusive scans; 3 fill cells and quads at their slab's offset. */
#include <assert.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/dual.h"
#include "core/diag.h"
#include "core/bits.h"


typedef struct conn {
    size_t nx, ny, nz, cx, cy, cz, W, Wc;
    uint64_t *nbits, *cbits;
    uint32_t *cpre;
    size_t *cbase, *qbase;
} conn;

/* Bits of word w that hold k in [lo, hi). */
static uint64_t range_mask(size_t w, size_t lo, size_t hi)
{
    size_t k0 = 64 * w;
    size_t a = lo > k0 ? lo - k0 : 0;
    size_t b = hi > k0 ? hi - k0 : 0;
    if (b > 64) b = 64;
    if (b <= a) return 0;
    uint64_t m = b == 64 ? ~(uint64_t)0 : (((uint64_t)1 << b) - 1);
    return m & ~(((uint64_t)1 << a) - 1);
}

static const uint64_t *node_row(const conn *c, size_t i, size_t j)
{
    return c->nbits + (i * c->ny + j) * c->W;
}

/* Sign-changing interior edges whose lower endpoint is node (i,j,64w+b), as bit masks per axis.
 * x-edge (i,j,k)-(i+1,j,k) is interior when 1 <= j <= ny-2 and 1 <= k <= nz-2 (its cells
 * (i, j-1..j, k-1..k) exist); y and z edges likewise. */
static void edge_words(const conn *c, size_t i, size_t j, size_t w, uint64_t m[3])
{
    const uint64_t *r = node_row(c, i, j);
    uint64_t b = r[w];
    int ti = i >= 1 && i + 2 <= c->nx, tj = j >= 1 && j + 2 <= c->ny;
    uint64_t in1 = range_mask(w, 1, c->nz - 1), in0 = range_mask(w, 0, c->nz - 1);
    m[0] = m[1] = m[2] = 0;
    if (i + 1 < c->nx && tj) m[0] = (b ^ node_row(c, i + 1, j)[w]) & in1;
    if (ti && j + 1 < c->ny) m[1] = (b ^ node_row(c, i, j + 1)[w]) & in1;
    if (ti && tj) {
        uint64_t next = w + 1 < c->W ? r[w + 1] : 0;
        m[2] = (b ^ ((b >> 1) | (next << 63))) & in0;
    }
}

/* Index of active cell (i,j,k) in the output cell array. */
static uint32_t cell_rank(const conn *c, size_t i, size_t j, size_t k)
{
    size_t wi = (i * c->cy + j) * c->Wc + k / 64;
    uint64_t below = (((uint64_t)1 << (k & 63)) - 1);
    assert((c->cbits[wi] >> (k & 63)) & 1);
    return (uint32_t)(c->cbase[i] + c->cpre[wi] + sdc__popcount64(c->cbits[wi] & below));
}

/* Packs 8 bytes of 0/1 into 8 bits (byte b -> bit b): the multiplier's bit 56-7b moves byte
 * b (at bit 8b) to bit 56+b; all other partial products land at distinct positions outside
 * the top byte, so nothing carries into it. */
static uint64_t pack8(const unsigned char *m)
{
    uint64_t x;
    memcpy(&x, m, 8);
    /* host byte order: byte b of m is the byte of weight 2^(8b) on little-endian machines */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    x = __builtin_bswap64(x);
#endif
    return (x * 0x0102040810204080ull) >> 56;
}

/* Pass 1: node sign bits of slab i; returns 0 if a value is not finite. Full words go
 * through a fixed-length byte loop the compiler vectorises, then pack8. */
static int pass_signs(conn *c, const float *values, float level, size_t i)
{
    int ok = 1;
    unsigned char m[64];
    for (size_t j = 0; j < c->ny; j++) {
        const float *v = values + (i * c->ny + j) * c->nz;
        uint64_t *out = c->nbits + (i * c->ny + j) * c->W;
        for (size_t w = 0; w < c->W; w++) {
            size_t k0 = 64 * w, n = c->nz - k0 < 64 ? c->nz - k0 : 64;
            uint64_t bits = 0;
            if (n == 64) {
                unsigned char fin = 1;
                for (int b = 0; b < 64; b++) {
                    float x = v[k0 + b];
                    m[b] = x < level;
                    fin &= fabsf(x) <= FLT_MAX;
                }
                ok &= fin;
                for (int b = 0; b < 8; b++) bits |= pack8(m + 8 * b) << (8 * b);
            } else {
                for (size_t b = 0; b < n; b++) {
                    float x = v[k0 + b];
                    ok &= fabsf(x) <= FLT_MAX;
                    bits |= (uint64_t)(x < level) << b;
                }
            }
            out[w] = bits;
        }
    }
    return ok;
}

/* Pass 2: active-cell bits and rank prefix of cell slab i; returns the slab's cell count and
 * stores the quad count of node slab i in *nq. */
static size_t pass_cells(conn *c, size_t i, size_t *nq)
{
    size_t count = 0, quads = 0;
    for (size_t j = 0; j < c->cy; j++) {
        const uint64_t *r0 = node_row(c, i, j), *r1 = node_row(c, i + 1, j);
        const uint64_t *r2 = node_row(c, i, j + 1), *r3 = node_row(c, i + 1, j + 1);
        size_t base = (i * c->cy + j) * c->Wc;
        for (size_t w = 0; w < c->Wc; w++) {
            /* A cell spans nodes k and k+1 of the four rows: OR/AND over the rows, then over
             * the two k's (bit k and bit k+1, taken from the next word at the word's end). */
            uint64_t o = r0[w] | r1[w] | r2[w] | r3[w], a = r0[w] & r1[w] & r2[w] & r3[w];
            uint64_t on = 0, an = 0;
            if (w + 1 < c->W) {
                on = r0[w + 1] | r1[w + 1] | r2[w + 1] | r3[w + 1];
                an = r0[w + 1] & r1[w + 1] & r2[w + 1] & r3[w + 1];
            }
            uint64_t o8 = o | (o >> 1) | (on << 63), a8 = a & ((a >> 1) | (an << 63));
            uint64_t act = o8 & ~a8 & range_mask(w, 0, c->cz);
            c->cbits[base + w] = act;
            c->cpre[base + w] = (uint32_t)count;
            count += sdc__popcount64(act);
        }
    }
    for (size_t j = 0; j < c->ny; j++)
        for (size_t w = 0; w < c->W; w++) {
            uint64_t m[3];
            edge_words(c, i, j, w, m);
            quads += sdc__popcount64(m[0]) + sdc__popcount64(m[1]) + sdc__popcount64(m[2]);
        }
    *nq = quads;
    return count;
}

/* Pass 3: cells and quads of slab i. */
static void pass_fill(const conn *c, size_t i, sdc_dual *d)
{
    uint32_t *cell = d->cells + 3 * c->cbase[i];
    for (size_t j = 0; j < c->cy; j++)
        for (size_t w = 0; w < c->Wc; w++)
            for (uint64_t act = c->cbits[(i * c->cy + j) * c->Wc + w]; act; act &= act - 1) {
                *cell++ = (uint32_t)i;
                *cell++ = (uint32_t)j;
                *cell++ = (uint32_t)(64 * w + sdc__ctz64(act));
            }
    sdc_dual_quad *q = d->quads + c->qbase[i];
    for (size_t j = 0; j < c->ny; j++) {
        const uint64_t *r = node_row(c, i, j);
        for (size_t w = 0; w < c->W; w++) {
            uint64_t m[3];
            edge_words(c, i, j, w, m);
            for (uint64_t all = m[0] | m[1] | m[2]; all; all &= all - 1) {
                unsigned b = sdc__ctz64(all);
                size_t k = 64 * w + b;
                uint8_t inside = (uint8_t)((r[w] >> b) & 1);
                for (int axis = 0; axis < 3; axis++) {
                    if (!((m[axis] >> b) & 1)) continue;
                    /* Cells A = n-e_u-e_v, B = n-e_u, C = n, D = n-e_v, (u,v) = (y,z), (z,x),
                     * (x,y) for axis x, y, z; k-neighbours are consecutive ranks. */
                    uint32_t A, B, C, D;
                    if (axis == 0) {
                        A = cell_rank(c, i, j - 1, k - 1);
                        B = A + 1;
                        D = cell_rank(c, i, j, k - 1);
                        C = D + 1;
                    } else if (axis == 1) {
                        A = cell_rank(c, i - 1, j, k - 1);
                        D = A + 1;
                        B = cell_rank(c, i, j, k - 1);
                        C = B + 1;
                    } else {
                        A = cell_rank(c, i - 1, j - 1, k);
                        B = cell_rank(c, i - 1, j, k);
                        C = cell_rank(c, i, j, k);
                        D = cell_rank(c, i, j - 1, k);
                    }
                    q->q[0] = A;
                    q->q[2] = C;
                    /* Lower endpoint outside: the surface faces -axis; (A,B,C) then winds
                     * counter-clockwise seen from there. Inside: reversed. */
                    q->q[1] = inside ? D : B;
                    q->q[3] = inside ? B : D;
                    q->node[0] = (uint32_t)i;
                    q->node[1] = (uint32_t)j;
                    q->node[2] = (uint32_t)k;
                    q->axis = (uint8_t)axis;
                    q->lower_inside = inside;
                    q++;
                }
            }
        }
    }
    assert(q == d->quads + c->qbase[i + 1]);
}

void sdc_dual_free(sdc_dual *d)
{
    if (!d) return;
    free(d->cells);
    free(d->quads);
    memset(d, 0, sizeof *d);
}

static void *alloc_array(size_t n, size_t elem)
{
    size_t bytes;
    if (!sdc__mul_ok(n ? n : 1, elem, &bytes)) return NULL;
    return malloc(bytes);
}

sdc_status sdc_dual_build(const sdc_grid *g, float level, int threads, sdc_dual *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!g || !g->values || g->nx < 2 || g->ny < 2 || g->nz < 2 || !isfinite(level))
        return SDC_ERR_INVALID;
    size_t nodes;
    if (!sdc__mul_ok(g->nx, g->ny, &nodes) || !sdc__mul_ok(nodes, g->nz, &nodes) ||
        nodes > SDC_GRID_MAX_NODES)
        return SDC_ERR_RANGE;
    int nt = threads > 0 ? threads : 1;
    conn c;
    c.nx = g->nx;
    c.ny = g->ny;
    c.nz = g->nz;
    c.cx = c.nx - 1;
    c.cy = c.ny - 1;
    c.cz = c.nz - 1;
    c.W = (c.nz + 63) / 64;
    c.Wc = (c.cz + 63) / 64;
    /* Sizes below are bounded by nodes <= 2^31, so the products cannot overflow. */
    c.nbits = alloc_array(c.nx * c.ny * c.W, sizeof(uint64_t));
    c.cbits = alloc_array(c.cx * c.cy * c.Wc, sizeof(uint64_t));
    c.cpre = alloc_array(c.cx * c.cy * c.Wc, sizeof(uint32_t));
    c.cbase = alloc_array(c.cx + 1, sizeof(size_t));
    c.qbase = alloc_array(c.cx + 1, sizeof(size_t));
    sdc_status st = SDC_OK;
    if (!c.nbits || !c.cbits || !c.cpre || !c.cbase || !c.qbase) {
        st = SDC_ERR_NOMEM;
        goto fail;
    }
    long long snx = (long long)c.nx, scx = (long long)c.cx;
    int ok = 1;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(&& : ok)
    for (long long i = 0; i < snx; i++) ok = pass_signs(&c, g->values, level, (size_t)i) && ok;
    if (!ok) {
        st = SDC_ERR_NUMERIC;
        goto fail;
    }
    /* Counts go to cbase[i+1] / qbase[i+1]; the scan below turns them into offsets. */
#pragma omp parallel for num_threads(nt) schedule(dynamic, 1)
    for (long long i = 0; i < scx; i++)
        c.cbase[i + 1] = pass_cells(&c, (size_t)i, &c.qbase[i + 1]);
    c.cbase[0] = c.qbase[0] = 0;
    for (size_t i = 0; i < c.cx; i++) {
        c.cbase[i + 1] += c.cbase[i];
        c.qbase[i + 1] += c.qbase[i];
    }
    out->ncells = c.cbase[c.cx];
    out->nquads = c.qbase[c.cx];
    out->cells = alloc_array(out->ncells, 3 * sizeof(uint32_t));
    out->quads = alloc_array(out->nquads, sizeof(sdc_dual_quad));
    if (!out->cells || !out->quads) {
        st = SDC_ERR_NOMEM;
        goto fail;
    }
#pragma omp parallel for num_threads(nt) schedule(dynamic, 1)
    for (long long i = 0; i < scx; i++) pass_fill(&c, (size_t)i, out);
    out->dims[0] = c.nx;
    out->dims[1] = c.ny;
    out->dims[2] = c.nz;
    out->level = level;
fail:
    free(c.nbits);
    free(c.cbits);
    free(c.cpre);
    free(c.cbase);
    free(c.qbase);
    if (st) sdc_dual_free(out);
    return st;
}

long long sdc_dual_find_cell(const sdc_dual *d, uint32_t i, uint32_t j, uint32_t k)
{
    if (!d || !d->cells) return -1;
    size_t lo = 0, hi = d->ncells;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        const uint32_t *p = d->cells + 3 * mid;
        int less = p[0] != i ? p[0] < i : p[1] != j ? p[1] < j : p[2] < k;
        if (less) lo = mid + 1;
        else hi = mid;
    }
    if (lo < d->ncells) {
        const uint32_t *p = d->cells + 3 * lo;
        if (p[0] == i && p[1] == j && p[2] == k) return (long long)lo;
    }
    return -1;
}

sdc_status sdc_dual_to_mesh(const sdc_dual *d, const float *cell_verts, sdc_mesh *out)
{
    if (!out) return SDC_ERR_INVALID;
    sdc_mesh_free(out);
    if (!d || (d->ncells && (!cell_verts || !d->cells)) || (d->nquads && !d->quads))
        return SDC_ERR_INVALID;
    if (d->ncells > UINT32_MAX) return SDC_ERR_RANGE;
    size_t nt;
    if (!sdc__mul_ok(d->nquads, 2, &nt)) return SDC_ERR_RANGE;
    sdc_mesh m = { 0 };
    sdc_status st = sdc_mesh_reserve(&m, d->ncells, nt);
    if (st) {
        sdc_mesh_free(&m);
        return st;
    }
    if (d->ncells) memcpy(m.verts, cell_verts, d->ncells * 3 * sizeof(float));
    for (size_t q = 0; q < d->nquads; q++) {
        const uint32_t *v = d->quads[q].q;
        uint32_t *t = m.tris + 6 * q;
        t[0] = v[0], t[1] = v[1], t[2] = v[2];
        t[3] = v[0], t[4] = v[2], t[5] = v[3];
    }
    m.nv = d->ncells;
    m.nt = nt;
    *out = m;
    return SDC_OK;
}
