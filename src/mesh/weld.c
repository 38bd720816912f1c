/* Exact-position vertex welding: the STL readers' incremental welder (mesh_io.h) and
 * sdc_mesh_weld (sdc/mesh.h). */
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
