/* Every options struct has a _default() (issue 16): each sets the defaults its header names,
 * and a call with the defaults gives the same result as the call with opt = NULL or a zeroed
 * struct (whose zero fields mean "the default"). */
#include <math.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"
#include "support/fixtures.h"

static int make_grid(sdc_grid *g, sdc_shape s, size_t n)
{
    if (sdc_grid_init(g, n, n, n)) return 1;
    fixture_cubic_bounds(g);
    double c[3] = { 0.011, -0.007, 0.013 };
    return sdc_grid_fill_shape(g, s, c) != SDC_OK;
}

static int same_mesh(const sdc_mesh *a, const sdc_mesh *b)
{
    return a->nv == b->nv && a->nt == b->nt &&
           (a->nv == 0 || !memcmp(a->verts, b->verts, a->nv * 3 * sizeof(float))) &&
           (a->nt == 0 || !memcmp(a->tris, b->tris, a->nt * 3 * sizeof(uint32_t)));
}

static void test_meshers(void)
{
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_CSG, 25) == 0);
    sdc_dc_options dc, dz;
    memset(&dc, 0x5a, sizeof dc);
    sdc_dc_options_default(&dc);
    CHECK(dc.level == 0.0f && dc.clamp == 0 && dc.cutoff == SDC_DC_DEFAULT_CUTOFF && dc.threads == 1);
    memset(&dz, 0, sizeof dz);
    sdc_mesh a = { 0 }, b = { 0 }, c = { 0 };
    CHECK(sdc_dc_extract(&g, &dc, &a, NULL) == SDC_OK && a.nt > 0);
    CHECK(sdc_dc_extract(&g, NULL, &b, NULL) == SDC_OK);
    CHECK(sdc_dc_extract(&g, &dz, &c, NULL) == SDC_OK);
    CHECK(same_mesh(&a, &b) && same_mesh(&a, &c));
    sdc_mc_options mc;
    memset(&mc, 0x5a, sizeof mc);
    sdc_mc_options_default(&mc);
    CHECK(mc.level == 0.0f && mc.threads == 1);
    CHECK(sdc_mc_extract(&g, &mc, &a, NULL) == SDC_OK && a.nt > 0);
    CHECK(sdc_mc_extract(&g, NULL, &b, NULL) == SDC_OK && same_mesh(&a, &b));
    sdc_ndc_options no;
    memset(&no, 0x5a, sizeof no);
    sdc_ndc_options_default(&no);
    CHECK(no.reg == SDC_NDC_DEFAULT_REG && no.threads == 1);
    sdc_bvh_options bo;
    memset(&bo, 0x5a, sizeof bo);
    sdc_bvh_options_default(&bo);
    CHECK(bo.leaf_size == 4 && bo.sah_bins == 16);
    sdc_render_options r1, r2;
    memset(&r1, 0x11, sizeof r1);
    memset(&r2, 0x22, sizeof r2);
    sdc_render_options_default(&r1);
    sdc_render_options_init(&r2);
    CHECK(memcmp(&r1, &r2, sizeof r1) == 0);
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
    sdc_mesh_free(&c);
    sdc_grid_free(&g);
}

static void test_eval(void)
{
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_TORUS, 25) == 0);
    sdc_mesh p = { 0 }, q = { 0 };
    CHECK(sdc_mc_extract(&g, NULL, &p, NULL) == SDC_OK);
    CHECK(sdc_dc_extract(&g, NULL, &q, NULL) == SDC_OK);
    sdc_eval_options eo, ez;
    memset(&eo, 0x5a, sizeof eo);
    sdc_eval_options_default(&eo);
    CHECK(eo.samples == 100000 && eo.seed == 0 && eo.threads == 1 && eo.f1_tau == 0.003 &&
          eo.edge_radius == 0.004 && eo.edge_cos == 0.2 && eo.lsdp_res == 64 &&
          eo.lsdp_band == 2.0 && eo.iou_res == 64 && eo.winding_beta == 2.0 &&
          eo.normalize == SDC_EVAL_NORMALIZE_NONE && eo.margin == SDC_SDF_DEFAULT_MARGIN &&
          eo.skip == 0 && eo.progress == NULL);
    eo.samples = 5000;
    memset(&ez, 0, sizeof ez);
    ez.samples = 5000;
    eo.skip = ez.skip = SDC_EVAL_SKIP_IOU;
    sdc_eval_result ra, rb;
    CHECK(sdc_eval(&p, &q, &eo, &ra, NULL) == SDC_OK);
    CHECK(sdc_eval(&p, &q, &ez, &rb, NULL) == SDC_OK);
    CHECK(ra.cd == rb.cd && ra.nc == rb.nc && ra.f1 == rb.f1 && ra.lsd_p == rb.lsd_p &&
          ra.ecd == rb.ecd);
    sdc_vertex_offset_options vo, vz;
    memset(&vo, 0x5a, sizeof vo);
    sdc_vertex_offset_options_default(&vo);
    CHECK(vo.radius == 0.0 && vo.sharp_cos == 0.2 && vo.curved_deg == 2.0 &&
          vo.winding_beta == 2.0 && vo.threads == 1 && vo.normalize == SDC_EVAL_NORMALIZE_NONE);
    memset(&vz, 0, sizeof vz);
    vo.radius = vz.radius = g.spacing[0];
    sdc_vertex_offset_result va, vb;
    CHECK(sdc_vertex_offsets(&q, &p, &vo, &va, NULL, NULL, NULL) == SDC_OK);
    CHECK(sdc_vertex_offsets(&q, &p, &vz, &vb, NULL, NULL, NULL) == SDC_OK);
    CHECK(memcmp(&va, &vb, sizeof va) == 0);
    sdc_mesh_free(&p);
    sdc_mesh_free(&q);
    sdc_grid_free(&g);
}

int main(void)
{
    RUN(test_meshers);
    RUN(test_eval);
    return check_report();
}
