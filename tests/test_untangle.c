/* Self-intersection removal (sdc/untangle.h): the all-centres mesh that the guarantee rests on
 * has no self-intersection; 10,000 random and noisy small grids meshed by unclamped DC (the
 * worst case) come out with none by the exact test, vertices in their cells, connectivity
 * unchanged; noisy analytic grids by SDC; identical bytes for 1 and 2 threads; bad arguments. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/untangle.h"
#include "support/check.h"
#include "support/fixtures.h"

/* A random grid: values uniform in [-1, 1] (every sign pattern), or a sphere plus noise. */
static void random_grid(sdc_grid *g, uint64_t *rng, int kind)
{
    size_t n[3];
    for (int a = 0; a < 3; a++) n[a] = 4 + (size_t)(fixture_unit(rng) * 4.0);
    CHECK(sdc_grid_init(g, n[0], n[1], n[2]) == SDC_OK);
    fixture_cubic_bounds(g);
    double c[3], r = 0.15 + 0.3 * fixture_unit(rng), sigma = fixture_unit(rng) * 0.6;
    for (int a = 0; a < 3; a++) c[a] = 0.2 * (fixture_unit(rng) - 0.5);
    for (size_t i = 0; i < n[0]; i++)
        for (size_t j = 0; j < n[1]; j++)
            for (size_t k = 0; k < n[2]; k++) {
                double v;
                if (kind == 0) {
                    v = 2.0 * fixture_unit(rng) - 1.0;
                } else {
                    double p[3] = { g->origin[0] + g->spacing[0] * (double)i,
                                    g->origin[1] + g->spacing[1] * (double)j,
                                    g->origin[2] + g->spacing[2] * (double)k };
                    double q = 0.0;
                    for (int a = 0; a < 3; a++) q += (p[a] - c[a]) * (p[a] - c[a]);
                    v = sqrt(q) - r + sigma * g->spacing[0] * (2.0 * fixture_unit(rng) - 1.0);
                }
                if (v == 0.0) v = 1e-3;
                g->values[sdc_grid_index(g, i, j, k)] = (float)v;
            }
}

static size_t si_of(const sdc_mesh *m)
{
    sdc_si_result r;
    CHECK(sdc_si_count(m, 1, &r, NULL, NULL) == SDC_OK);
    return r.si;
}

/* Every vertex in its closed cell (DC's unclamped vertices are clamped when moved). */
static size_t outside_moved(const sdc_grid *g, const sdc_dual *d, const sdc_mesh *before,
                            const sdc_mesh *after)
{
    size_t bad = 0;
    for (size_t c = 0; c < d->ncells; c++) {
        if (!memcmp(before->verts + 3 * c, after->verts + 3 * c, 3 * sizeof(float))) continue;
        for (int a = 0; a < 3; a++) {
            double lo = g->origin[a] + g->spacing[a] * (double)d->cells[3 * c + a];
            double x = after->verts[3 * c + a];
            bad += x < lo || x > lo + g->spacing[a];
        }
    }
    return bad;
}

static void test_centres_are_clean(void)
{
    uint64_t rng = 1;
    size_t meshes = 0, si = 0;
    for (int it = 0; it < 2000; it++) {
        sdc_grid g;
        random_grid(&g, &rng, it & 1);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
        float *v = malloc((d.ncells ? d.ncells : 1) * 3 * sizeof(float));
        for (size_t c = 0; c < d.ncells; c++)
            for (int a = 0; a < 3; a++)
                v[3 * c + a] = (float)(g.origin[a] + g.spacing[a] * ((double)d.cells[3 * c + a] + 0.5));
        sdc_mesh m = { 0 };
        CHECK(sdc_dual_to_mesh(&d, v, &m) == SDC_OK);
        meshes += m.nt > 0;
        si += si_of(&m);
        sdc_mesh_free(&m);
        free(v);
        sdc_dual_free(&d);
        sdc_grid_free(&g);
    }
    CHECKF(si == 0 && meshes > 1500, "%zu self-intersecting triangles over %zu meshes", si, meshes);
}

static void test_random_dc(void)
{
    uint64_t rng = 7;
    size_t with_si = 0, left = 0, outside = 0, changed_topo = 0, total_before = 0;
    for (int it = 0; it < 10000; it++) {
        sdc_grid g;
        random_grid(&g, &rng, it & 1);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
        float *v = malloc((d.ncells ? d.ncells : 1) * 3 * sizeof(float));
        sdc_dc_options o = { 0.0f, 0, 0.0, 1 }; /* unclamped: vertices may leave their cell */
        CHECK(sdc_dc_solve(&g, &d, &o, v, NULL) == SDC_OK);
        sdc_mesh m = { 0 }, m0 = { 0 };
        CHECK(sdc_dual_to_mesh(&d, v, &m) == SDC_OK);
        CHECK(sdc_dual_to_mesh(&d, v, &m0) == SDC_OK);
        sdc_untangle_stats st;
        CHECK(sdc_dual_untangle(&g, &d, 1, &m, &st) == SDC_OK);
        with_si += st.si_before > 0;
        total_before += st.si_before;
        size_t after = si_of(&m);
        left += after + st.si_after;
        outside += outside_moved(&g, &d, &m0, &m);
        changed_topo += m.nt != m0.nt ||
                        (m.nt && memcmp(m.tris, m0.tris, m.nt * 3 * sizeof(uint32_t)));
        sdc_mesh_free(&m);
        sdc_mesh_free(&m0);
        free(v);
        sdc_dual_free(&d);
        sdc_grid_free(&g);
    }
    CHECKF(left == 0 && outside == 0 && changed_topo == 0,
           "%zu SI left, %zu coordinates outside, %zu topology changes", left, outside,
           changed_topo);
    CHECKF(with_si > 1000, "only %zu of 10000 grids had self-intersections to remove (%zu)",
           with_si, total_before);
}

static void test_sdc_threads_and_args(void)
{
    sdc_nn_model model;
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, 8, SDC_NN_HEAD_SIGMOID);
    CHECK(sdc_nn_model_init(&model, &cfg) == SDC_OK);
    sdc_nn_model_init_params(&model, 3);
    const sdc_shape shapes[3] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_CSG };
    size_t removed = 0;
    for (int s = 0; s < 3; s++) {
        for (int res = 17; res <= 33; res += 16) {
            sdc_grid g;
            CHECK(sdc_grid_init(&g, (size_t)res, (size_t)res, (size_t)res) == SDC_OK);
            fixture_cubic_bounds(&g);
            double ctr[3] = { 0.011, -0.007, 0.013 };
            CHECK(sdc_grid_fill_shape(&g, shapes[s], ctr) == SDC_OK);
            uint64_t rng = 11;
            for (size_t i = 0; i < g.nx * g.ny * g.nz; i++)
                g.values[i] += (float)(0.4 * g.spacing[0] * (2.0 * fixture_unit(&rng) - 1.0));
            sdc_mesh a = { 0 }, b = { 0 };
            /* The gate in full whatever the noise (no fade): its QEF points, built from the
             * noisy gradients, fold triangles over, which is what this test needs. */
            sdc_sdc_options so;
            sdc_sdc_options_default(&so);
            so.gate_noise_hi = 0.0;
            CHECK(sdc_sdc_extract(&g, &model, &so, &a, NULL) == SDC_OK);
            CHECK(sdc_sdc_extract(&g, &model, &so, &b, NULL) == SDC_OK);
            sdc_dual d;
            CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
            sdc_untangle_stats s1, s2;
            CHECK(sdc_dual_untangle(&g, &d, 1, &a, &s1) == SDC_OK);
            CHECK(sdc_dual_untangle(&g, &d, 2, &b, &s2) == SDC_OK);
            CHECK(memcmp(a.verts, b.verts, a.nv * 3 * sizeof(float)) == 0);
            CHECK(s1.si_before == s2.si_before && s1.moved == s2.moved && s1.rounds == s2.rounds);
            CHECK(s1.si_after == 0 && si_of(&a) == 0);
            /* explicit targets at the cell centres: the same pass */
            {
                sdc_mesh c0 = { 0 };
                CHECK(sdc_sdc_extract(&g, &model, &so, &c0, NULL) == SDC_OK);
                float *tg = malloc(d.ncells * 3 * sizeof(float));
                for (size_t c = 0; c < d.ncells; c++)
                    for (int ax = 0; ax < 3; ax++)
                        tg[3 * c + ax] = (float)(g.origin[ax] +
                                                 g.spacing[ax] * ((double)d.cells[3 * c + ax] + 0.5));
                sdc_untangle_stats s3;
                CHECK(sdc_dual_untangle_to(&g, &d, tg, 1, &c0, &s3) == SDC_OK);
                CHECK(memcmp(c0.verts, a.verts, a.nv * 3 * sizeof(float)) == 0 &&
                      s3.moved == s1.moved);
                free(tg);
                sdc_mesh_free(&c0);
            }
            removed += s1.si_before;
            /* SDC's vertices stay strictly inside their cells. */
            size_t bad = 0;
            for (size_t c = 0; c < d.ncells; c++)
                for (int ax = 0; ax < 3; ax++) {
                    double lo = g.origin[ax] + g.spacing[ax] * (double)d.cells[3 * c + ax];
                    double x = a.verts[3 * c + ax];
                    bad += !(x > lo && x < lo + g.spacing[ax]);
                }
            CHECK(bad == 0);
            if (s == 0 && res == 17) {
                sdc_mesh_free(&b);
                CHECK(sdc_dual_untangle(&g, &d, 1, &b, NULL) == SDC_ERR_INVALID); /* nv 0 */
                CHECK(sdc_dual_untangle(NULL, &d, 1, &a, NULL) == SDC_ERR_INVALID);
                CHECK(sdc_dual_untangle(&g, NULL, 1, &a, NULL) == SDC_ERR_INVALID);
                CHECK(sdc_dual_untangle(&g, &d, 1, NULL, NULL) == SDC_ERR_INVALID);
            }
            sdc_dual_free(&d);
            sdc_mesh_free(&a);
            sdc_mesh_free(&b);
            sdc_grid_free(&g);
        }
    }
    CHECKF(removed > 0, "the noisy grids had no self-intersection to remove");
    sdc_nn_model_free(&model);
}

int main(void)
{
    RUN(test_centres_are_clean);
    RUN(test_random_dc);
    RUN(test_sdc_threads_and_args);
    return check_report();
}
