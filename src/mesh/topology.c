/* Edge-based topology statistics of a triangle mesh (see sdc_mesh_topology in sdc/mesh.h).
 * Every triangle contributes three directed half-edges; sorting them by their undirected key
 * groups the uses of each edge, so no hash table is needed and the result is deterministic. */
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "core/diag.h"

typedef struct half_edge {
    uint32_t lo, hi;   /* undirected key */
    uint32_t forward;  /* 1 if traversed lo -> hi */
} half_edge;

static int cmp_half_edge(const void *pa, const void *pb)
{
    const half_edge *a = pa, *b = pb;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    return (int)a->forward - (int)b->forward;
}

static uint32_t uf_find(uint32_t *parent, uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

static void uf_union(uint32_t *parent, uint32_t a, uint32_t b)
{
    a = uf_find(parent, a);
    b = uf_find(parent, b);
    if (a == b) return;
    if (a < b) parent[b] = a;
    else parent[a] = b;
}

sdc_status sdc_mesh_topology_compute(const sdc_mesh *m, sdc_mesh_topology *out)
{
    if (!m || !out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (m->nv > UINT32_MAX) return SDC_ERR_RANGE;
    for (size_t t = 0; t < 3 * m->nt; t++)
        if (m->tris[t] >= m->nv) return SDC_ERR_INVALID;
    size_t nh;
    if (!sdc__mul_ok(m->nt, 3, &nh)) return SDC_ERR_RANGE;
    half_edge *he = malloc((nh ? nh : 1) * sizeof *he);
    uint32_t *parent = malloc((m->nv ? m->nv : 1) * sizeof *parent);
    unsigned char *used = calloc(m->nv ? m->nv : 1, 1);
    if (!he || !parent || !used) {
        free(he);
        free(parent);
        free(used);
        return SDC_ERR_NOMEM;
    }
    for (size_t v = 0; v < m->nv; v++) parent[v] = (uint32_t)v;
    size_t n = 0;
    for (size_t t = 0; t < m->nt; t++) {
        const uint32_t *tri = m->tris + 3 * t;
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) out->degenerate_triangles++;
        for (int e = 0; e < 3; e++) {
            uint32_t a = tri[e], b = tri[(e + 1) % 3];
            used[a] = 1;
            uf_union(parent, a, b);
            if (a == b) continue; /* a collapsed edge is not an edge */
            he[n].lo = a < b ? a : b;
            he[n].hi = a < b ? b : a;
            he[n].forward = a < b;
            n++;
        }
    }
    qsort(he, n, sizeof *he, cmp_half_edge);
    for (size_t i = 0; i < n;) {
        size_t j = i, fwd = 0;
        while (j < n && he[j].lo == he[i].lo && he[j].hi == he[i].hi) {
            fwd += he[j].forward;
            j++;
        }
        size_t uses = j - i;
        out->edges++;
        if (uses == 1) out->boundary_edges++;
        else if (uses > 2) out->nonmanifold_edges++;
        else if (fwd != 1) out->misoriented_edges++;
        i = j;
    }
    for (size_t v = 0; v < m->nv; v++) {
        if (!used[v]) continue;
        out->referenced_vertices++;
        if (uf_find(parent, (uint32_t)v) == v) out->components++;
    }
    out->euler = (long long)out->referenced_vertices - (long long)out->edges + (long long)m->nt;
    free(he);
    free(parent);
    free(used);
    return SDC_OK;
}
