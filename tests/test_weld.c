/* sdc_mesh_weld: exact-position merging, sliver removal, order, errors; and its purpose:
 * Marching Cubes on grids with nodes exactly on the level gives, once welded, a closed mesh
 * without zero-area triangles or coincident vertices. */
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"

static void test_small(void)
{
    /* Two triangles sharing an edge given twice (vertices 1,4 and 2,3 coincide), a sliver
     * (0, 5, 6 where 6 is a copy of 0), and -0 vs +0. */
    float v[] = { 0, 0, 0,  1, 0, 0,  0, 1, 0,  0, 1, 0,  1, 0, 0,  1, 1, 0,  -0.0f, 0, -0.0f };
    uint32_t t[] = { 0, 1, 2,  3, 4, 5,  0, 5, 6 };
    sdc_mesh m = { 0 };
    CHECK(sdc_mesh_reserve(&m, 7, 3) == SDC_OK);
    memcpy(m.verts, v, sizeof v);
    memcpy(m.tris, t, sizeof t);
    m.nv = 7, m.nt = 3;
    sdc_mesh_weld_stats s;
    CHECK(sdc_mesh_weld(&m, &s) == SDC_OK);
    CHECK(m.nv == 4 && m.nt == 2 && s.merged_vertices == 3 && s.dropped_triangles == 1);
    uint32_t want[] = { 0, 1, 2,  2, 1, 3 };
    CHECK(memcmp(m.tris, want, sizeof want) == 0);
    CHECK(m.verts[9] == 1 && m.verts[10] == 1 && m.verts[11] == 0);
    /* Idempotent. */
    CHECK(sdc_mesh_weld(&m, &s) == SDC_OK && s.merged_vertices == 0 && s.dropped_triangles == 0);
    /* A bad index leaves the mesh as it was. */
    m.tris[0] = 9;
    CHECK(sdc_mesh_weld(&m, &s) == SDC_ERR_INVALID && m.nv == 4 && m.nt == 2);
    CHECK(sdc_mesh_weld(NULL, &s) == SDC_ERR_INVALID);
    sdc_mesh_free(&m);
    sdc_mesh e = { 0 };
    CHECK(sdc_mesh_weld(&e, NULL) == SDC_OK && e.nv == 0);
}

/* A box whose faces lie exactly on grid planes: many nodes have value 0. */
static void test_mc_exact_level(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 17, 17, 17) == SDC_OK);
    for (size_t k = 0; k < 17; k++)
        for (size_t j = 0; j < 17; j++)
            for (size_t i = 0; i < 17; i++) {
                /* L-infinity distance to the box [4,12]^3 in node units (exact zeros on it). */
                double d = 0;
                double c[3] = { (double)i, (double)j, (double)k };
                for (int a = 0; a < 3; a++) {
                    double e = c[a] < 8 ? 4 - c[a] : c[a] - 12;
                    if (a == 0 || e > d) d = e;
                }
                g.values[(i * 17 + j) * 17 + k] = (float)d;
            }
    sdc_mesh m = { 0 };
    sdc_mc_options o = { 0.0f, 1 };
    CHECK(sdc_mc_extract(&g, &o, &m, NULL) == SDC_OK && m.nt > 0);
    sdc_mesh_topology t1;
    sdc_si_result si0;
    CHECK(sdc_si_count(&m, 1, &si0, NULL, NULL) == SDC_OK);
    sdc_mesh_weld_stats s;
    CHECK(sdc_mesh_weld(&m, &s) == SDC_OK);
    CHECK(sdc_mesh_topology_compute(&m, &t1) == SDC_OK);
    CHECKF(si0.degenerate > 0 && s.dropped_triangles > 0 && s.merged_vertices > 0,
           "zero-area before %zu, dropped %zu", si0.degenerate, s.dropped_triangles);
    CHECKF(t1.degenerate_triangles == 0 && t1.boundary_edges == 0 && t1.nonmanifold_edges == 0 &&
           t1.components == 1 && t1.euler == 2,
           "after: degenerate %zu boundary %zu nonmanifold %zu components %zu euler %lld",
           t1.degenerate_triangles, t1.boundary_edges, t1.nonmanifold_edges, t1.components,
           t1.euler);
    sdc_si_result si;
    CHECK(sdc_si_count(&m, 1, &si, NULL, NULL) == SDC_OK && si.si == 0);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

/* sdc_mesh_weld_grid == sdc_mesh_weld, bytes and stats, on MC meshes of grids with many
 * exact-level nodes, values that round onto nodes, interior vertices (random grids have
 * ambiguous cells), several geometries, and geometries too fine for float32 (the fallback). */
static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double urand(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}

static void weld_both(const sdc_grid *g, float level, int *interior_seen, int *merged_seen)
{
    sdc_mesh a = { 0 }, b = { 0 };
    sdc_mc_options o = { level, 1 };
    sdc_mc_stats ms;
    CHECK(sdc_mc_extract(g, &o, &a, &ms) == SDC_OK);
    CHECK(sdc_mc_extract(g, &o, &b, NULL) == SDC_OK);
    size_t dims[3] = { g->nx, g->ny, g->nz };
    sdc_mesh_weld_stats sa, sb;
    CHECK(sdc_mesh_weld(&a, &sa) == SDC_OK);
    CHECK(sdc_mesh_weld_grid(&b, dims, g->origin, g->spacing, ms.interior_vertices, &sb) == SDC_OK);
    CHECKF(a.nv == b.nv && a.nt == b.nt && sa.merged_vertices == sb.merged_vertices &&
           sa.dropped_triangles == sb.dropped_triangles &&
           memcmp(a.verts, b.verts, 3 * a.nv * sizeof *a.verts) == 0 &&
           memcmp(a.tris, b.tris, 3 * a.nt * sizeof *a.tris) == 0,
           "weld %zu v %zu t (merged %zu dropped %zu), weld_grid %zu v %zu t (%zu, %zu)", a.nv,
           a.nt, sa.merged_vertices, sa.dropped_triangles, b.nv, b.nt, sb.merged_vertices,
           sb.dropped_triangles);
    *interior_seen |= ms.interior_vertices > 0;
    *merged_seen |= sa.merged_vertices > 0;
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
}

static void test_weld_grid_same(void)
{
    int interior = 0, merged = 0;
    for (int trial = 0; trial < 40; trial++) {
        size_t n[3] = { 6 + (size_t)(urand() * 10), 6 + (size_t)(urand() * 10), 6 + (size_t)(urand() * 70) };
        sdc_grid g;
        CHECK(sdc_grid_init(&g, n[0], n[1], n[2]) == SDC_OK);
        int kind = trial % 4;
        for (int a = 0; a < 3; a++) {
            if (trial % 3 == 1) g.origin[a] = -3.7 + a, g.spacing[a] = 0.1 + 0.07 * a;
            if (trial % 3 == 2) g.origin[a] = 1e3 * (a + 1), g.spacing[a] = 1.0 / 3.0;
        }
        for (size_t x = 0; x < n[0] * n[1] * n[2]; x++) {
            double r = urand();
            /* 0: few values {-1, 0, 1}: many exact-level nodes; 1: tiny values that round
               onto nodes; 2: smooth-ish random; 3: a mix */
            g.values[x] = kind == 0   ? (float)((int)(r * 3) - 1)
                          : kind == 1 ? (float)((r - 0.5) * (urand() < 0.5 ? 1e-12 : 1.0))
                          : kind == 2 ? (float)(r - 0.5)
                                      : (float)(urand() < 0.2 ? 0.0 : r - 0.5);
        }
        weld_both(&g, 0.0f, &interior, &merged);
        sdc_grid_free(&g);
    }
    CHECK(interior && merged);
    /* Too fine for float32 (nodes 1e-3 apart at 1e6 collapse): the general weld. */
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 12, 12, 12) == SDC_OK);
    for (int a = 0; a < 3; a++) g.origin[a] = 1e6, g.spacing[a] = 1e-3;
    for (size_t x = 0; x < 12 * 12 * 12; x++) g.values[x] = (float)((int)(urand() * 3) - 1);
    weld_both(&g, 0.0f, &interior, &merged);
    sdc_grid_free(&g);
    /* Not an MC mesh of that grid (a wrong interior count): the general weld, same result. */
    float v[] = { 0, 0, 0,  1, 0, 0,  0, 1, 0,  0, 1, 0 };
    uint32_t t[] = { 0, 1, 2,  3, 1, 0 };
    sdc_mesh m = { 0 };
    CHECK(sdc_mesh_reserve(&m, 4, 2) == SDC_OK);
    memcpy(m.verts, v, sizeof v);
    memcpy(m.tris, t, sizeof t);
    m.nv = 4, m.nt = 2;
    size_t d3[3] = { 2, 2, 2 };
    double o3[3] = { 0, 0, 0 }, s3[3] = { 1, 1, 1 };
    sdc_mesh_weld_stats s;
    CHECK(sdc_mesh_weld_grid(&m, d3, o3, s3, 3, &s) == SDC_OK && m.nv == 3 &&
          s.merged_vertices == 1 && s.dropped_triangles == 0);
    CHECK(sdc_mesh_weld_grid(&m, NULL, o3, s3, 0, &s) == SDC_ERR_INVALID);
    m.tris[0] = 7;
    CHECK(sdc_mesh_weld_grid(&m, d3, o3, s3, 0, &s) == SDC_ERR_INVALID && m.nv == 3);
    sdc_mesh_free(&m);
}

int main(void)
{
    RUN(test_small);
    RUN(test_mc_exact_level);
    RUN(test_weld_grid_same);
    return check_report();
}
