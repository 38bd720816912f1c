/* Neural field (sdc/field.h) and point queries (sdc_sdf_points): every float op against its
 * naive double reference (forward and each gradient), finite-difference gradients of the
 * references and of the whole network, the batch forward/backward against the reference
 * network, thread-count determinism of a fit, fit quality on a sphere, grid sampling in the
 * frame of sdc_sdf_from_mesh, and the error paths. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/field.h"
#include "sdc/sdf.h"
#include "sdc/mesh.h"
#include "field/field_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng = 12345;
static double srand1(void) { return 2.0 * fixture_unit(&rng) - 1.0; }
static int irand(int lo, int hi) { return lo + (int)(fixture_unit(&rng) * (hi - lo + 1)); }

/* max |a - b| / max(max |b|, floor): the robust relative error of ggml's gradient checks */
static double rel_err(const float *a, const double *b, size_t n, double floor)
{
    double e = 0, m = floor;
    for (size_t i = 0; i < n; i++) {
        e = fmax(e, fabs((double)a[i] - b[i]));
        m = fmax(m, fabs(b[i]));
    }
    return e / m;
}

static double rel_err_d(const double *a, const double *b, size_t n, double floor)
{
    double e = 0, m = floor;
    for (size_t i = 0; i < n; i++) {
        e = fmax(e, fabs(a[i] - b[i]));
        m = fmax(m, fabs(b[i]));
    }
    return e / m;
}

static float *frand(size_t n, double scale)
{
    float *p = malloc((n ? n : 1) * sizeof *p);
    for (size_t i = 0; i < n; i++) p[i] = (float)(scale * srand1());
    return p;
}

static double *to_d(const float *p, size_t n)
{
    double *d = malloc((n ? n : 1) * sizeof *d);
    for (size_t i = 0; i < n; i++) d[i] = p[i];
    return d;
}

static void sphere_mesh(sdc_mesh *m, int level, double r)
{
    const double c[3] = { 0.02, -0.01, 0.015 };
    fixture_icosphere_mesh(m, level, r, c);
}

/* ---- encoding ------------------------------------------------------------------------------ */

static void test_encode(void)
{
    for (int trial = 0; trial < 8; trial++) {
        size_t n = (size_t)irand(1, 70);
        int L = irand(0, 8), E = sdc_field_encoding_dim(L);
        float *pos = frand(3 * n, 0.5), *out = frand(n * (size_t)E, 1);
        double *pd = to_d(pos, 3 * n), *ref = malloc(n * (size_t)E * sizeof *ref);
        sdc_field_encode_forward(out, pos, n, L, 2);
        sdc__field_ref_encode_forward(ref, pd, n, L);
        CHECKF(rel_err(out, ref, n * (size_t)E, 1) < 1e-6, "encode forward L=%d", L);
        /* backward: float == reference (accumulating onto a start value) */
        float *dout = frand(n * (size_t)E, 1), *dpos = frand(3 * n, 1);
        double *dd = to_d(dout, n * (size_t)E), *dpr = to_d(dpos, 3 * n);
        sdc_field_encode_backward(dpos, dout, pos, n, L, 2);
        sdc__field_ref_encode_backward(dpr, dd, pd, n, L);
        CHECKF(rel_err(dpos, dpr, 3 * n, 1) < 1e-5, "encode backward L=%d", L);
        /* finite differences of the reference: d/dpos of sum dout * gamma(pos) */
        double *g = calloc(3 * n, sizeof *g), *fd = malloc(3 * n * sizeof *fd);
        sdc__field_ref_encode_backward(g, dd, pd, n, L);
        double hh = 1e-6;
        for (size_t k = 0; k < 3 * n; k++) {
            double keep = pd[k], s[2];
            for (int side = 0; side < 2; side++) {
                pd[k] = keep + (side ? -hh : hh);
                sdc__field_ref_encode_forward(ref, pd, n, L);
                s[side] = 0;
                for (size_t e = 0; e < n * (size_t)E; e++) s[side] += dd[e] * ref[e];
            }
            pd[k] = keep;
            fd[k] = (s[0] - s[1]) / (2 * hh);
        }
        CHECKF(rel_err_d(g, fd, 3 * n, 1) < 1e-6, "encode FD L=%d: %g", L, rel_err_d(g, fd, 3 * n, 1));
        free(pos); free(out); free(pd); free(ref); free(dout); free(dpos); free(dd); free(dpr);
        free(g); free(fd);
    }
}

/* ---- linear -------------------------------------------------------------------------------- */

static void test_linear(void)
{
    for (int trial = 0; trial < 24; trial++) {
        size_t n = (size_t)(trial % 4 == 0 ? irand(100, 300) : irand(1, 60));
        int C = trial % 5 == 0 ? 1 : irand(1, 70), OC = trial % 6 == 1 ? 1 : irand(1, 70);
        int with_b = trial % 3 != 2;
        float *in = frand(n * (size_t)C, 1), *w = frand((size_t)C * (size_t)OC, 1);
        float *b = frand((size_t)OC, 1), *out = frand(n * (size_t)OC, 1);
        double *ind = to_d(in, n * (size_t)C), *wd = to_d(w, (size_t)C * (size_t)OC);
        double *bd = to_d(b, (size_t)OC), *ref = malloc(n * (size_t)OC * sizeof *ref);
        sdc_field_linear_forward(out, in, w, with_b ? b : NULL, n, C, OC, 2);
        sdc__field_ref_linear_forward(ref, ind, wd, with_b ? bd : NULL, n, C, OC);
        CHECKF(rel_err(out, ref, n * (size_t)OC, 1) < 1e-5, "linear forward n%zu C%d OC%d", n, C, OC);
        /* backward, accumulating onto random start values; each gradient alone and all */
        float *dout = frand(n * (size_t)OC, 1), *din = frand(n * (size_t)C, 1);
        float *dw = frand((size_t)C * (size_t)OC, 1), *db = frand((size_t)OC, 1);
        double *doutd = to_d(dout, n * (size_t)OC), *dind = to_d(din, n * (size_t)C);
        double *dwd = to_d(dw, (size_t)C * (size_t)OC), *dbd = to_d(db, (size_t)OC);
        float *scratch = malloc(sdc_field_linear_scratch(n, C, OC) * sizeof *scratch);
        int which = trial % 4; /* 0 all, 1 din only, 2 dw only, 3 db only */
        sdc_field_linear_backward(which <= 1 ? din : NULL, which == 0 || which == 2 ? dw : NULL,
                                  which == 0 || which == 3 ? db : NULL, dout, in, w, scratch, n,
                                  C, OC, 2);
        sdc__field_ref_linear_backward(which <= 1 ? dind : NULL, which == 0 || which == 2 ? dwd : NULL,
                                       which == 0 || which == 3 ? dbd : NULL, doutd, ind, wd, n, C, OC);
        double tol = 1e-5 * sqrt((double)n + C + OC);
        CHECKF(rel_err(din, dind, n * (size_t)C, 1) < tol, "linear din n%zu C%d OC%d", n, C, OC);
        CHECKF(rel_err(dw, dwd, (size_t)C * (size_t)OC, 1) < tol, "linear dw n%zu C%d OC%d", n, C, OC);
        CHECKF(rel_err(db, dbd, (size_t)OC, 1) < tol, "linear db n%zu C%d OC%d", n, C, OC);
        /* thread count changes no bit */
        float *o1 = malloc(n * (size_t)OC * sizeof *o1), *w1 = calloc((size_t)C * (size_t)OC, sizeof *w1);
        float *w3 = calloc((size_t)C * (size_t)OC, sizeof *w3), *i1 = calloc(n * (size_t)C, sizeof *i1);
        float *i3 = calloc(n * (size_t)C, sizeof *i3), *o3 = malloc(n * (size_t)OC * sizeof *o3);
        sdc_field_linear_forward(o1, in, w, b, n, C, OC, 1);
        sdc_field_linear_forward(o3, in, w, b, n, C, OC, 3);
        sdc_field_linear_backward(i1, w1, NULL, dout, in, w, scratch, n, C, OC, 1);
        sdc_field_linear_backward(i3, w3, NULL, dout, in, w, scratch, n, C, OC, 3);
        CHECK(memcmp(o1, o3, n * (size_t)OC * sizeof *o1) == 0);
        CHECK(memcmp(w1, w3, (size_t)C * (size_t)OC * sizeof *w1) == 0);
        CHECK(memcmp(i1, i3, n * (size_t)C * sizeof *i1) == 0);
        free(o1); free(w1); free(w3); free(i1); free(i3); free(o3);
        free(in); free(w); free(b); free(out); free(ind); free(wd); free(bd); free(ref);
        free(dout); free(din); free(dw); free(db); free(doutd); free(dind); free(dwd); free(dbd);
        free(scratch);
    }
}

/* Finite differences of the reference linear op, projected on a random dout. */
static void test_linear_fd(void)
{
    size_t n = 7;
    int C = 5, OC = 4;
    size_t nin = n * (size_t)C, nw = (size_t)(C * OC);
    double in[35], w[20], b[4], dout[28], out[28];
    for (size_t i = 0; i < nin; i++) in[i] = srand1();
    for (size_t i = 0; i < nw; i++) w[i] = srand1();
    for (int i = 0; i < OC; i++) b[i] = srand1();
    for (size_t i = 0; i < n * (size_t)OC; i++) dout[i] = srand1();
    double din[35] = { 0 }, dw[20] = { 0 }, db[4] = { 0 };
    sdc__field_ref_linear_backward(din, dw, db, dout, in, w, n, C, OC);
    double *vars[3] = { in, w, b }, *grads[3] = { din, dw, db };
    size_t cnt[3] = { nin, nw, (size_t)OC };
    for (int v = 0; v < 3; v++) {
        double fd[35];
        for (size_t k = 0; k < cnt[v]; k++) {
            double keep = vars[v][k], s[2];
            for (int side = 0; side < 2; side++) {
                vars[v][k] = keep + (side ? -1e-6 : 1e-6);
                sdc__field_ref_linear_forward(out, in, w, b, n, C, OC);
                s[side] = 0;
                for (size_t i = 0; i < n * (size_t)OC; i++) s[side] += dout[i] * out[i];
            }
            vars[v][k] = keep;
            fd[k] = (s[0] - s[1]) / 2e-6;
        }
        CHECKF(rel_err_d(grads[v], fd, cnt[v], 1) < 1e-7, "linear FD var %d", v);
    }
}

/* ---- ReLU and loss ---------------------------------------------------------------------------- */

static void test_relu_loss(void)
{
    size_t m = 301;
    float *x = frand(m, 1), *y = malloc(m * sizeof *y), *dy = frand(m, 1), *dx = frand(m, 1);
    double *xd = to_d(x, m), *yd = malloc(m * sizeof *yd), *dyd = to_d(dy, m), *dxd = to_d(dx, m);
    sdc_field_relu_forward(y, x, m, 2);
    sdc__field_ref_relu_forward(yd, xd, m);
    CHECK(rel_err(y, yd, m, 1) == 0);
    sdc_field_relu_backward(dx, dy, y, m, 2);
    sdc__field_ref_relu_backward(dxd, dyd, yd, m);
    CHECK(rel_err(dx, dxd, m, 1) < 1e-7);
    /* in place: dx == dy is masked */
    float *g = frand(m, 1);
    double *gd = to_d(g, m), *gz = calloc(m, sizeof *gz);
    sdc_field_relu_backward(g, g, y, m, 2);
    sdc__field_ref_relu_backward(gz, gd, yd, m);
    CHECK(rel_err(g, gz, m, 1) == 0);
    /* FD of the reference ReLU away from the kink */
    double fd[301], gr[301] = { 0 };
    sdc__field_ref_relu_backward(gr, dyd, yd, m);
    for (size_t k = 0; k < m; k++) {
        double a = xd[k] + 1e-7, c = xd[k] - 1e-7;
        fd[k] = dyd[k] * ((a > 0 ? a : 0) - (c > 0 ? c : 0)) / 2e-7;
        if (fabs(xd[k]) < 1e-6) fd[k] = gr[k];
    }
    CHECK(rel_err_d(gr, fd, m, 1) < 1e-6);

    /* loss, clamped and plain */
    float *p = frand(m, 0.2), *t = frand(m, 0.2);
    double *pd = to_d(p, m), *td = to_d(t, m);
    for (int k = 0; k < 2; k++) {
        float delta = k ? 0.1f : 0.0f;
        double lf = sdc_field_loss_forward(p, t, m, delta), lr = sdc__field_ref_loss_forward(pd, td, m, delta);
        CHECKF(fabs(lf - lr) < 1e-7, "loss %g vs %g", lf, lr);
        float *dp = frand(m, 1);
        double *dpd = to_d(dp, m), *g0 = calloc(m, sizeof *g0), *fdl = malloc(m * sizeof *fdl);
        sdc_field_loss_backward(dp, p, t, m, delta, 0.7f);
        sdc__field_ref_loss_backward(dpd, pd, td, m, delta, 0.7);
        CHECK(rel_err(dp, dpd, m, 1e-3) < 1e-6);
        sdc__field_ref_loss_backward(g0, pd, td, m, delta, 1.0);
        for (size_t i = 0; i < m; i++) {
            double keep = pd[i], h = 1e-7;
            pd[i] = keep + h;
            double a = sdc__field_ref_loss_forward(pd, td, m, delta);
            pd[i] = keep - h;
            double c = sdc__field_ref_loss_forward(pd, td, m, delta);
            pd[i] = keep;
            fdl[i] = (a - c) / (2 * h);
        }
        CHECKF(rel_err_d(g0, fdl, m, 1e-3) < 1e-5, "loss FD delta %g", (double)delta);
        free(dp); free(dpd); free(g0); free(fdl);
    }
    free(x); free(y); free(dy); free(dx); free(xd); free(yd); free(dyd); free(dxd);
    free(g); free(gd); free(gz); free(p); free(t); free(pd); free(td);
}

/* ---- the network ---------------------------------------------------------------------------- */

/* Batch forward == reference network; batch backward == finite differences of the reference
 * network (double), projected on a random dpred. */
static void test_network(void)
{
    sdc_field_config cfg = { 2, 7, 2 };
    sdc_field f;
    CHECK(sdc_field_init(&f, &cfg) == SDC_OK);
    CHECK(f.nparams == sdc_field_param_count(&cfg));
    CHECK(f.nparams == (size_t)(15 * 7 + 7 + 7 * 7 + 7 + 7 + 1));
    sdc_field_init_params(&f, 5);
    size_t n = 37;
    float *pos = frand(3 * n, 0.5);
    double *pd = to_d(pos, 3 * n), *ref = malloc(n * sizeof *ref);
    double *par = to_d(f.params, f.nparams);
    sdc__field_ws ws;
    CHECK(sdc__field_ws_init(&ws, &f, n, 1) == SDC_OK);
    sdc_field_encode_forward(ws.enc, pos, n, cfg.bands, 1);
    sdc__field_forward(&f, &ws, n, 2);
    sdc__field_ref_net_forward(ref, &f, par, pd, n);
    CHECK(rel_err(ws.act[f.nlayers - 1], ref, n, 1e-3) < 1e-5);
    /* the public evaluation gives the same bits as the batch forward */
    float *ev = malloc(n * sizeof *ev);
    CHECK(sdc_field_eval(&f, pd, n, ev, 3) == SDC_OK);
    CHECK(memcmp(ev, ws.act[f.nlayers - 1], n * sizeof *ev) == 0);

    float *dpred = frand(n, 1), *grads = calloc(f.nparams, sizeof *grads);
    double *dpd = to_d(dpred, n), *fd = malloc(f.nparams * sizeof *fd);
    sdc__field_backward(&f, &ws, dpred, grads, n, 2);
    for (size_t k = 0; k < f.nparams; k++) {
        double keep = par[k], s[2];
        for (int side = 0; side < 2; side++) {
            par[k] = keep + (side ? -1e-6 : 1e-6);
            sdc__field_ref_net_forward(ref, &f, par, pd, n);
            s[side] = 0;
            for (size_t i = 0; i < n; i++) s[side] += dpd[i] * ref[i];
        }
        par[k] = keep;
        fd[k] = (s[0] - s[1]) / 2e-6;
    }
    CHECKF(rel_err(grads, fd, f.nparams, 1e-2) < 1e-4, "network FD: %g", rel_err(grads, fd, f.nparams, 1e-2));
    /* same gradients with one thread */
    float *g1 = calloc(f.nparams, sizeof *g1);
    sdc__field_backward(&f, &ws, dpred, g1, n, 1);
    CHECK(memcmp(g1, grads, f.nparams * sizeof *g1) == 0);
    sdc__field_ws_free(&ws);
    free(pos); free(pd); free(ref); free(par); free(ev); free(dpred); free(grads); free(dpd);
    free(fd); free(g1);
    sdc_field_free(&f);

    /* configuration limits */
    sdc_field_config bad[4] = { { -1, 8, 2 }, { 13, 8, 2 }, { 2, 0, 2 }, { 2, 8, 9 } };
    for (int i = 0; i < 4; i++) {
        CHECK(sdc_field_config_check(&bad[i]) == SDC_ERR_INVALID);
        CHECK(sdc_field_param_count(&bad[i]) == 0);
        CHECK(sdc_field_init(&f, &bad[i]) == SDC_ERR_INVALID && f.params == NULL);
    }
    sdc_field_config_default(&cfg);
    CHECK(sdc_field_param_count(&cfg) == 10945);
}

/* ---- point queries ----------------------------------------------------------------------------- */

static void test_sdf_points(void)
{
    sdc_mesh m;
    sphere_mesh(&m, 2, 0.3);
    sdc_sdf_transform xf;
    CHECK(sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, NULL) == SDC_OK);
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 16) == SDC_OK);
    sdc_grid g;
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    CHECK(sdc_sdf_from_mesh(&m, &xf, &dom, &o, &g, NULL, NULL) == SDC_OK);
    size_t n = g.nx * g.ny * g.nz;
    double *p = malloc(3 * n * sizeof *p), *d = malloc(n * sizeof *d);
    for (size_t x = 0; x < n; x++) {
        size_t i = x / (g.ny * g.nz), j = (x / g.nz) % g.ny, k = x % g.nz;
        p[3 * x] = g.origin[0] + g.spacing[0] * (double)i;
        p[3 * x + 1] = g.origin[1] + g.spacing[1] * (double)j;
        p[3 * x + 2] = g.origin[2] + g.spacing[2] * (double)k;
    }
    sdc_sdf_stats st;
    o.threads = 2;
    CHECK(sdc_sdf_points(&m, &xf, p, n, &o, d, &st, NULL) == SDC_OK);
    size_t same = 0, inside = 0;
    for (size_t x = 0; x < n; x++) {
        same += (float)d[x] == g.values[x];
        inside += g.values[x] < 0;
    }
    CHECKF(same == n, "%zu of %zu nodes equal", same, n);
    CHECK(st.closed == 1 && st.sign_used == SDC_SDF_SIGN_WINDING && st.inside == inside);
    o.sign = SDC_SDF_SIGN_NONE;
    CHECK(sdc_sdf_points(&m, &xf, p, n, &o, d, &st, NULL) == SDC_OK);
    for (size_t x = 0; x < n; x++) same -= (float)d[x] == fabsf(g.values[x]);
    CHECK(same == 0 && st.inside == 0 && st.sign_used == SDC_SDF_SIGN_NONE);
    /* errors */
    sdc_diag dg;
    p[5] = NAN;
    CHECK(sdc_sdf_points(&m, &xf, p, n, &o, d, NULL, &dg) == SDC_ERR_NUMERIC);
    CHECK(strstr(dg.msg, "point 1") != NULL);
    sdc_mesh empty;
    memset(&empty, 0, sizeof empty);
    CHECK(sdc_sdf_points(&empty, NULL, p, 1, NULL, d, NULL, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdf_points(&m, NULL, NULL, 1, NULL, d, NULL, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdf_points(&m, NULL, p, 0, NULL, NULL, NULL, NULL) == SDC_OK);
    free(p);
    free(d);
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
}

/* ---- fitting ------------------------------------------------------------------------------------ */

static void small_options(sdc_field_options *o)
{
    sdc_field_options_default(o);
    o->cfg.bands = 3;
    o->cfg.width = 16;
    o->cfg.depth = 2;
    o->samples = 6000;
    o->batch = 1100; /* two full chunks and a partial one */
    o->iters = 40;
}

static void test_fit_determinism(void)
{
    sdc_mesh m;
    sphere_mesh(&m, 2, 0.3);
    sdc_sdf_transform xf;
    sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, NULL);
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, 16);
    sdc_field_options o;
    small_options(&o);
    sdc_field a, b, c;
    sdc_field_stats sa, sb;
    o.threads = 1;
    CHECK(sdc_field_fit(&a, &m, &xf, &dom, &o, &sa, NULL) == SDC_OK);
    o.threads = 2;
    CHECK(sdc_field_fit(&b, &m, &xf, &dom, &o, &sb, NULL) == SDC_OK);
    CHECK(a.nparams == b.nparams && memcmp(a.params, b.params, a.nparams * sizeof(float)) == 0);
    CHECK(sa.loss_last == sb.loss_last && sa.steps == 40 && sa.samples == 6000 && sa.uniform == 1200);
    CHECK(sa.targets.closed == 1);
    o.seed = 2;
    CHECK(sdc_field_fit(&c, &m, &xf, &dom, &o, NULL, NULL) == SDC_OK);
    CHECK(memcmp(a.params, c.params, a.nparams * sizeof(float)) != 0);
    /* early stop: the first K steps of the same schedule */
    sdc_field e;
    sdc_field_stats se;
    o.seed = 1;
    o.stop_at = 10;
    CHECK(sdc_field_fit(&e, &m, &xf, &dom, &o, &se, NULL) == SDC_OK);
    CHECK(se.steps == 10 && se.loss_last > sa.loss_last);
    /* samples of 1 and 2 threads are the same bits */
    sdc_grid g1, g2;
    CHECK(sdc_field_sample(&a, &dom, 1, &g1) == SDC_OK);
    CHECK(sdc_field_sample(&a, &dom, 2, &g2) == SDC_OK);
    CHECK(memcmp(g1.values, g2.values, g1.nx * g1.ny * g1.nz * sizeof(float)) == 0);
    sdc_grid_free(&g1);
    sdc_grid_free(&g2);
    /* a domain sdc_grid_set_bounds refuses (spacing below FLT_MIN) fails, rather than silently
     * keeping the default geometry (issue 16) */
    sdc_sdf_domain tiny = dom;
    tiny.lo[2] = 0, tiny.hi[2] = 1e-40;
    CHECK(sdc_field_sample(&a, &tiny, 1, &g1) == SDC_ERR_RANGE && g1.values == NULL);
    sdc_field_free(&a);
    sdc_field_free(&b);
    sdc_field_free(&c);
    sdc_field_free(&e);
    sdc_mesh_free(&m);
}

/* A sphere fits well: small error near the surface, no sign errors away from it; the grid has
 * the geometry of sdc_sdf_from_mesh's and its nodes are sdc_field_eval's values. */
static void test_fit_quality(void)
{
    sdc_mesh m;
    sphere_mesh(&m, 3, 0.3);
    sdc_sdf_transform xf;
    sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, NULL);
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, 24);
    sdc_field_options o;
    sdc_field_options_default(&o);
    o.cfg.width = 32;
    o.cfg.bands = 4;
    o.samples = 30000;
    o.batch = 1024;
    o.iters = 300;
    o.threads = 2;
    sdc_field f;
    sdc_field_stats fs;
    CHECK(sdc_field_fit(&f, &m, &xf, &dom, &o, &fs, NULL) == SDC_OK);
    sdc_grid g, ex;
    CHECK(sdc_field_sample(&f, &dom, 2, &g) == SDC_OK);
    CHECK(sdc_sdf_from_mesh(&m, &xf, &dom, NULL, &ex, NULL, NULL) == SDC_OK);
    CHECK(g.nx == ex.nx && g.ny == ex.ny && g.nz == ex.nz && g.has_geometry == 1);
    for (int a = 0; a < 3; a++) CHECK(g.origin[a] == ex.origin[a] && g.spacing[a] == ex.spacing[a]);
    sdc_field_error e;
    CHECK(sdc_field_compare(&g, &ex, 2.0, &e) == SDC_OK);
    CHECKF(e.nodes > 100 && e.mean_abs < 0.25, "mean %g cells (%zu nodes)", e.mean_abs, e.nodes);
    /* sign errors only right at the surface (measured: 17 nodes, all within half a cell) */
    size_t far = 0;
    for (size_t x = 0; x < g.nx * g.ny * g.nz; x++)
        far += fabsf(ex.values[x]) > 0.5f * (float)g.spacing[0] && (g.values[x] < 0) != (ex.values[x] < 0);
    CHECKF(far == 0 && e.sign_flips < 100, "%zu sign flips, %zu beyond half a cell", e.sign_flips, far);
    CHECK(fs.loss_last < fs.loss_first);
    /* node values == sdc_field_eval at the node positions */
    double p[3 * 3];
    size_t idx[3] = { 0, 7 * 25 * 25 + 11 * 25 + 3, 25 * 25 * 25 - 1 };
    for (int q = 0; q < 3; q++) {
        size_t x = idx[q], i = x / 625, j = (x / 25) % 25, k = x % 25;
        p[3 * q] = g.origin[0] + g.spacing[0] * (double)i;
        p[3 * q + 1] = g.origin[1] + g.spacing[1] * (double)j;
        p[3 * q + 2] = g.origin[2] + g.spacing[2] * (double)k;
    }
    float v[3];
    CHECK(sdc_field_eval(&f, p, 3, v, 1) == SDC_OK);
    for (int q = 0; q < 3; q++) CHECK(v[q] == g.values[idx[q]]);
    /* compare: a grid against itself, and mismatched dimensions */
    CHECK(sdc_field_compare(&ex, &ex, 2.0, &e) == SDC_OK && e.mean_abs == 0 && e.sign_flips == 0);
    sdc_grid small;
    sdc_grid_init(&small, 3, 3, 3);
    CHECK(sdc_field_compare(&small, &ex, 2.0, &e) == SDC_ERR_INVALID);
    CHECK(sdc_field_compare(&ex, &ex, 0.0, &e) == SDC_ERR_INVALID);
    sdc_grid_free(&small);
    sdc_grid_free(&g);
    sdc_grid_free(&ex);
    sdc_field_free(&f);
    sdc_mesh_free(&m);
}

static void test_fit_errors(void)
{
    sdc_mesh m;
    sphere_mesh(&m, 1, 0.3);
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, 8);
    sdc_field_options o;
    small_options(&o);
    o.iters = 2;
    sdc_field f;
    sdc_diag d;
    sdc_field_options bad = o;
    bad.cfg.width = 0;
    CHECK(sdc_field_fit(&f, &m, NULL, &dom, &bad, NULL, &d) == SDC_ERR_INVALID && f.params == NULL);
    bad = o;
    bad.lr = NAN;
    CHECK(sdc_field_fit(&f, &m, NULL, &dom, &bad, NULL, &d) == SDC_ERR_INVALID);
    bad = o;
    bad.sigma[0] = bad.sigma[1] = bad.sigma[2] = 0;
    CHECK(sdc_field_fit(&f, &m, NULL, &dom, &bad, NULL, &d) == SDC_ERR_INVALID);
    bad.uniform = 1; /* uniform samples only: fine */
    CHECK(sdc_field_fit(&f, &m, NULL, &dom, &bad, NULL, &d) == SDC_OK);
    sdc_field_free(&f);
    sdc_sdf_domain bd = dom;
    bd.hi[1] = bd.lo[1];
    CHECK(sdc_field_fit(&f, &m, NULL, &bd, &o, NULL, &d) == SDC_ERR_INVALID);
    sdc_mesh empty;
    memset(&empty, 0, sizeof empty);
    CHECK(sdc_field_fit(&f, &empty, NULL, &dom, &o, NULL, &d) == SDC_ERR_INVALID);
    /* zero area: every triangle degenerate */
    sdc_mesh flat;
    memset(&flat, 0, sizeof flat);
    sdc_mesh_push_vertex(&flat, 0, 0, 0);
    sdc_mesh_push_vertex(&flat, 0.1f, 0, 0);
    sdc_mesh_push_vertex(&flat, 0.2f, 0, 0);
    sdc_mesh_push_triangle(&flat, 0, 1, 2);
    CHECK(sdc_field_fit(&f, &flat, NULL, &dom, &o, NULL, &d) == SDC_ERR_INVALID && f.params == NULL);
    /* a non-finite vertex */
    m.verts[4] = NAN;
    CHECK(sdc_field_fit(&f, &m, NULL, &dom, &o, NULL, &d) != SDC_OK && f.params == NULL);
    sdc_mesh_free(&flat);
    sdc_mesh_free(&m);
    /* sample: bad arguments */
    sdc_grid g;
    CHECK(sdc_field_sample(NULL, &dom, 1, &g) == SDC_ERR_INVALID && g.values == NULL);
    CHECK(sdc_field_eval(NULL, NULL, 0, NULL, 1) == SDC_ERR_INVALID);
}

int main(void)
{
    RUN(test_encode);
    RUN(test_linear);
    RUN(test_linear_fd);
    RUN(test_relu_loss);
    RUN(test_network);
    RUN(test_sdf_points);
    RUN(test_fit_determinism);
    RUN(test_fit_quality);
    RUN(test_fit_errors);
    return check_report();
}
