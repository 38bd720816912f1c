/* The DIN's regularisers (sdc/din.h, sdc_din_reg): the Eikonal term's parameter gradient
 * against finite differences; the mesh regulariser's decoder pass against the composition of
 * sdc_sdr_eval (itself checked in test_sdr) with a full-grid decoder backward, and its code
 * gradient against finite differences; a plain run continued with a regulariser from a
 * checkpoint equal to the uninterrupted regularised run, on 1 and 2 threads; refused resumes. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "sdc/nn.h"
#include "sdc/sdr.h"
#include "sdc/sdc.h"
#include "sdc/analytic.h"
#include "din/din_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static sdc_din_samples sh[3];

static void base_options(sdc_din_train_options *o)
{
    sdc_din_train_options_default(o);
    sdc_din_config c = { 4, 24, 3, 2, 1, 1 };
    o->cfg = c;
    o->epochs = 40;
    o->shapes_per_batch = 2;
    o->points_per_shape = 256;
    o->micro_batch = 384;
    o->lr_net = 3e-3f;
    o->lr_code = 3e-3f;
}

/* a decoder trained plainly for `epochs` epochs (so its shapes have surfaces) */
static sdc_din_trainer *trained(sdc_din_train_options *o, int epochs)
{
    sdc_din_trainer *t = NULL;
    CHECK(sdc_din_trainer_create(&t, o, sh, 3, NULL) == SDC_OK);
    for (int e = 0; e < epochs; e++) CHECK(sdc_din_trainer_epoch(t, NULL) == SDC_OK);
    return t;
}

static void test_eikonal_fd(void)
{
    sdc_din_train_options o;
    base_options(&o);
    o.reg = SDC_DIN_REG_EIKONAL;
    o.reg_fd = 1e-2f;
    o.reg_from = o.epochs;
    sdc_din_trainer *t = trained(&o, 10);
    const size_t K = 48, P = t->m.nparams, NC = 3 * 4;
    const float *pts = sh[1].pts + 3 * 100; /* 48 consecutive samples of shape 1 */
    memset(t->gp, 0, P * sizeof(float));
    memset(t->gc, 0, NC * sizeof(float));
    double term;
    CHECK(sdc__din_reg_eikonal(t, 1, pts, K, 1, 1.0f, &term) == SDC_OK);
    CHECK(term > 0 && isfinite(term));
    float *gp = malloc(P * sizeof(float)), gc[12];
    memcpy(gp, t->gp, P * sizeof(float));
    memcpy(gc, t->gc, sizeof gc);
    /* the term itself from plain evaluations */
    double ref = 0;
    for (size_t s = 0; s < K; s++) {
        float q[18], f[6];
        for (int e = 0; e < 6; e++) {
            memcpy(q + 3 * e, pts + 3 * s, 12);
            q[3 * e + e / 2] = (float)((double)q[3 * e + e / 2] + ((e & 1) ? -1e-2 : 1e-2));
        }
        CHECK(sdc_din_eval(&t->m, t->m.codes + 4, q, 6, f, 1) == SDC_OK);
        double g2 = 0;
        for (int a = 0; a < 3; a++) {
            double d = ((double)f[2 * a] - f[2 * a + 1]) /
                       ((double)q[3 * (2 * a) + a] - q[3 * (2 * a + 1) + a]);
            g2 += d * d;
        }
        ref += (sqrt(g2) - 1) * (sqrt(g2) - 1) / (double)K;
    }
    CHECKF(fabs(ref - term) <= 1e-9 + 1e-6 * ref, "term %.9g ref %.9g", term, ref);
    /* finite differences over parameters (the largest gradients) and shape 1's code */
    int ok = 0, n = 0;
    uint64_t rs = 99;
    for (int k = 0; k < 12; k++) {
        float *x;
        float an;
        if (k < 8) {
            size_t i = (size_t)(fixture_unit(&rs) * (double)P), best = i;
            for (int r = 0; r < 200; r++) {
                size_t c = (size_t)(fixture_unit(&rs) * (double)P);
                if (fabs(gp[c]) > fabs(gp[best])) best = c;
            }
            x = &t->m.params[best];
            an = gp[best];
        } else {
            x = &t->m.codes[4 + (k - 8)];
            an = gc[4 + (k - 8)];
        }
        float x0 = *x;
        double e = 1e-4, tp, tm; /* the gradient of a ReLU net is piecewise constant: small steps */
        *x = (float)(x0 + e);
        CHECK(sdc__din_reg_eikonal(t, 1, pts, K, 1, 0.0f, &tp) == SDC_OK);
        *x = (float)(x0 - e);
        CHECK(sdc__din_reg_eikonal(t, 1, pts, K, 1, 0.0f, &tm) == SDC_OK);
        double fd = (tp - tm) / ((double)(float)(x0 + e) - (double)(float)(x0 - e));
        *x = x0;
        n++;
        if (fabs(fd - an) <= 0.05 * fabs(an) + 1e-4) ok++;
        else fprintf(stderr, "  eikonal fd %d: analytic %.6g fd %.6g\n", k, an, fd);
    }
    CHECKF(ok >= n - 1, "%d of %d gradients agree", ok, n);
    free(gp);
    sdc_din_trainer_free(t);
}

static void test_mesh_reg_composition(void)
{
    sdc_nn_model mesher;
    CHECK(sdc_nn_model_builtin(&mesher, "sdc-default", NULL) == SDC_OK);
    sdc_din_train_options o;
    base_options(&o);
    o.reg = SDC_DIN_REG_MESH;
    o.reg_mesher = &mesher;
    o.reg_res = 12;
    o.epochs = 80;
    o.reg_from = 80; /* trained plainly; the test calls the regulariser itself */
    sdc_din_trainer *t = trained(&o, 80);
    const size_t P = t->m.nparams, NC = 12;
    const float scale = 0.7f;
    memset(t->gp, 0, P * sizeof(float));
    memset(t->gc, 0, NC * sizeof(float));
    double term;
    CHECK(sdc__din_reg_mesh(t, 2, scale, &term) == SDC_OK);
    CHECKF(term > 0, "L_SDR %g: the decoder's shape 2 has no surface at 12^3", term);
    /* the same by hand: the grid, sdc_sdr_eval, every node through the decoder */
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 12) == SDC_OK);
    sdc_grid g;
    CHECK(sdc_din_predict_grid(&t->m, t->m.codes + 8, &dom, 1, &g) == SDC_OK);
    size_t nn = g.nx * g.ny * g.nz;
    float *dv = malloc(nn * sizeof *dv), *pts = malloc(nn * 3 * sizeof *pts);
    uint32_t *shp = malloc(nn * sizeof *shp);
    sdc_sdr_terms tr;
    CHECK(sdc_sdr_eval(&g, &mesher, NULL, &tr, dv, NULL) == SDC_OK);
    CHECK(tr.loss == term);
    for (size_t i = 0; i < nn; i++) {
        pts[3 * i] = (float)(g.origin[0] + g.spacing[0] * (double)(i / (g.ny * g.nz)));
        pts[3 * i + 1] = (float)(g.origin[1] + g.spacing[1] * (double)((i / g.nz) % g.ny));
        pts[3 * i + 2] = (float)(g.origin[2] + g.spacing[2] * (double)(i % g.nz));
        shp[i] = 2;
        dv[i] *= scale;
    }
    sdc_din_ws *ws = NULL;
    CHECK(sdc_din_ws_create(&ws, &t->m, nn, 1) == SDC_OK);
    float *out = malloc(nn * sizeof *out), *gp = calloc(P, sizeof(float)), gc[12] = { 0 };
    CHECK(sdc_din_forward(&t->m, ws, t->m.codes, shp, pts, nn, out, 1) == SDC_OK);
    CHECK(sdc_din_backward(&t->m, ws, dv, gp, gc, NULL, nn, 1) == SDC_OK);
    double emax = 0, gmax = 0;
    for (size_t i = 0; i < P; i++) {
        emax = fmax(emax, fabs(gp[i] - t->gp[i]));
        gmax = fmax(gmax, fabs(gp[i]));
    }
    CHECKF(gmax > 0 && emax <= 1e-4 * gmax, "params: err %g of %g", emax, gmax);
    for (int k = 0; k < 4; k++) CHECK(gc[k] == 0 && t->gc[k] == 0); /* shape 0 untouched */
    emax = gmax = 0;
    for (int k = 8; k < 12; k++) {
        emax = fmax(emax, fabs(gc[k] - t->gc[k]));
        gmax = fmax(gmax, fabs(gc[k]));
    }
    CHECKF(gmax > 0 && emax <= 1e-4 * gmax, "code: err %g of %g", emax, gmax);
    /* d L_SDR / d code by central differences. L_SDR jumps where a node enters or leaves the
     * band (by its residual^2 / |B|) and where the connectivity changes, so the step is small
     * and a pair whose band size or vertex count differs is skipped. */
    float gcode[4];
    for (int k = 0; k < 4; k++) gcode[k] = t->gc[8 + k] / scale;
    int ok = 0, n = 0;
    for (int k = 0; k < 4; k++) {
        float *x = &t->m.codes[8 + k], x0 = *x;
        double l[2], e = 2e-5;
        size_t nv[2], nb[2];
        for (int s = 0; s < 2; s++) {
            *x = (float)(x0 + (s ? -e : e));
            sdc_grid gk;
            CHECK(sdc_din_predict_grid(&t->m, t->m.codes + 8, &dom, 1, &gk) == SDC_OK);
            CHECK(sdc_sdr_eval(&gk, &mesher, NULL, &tr, NULL, NULL) == SDC_OK);
            l[s] = tr.loss;
            nv[s] = tr.verts;
            nb[s] = tr.nodes;
            sdc_grid_free(&gk);
        }
        double fd = (l[0] - l[1]) / ((double)(float)(x0 + e) - (double)(float)(x0 - e));
        *x = x0;
        if (nv[0] != nv[1] || nb[0] != nb[1]) continue;
        n++;
        if (fabs(fd - gcode[k]) <= 0.1 * fabs(gcode[k]) + 1e-3 * gmax / scale) ok++;
        else fprintf(stderr, "  mesh reg fd code %d: analytic %.6g fd %.6g\n", k, gcode[k], fd);
    }
    CHECKF(n >= 2 && ok >= n - 1, "%d of %d code gradients agree", ok, n);
    free(out);
    free(gp);
    free(dv);
    free(pts);
    free(shp);
    sdc_din_ws_free(ws);
    sdc_grid_free(&g);
    sdc_din_trainer_free(t);
    sdc_nn_model_free(&mesher);
}

/* sdc_sdr_points_loss at the band nodes equals the node form of L_SDR (L_D's node set), value
 * and vertex gradient; the mesh's backward equals sdc_sdr_eval's network part. */
static void test_points_loss_matches_nodes(void)
{
    sdc_nn_model mesher;
    CHECK(sdc_nn_model_builtin(&mesher, "sdc-default", NULL) == SDC_OK);
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 18, 18, 18) == SDC_OK);
    fixture_cubic_bounds(&g);
    double c[3] = { 0.011, -0.006, 0.004 };
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_TORUS, c) == SDC_OK);
    sdc_sdr_mesh sm;
    CHECK(sdc_sdr_mesh_build(&sm, &g, &mesher, 1, NULL) == SDC_OK);
    CHECK(sm.ntris > 0);
    double h = g.spacing[0];
    size_t nn = g.nx * g.ny * g.nz, nb = 0;
    double *q = malloc(nn * 3 * sizeof *q), *fq = malloc(nn * sizeof *fq);
    for (size_t i = 0; i < nn; i++) {
        double f = (double)g.values[i] / h;
        if (!(fabs(f) < 1.5)) continue;
        q[3 * nb] = (double)(i / (g.ny * g.nz));
        q[3 * nb + 1] = (double)((i / g.nz) % g.ny);
        q[3 * nb + 2] = (double)(i % g.nz);
        fq[nb++] = f;
    }
    double loss, *dvp = calloc(sm.nverts * 3, sizeof *dvp), *dfq = malloc(nb * sizeof *dfq);
    CHECK(sdc_sdr_points_loss(&sm, q, fq, nb, 2, &loss, dfq, dvp) == SDC_OK);
    sdc_sdr_options o;
    sdc_sdr_options_default(&o);
    o.nodes = SDC_SDR_NODES_VALUE;
    sdc_sdr_terms t;
    float *gv = malloc(sm.nverts * 3 * sizeof *gv);
    CHECK(sdc_sdr_eval_verts(&g, sm.verts, sm.nverts, &o, &t, gv, NULL, NULL) == SDC_OK);
    CHECKF(t.nodes == nb && fabs(t.loss - loss) <= 1e-9 * loss, "loss %.10g vs %.10g", loss, t.loss);
    double e = 0, m = 0;
    for (size_t i = 0; i < sm.nverts * 3; i++) {
        e = fmax(e, fabs(dvp[i] - gv[i]));
        m = fmax(m, fabs(gv[i]));
    }
    CHECKF(m > 0 && e <= 1e-5 * m, "dverts err %g of %g", e, m);
    /* network part: sdc_sdr_eval's dvalues minus its direct part = mesh_backward(dverts) */
    float *dall = malloc(nn * sizeof *dall), *ddir = malloc(nn * sizeof *ddir), *dnet = malloc(nn * sizeof *dnet);
    CHECK(sdc_sdr_eval(&g, &mesher, &o, &t, dall, NULL) == SDC_OK);
    CHECK(sdc_sdr_eval_verts(&g, sm.verts, sm.nverts, &o, &t, gv, ddir, NULL) == SDC_OK);
    CHECK(sdc_sdr_mesh_backward(&sm, &g, &mesher, gv, dnet, 1) == SDC_OK);
    e = m = 0;
    for (size_t i = 0; i < nn; i++) {
        e = fmax(e, fabs((double)dall[i] - ddir[i] - dnet[i]));
        m = fmax(m, fabs(dall[i]));
    }
    CHECKF(m > 0 && e <= 1e-5 * m, "dvalues err %g of %g", e, m);
    CHECK(sdc_sdr_points_loss(&sm, q, fq, 0, 1, &loss, NULL, NULL) == SDC_ERR_INVALID);
    fq[0] = NAN;
    CHECK(sdc_sdr_points_loss(&sm, q, fq, nb, 1, &loss, NULL, NULL) == SDC_ERR_NUMERIC);
    free(q);
    free(fq);
    free(dvp);
    free(dfq);
    free(gv);
    free(dall);
    free(ddir);
    free(dnet);
    sdc_sdr_mesh_free(&sm);
    sdc_grid_free(&g);
    sdc_nn_model_free(&mesher);
}

/* The surface and near-surface point variants: the code gradient against central differences
 * at the same points (surface: the same triangles and barycentrics, following the mesh; near:
 * the same points in space), the public entry point, and the same bits on 2 threads. */
static double points_term(sdc_din_trainer *t, sdc_nn_model *mesher, const uint32_t *tri,
                          const double *bary, const double *pw, size_t n, float scale)
{
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 12) == SDC_OK);
    sdc_grid g;
    CHECK(sdc_din_predict_grid(&t->m, t->m.codes + 8, &dom, 1, &g) == SDC_OK);
    sdc_sdr_mesh sm;
    CHECK(sdc_sdr_mesh_build(&sm, &g, mesher, 1, NULL) == SDC_OK);
    double term = -1;
    CHECK(sdc__din_reg_points_at(t, 2, &g, &sm, tri, bary, pw, n, scale, &term) == SDC_OK);
    sdc_sdr_mesh_free(&sm);
    sdc_grid_free(&g);
    return term;
}

static void point_variant(int sampling)
{
    sdc_nn_model mesher;
    CHECK(sdc_nn_model_builtin(&mesher, "sdc-default", NULL) == SDC_OK);
    sdc_din_train_options o;
    base_options(&o);
    o.reg = SDC_DIN_REG_MESH;
    o.reg_mesher = &mesher;
    o.reg_res = 12;
    o.epochs = 80;
    o.reg_from = 80;
    o.reg_sampling = sampling;
    o.reg_points = 700;
    sdc_din_trainer *t = trained(&o, 80);
    const size_t P = t->m.nparams, n = 700;
    /* the points: drawn on shape 2's mesh, barycentrics from a hash */
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 12) == SDC_OK);
    sdc_grid g;
    CHECK(sdc_din_predict_grid(&t->m, t->m.codes + 8, &dom, 1, &g) == SDC_OK);
    sdc_sdr_mesh sm;
    CHECK(sdc_sdr_mesh_build(&sm, &g, &mesher, 1, NULL) == SDC_OK);
    CHECK(sm.ntris > 0);
    uint32_t *tri = malloc(n * sizeof *tri);
    double *bary = malloc(n * 3 * sizeof *bary), *pw = malloc(n * 3 * sizeof *pw);
    uint64_t rs = 7;
    for (size_t i = 0; i < n; i++) {
        tri[i] = (uint32_t)(fixture_unit(&rs) * (double)sm.ntris);
        double u = fixture_unit(&rs), v = fixture_unit(&rs);
        if (u + v > 1) u = 1 - u, v = 1 - v;
        bary[3 * i] = 1 - u - v, bary[3 * i + 1] = u, bary[3 * i + 2] = v;
        for (int a = 0; a < 3; a++) {
            double c = 0;
            for (int k = 0; k < 3; k++) c += bary[3 * i + k] * sm.verts[3 * sm.tris[3 * tri[i] + k] + a];
            pw[3 * i + a] = g.origin[a] + g.spacing[0] * (c + 0.6 * (fixture_unit(&rs) - 0.5));
        }
    }
    sdc_sdr_mesh_free(&sm);
    sdc_grid_free(&g);
    int surface = sampling == SDC_DIN_SDR_SURFACE;
    const uint32_t *T = surface ? tri : NULL;
    const double *B = surface ? bary : NULL, *PW = surface ? NULL : pw;
    memset(t->gp, 0, P * sizeof(float));
    memset(t->gc, 0, 12 * sizeof(float));
    double term = points_term(t, &mesher, T, B, PW, n, 1.0f);
    CHECKF(term > 0, "sampling %d: term %g", sampling, term);
    float gc[4];
    memcpy(gc, t->gc + 8, sizeof gc);
    int ok = 0, cnt = 0;
    for (int k = 0; k < 4; k++) {
        float *x = &t->m.codes[8 + k], x0 = *x;
        double l[2], e = 2e-5;
        for (int s2 = 0; s2 < 2; s2++) {
            *x = (float)(x0 + (s2 ? -e : e));
            l[s2] = points_term(t, &mesher, T, B, PW, n, 0.0f);
        }
        *x = x0;
        double fd = (l[0] - l[1]) / ((double)(float)(x0 + e) - (double)(float)(x0 - e));
        cnt++;
        if (fabs(fd - gc[k]) <= 0.05 * fabs(gc[k]) + 1e-4) ok++;
        else fprintf(stderr, "  sampling %d code %d: analytic %.6g fd %.6g\n", sampling, k, gc[k], fd);
    }
    CHECKF(ok >= cnt - 1, "sampling %d: %d of %d code gradients agree", sampling, ok, cnt);
    /* the drawing entry point: a term, and the same bits on 2 threads */
    memset(t->gp, 0, P * sizeof(float));
    memset(t->gc, 0, 12 * sizeof(float));
    double t1, t2;
    CHECK(sdc__din_reg_mesh(t, 2, 1.0f, &t1) == SDC_OK && t1 > 0);
    float *gp = malloc(P * sizeof(float));
    memcpy(gp, t->gp, P * sizeof(float));
    t->o.threads = 2;
    memset(t->gp, 0, P * sizeof(float));
    CHECK(sdc__din_reg_mesh(t, 2, 1.0f, &t2) == SDC_OK);
    CHECK(t1 == t2 && memcmp(gp, t->gp, P * sizeof(float)) == 0);
    free(gp);
    free(tri);
    free(bary);
    free(pw);
    sdc_din_trainer_free(t);
    sdc_nn_model_free(&mesher);
}

static void test_point_variants(void)
{
    point_variant(SDC_DIN_SDR_SURFACE);
    point_variant(SDC_DIN_SDR_NEAR);
}

/* A plain run's checkpoint at epoch R, continued with the regulariser from R, equals the
 * regularised run from the start (on another thread count); a checkpoint taken after the
 * regulariser acted resumes only the same regulariser. */
static void test_branch_resume(void)
{
    sdc_nn_model mesher;
    CHECK(sdc_nn_model_builtin(&mesher, "ndc-default", NULL) == SDC_OK);
    sdc_din_train_options plain, reg, eik;
    base_options(&plain);
    plain.epochs = 34;
    reg = plain;
    reg.reg = SDC_DIN_REG_MESH;
    reg.reg_mesher = &mesher;
    reg.reg_res = 10;
    reg.reg_from = 31;
    reg.reg_weight = 0.5f;
    reg.reg_shapes = 2;
    eik = reg;
    eik.reg = SDC_DIN_REG_EIKONAL;
    eik.reg_mesher = NULL;

    sdc_din_trainer *a = NULL, *b = NULL, *c = NULL, *d = NULL;
    CHECK(sdc_din_trainer_create(&a, &reg, sh, 3, NULL) == SDC_OK);
    sdc_din_epoch_stats es;
    double rl = 0;
    for (int e = 0; e < 34; e++) {
        CHECK(sdc_din_trainer_epoch(a, &es) == SDC_OK);
        if (e < 31) CHECK(es.reg_loss == 0);
        else rl += es.reg_loss;
    }
    CHECKF(rl > 0, "the regulariser never saw a surface");
    b = trained(&plain, 31);
    sdc_membuf mb = { 0 };
    sdc_sink sk = sdc_membuf_sink(&mb);
    CHECK(sdc_din_trainer_save_sink(b, &sk) == SDC_OK);
    reg.threads = 2;
    CHECK(sdc_din_trainer_create(&c, &reg, sh, 3, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_resume_mem(c, mb.data, mb.size, NULL) == SDC_OK);
    for (int e = 31; e < 34; e++) CHECK(sdc_din_trainer_epoch(c, NULL) == SDC_OK);
    const sdc_din_model *ma = sdc_din_trainer_model(a), *mc = sdc_din_trainer_model(c);
    CHECK(memcmp(ma->params, mc->params, ma->nparams * 4) == 0);
    CHECK(memcmp(ma->codes, mc->codes, 3 * 4 * 4) == 0);
    /* after the regulariser acted: the same regulariser resumes, another does not */
    sdc_membuf mb2 = { 0 };
    sdc_sink sk2 = sdc_membuf_sink(&mb2);
    CHECK(sdc_din_trainer_save_sink(a, &sk2) == SDC_OK);
    sdc_din_trainer_free(c);
    c = NULL;
    CHECK(sdc_din_trainer_create(&c, &reg, sh, 3, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_resume_mem(c, mb2.data, mb2.size, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_create(&d, &eik, sh, 3, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_resume_mem(d, mb2.data, mb2.size, NULL) == SDC_ERR_INVALID);
    sdc_din_trainer_free(d);
    d = NULL;
    CHECK(sdc_din_trainer_create(&d, &plain, sh, 3, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_resume_mem(d, mb2.data, mb2.size, NULL) == SDC_ERR_INVALID);
    /* the plain checkpoint resumes the Eikonal branch too */
    sdc_din_trainer_free(d);
    d = NULL;
    CHECK(sdc_din_trainer_create(&d, &eik, sh, 3, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_resume_mem(d, mb.data, mb.size, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_epoch(d, &es) == SDC_OK && es.reg_loss > 0);
    /* bad regulariser options */
    sdc_din_train_options bad = reg;
    bad.reg_mesher = NULL;
    sdc_diag dg = { { 0 }, 0, -1 };
    CHECK(sdc_din_train_options_check(&bad, &dg) == SDC_ERR_INVALID && dg.msg[0]);
    bad = eik;
    bad.reg_fd = 0;
    CHECK(sdc_din_train_options_check(&bad, &dg) == SDC_ERR_INVALID);
    bad = eik;
    bad.reg = 7;
    CHECK(sdc_din_train_options_check(&bad, &dg) == SDC_ERR_INVALID);
    sdc_membuf_free(&mb);
    sdc_membuf_free(&mb2);
    sdc_din_trainer_free(a);
    sdc_din_trainer_free(b);
    sdc_din_trainer_free(c);
    sdc_din_trainer_free(d);
    sdc_nn_model_free(&mesher);
}

int main(void)
{
    CHECK(fixture_din_sphere_samples(&sh[0], 0.22, 4000, 1) == 0);
    CHECK(fixture_din_sphere_samples(&sh[1], 0.3, 4000, 1) == 0);
    CHECK(fixture_din_sphere_samples(&sh[2], 0.38, 4000, 1) == 0);
    RUN(test_eikonal_fd);
    RUN(test_mesh_reg_composition);
    RUN(test_points_loss_matches_nodes);
    RUN(test_point_variants);
    RUN(test_branch_resume);
    for (int k = 0; k < 3; k++) sdc_din_samples_free(&sh[k]);
    return check_report();
}
