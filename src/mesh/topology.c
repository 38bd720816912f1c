/* Edge-based topology statistics of a triangle mesh (see sdc_mesh_topology in sdc/mesh.h).
 * Every triangle contributes three directed half-edges; grouping them by their undirected key
 * (lo, hi) groups the uses of each edge, so no hash table is needed and the result is
 * deterministic. The grouping is a counting sort by lo (one bucket per vertex), then each
 * bucket, a vertex's few edges, sorted by hi: linear time, where a comparison sort of all
 * half-edges was most of `sdc mesh`'s report on large meshes. */
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "core/diag.h"

/* A half-edge in its bucket lo: hi << 1 | forward (1 if traversed lo -> hi). */
static int cmp_u64(const void *pa, const void *pb)
{
    uint64_t a = *(const uint64_t *)pa, b = *(const uint64_t *)pb;
    return a < b ? -1 : a > b;
}

static void sort_bucket(uint64_t *k, size_t n)
{
    if (n > 32) {
        qsort(k, n, sizeof *k, cmp_u64);
        return;
    }
    for (size_t i = 1; i < n; i++) {
        uint64_t x = k[i];
        size_t j = i;
        while (j > 0 && k[j - 1] > x) {
            k[j] = k[j - 1];
            j--;
        }
        k[j] = x;
    }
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
    uint64_t *he = malloc((nh ? nh : 1) * sizeof *he);
    size_t *start = calloc(m->nv + 1, sizeof *start);
    uint32_t *parent = malloc((m->nv ? m->nv : 1) * sizeof *parent);
    unsigned char *used = calloc(m->nv ? m->nv : 1, 1);
    if (!he || !start || !parent || !used) {
        free(he);
        free(start);
        free(parent);
        free(used);
        return SDC_ERR_NOMEM;
    }
    for (size_t v = 0; v < m->nv; v++) parent[v] = (uint32_t)v;
    /* Pass 1: components, degenerate triangles, and the bucket sizes. */
    for (size_t t = 0; t < m->nt; t++) {
        const uint32_t *tri = m->tris + 3 * t;
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) out->degenerate_triangles++;
        for (int e = 0; e < 3; e++) {
            uint32_t a = tri[e], b = tri[(e + 1) % 3];
            used[a] = 1;
            uf_union(parent, a, b);
            if (a == b) continue; /* a collapsed edge is not an edge */
            start[(a < b ? a : b) + 1]++;
        }
    }
    for (size_t v = 0; v < m->nv; v++) start[v + 1] += start[v];
    size_t n = start[m->nv];
    /* Pass 2: scatter into the buckets (start[lo] advances to the bucket's end). */
    for (size_t t = 0; t < m->nt; t++) {
        const uint32_t *tri = m->tris + 3 * t;
        for (int e = 0; e < 3; e++) {
            uint32_t a = tri[e], b = tri[(e + 1) % 3];
            if (a == b) continue;
            uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
            he[start[lo]++] = (uint64_t)hi << 1 | (uint64_t)(a < b);
        }
    }
    for (size_t v = 0, b0 = 0; v < m->nv; v++) {
        size_t b1 = start[v];
        sort_bucket(he + b0, b1 - b0);
        for (size_t i = b0; i < b1;) {
            size_t j = i, fwd = 0;
            while (j < b1 && he[j] >> 1 == he[i] >> 1) {
                fwd += (size_t)(he[j] & 1);
                j++;
            }
            size_t uses = j - i;
            out->edges++;
            if (uses == 1) out->boundary_edges++;
            else if (uses > 2) out->nonmanifold_edges++;
            else if (fwd != 1) out->misoriented_edges++;
            i = j;
        }
        b0 = b1;
    }
    (void)n;
    for (size_t v = 0; v < m->nv; v++) {
        if (!used[v]) continue;
        out->referenced_vertices++;
        if (uf_find(parent, (uint32_t)v) == v) out->components++;
    }
    out->euler = (long long)out->referenced_vertices - (long long)out->edges + (long long)m->nt;
    free(he);
    free(start);
    free(parent);
    free(used);
    return SDC_OK;
}
