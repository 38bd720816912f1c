/* Manifold dual connectivity: one vertex per contour loop (patch) of a cell, face vertices
 * where two patches share both segments of an ambiguous face (sdc/dual.h, docs/manifold.md).
 *
 * Legend: a cell's corner c (0..7) is at offset ((c>>2)&1, (c>>1)&1, c&1) from its lowest node;
 * local edge e (0..11) is (lower corner, axis) of the table below, the numbering of dc.c. Face
 * (a, s) of a cell is the one normal to axis a on side s (0 low, 1 high); its corners p0..p3
 * have bit a = s and (bit u, bit v) = (0,0), (1,0), (1,1), (0,1) with u = (a+1)%3, v = (a+2)%3,
 * and its edge fe_i joins p_i and p_(i+1). The order depends only on the face's position, so
 * the two cells sharing a face see its corners in the same order.
 *
 * Passes: 1 (parallel over cells) loops of each cell and, per face, whether an ambiguous
 * face's two segments are on one loop; exclusive scan of the patch counts; 2 (serial over
 * cells, a flag test each) face vertices where both cells' loops hold both segments; 3 (parallel
 * over quads) the patch of each of the 4 cells and the inserted vertices of each side. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/dual.h"
#include "core/diag.h"

static const unsigned char cell_edges[12][2] = {
    { 0, 0 }, { 1, 0 }, { 2, 0 }, { 3, 0 },
    { 0, 1 }, { 1, 1 }, { 4, 1 }, { 5, 1 },
    { 0, 2 }, { 2, 2 }, { 4, 2 }, { 6, 2 },
};

void sdc_dual_cell_edge(int e, int *corner, int *axis)
{
    if (e < 0 || e > 11) e = 0;
    if (corner) *corner = cell_edges[e][0];
    if (axis) *axis = cell_edges[e][1];
}

/* Local edge with lower corner c along axis a (-1 where corner c has bit a set). */
static const signed char edge_of[8][3] = {
    { 0, 4, 8 }, { 1, 5, -1 }, { 2, -1, 9 }, { 3, -1, -1 },
    { -1, 6, 10 }, { -1, 7, -1 }, { -1, -1, 11 }, { -1, -1, -1 },
};

static int edge_index(int corner, int axis)
{
    return edge_of[corner][axis];
}

/* Face f = 2a + s: its corners p0..p3 and edges fe0..fe3 (fe_i joins p_i and p_(i+1)), as the
 * legend defines them (generated from it; a wrong entry would make neighbouring cells disagree,
 * which the closed-mesh tests of tests/test_manifold.c see at once). */
static const unsigned char face_p[6][4] = {
    { 0, 2, 3, 1 }, { 4, 6, 7, 5 }, { 0, 1, 5, 4 }, { 2, 3, 7, 6 }, { 0, 4, 6, 2 }, { 1, 5, 7, 3 },
};
static const unsigned char face_e[6][4] = {
    { 4, 9, 5, 8 }, { 6, 11, 7, 10 }, { 8, 1, 10, 0 }, { 9, 3, 11, 2 }, { 0, 6, 2, 4 }, { 1, 7, 3, 5 },
};

static void face_geometry(int a, int s, int p[4], int fe[4])
{
    for (int i = 0; i < 4; i++) {
        p[i] = face_p[2 * a + s][i];
        fe[i] = face_e[2 * a + s][i];
    }
}

/* The contour of one cell. */
typedef struct cell_contour {
    int nloops;
    uint16_t loop[4];     /* edge mask of each loop, ordered by lowest edge */
    signed char label[12]; /* loop of each sign-changing edge, -1 for the others */
    uint8_t both;         /* bit 2a+s: face (a,s) is ambiguous and one loop holds both segments */
    unsigned char seg[6][2][2]; /* face 2a+s's segments (ambiguous faces: both; others: [0]) */
} cell_contour;

/* Segments of face (a, s) from the corner values a_i = value - level (double) and the inside
 * bits: returns the number of segments (0, 1 or 2) and writes them as local edge pairs. */
static int face_segments(int a, int s, const double *val, const int *in, unsigned char seg[2][2])
{
    int p[4], fe[4], sc[4], n = 0;
    face_geometry(a, s, p, fe);
    for (int i = 0; i < 4; i++) {
        sc[i] = in[p[i]] != in[p[(i + 1) % 4]];
        n += sc[i];
    }
    if (n == 0) return 0;
    if (n == 2) {
        int k = 0;
        for (int i = 0; i < 4; i++)
            if (sc[i]) seg[0][k++] = (unsigned char)fe[i];
        return 1;
    }
    /* Ambiguous: p0, p2 on one side, p1, p3 on the other. The inside corners are joined (the
     * saddle of the bilinear interpolant is inside) iff |a_in a_in'| > |a_out a_out'|, i.e.
     * a_in a_in' > a_out a_out' (a_in < 0 <= a_out); the products are of the same doubles in
     * both cells sharing the face (multiplication commutes exactly). */
    int even_in = in[p[0]];
    double pe = val[p[0]] * val[p[2]], po = val[p[1]] * val[p[3]];
    int joined = even_in ? pe > po : po > pe;
    /* Cutting off the odd corners p1, p3 gives segments (fe0, fe1), (fe2, fe3); the even ones
     * p0, p2, (fe3, fe0), (fe1, fe2). The cut-off corners are the outside ones iff joined. */
    int cut_odd = even_in == joined;
    if (cut_odd) {
        seg[0][0] = (unsigned char)fe[0], seg[0][1] = (unsigned char)fe[1];
        seg[1][0] = (unsigned char)fe[2], seg[1][1] = (unsigned char)fe[3];
    } else {
        seg[0][0] = (unsigned char)fe[3], seg[0][1] = (unsigned char)fe[0];
        seg[1][0] = (unsigned char)fe[1], seg[1][1] = (unsigned char)fe[2];
    }
    return 2;
}

/* Loops of the cell with corner values val (value - level) and inside bits in. */
static void cell_loops(const double *val, const int *in, cell_contour *cc)
{
    signed char nb[12][2], nbface[12][2];
    int deg[12] = { 0 }, nseg[6];
    memset(cc, 0, sizeof *cc);
    for (int e = 0; e < 12; e++) cc->label[e] = -1;
    for (int f = 0; f < 6; f++) {
        nseg[f] = face_segments(f >> 1, f & 1, val, in, cc->seg[f]);
        for (int s = 0; s < nseg[f]; s++) {
            int e0 = cc->seg[f][s][0], e1 = cc->seg[f][s][1];
            nb[e0][deg[e0]] = (signed char)e1, nbface[e0][deg[e0]++] = (signed char)f;
            nb[e1][deg[e1]] = (signed char)e0, nbface[e1][deg[e1]++] = (signed char)f;
        }
    }
    /* Every sign-changing edge lies on 2 faces, each giving it one partner: degree 2, so the
     * segments form disjoint cycles. Trace them from the lowest unlabelled edge. */
    for (int e = 0; e < 12; e++) {
        if (deg[e] != 2 || cc->label[e] >= 0 || cc->nloops == 4) continue;
        int l = cc->nloops++, cur = e, face = nbface[e][0];
        uint16_t mask = 0;
        do {
            cc->label[cur] = (signed char)l;
            mask |= (uint16_t)(1u << cur);
            int slot = nbface[cur][0] == face ? 0 : 1;
            int nxt = nb[cur][slot];
            face = nbface[nxt][0] == face ? nbface[nxt][1] : nbface[nxt][0];
            cur = nxt;
        } while (cur != e);
        cc->loop[l] = mask;
    }
    for (int f = 0; f < 6; f++)
        if (nseg[f] == 2 && cc->label[cc->seg[f][0][0]] == cc->label[cc->seg[f][1][0]])
            cc->both |= (uint8_t)(1u << f);
}

/* Corner values (value - level, double) and inside bits of cell (i,j,k). */
static void cell_values(const sdc_grid *g, float level, const uint32_t *cell, double *val, int *in)
{
    for (int c = 0; c < 8; c++) {
        float x = g->values[sdc_grid_index(g, cell[0] + ((c >> 2) & 1), cell[1] + ((c >> 1) & 1),
                                           cell[2] + (c & 1))];
        in[c] = x < level;
        val[c] = (double)x - (double)level;
    }
}

void sdc_dual_manifold_free(sdc_dual_manifold *m)
{
    if (!m) return;
    sdc_dual_free(&m->dual);
    free(m->patch_cell);
    free(m->patch_edges);
    free(m->cell_first);
    free(m->face);
    free(m->polys);
    memset(m, 0, sizeof *m);
}

size_t sdc_dual_manifold_nverts(const sdc_dual_manifold *m)
{
    return m ? m->npatches + m->nface : 0;
}

static void *alloc_array(size_t n, size_t elem)
{
    size_t bytes;
    if (!sdc__mul_ok(n ? n : 1, elem, &bytes)) return NULL;
    return malloc(bytes);
}

/* Local edge (in the cell with lowest node c) of the grid edge with lower node n along axis. */
static int local_edge(const uint32_t *c, const uint32_t *n, int axis)
{
    int corner = (int)(n[0] - c[0]) << 2 | (int)(n[1] - c[1]) << 1 | (int)(n[2] - c[2]);
    return edge_index(corner, axis);
}

/* Index of the face vertex of face (cell, axis) on the segment holding local edge e of `cell`,
 * or UINT32_MAX. The face list is sorted by (cell, axis). */
static uint32_t find_face_vertex(const sdc_dual_manifold *m, uint32_t cell, int axis, int e)
{
    size_t lo = 0, hi = m->nface;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        const sdc_dual_face_vertex *f = m->face + mid;
        if (f->cell < cell || (f->cell == cell && f->axis < axis)) lo = mid + 1;
        else hi = mid;
    }
    for (size_t k = lo; k < m->nface && m->face[k].cell == cell && m->face[k].axis == axis; k++)
        if (m->face[k].edge[0] == e || m->face[k].edge[1] == e)
            return (uint32_t)(m->npatches + k);
    return UINT32_MAX;
}

/* Pass 1: the loops of each cell (up to 4, as edge masks) and its faces holding both
 * segments (both[c]); the loop counts go to cell_first[c + 1]. */
static void loops_pass(const sdc_grid *g, float level, const sdc_dual *d, int nt,
                       uint16_t *loops, uint8_t *both, uint32_t *cell_first)
{
    long long sn = (long long)d->ncells;
#pragma omp parallel for num_threads(nt) schedule(static, 1024)
    for (long long c = 0; c < sn; c++) {
        double val[8];
        int in[8];
        cell_contour cc;
        cell_values(g, level, d->cells + 3 * c, val, in);
        cell_loops(val, in, &cc);
        for (int l = 0; l < 4; l++) loops[4 * c + l] = l < cc.nloops ? cc.loop[l] : 0;
        both[c] = cc.both;
        cell_first[c + 1] = (uint32_t)cc.nloops;
    }
}

/* The patches: cell_first's prefix sums, each patch's cell and edge mask. */
static sdc_status patches(sdc_dual_manifold *out, const uint16_t *loops)
{
    size_t n = out->dual.ncells;
    out->cell_first[0] = 0;
    size_t multi = 0;
    for (size_t c = 0; c < n; c++) {
        multi += out->cell_first[c + 1] > 1;
        out->cell_first[c + 1] += out->cell_first[c];
    }
    out->multi_cells = multi;
    out->npatches = out->cell_first[n];
    out->patch_cell = alloc_array(out->npatches, sizeof(uint32_t));
    out->patch_edges = alloc_array(out->npatches, sizeof(uint16_t));
    if (!out->patch_cell || !out->patch_edges) return SDC_ERR_NOMEM;
    for (size_t c = 0; c < n; c++)
        for (uint32_t p = out->cell_first[c], l = 0; p < out->cell_first[c + 1]; p++, l++) {
            out->patch_cell[p] = (uint32_t)c;
            out->patch_edges[p] = loops[4 * c + l];
        }
    return SDC_OK;
}

/* Pass 2: face (c, a) -- the high face along a of cell c -- gets 2 face vertices when both
 * c's loops and its neighbour's hold both segments (rare: a counting pass, then a fill); each
 * face's pair ordered by lowest edge. */
static sdc_status face_vertices(sdc_dual_manifold *out, const sdc_grid *g, float level,
                                const uint8_t *both)
{
    const sdc_dual *d = &out->dual;
    size_t n = d->ncells, nface = 0;
    for (int fill = 0; fill < 2; fill++) {
        if (fill) {
            out->face = alloc_array(nface, sizeof(sdc_dual_face_vertex));
            if (!out->face) return SDC_ERR_NOMEM;
            nface = 0;
        }
        for (size_t c = 0; c < n; c++) {
            if (!(both[c] & 0x2a)) continue; /* bits 2a+1: high faces */
            const uint32_t *cell = d->cells + 3 * c;
            for (int a = 0; a < 3; a++) {
                if (!(both[c] >> (2 * a + 1) & 1)) continue;
                uint32_t nb[3] = { cell[0], cell[1], cell[2] };
                nb[a]++;
                long long o = sdc_dual_find_cell(d, nb[0], nb[1], nb[2]);
                if (o < 0 || !(both[o] >> (2 * a) & 1)) continue;
                double val[8];
                int in[8];
                unsigned char seg[2][2];
                cell_values(g, level, cell, val, in);
                face_segments(a, 1, val, in, seg);
                for (int s = 0; s < 2; s++) {
                    if (fill) {
                        sdc_dual_face_vertex *fv = out->face + nface;
                        fv->cell = (uint32_t)c;
                        fv->axis = (uint8_t)a;
                        int e0 = seg[s][0], e1 = seg[s][1];
                        fv->edge[0] = (uint8_t)(e0 < e1 ? e0 : e1);
                        fv->edge[1] = (uint8_t)(e0 < e1 ? e1 : e0);
                    }
                    nface++;
                }
            }
        }
    }
    out->nface = nface;
    /* Two segments of one face: order each face's pair by lowest edge. */
    for (size_t k = 0; k + 1 < nface; k += 2)
        if (out->face[k].edge[0] > out->face[k + 1].edge[0]) {
            sdc_dual_face_vertex t = out->face[k];
            out->face[k] = out->face[k + 1];
            out->face[k + 1] = t;
        }
    return SDC_OK;
}

/* Pass 3: the polygon of each quad (its four patches, and the face vertices on its sides);
 * returns the extra triangles the face vertices make. */
static size_t polygons(sdc_dual_manifold *out, int nt)
{
    const sdc_dual *d = &out->dual;
    long long nq = (long long)d->nquads;
    size_t extra = 0;
#pragma omp parallel for num_threads(nt) schedule(static, 4096) reduction(+ : extra)
    for (long long q = 0; q < nq; q++) {
        const sdc_dual_quad *dq = d->quads + q;
        sdc_dual_mpoly *mp = out->polys + q;
        int le[4];
        for (int i = 0; i < 4; i++) {
            const uint32_t *cell = d->cells + 3 * (size_t)dq->q[i];
            int e = local_edge(cell, dq->node, dq->axis);
            le[i] = e;
            uint32_t p = out->cell_first[dq->q[i]];
            while (p + 1 < out->cell_first[dq->q[i] + 1] && !(out->patch_edges[p] >> e & 1)) p++;
            mp->v[i] = p;
        }
        for (int i = 0; i < 4; i++) {
            mp->side[i] = UINT32_MAX;
            if (!out->nface) continue;
            uint32_t x = dq->q[i], y = dq->q[(i + 1) % 4];
            const uint32_t *cx = d->cells + 3 * (size_t)x, *cy = d->cells + 3 * (size_t)y;
            int a = cx[0] != cy[0] ? 0 : cx[1] != cy[1] ? 1 : 2;
            int xlow = cx[a] < cy[a];
            uint32_t low = xlow ? x : y;
            mp->side[i] = find_face_vertex(out, low, a, xlow ? le[i] : le[(i + 1) % 4]);
            extra += mp->side[i] != UINT32_MAX;
        }
    }
    return extra;
}

sdc_status sdc_dual_manifold_build(const sdc_grid *g, float level, int threads,
                                   sdc_dual_manifold *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    sdc_status st = sdc_dual_build(g, level, threads, &out->dual);
    if (st) return st;
    const sdc_dual *d = &out->dual;
    int nt = threads > 0 ? threads : 1;
    size_t n = d->ncells;
    if (n > UINT32_MAX / 4) {
        st = SDC_ERR_RANGE;
        goto fail;
    }
    uint16_t *loops = alloc_array(n, 4 * sizeof(uint16_t));
    uint8_t *both = alloc_array(n, 1);
    out->cell_first = alloc_array(n + 1, sizeof(uint32_t));
    out->polys = alloc_array(d->nquads, sizeof(sdc_dual_mpoly));
    st = SDC_ERR_NOMEM;
    if (loops && both && out->cell_first && out->polys) {
        loops_pass(g, level, d, nt, loops, both, out->cell_first);
        st = patches(out, loops);
        if (!st) st = face_vertices(out, g, level, both);
    }
    free(loops);
    free(both);
    if (st) goto fail;
    out->ntris = 2 * d->nquads + polygons(out, nt);
    return SDC_OK;
fail:
    sdc_dual_manifold_free(out);
    return st;
}

/* Crossing of local edge e of cell `cell`, world coordinates (double). */
static void edge_crossing(const sdc_grid *g, float level, const uint32_t *cell, int e, double p[3])
{
    int k0 = cell_edges[e][0], axis = cell_edges[e][1], k1 = k0 + (4 >> axis);
    size_t n0[3], n1[3];
    for (int a = 0; a < 3; a++) {
        n0[a] = cell[a] + (size_t)((k0 >> (2 - a)) & 1);
        n1[a] = cell[a] + (size_t)((k1 >> (2 - a)) & 1);
    }
    double f0 = g->values[sdc_grid_index(g, n0[0], n0[1], n0[2])];
    double f1 = g->values[sdc_grid_index(g, n1[0], n1[1], n1[2])];
    double t = f1 != f0 ? ((double)level - f0) / (f1 - f0) : 0.5;
    for (int a = 0; a < 3; a++) {
        double h = g->spacing[a];
        double x = (double)n0[a] + (a == axis ? t : 0.0);
        p[a] = g->origin[a] + h * x;
    }
}

sdc_status sdc_dual_manifold_face_points(const sdc_grid *g, const sdc_dual_manifold *m,
                                         float *verts)
{
    if (!g || !g->values || !m || (m->nface && (!verts || !m->face))) return SDC_ERR_INVALID;
    const sdc_dual *d = &m->dual;
    if (d->dims[0] != g->nx || d->dims[1] != g->ny || d->dims[2] != g->nz) return SDC_ERR_INVALID;
    for (size_t k = 0; k < m->nface; k++) {
        const sdc_dual_face_vertex *f = m->face + k;
        if (f->cell >= d->ncells || f->edge[0] > 11 || f->edge[1] > 11) return SDC_ERR_INVALID;
        double p0[3], p1[3];
        edge_crossing(g, d->level, d->cells + 3 * (size_t)f->cell, f->edge[0], p0);
        edge_crossing(g, d->level, d->cells + 3 * (size_t)f->cell, f->edge[1], p1);
        for (int a = 0; a < 3; a++) verts[3 * (m->npatches + k) + a] = (float)(0.5 * (p0[a] + p1[a]));
    }
    return SDC_OK;
}

sdc_status sdc_dual_manifold_to_mesh(const sdc_dual_manifold *m, const float *verts,
                                     sdc_mesh *out)
{
    if (!out) return SDC_ERR_INVALID;
    sdc_mesh_free(out);
    if (!m) return SDC_ERR_INVALID;
    size_t nv = sdc_dual_manifold_nverts(m), nq = m->dual.nquads;
    if ((nv && !verts) || (nq && !m->polys)) return SDC_ERR_INVALID;
    if (nv > UINT32_MAX) return SDC_ERR_RANGE;
    sdc_mesh mm = { 0 };
    sdc_status st = sdc_mesh_reserve(&mm, nv, m->ntris);
    if (st) {
        sdc_mesh_free(&mm);
        return st;
    }
    if (nv) memcpy(mm.verts, verts, nv * 3 * sizeof(float));
    uint32_t *t = mm.tris;
    size_t nt = 0;
    for (size_t q = 0; q < nq; q++) {
        const sdc_dual_mpoly *p = m->polys + q;
        uint32_t ring[8];
        int k = 0, first = -1;
        for (int i = 0; i < 4; i++) {
            ring[k++] = p->v[i];
            if (p->side[i] != UINT32_MAX) {
                if (first < 0) first = k;
                ring[k++] = p->side[i];
            }
        }
        if (first < 0) {
            /* the fixed A-C diagonal of sdc_dual_to_mesh */
            t[0] = ring[0], t[1] = ring[1], t[2] = ring[2];
            t[3] = ring[0], t[4] = ring[2], t[5] = ring[3];
            t += 6;
            nt += 2;
            continue;
        }
        /* Fan from the first inserted vertex: its diagonals join it to vertices that share no
         * other polygon with it, so each is used by exactly these two triangles. */
        for (int j = 1; j + 1 < k; j++) {
            if (nt == m->ntris) break; /* inconsistent polys: not reached */
            t[0] = ring[first];
            t[1] = ring[(first + j) % k];
            t[2] = ring[(first + j + 1) % k];
            t += 3;
            nt++;
        }
    }
    mm.nv = nv;
    mm.nt = nt;
    *out = mm;
    return SDC_OK;
}
