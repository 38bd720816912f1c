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

int main(void)
{
    RUN(test_small);
    RUN(test_mc_exact_level);
    return check_report();
}
