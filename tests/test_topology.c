/* sdc_mesh_topology_compute (bucketed by vertex) against a naive reference (every half-edge
 * compared with every other) on random meshes with boundary, non-manifold, misoriented and
 * collapsed edges, isolated vertices and a vertex of high degree (a bucket past the
 * insertion-sort size). */
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"

static void naive(const sdc_mesh *m, sdc_mesh_topology *t)
{
    memset(t, 0, sizeof *t);
    size_t nh = 3 * m->nt;
    uint32_t *lo = malloc(nh * sizeof *lo), *hi = malloc(nh * sizeof *hi);
    unsigned char *fw = malloc(nh), *seen = calloc(nh, 1), *used = calloc(m->nv + 1, 1);
    uint32_t *comp = malloc((m->nv + 1) * sizeof *comp);
    size_t n = 0;
    for (size_t v = 0; v < m->nv; v++) comp[v] = (uint32_t)v;
    for (size_t f = 0; f < m->nt; f++) {
        const uint32_t *r = m->tris + 3 * f;
        if (r[0] == r[1] || r[1] == r[2] || r[0] == r[2]) t->degenerate_triangles++;
        for (int e = 0; e < 3; e++) {
            uint32_t a = r[e], b = r[(e + 1) % 3];
            used[a] = 1;
            /* components: relabel the larger label everywhere (quadratic, fine here) */
            uint32_t ca = comp[a], cb = comp[b], keep = ca < cb ? ca : cb, drop = ca < cb ? cb : ca;
            for (size_t v = 0; v < m->nv; v++)
                if (comp[v] == drop) comp[v] = keep;
            if (a == b) continue;
            lo[n] = a < b ? a : b, hi[n] = a < b ? b : a, fw[n] = a < b, n++;
        }
    }
    for (size_t i = 0; i < n; i++) {
        if (seen[i]) continue;
        size_t uses = 0, fwd = 0;
        for (size_t j = i; j < n; j++)
            if (lo[j] == lo[i] && hi[j] == hi[i]) seen[j] = 1, uses++, fwd += fw[j];
        t->edges++;
        if (uses == 1) t->boundary_edges++;
        else if (uses > 2) t->nonmanifold_edges++;
        else if (fwd != 1) t->misoriented_edges++;
    }
    for (size_t v = 0; v < m->nv; v++) {
        if (!used[v]) continue;
        t->referenced_vertices++;
        t->components += comp[v] == v;
    }
    t->euler = (long long)t->referenced_vertices - (long long)t->edges + (long long)m->nt;
    free(lo), free(hi), free(fw), free(seen), free(used), free(comp);
}

static void test_random(void)
{
    uint32_t r = 7;
    size_t seen_b = 0, seen_n = 0, seen_m = 0, seen_d = 0, seen_c = 0;
    for (int trial = 0; trial < 60; trial++) {
        size_t nv = 5 + (size_t)(trial * 7 % 120), nt = 1 + (size_t)(trial * 13 % 300);
        sdc_mesh m = { 0 };
        CHECK(sdc_mesh_reserve(&m, nv, nt) == SDC_OK);
        m.nv = nv, m.nt = nt;
        for (size_t v = 0; v < 3 * nv; v++) m.verts[v] = (float)v;
        for (size_t f = 0; f < nt; f++)
            for (int c = 0; c < 3; c++) {
                r = r * 1664525u + 1013904223u;
                /* small meshes reuse edges often; trial % 3 == 0 gives vertex 0 a degree of
                   about a third of the triangles */
                uint32_t v = (r >> 8) % (uint32_t)(trial % 2 ? nv : 1 + nv / 3);
                if (trial % 3 == 0 && c == 0 && (r >> 28) < 6) v = 0;
                m.tris[3 * f + (size_t)c] = v;
            }
        sdc_mesh_topology a, b;
        CHECK(sdc_mesh_topology_compute(&m, &a) == SDC_OK);
        naive(&m, &b);
        CHECKF(a.edges == b.edges && a.boundary_edges == b.boundary_edges &&
                   a.nonmanifold_edges == b.nonmanifold_edges &&
                   a.misoriented_edges == b.misoriented_edges && a.components == b.components &&
                   a.degenerate_triangles == b.degenerate_triangles &&
                   a.referenced_vertices == b.referenced_vertices && a.euler == b.euler,
               "trial %d: edges %zu/%zu boundary %zu/%zu nonmanifold %zu/%zu misoriented "
               "%zu/%zu components %zu/%zu", trial, a.edges, b.edges, a.boundary_edges,
               b.boundary_edges, a.nonmanifold_edges, b.nonmanifold_edges, a.misoriented_edges,
               b.misoriented_edges, a.components, b.components);
        seen_b += b.boundary_edges, seen_n += b.nonmanifold_edges;
        seen_m += b.misoriented_edges, seen_d += b.degenerate_triangles, seen_c += b.components > 1;
        sdc_mesh_free(&m);
    }
    CHECK(seen_b && seen_n && seen_m && seen_d && seen_c);
}

int main(void)
{
    RUN(test_random);
    return check_report();
}
