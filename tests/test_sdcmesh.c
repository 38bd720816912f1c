/* The SDC / NDC meshers: vertices from the dense double reference network, strictly inside
 * their cells (also with a saturated head), DC's topology, thread determinism, grid sizes
 * 17^3..65^3 and non-cubic, levels, the linear head's clipping, and the training helper
 * (loss gradient through the network against finite differences). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/sdcmesh.h"
#include "sdc/loss.h"
#include "nn/nn_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static int make_model(sdc_nn_model *m, int width, sdc_nn_head head, uint64_t seed)
{
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, width, head);
    if (sdc_nn_model_init(m, &cfg)) return 1;
    sdc_nn_model_init_params(m, seed);
    return 0;
}

static int make_grid(sdc_grid *g, sdc_shape s, size_t nx, size_t ny, size_t nz)
{
    if (sdc_grid_init(g, nx, ny, nz)) return 1;
    fixture_cubic_bounds(g); /* cubic cells of side 1/(max n - 1), centred */
    double c[3] = { 0.011, -0.007, 0.013 };
    return sdc_grid_fill_shape(g, s, c) != SDC_OK;
}

/* Every vertex strictly inside (or, closed = 1, inside or on) its cell, compared in double. */
static int vertices_in_cells(const sdc_grid *g, const sdc_dual *d, const sdc_mesh *m, int closed)
{
    if (m->nv != d->ncells) return 0;
    for (size_t c = 0; c < d->ncells; c++)
        for (int a = 0; a < 3; a++) {
            double x = (double)m->verts[3 * c + a], i = (double)d->cells[3 * c + a];
            double lo = g->origin[a] + g->spacing[a] * i, hi = g->origin[a] + g->spacing[a] * (i + 1.0);
            if (closed ? (x < lo || x > hi) : (x <= lo || x >= hi)) return 0;
        }
    return 1;
}

static void test_matches_reference(void)
{
    sdc_nn_model m;
    CHECK(make_model(&m, 8, SDC_NN_HEAD_SIGMOID, 7) == 0);
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_TORUS, 17, 19, 17) == 0);
    sdc_mesh mesh = { 0 };
    sdc_sdc_options o = { 0.0f, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 };
    sdc_sdc_stats st;
    CHECK(sdc_sdc_extract(&g, &m, &o, &mesh, &st) == SDC_OK);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    CHECK(st.cells == d.ncells && st.quads == d.nquads && mesh.nt == 2 * d.nquads);
    /* The dense double-precision network of the neural core, read at the active cells. */
    size_t np = m.nparams, nn = g.nx * g.ny * g.nz;
    double *pd = malloc(np * sizeof *pd), *vd = malloc(nn * sizeof *vd);
    for (size_t i = 0; i < np; i++) pd[i] = m.params[i];
    for (size_t i = 0; i < nn; i++) vd[i] = g.values[i];
    sdc__ref_net ref;
    memset(&ref, 0, sizeof ref);
    int L = m.cfg.nlayers;
    CHECK(sdc__ref_net_forward(&ref, &m.cfg, m.w_off, m.b_off, pd, vd, g.nx, g.ny, g.nz,
                               (double)sdc_nn_grid_scale(&g)) == 1);
    double worst = 0.0;
    float *wv = malloc(d.ncells * 3 * sizeof *wv);
    for (size_t c = 0; c < d.ncells; c++) {
        const uint32_t *cl = d.cells + 3 * c;
        size_t vox = ((size_t)cl[0] * g.ny + cl[1]) * g.nz + cl[2];
        for (int a = 0; a < 3; a++) {
            double off = ref.act[L - 1][3 * vox + a];
            double x = g.origin[a] + g.spacing[a] * ((double)cl[a] + off);
            double e = fabs((double)mesh.verts[3 * c + a] - x) / g.spacing[a];
            worst = e > worst ? e : worst;
            wv[3 * c + a] = mesh.verts[3 * c + a];
        }
    }
    CHECKF(worst < 1e-5, "vertex vs dense reference: %.3g cells", worst);
    /* The mesh is sdc_dual_to_mesh of its vertices. */
    sdc_mesh m2 = { 0 };
    CHECK(sdc_dual_to_mesh(&d, wv, &m2) == SDC_OK);
    CHECK(m2.nt == mesh.nt && memcmp(m2.tris, mesh.tris, mesh.nt * 3 * sizeof(uint32_t)) == 0);
    CHECK(vertices_in_cells(&g, &d, &mesh, 0));
    sdc_mesh_free(&m2);
    free(wv);
    sdc__ref_net_free(&ref);
    free(pd);
    free(vd);
    sdc_dual_free(&d);
    sdc_mesh_free(&mesh);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

/* Same triangles as DC, strictly inside cells, identical bytes for 1 and 2 threads, on
 * 17^3..65^3 and non-cubic grids. */
static void test_sizes_topology_threads(void)
{
    sdc_nn_model m;
    CHECK(make_model(&m, 8, SDC_NN_HEAD_SIGMOID, 11) == 0);
    const size_t dims[5][3] = { { 17, 17, 17 }, { 33, 33, 33 }, { 65, 65, 65 },
                                { 20, 31, 17 }, { 41, 18, 29 } };
    const sdc_shape shapes[5] = { SDC_SHAPE_SPHERE, SDC_SHAPE_CSG, SDC_SHAPE_TORUS,
                                  SDC_SHAPE_BOX, SDC_SHAPE_CSG };
    for (int t = 0; t < 5; t++) {
        sdc_grid g;
        CHECK(make_grid(&g, shapes[t], dims[t][0], dims[t][1], dims[t][2]) == 0);
        sdc_mesh a = { 0 }, b = { 0 }, dc = { 0 };
        sdc_sdc_options o1 = { 0.0f, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 }, o2 = { 0.0f, 2, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 };
        CHECK(sdc_sdc_extract(&g, &m, &o1, &a, NULL) == SDC_OK);
        CHECK(sdc_sdc_extract(&g, &m, &o2, &b, NULL) == SDC_OK);
        sdc_dc_options od = { 0.0f, 0, 0.0, 1 };
        CHECK(sdc_dc_extract(&g, &od, &dc, NULL) == SDC_OK);
        CHECK(a.nt > 0 && a.nv == b.nv && a.nt == b.nt);
        CHECK(memcmp(a.verts, b.verts, a.nv * 3 * sizeof(float)) == 0);
        CHECK(memcmp(a.tris, b.tris, a.nt * 3 * sizeof(uint32_t)) == 0);
        CHECK(a.nv == dc.nv && a.nt == dc.nt);
        CHECK(memcmp(a.tris, dc.tris, a.nt * 3 * sizeof(uint32_t)) == 0);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
        CHECKF(vertices_in_cells(&g, &d, &a, 0), "grid %zu", t + (size_t)0);
        sdc_dual_free(&d);
        sdc_mesh_free(&a);
        sdc_mesh_free(&b);
        sdc_mesh_free(&dc);
        sdc_grid_free(&g);
    }
    sdc_nn_model_free(&m);
}

/* A head driven far into saturation (offsets round to exactly 0 or 1 in float): still
 * strictly inside, counted as clipped. Linear head: clipped to the closed cell. */
static void test_saturation_and_linear(void)
{
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_CSG, 25, 25, 25) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    for (int h = 0; h < 2; h++) {
        sdc_nn_model m;
        CHECK(make_model(&m, 8, h ? SDC_NN_HEAD_LINEAR : SDC_NN_HEAD_SIGMOID, 3) == 0);
        int L = m.cfg.nlayers;
        size_t w0 = m.w_off[L - 1], w1 = m.b_off[L - 1] + 3;
        for (size_t i = w0; i < w1; i++) m.params[i] *= 400.0f;
        sdc_mesh mesh = { 0 };
        sdc_sdc_stats st;
        sdc_sdc_options o = { 0.0f, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 }; /* no gate: the head's own rule */
        CHECK(sdc_sdc_extract(&g, &m, &o, &mesh, &st) == SDC_OK);
        CHECKF(st.clipped > d.ncells / 4, "head %d: %zu of %zu clipped", h, st.clipped, d.ncells);
        CHECKF(vertices_in_cells(&g, &d, &mesh, h), "head %d", h);
        sdc_mesh_free(&mesh);
        sdc_nn_model_free(&m);
    }
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

/* A level: the same mesh as the shifted grid at level 0. */
static void test_level(void)
{
    sdc_nn_model m;
    CHECK(make_model(&m, 8, SDC_NN_HEAD_SIGMOID, 5) == 0);
    sdc_grid g, s;
    CHECK(make_grid(&g, SDC_SHAPE_SPHERE, 21, 21, 21) == 0);
    CHECK(make_grid(&s, SDC_SHAPE_SPHERE, 21, 21, 21) == 0);
    for (size_t i = 0; i < 21 * 21 * 21; i++) s.values[i] = g.values[i] - 0.05f;
    sdc_mesh a = { 0 }, b = { 0 };
    sdc_sdc_options oa = { 0.05f, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 }, ob = { 0.0f, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 };
    CHECK(sdc_sdc_extract(&g, &m, &oa, &a, NULL) == SDC_OK);
    CHECK(sdc_sdc_extract(&s, &m, &ob, &b, NULL) == SDC_OK);
    CHECK(a.nv == b.nv && a.nt == b.nt && a.nt > 0);
    CHECK(memcmp(a.verts, b.verts, a.nv * 3 * sizeof(float)) == 0);
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
    sdc_grid_free(&g);
    sdc_grid_free(&s);
    sdc_nn_model_free(&m);
}

/* The network over tiles (sdc_sdc_options.tile): every tile size gives the bytes of one tile
 * (a tile edge past the grid), for the three heads, 1 and 2 threads, a level, non-cubic grids;
 * a workspace reused across plans of growing and shrinking size; the workspace rules. */
static void test_tiles(void)
{
    const sdc_nn_head heads[3] = { SDC_NN_HEAD_SIGMOID, SDC_NN_HEAD_LINEAR, SDC_NN_HEAD_RESIDUAL };
    const size_t dims[3][3] = { { 41, 33, 29 }, { 65, 65, 65 }, { 18, 40, 23 } };
    const sdc_shape shapes[3] = { SDC_SHAPE_CSG, SDC_SHAPE_TORUS, SDC_SHAPE_SPHERE };
    const int tiles[5] = { 1, 3, 7, 16, 0 };
    for (int h = 0; h < 3; h++) {
        sdc_nn_model m;
        CHECK(make_model(&m, 8, heads[h], 21 + (uint64_t)h) == 0);
        for (int t = 0; t < 3; t++) {
            sdc_grid g;
            CHECK(make_grid(&g, shapes[t], dims[t][0], dims[t][1], dims[t][2]) == 0);
            sdc_sdc_options o;
            sdc_sdc_options_default(&o);
            o.level = t == 2 ? 0.03f : 0.0f;
            o.tile = 1 << 20;
            sdc_mesh whole = { 0 };
            CHECK(sdc_sdc_extract(&g, &m, &o, &whole, NULL) == SDC_OK);
            CHECK(whole.nt > 0);
            for (int k = 0; k < 5; k++) {
                if (tiles[k] == 1 && t == 1) continue; /* 65^3 one cell a tile: slow */
                sdc_mesh a = { 0 };
                o.tile = tiles[k];
                o.threads = 1 + (k & 1);
                CHECK(sdc_sdc_extract(&g, &m, &o, &a, NULL) == SDC_OK);
                CHECKF(a.nv == whole.nv && a.nt == whole.nt &&
                           memcmp(a.verts, whole.verts, a.nv * 3 * sizeof(float)) == 0 &&
                           memcmp(a.tris, whole.tris, a.nt * 3 * sizeof(uint32_t)) == 0,
                       "head %d grid %d tile %d", h, t, tiles[k]);
                sdc_mesh_free(&a);
            }
            sdc_mesh_free(&whole);
            sdc_grid_free(&g);
        }
        sdc_nn_model_free(&m);
    }
    /* The workspace: reserved for a large plan, it serves a small one; not the other way
     * round without reserving; a training workspace is not reserved into. */
    sdc_nn_model m;
    CHECK(make_model(&m, 4, SDC_NN_HEAD_SIGMOID, 3) == 0);
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_SPHERE, 21, 21, 21) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    CHECK(d.ncells > 10);
    int K = sdc_nn_config_conv3_count(&m.cfg);
    sdc_nn_plan big, small;
    CHECK(sdc_nn_plan_build(&big, K, 21, 21, 21, d.cells, d.ncells, 0, 1) == SDC_OK);
    CHECK(sdc_nn_plan_build(&small, K, 21, 21, 21, d.cells, 10, 0, 1) == SDC_OK);
    float *ob = malloc(d.ncells * 3 * sizeof *ob), *os = malloc(10 * 3 * sizeof *os);
    float scale = sdc_nn_grid_scale(&g);
    sdc_nn_ws ws;
    memset(&ws, 0, sizeof ws);
    CHECK(sdc_nn_ws_reserve(&ws, &m, &small) == SDC_OK);
    CHECK(sdc_nn_forward(&m, &big, &ws, &g, scale, ob, 1) == SDC_ERR_INVALID);
    CHECK(sdc_nn_ws_reserve(&ws, &m, &big) == SDC_OK);
    CHECK(sdc_nn_forward(&m, &big, &ws, &g, scale, ob, 1) == SDC_OK);
    CHECK(sdc_nn_ws_reserve(&ws, &m, &small) == SDC_OK);
    CHECK(sdc_nn_forward(&m, &small, &ws, &g, scale, os, 2) == SDC_OK);
    CHECK(memcmp(os, ob, 10 * 3 * sizeof *os) == 0);
    sdc_nn_ws_free(&ws);
    CHECK(sdc_nn_ws_reserve(NULL, &m, &big) == SDC_ERR_INVALID);
    sdc_nn_plan tp;
    CHECK(sdc_nn_plan_build(&tp, K, 21, 21, 21, d.cells, 10, 1, 1) == SDC_OK);
    CHECK(sdc_nn_ws_init(&ws, &m, &tp, 1) == SDC_OK);
    CHECK(sdc_nn_ws_reserve(&ws, &m, &big) == SDC_ERR_INVALID);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&tp);
    sdc_nn_plan_free(&big);
    sdc_nn_plan_free(&small);
    free(ob);
    free(os);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

static void test_bad_args(void)
{
    sdc_nn_model m;
    CHECK(make_model(&m, 4, SDC_NN_HEAD_SIGMOID, 1) == 0);
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_SPHERE, 9, 9, 9) == 0);
    sdc_mesh mesh = { 0 };
    CHECK(sdc_sdc_extract(NULL, &m, NULL, &mesh, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdc_extract(&g, NULL, NULL, &mesh, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdc_extract(&g, &m, NULL, NULL, NULL) == SDC_ERR_INVALID);
    sdc_sdc_options bad = { NAN, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 };
    CHECK(sdc_sdc_extract(&g, &m, &bad, &mesh, NULL) == SDC_ERR_INVALID);
    g.values[3] = NAN;
    CHECK(sdc_sdc_extract(&g, &m, NULL, &mesh, NULL) == SDC_ERR_NUMERIC);
    g.values[3] = 1.0f;
    sdc_nn_config cfg = m.cfg;
    cfg.channels[cfg.nlayers] = 4;
    sdc_nn_model m4;
    CHECK(sdc_nn_model_init(&m4, &cfg) == SDC_OK);
    CHECK(sdc_sdc_extract(&g, &m4, NULL, &mesh, NULL) == SDC_ERR_INVALID);
    CHECK(mesh.nt == 0);
    /* No sign change: an empty mesh. */
    for (size_t i = 0; i < 729; i++) g.values[i] = 0.5f;
    sdc_sdc_stats st;
    CHECK(sdc_sdc_extract(&g, &m, NULL, &mesh, &st) == SDC_OK);
    CHECK(mesh.nv == 0 && mesh.nt == 0 && st.cells == 0);
    sdc_nn_model_free(&m4);
    sdc_mesh_free(&mesh);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

/* Training step plumbing: dL/dparams of the last layer's biases, backpropagated from the loss
 * gradient through the network, against central differences of the loss. */
static double frame_loss(sdc_nn_model *m, const sdc_grid *in, const sdc_grid *tg, int backward,
                         sdc_loss_terms *t)
{
    sdc_sdc_frame f;
    CHECK(sdc_sdc_frame_build(&f, m, in, 1, 1) == SDC_OK);
    sdc_nn_ws ws;
    CHECK(sdc_nn_ws_init(&ws, m, &f.plan, 1) == SDC_OK);
    CHECK(sdc_sdc_frame_forward(&f, m, &ws, in, 1) == SDC_OK);
    for (size_t c = 0; c < 3 * f.dual.ncells; c++)
        CHECK(f.verts[c] == (float)((double)f.dual.cells[c] + (double)f.offsets[c]));
    sdc_loss_options lo = { 1.5, 0.5, 1 };
    CHECK(sdc_loss_eval(in, tg, &f.dual, f.verts, &lo, t, backward ? f.grad : NULL) == SDC_OK);
    if (backward) CHECK(sdc_nn_backward(m, &f.plan, &ws, in, f.scale, f.grad, NULL, 1) == SDC_OK);
    sdc_nn_ws_free(&ws);
    sdc_sdc_frame_free(&f);
    return t->total;
}

static void test_training_helper(void)
{
    sdc_nn_model m;
    CHECK(make_model(&m, 8, SDC_NN_HEAD_SIGMOID, 9) == 0);
    CHECK(sdc_nn_model_alloc_train(&m) == SDC_OK);
    /* Scale the head's input down so the offsets stay away from saturation. */
    int L = m.cfg.nlayers;
    for (size_t i = m.w_off[L - 1]; i < m.b_off[L - 1] + 3; i++) m.params[i] *= 0.1f;
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_CSG, 16, 16, 16) == 0);
    sdc_loss_terms t;
    sdc_nn_model_zero_grad(&m);
    frame_loss(&m, &g, &g, 1, &t);
    CHECK(t.band_nodes > 0 && t.normal_edges > 0);
    for (int k = 0; k < 3; k++) {
        size_t p = m.b_off[L - 1] + (size_t)k;
        float keep = m.params[p];
        const float eps = 1e-3f;
        m.params[p] = keep + eps;
        double lp = frame_loss(&m, &g, &g, 0, &t);
        m.params[p] = keep - eps;
        double lm = frame_loss(&m, &g, &g, 0, &t);
        m.params[p] = keep;
        double fd = (lp - lm) / (2.0 * (double)eps), an = m.grads[p];
        CHECKF(fabs(fd - an) <= 2e-2 * fabs(an) + 1e-6, "bias %d: fd %.6g analytic %.6g", k, fd, an);
    }
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

int main(void)
{
    RUN(test_bad_args);
    RUN(test_matches_reference);
    RUN(test_sizes_topology_threads);
    RUN(test_saturation_and_linear);
    RUN(test_level);
    RUN(test_tiles);
    RUN(test_training_helper);
    return check_report();
}
