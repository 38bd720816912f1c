/* The built-in models (sdc_nn_model_builtin): the default SDC model is there, loads, has the
 * sigmoid head, and is trained: on analytic shapes it puts the vertices much closer to the
 * surface than the cell centres an untrained sigmoid head gives, stays strictly inside the
 * cells, gives the same bytes for 1 and 2 threads, and runs unchanged at 129^3. Unknown names
 * fail with a message listing the models there are. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"
#include "support/fixtures.h"

static const double centre[3] = { 0.011, -0.007, 0.013 };

static int make_grid(sdc_grid *g, sdc_shape s, size_t n)
{
    if (sdc_grid_init(g, n, n, n)) return 1;
    fixture_cubic_bounds(g);
    return sdc_grid_fill_shape(g, s, centre) != SDC_OK;
}

/* Mean |SDF| at the mesh's vertices, in cells. */
static double mean_vertex_error(const sdc_grid *g, sdc_shape s, const sdc_mesh *m)
{
    double sum = 0;
    for (size_t v = 0; v < m->nv; v++) {
        double p[3] = { m->verts[3 * v], m->verts[3 * v + 1], m->verts[3 * v + 2] };
        sum += fabs(sdc_shape_eval(s, centre, p));
    }
    return m->nv ? sum / (double)m->nv / g->spacing[0] : 1e9;
}

static void test_names(void)
{
    CHECK(sdc_nn_builtin_count() >= 1);
    int found = 0;
    for (size_t i = 0; i < sdc_nn_builtin_count(); i++)
        found |= strcmp(sdc_nn_builtin_name(i), "sdc-default") == 0;
    CHECK(found);
    CHECK(sdc_nn_builtin_name(sdc_nn_builtin_count()) == NULL);
    sdc_nn_model m;
    sdc_diag d = { { 0 }, 0, -1 };
    CHECK(sdc_nn_model_builtin(&m, "no-such-model", &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, "no-such-model") && strstr(d.msg, "sdc-default"));
    CHECK(sdc_nn_model_builtin(NULL, "sdc-default", NULL) == SDC_ERR_INVALID);
    CHECK(sdc_nn_model_builtin(&m, NULL, NULL) == SDC_ERR_INVALID);
}

/* The built-in SDC model meshes exact analytic SDFs closely, strictly inside the cells,
 * thread-independently. */
static void check_sdc_model(const char *name)
{
    sdc_nn_model m;
    sdc_diag d = { { 0 }, 0, -1 };
    CHECKF(sdc_nn_model_builtin(&m, name, &d) == SDC_OK, "%s", d.msg);
    CHECK(m.cfg.head != SDC_NN_HEAD_LINEAR);
    const sdc_shape shapes[3] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_CSG };
    for (int s = 0; s < 3; s++) {
        sdc_grid g;
        CHECK(make_grid(&g, shapes[s], 65) == 0);
        sdc_mesh a = { 0 }, b = { 0 };
        sdc_sdc_options o1 = { 0.0f, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 }, o2 = { 0.0f, 2, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 };
        sdc_sdc_stats st;
        CHECK(sdc_sdc_extract(&g, &m, &o1, &a, &st) == SDC_OK && a.nt > 0);
        CHECK(sdc_sdc_extract(&g, &m, &o2, &b, NULL) == SDC_OK);
        CHECK(a.nv == b.nv && a.nt == b.nt &&
              memcmp(a.verts, b.verts, 3 * a.nv * sizeof *a.verts) == 0 &&
              memcmp(a.tris, b.tris, 3 * a.nt * sizeof *a.tris) == 0);
        /* Cell centres are ~0.25-0.3 cells off the surface on average; a trained model must
         * do several times better (DC: ~0.01-0.05). */
        double e = mean_vertex_error(&g, shapes[s], &a);
        CHECKF(e < 0.08, "%s %s: mean |f(vertex)| %.4f cells", name, sdc_shape_name(shapes[s]), e);
        /* The default options add the smooth-region gate: on these smooth or piecewise-smooth
         * shapes the vertices come several times closer (measured at 65^3: 0.007-0.012 against
         * 0.039-0.043 cells without it). */
        sdc_mesh gm = { 0 };
        CHECK(sdc_sdc_extract(&g, &m, NULL, &gm, NULL) == SDC_OK && gm.nt == a.nt);
        double eg = mean_vertex_error(&g, shapes[s], &gm);
        CHECKF(eg < 0.5 * e && eg < 0.02, "%s %s gated: mean |f(vertex)| %.4f cells (not gated %.4f)",
               name, sdc_shape_name(shapes[s]), eg, e);
        sdc_mesh_free(&gm);
        sdc_dual du;
        CHECK(sdc_dual_build(&g, 0.0f, 1, &du) == SDC_OK && du.ncells == a.nv);
        for (size_t c = 0; c < du.ncells; c++)
            for (int ax = 0; ax < 3; ax++) {
                double x = a.verts[3 * c + ax], i = du.cells[3 * c + ax];
                double lo = g.origin[ax] + g.spacing[ax] * i, hi = lo + g.spacing[ax];
                if (!(x > lo && x < hi)) {
                    CHECKF(0, "vertex %zu outside its cell", c);
                    c = du.ncells;
                    break;
                }
            }
        sdc_dual_free(&du);
        sdc_mesh_free(&a);
        sdc_mesh_free(&b);
        sdc_grid_free(&g);
    }
    /* Any grid size: 129^3 (trained at 32^3 and 64^3). */
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_TORUS, 129) == 0);
    sdc_mesh a = { 0 };
    sdc_sdc_options o = { 0.0f, 2, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 };
    CHECK(sdc_sdc_extract(&g, &m, &o, &a, NULL) == SDC_OK && a.nt > 0);
    double e = mean_vertex_error(&g, SDC_SHAPE_TORUS, &a);
    CHECKF(e < 0.08, "%s torus 129^3: mean |f(vertex)| %.4f cells", name, e);
    sdc_mesh_free(&a);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

static void test_default_model(void)
{
    check_sdc_model("sdc-default");
}

int main(void)
{
    RUN(test_names);
    RUN(test_default_model);
    return check_report();
}
