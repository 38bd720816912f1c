/* Exact-position vertex welding: the STL readers' incremental welder (mesh_io.h) and
 * sdc_mesh_weld (sdc/mesh.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

static uint32_t canon(float f) { return f == 0 ? 0u : sdc__bits_f32(f); }

static uint64_t hash3(uint32_t a, uint32_t b, uint32_t c)
{
    uint64_t h = a * 0x9E3779B97F4A7C15ull;
    h = (h ^ (h >> 32) ^ b) * 0xC2B2AE3D27D4EB4Full;
    h = (h ^ (h >> 29) ^ c) * 0x165667B19E3779F9ull;
    return h ^ (h >> 32);
}

static sdc__weld_slot *alloc_slots(size_t cap)
{
    sdc__weld_slot *t = malloc(cap * sizeof *t);
    if (t)
        for (size_t i = 0; i < cap; i++) t[i].id = UINT32_MAX;
    return t;
}

int sdc__welder_init(sdc__welder *w, size_t expect)
{
    size_t cap = 64;
    while (cap < 2 * expect && cap < ((size_t)1 << 40)) cap *= 2;
    w->table = alloc_slots(cap);
    w->mask = cap - 1;
    w->used = 0;
    return w->table != NULL;
}

static int welder_grow(sdc__welder *w)
{
    size_t cap = 2 * (w->mask + 1);
    sdc__weld_slot *t = alloc_slots(cap);
    if (!t) return 0;
    for (size_t i = 0; i <= w->mask; i++) {
        const sdc__weld_slot *e = &w->table[i];
        if (e->id == UINT32_MAX) continue;
        size_t s = (size_t)hash3(e->k[0], e->k[1], e->k[2]) & (cap - 1);
        while (t[s].id != UINT32_MAX) s = (s + 1) & (cap - 1);
        t[s] = *e;
    }
    free(w->table);
    w->table = t;
    w->mask = cap - 1;
    return 1;
}

int sdc__welder_add(sdc__welder *w, sdc_mesh *m, const float *p, uint32_t *id)
{
    uint32_t kx = canon(p[0]), ky = canon(p[1]), kz = canon(p[2]);
    size_t s = (size_t)hash3(kx, ky, kz) & w->mask;
    for (;;) {
        sdc__weld_slot *e = &w->table[s];
        if (e->id == UINT32_MAX) break;
        if (e->k[0] == kx && e->k[1] == ky && e->k[2] == kz) {
            *id = e->id;
            return 1;
        }
        s = (s + 1) & w->mask;
    }
    if (m->nv >= UINT32_MAX - 1 || sdc_mesh_push_vertex(m, p[0], p[1], p[2])) return 0;
    *id = (uint32_t)(m->nv - 1);
    sdc__weld_slot *e = &w->table[s];
    e->k[0] = kx;
    e->k[1] = ky;
    e->k[2] = kz;
    e->id = *id;
    if (++w->used > (w->mask + 1) / 2 && !welder_grow(w)) return 0;
    return 1;
}

sdc_status sdc_mesh_weld(sdc_mesh *m, sdc_mesh_weld_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!m || (m->nv && !m->verts) || (m->nt && !m->tris)) return SDC_ERR_INVALID;
    for (size_t i = 0; i < 3 * m->nt; i++)
        if (m->tris[i] >= m->nv) return SDC_ERR_INVALID;
    if (m->nv == 0) return SDC_OK;
    uint32_t *remap = malloc(m->nv * sizeof *remap);
    sdc_mesh w = { 0 };
    sdc__welder wd;
    if (!remap || !sdc__welder_init(&wd, m->nv) || sdc_mesh_reserve(&w, m->nv, 0)) {
        free(remap);
        if (remap) free(wd.table);
        sdc_mesh_free(&w);
        return SDC_ERR_NOMEM;
    }
    for (size_t i = 0; i < m->nv; i++)
        if (!sdc__welder_add(&wd, &w, m->verts + 3 * i, &remap[i])) {
            free(remap);
            free(wd.table);
            sdc_mesh_free(&w);
            return SDC_ERR_NOMEM;
        }
    free(wd.table);
    size_t nt = 0;
    for (size_t t = 0; t < m->nt; t++) {
        uint32_t a = remap[m->tris[3 * t]], b = remap[m->tris[3 * t + 1]];
        uint32_t c = remap[m->tris[3 * t + 2]];
        if (a == b || b == c || a == c) continue;
        m->tris[3 * nt] = a, m->tris[3 * nt + 1] = b, m->tris[3 * nt + 2] = c;
        nt++;
    }
    if (stats) {
        stats->merged_vertices = m->nv - w.nv;
        stats->dropped_triangles = m->nt - nt;
    }
    memcpy(m->verts, w.verts, 3 * w.nv * sizeof *w.verts);
    m->nv = w.nv;
    m->nt = nt;
    free(remap);
    sdc_mesh_free(&w);
    return SDC_OK;
}

/* ---- sdc_mesh_weld_grid ------------------------------------------------------------------
 * Legend: f_a(n) = (float)(origin[a] + spacing[a] * n), the float coordinate of node n along
 * axis a, computed as sdc_mc_extract computes it; a coordinate "on the lattice" is one equal to
 * some f_a(n), 0 <= n < dims[a]; L(v) = how many of v's three coordinates are on it.
 *
 * Why only L = 3 and L = 1 vertices can have a twin (a vertex at the same position), when
 * every f_a is strictly increasing and exactly `free` vertices have L <= 1: a Marching Cubes
 * vertex on a grid edge along axis a is (f(n + t) on a, two lattice coordinates), t in [0, 1],
 * so L >= 2; f rounds monotonically, so f(n + t) lies in [f_a(n), f_a(n + 1)]. If the edge
 * vertices are the nv - free with L >= 2, the free (interior) vertices all have L <= 1. Twins
 * have the same L. Two L = 2 vertices at one position sit on one grid line inside one open
 * interval (f(n), f(n + 1)): one edge, and MC makes one vertex per edge. Two L = 0 vertices
 * at one position lie inside one cell, which has one interior vertex. So the twins are among
 * the L = 3 vertices (vertices on nodes exactly at or rounded onto the level) and the L = 1
 * ones (interior vertices on a cell face, degenerate cells only); only they are hashed. */

/* Index n with f[n] == x in the strictly increasing f[0..n), or -1. */
static long lattice_find(const float *f, size_t n, double origin, double spacing, float x)
{
    double u = ((double)x - origin) / spacing;
    if (!(u > -1.0) || !(u < (double)n)) return -1; /* also NaN */
    size_t i = u < 0 ? 0 : (size_t)(u + 0.5);
    if (i >= n) i = n - 1;
    while (i + 1 < n && f[i] < x) i++;
    while (i > 0 && f[i] > x) i--;
    return f[i] == x ? (long)i : -1;
}

sdc_status sdc_mesh_weld_grid(sdc_mesh *m, const size_t dims[3], const double origin[3],
                              const double spacing[3], size_t free_vertices,
                              sdc_mesh_weld_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!m || (m->nv && !m->verts) || (m->nt && !m->tris) || !dims || !origin || !spacing)
        return SDC_ERR_INVALID;
    for (size_t i = 0; i < 3 * m->nt; i++)
        if (m->tris[i] >= m->nv) return SDC_ERR_INVALID;
    if (m->nv == 0) return SDC_OK;
    size_t nl = dims[0] + dims[1] + dims[2];
    for (int a = 0; a < 3; a++)
        if (dims[a] < 2 || dims[a] > ((size_t)1 << 31) || !(spacing[a] > 0) ||
            !isfinite(origin[a]) || !isfinite(spacing[a]))
            return sdc_mesh_weld(m, stats);
    float *lat = malloc(nl * sizeof *lat);
    unsigned char *L = malloc(m->nv);
    if (!lat || !L) {
        free(lat);
        free(L);
        return SDC_ERR_NOMEM;
    }
    float *f[3] = { lat, lat + dims[0], lat + dims[0] + dims[1] };
    int monotone = 1;
    for (int a = 0; a < 3; a++)
        for (size_t n = 0; n < dims[a]; n++) {
            f[a][n] = (float)(origin[a] + spacing[a] * (double)n);
            if (n && !(f[a][n] > f[a][n - 1])) monotone = 0;
        }
    size_t ge2 = 0, cand = 0;
    for (size_t v = 0; v < m->nv && monotone; v++) {
        int l = 0;
        for (int a = 0; a < 3; a++)
            l += lattice_find(f[a], dims[a], origin[a], spacing[a], m->verts[3 * v + a]) >= 0;
        L[v] = (unsigned char)l;
        ge2 += l >= 2;
        cand += l == 3 || l == 1;
    }
    free(lat);
    if (!monotone || free_vertices > m->nv || ge2 != m->nv - free_vertices) {
        /* Not a mesh this shortcut can vouch for: weld it the general way. */
        free(L);
        return sdc_mesh_weld(m, stats);
    }
    /* first[v]: the earliest vertex at v's position (v itself when it has no earlier twin). */
    uint32_t *first = NULL;
    size_t merged = 0;
    if (cand) {
        size_t cap = 64;
        while (cap < 2 * cand) cap *= 2;
        sdc__weld_slot *t = alloc_slots(cap);
        first = malloc(m->nv * sizeof *first);
        if (!t || !first) {
            free(t);
            free(first);
            free(L);
            return SDC_ERR_NOMEM;
        }
        for (size_t v = 0; v < m->nv; v++) {
            first[v] = (uint32_t)v;
            if (L[v] != 3 && L[v] != 1) continue;
            const float *p = m->verts + 3 * v;
            uint32_t kx = canon(p[0]), ky = canon(p[1]), kz = canon(p[2]);
            size_t s = (size_t)hash3(kx, ky, kz) & (cap - 1);
            for (;;) {
                sdc__weld_slot *e = &t[s];
                if (e->id == UINT32_MAX) {
                    e->k[0] = kx, e->k[1] = ky, e->k[2] = kz, e->id = (uint32_t)v;
                    break;
                }
                if (e->k[0] == kx && e->k[1] == ky && e->k[2] == kz) {
                    first[v] = e->id;
                    merged++;
                    break;
                }
                s = (s + 1) & (cap - 1);
            }
        }
        free(t);
    }
    free(L);
    /* As sdc_mesh_weld: the kept vertices in order, each merged one mapped to its first. */
    if (merged) {
        size_t nv = 0;
        for (size_t v = 0; v < m->nv; v++) {
            if (first[v] != v) {
                first[v] = first[first[v]]; /* its first was kept and renumbered already */
                continue;
            }
            if (nv != v) memmove(m->verts + 3 * nv, m->verts + 3 * v, 3 * sizeof *m->verts);
            first[v] = (uint32_t)nv++;
        }
        m->nv = nv;
    }
    size_t nt = 0;
    for (size_t t = 0; t < m->nt; t++) {
        uint32_t a = m->tris[3 * t], b = m->tris[3 * t + 1], c = m->tris[3 * t + 2];
        if (merged) a = first[a], b = first[b], c = first[c];
        if (a == b || b == c || a == c) continue;
        m->tris[3 * nt] = a, m->tris[3 * nt + 1] = b, m->tris[3 * nt + 2] = c;
        nt++;
    }
    if (stats) {
        stats->merged_vertices = merged;
        stats->dropped_triangles = m->nt - nt;
    }
    m->nt = nt;
    free(first);
    return SDC_OK;
}
