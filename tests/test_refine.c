/* The residual head and test-time refinement: the residual head's forward/backward against
 * finite differences, base = DC clamped into the cells, a zero network meshes as its base
 * (strictly inside the cells), the residual model file round trip, refinement never raising the
 * loss and lowering it a lot on an analytic sphere, staying inside the cells, identical output
 * for 1 and 2 threads, and its errors. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/sdcmesh.h"
#include "sdc/refine.h"
#include "sdc/loss.h"
#include "support/check.h"
#include "support/fixtures.h"

static int make_grid(sdc_grid *g, sdc_shape s, size_t n)
{
    if (sdc_grid_init(g, n, n, n)) return 1;
    fixture_cubic_bounds(g);
    double c[3] = { 0.013, 0.007, 0.003 };
    return sdc_grid_fill_shape(g, s, c) != SDC_OK;
}

static void test_residual_fd(void)
{
    enum { N = 4 };
    float base[3 * N], x[3 * N], o[3 * N], dout[3 * N], dx[3 * N];
    for (int t = 0; t < 3 * N; t++) {
        base[t] = 0.02f + 0.96f * (float)t / (3 * N - 1);
        x[t] = 0.3f * sinf((float)t);
        dout[t] = cosf(1.7f * (float)t);
    }
    const float s = 2.0f;
    sdc_sdc_residual_forward(base, x, s, N, o);
    sdc_sdc_residual_backward(o, dout, s, N, dx);
    for (int t = 0; t < 3 * N; t++) {
        CHECK(o[t] > 0.0f && o[t] < 1.0f);
        float xp[3 * N], xm[3 * N], op[3 * N], om[3 * N];
        memcpy(xp, x, sizeof x);
        memcpy(xm, x, sizeof x);
        const float h = 1e-3f;
        xp[t] += h;
        xm[t] -= h;
        sdc_sdc_residual_forward(base, xp, s, N, op);
        sdc_sdc_residual_forward(base, xm, s, N, om);
        double fd = 0.0;
        for (int u = 0; u < 3 * N; u++) fd += (double)dout[u] * ((double)op[u] - om[u]) / (2.0 * h);
        CHECKF(fabs(fd - dx[t]) <= 1e-3 * (1.0 + fabs(fd)), "t %d fd %g analytic %g", t, fd, dx[t]);
    }
    /* x = 0 gives the base itself */
    memset(x, 0, sizeof x);
    sdc_sdc_residual_forward(base, x, s, N, o);
    for (int t = 0; t < 3 * N; t++) CHECK(fabsf(o[t] - base[t]) <= 1e-6f);
}

static void test_base_and_zero_model(void)
{
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_CSG, 24) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    float *base = malloc(d.ncells * 3 * sizeof(float)), *dc = malloc(d.ncells * 3 * sizeof(float));
    CHECK(base && dc);
    CHECK(sdc_sdc_base_offsets(&g, &d, 1, base) == SDC_OK);
    sdc_dc_options o = { 0.0f, 1, 0.0, 1 };
    CHECK(sdc_dc_solve(&g, &d, &o, dc, NULL) == SDC_OK);
    sdc_loss_world_to_cell(&g, dc, d.ncells, dc);
    size_t bad = 0;
    for (size_t t = 0; t < d.ncells * 3; t++) {
        double want = (double)dc[t] - d.cells[t];
        if (want < SDC_SDC_BASE_EPS) want = SDC_SDC_BASE_EPS;
        if (want > 1.0 - SDC_SDC_BASE_EPS) want = 1.0 - SDC_SDC_BASE_EPS;
        if (fabs(base[t] - want) > 1e-4) bad++;
        if (!(base[t] >= SDC_SDC_BASE_EPS - 1e-7 && base[t] <= 1.0 - SDC_SDC_BASE_EPS + 1e-7)) bad++;
    }
    CHECKF(bad == 0, "%zu base offsets differ from clamped DC", bad);
    /* a residual model with a zero last layer meshes as its base; file round trip */
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, 8, SDC_NN_HEAD_RESIDUAL);
    cfg.head_scale = 2.0f;
    sdc_nn_model m;
    CHECK(sdc_nn_model_init(&m, &cfg) == SDC_OK);
    sdc_nn_model_init_params(&m, 3);
    int L = cfg.nlayers;
    memset(m.params + m.w_off[L - 1], 0,
           (m.b_off[L - 1] + (size_t)cfg.channels[L] - m.w_off[L - 1]) * sizeof(float));
    const char *path = "test_refine_model.sdcnn";
    sdc_diag diag = { 0 };
    CHECK(sdc_nn_model_write(&m, 0, path, &diag) == SDC_OK);
    sdc_nn_model m2;
    CHECK(sdc_nn_model_read(&m2, path, &diag) == SDC_OK);
    remove(path);
    CHECK(m2.cfg.head == SDC_NN_HEAD_RESIDUAL && m2.cfg.head_scale == 2.0f);
    sdc_mesh mesh = { 0 };
    sdc_sdc_options so = { 0.0f, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0 };
    CHECK(sdc_sdc_extract(&g, &m2, &so, &mesh, NULL) == SDC_OK);
    CHECK(mesh.nv == d.ncells);
    size_t off = 0, outside = 0;
    for (size_t c = 0; c < d.ncells && mesh.nv == d.ncells; c++)
        for (int a = 0; a < 3; a++) {
            double v = ((double)mesh.verts[3 * c + a] - g.origin[a]) / g.spacing[a] - d.cells[3 * c + a];
            if (fabs(v - base[3 * c + a]) > 1e-4) off++;
            if (!(v > 0.0 && v < 1.0)) outside++;
        }
    CHECKF(off == 0 && outside == 0, "%zu vertices off their base, %zu outside their cells", off, outside);
    sdc_mesh_free(&mesh);
    sdc_nn_model_free(&m);
    sdc_nn_model_free(&m2);
    free(base);
    free(dc);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

static void test_refine(void)
{
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_SPHERE, 32) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    size_t n = d.ncells * 3;
    float *a = malloc(n * sizeof(float)), *b = malloc(n * sizeof(float));
    CHECK(a && b);
    for (size_t t = 0; t < n; t++) a[t] = 0.5f; /* cell centres: a poor start */
    memcpy(b, a, n * sizeof(float));
    sdc_refine_options o;
    sdc_refine_options_default(&o);
    o.iters = 25;
    sdc_refine_stats s1, s2;
    CHECK(sdc_refine_offsets(&g, &d, &o, a, &s1) == SDC_OK);
    o.threads = 2;
    CHECK(sdc_refine_offsets(&g, &d, &o, b, &s2) == SDC_OK);
    CHECK(memcmp(a, b, n * sizeof(float)) == 0);
    CHECK(s1.loss_end == s2.loss_end);
    CHECKF(s1.loss_end <= 0.15 * s1.loss_start, "L %g -> %g", s1.loss_start, s1.loss_end);
    size_t outside = 0;
    for (size_t t = 0; t < n; t++)
        if (!(a[t] >= SDC_REFINE_MARGIN && a[t] <= 1.0 - SDC_REFINE_MARGIN)) outside++;
    CHECK(outside == 0);
    /* the loss of the returned offsets is what stats says, and no more than the start's */
    float *v = malloc(n * sizeof(float));
    CHECK(v != NULL);
    for (size_t t = 0; t < n; t++) v[t] = (float)d.cells[t] + a[t];
    sdc_loss_terms lt;
    sdc_loss_options lo = { 1.5, 0.01, 1 };
    CHECK(sdc_loss_eval(&g, &g, &d, v, &lo, &lt, NULL) == SDC_OK);
    CHECK(lt.total == s1.loss_end && s1.loss_end <= s1.loss_start);
    /* refining an optimum further keeps it (best iterate) */
    memcpy(b, a, n * sizeof(float));
    o.iters = 3;
    CHECK(sdc_refine_offsets(&g, &d, &o, b, &s2) == SDC_OK);
    CHECK(s2.loss_end <= s2.loss_start);
    /* errors leave the offsets unchanged */
    memcpy(b, a, n * sizeof(float));
    b[5] = NAN;
    CHECK(sdc_refine_offsets(&g, &d, &o, b, NULL) == SDC_ERR_INVALID);
    CHECK(isnan(b[5]) && b[4] == a[4]);
    CHECK(sdc_refine_offsets(NULL, &d, &o, a, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_refine_offsets(&g, NULL, &o, a, NULL) == SDC_ERR_INVALID);
    free(v);
    free(a);
    free(b);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

int main(void)
{
    RUN(test_residual_fd);
    RUN(test_base_and_zero_model);
    RUN(test_refine);
    return check_report();
}
