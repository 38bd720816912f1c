/* Single-view reconstruction, stage 3 (sdc/svr.h's joint fine-tuning): on the small SVR world
 * (a ball and a brick) with the built-in SDC network, the gradients of L_SVR agree with central
 * differences along random directions of the encoder's and the decoder's parameters, and the
 * SDC network's gradient is alpha_d dL_D (L_SDR does not reach it); every network moves; the
 * same bytes for 1 and 2 threads; a run saved and resumed gives the bytes of an uninterrupted
 * one; other runs' checkpoints, truncations and corruptions refused; bad arguments. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"
#include "sdc/din.h"
#include "sdc/enc.h"
#include "sdc/nn.h"
#include "support/check.h"
#include "support/fixtures.h"
#include "support/svr_world.h"

#define STEPS 8

static sdc_svr_joint *joint(svr_world *w, sdc_encoder *e, sdc_din_model *dec, sdc_nn_model *m,
                            int threads, float alpha_sdr)
{
    sdc_svr_joint_options o;
    sdc_svr_joint_options_default(&o);
    o.batch = 2;
    o.points = 256;
    o.reg_views = 2;
    o.res = 16;
    o.lr_enc = o.lr_dec = o.lr_sdc = 1e-3f;
    o.delta = 0.05f;
    o.alpha_sdr = alpha_sdr;
    o.alpha_d = 0.5f;
    o.threads = threads;
    sdc_svr_joint *t = NULL;
    sdc_diag d;
    CHECKF(sdc_svr_joint_create(&t, &o, e, dec, m, &w->views, w->samples, w->ids, 2, &d) ==
               SDC_OK,
           "%s", d.msg);
    return t;
}

/* a copy of the world's decoder and a fresh built-in SDC network */
static void nets(const svr_world *w, sdc_din_model *dec, sdc_nn_model *m)
{
    CHECK(sdc_din_init(dec, &w->dec.cfg, 0) == SDC_OK);
    memcpy(dec->params, w->dec.params, w->dec.nparams * sizeof *dec->params);
    CHECK(sdc_nn_model_builtin(m, "sdc-default", NULL) == SDC_OK);
}

/* (T(p + e u) - T(p - e u)) / 2e against g . u, u a seeded direction over n parameters; T the
 * terms that reach those parameters: L_SDF + alpha_sdr L_SDR, or (d_only) alpha_d L_D. */
static void directional(sdc_svr_joint *t, float *p, size_t n, const float *g, double eps,
                        int d_only, const char *what)
{
    uint64_t s = 99;
    float *u = malloc(n * sizeof *u), *keep = malloc(n * sizeof *keep);
    CHECK(u && keep);
    if (!u || !keep) return;
    memcpy(keep, p, n * sizeof *p);
    double gu = 0;
    for (size_t i = 0; i < n; i++) {
        u[i] = (float)((double)(fixture_splitmix64(&s) >> 11) / 9007199254740992.0 - 0.5);
        gu += (double)g[i] * u[i];
    }
    double T[2];
    for (int k = 0; k < 2; k++) {
        for (size_t i = 0; i < n; i++) p[i] = (float)((double)keep[i] + (k ? -eps : eps) * u[i]);
        sdc_svr_joint_terms tr;
        CHECK(sdc_svr_joint_eval(t, 3, &tr, NULL, NULL, NULL) == SDC_OK);
        /* the decoder and encoder get L_SDF and L_SDR (L_D holds f fixed); the SDC network L_D */
        T[k] = d_only ? 0.5 * tr.d : tr.total - 0.5 * tr.d;
    }
    memcpy(p, keep, n * sizeof *p);
    double fd = (T[0] - T[1]) / (2 * eps);
    CHECKF(fabs(fd - gu) <= 0.03 * fabs(gu) + 1e-7, "%s: finite differences %.6g, gradient %.6g",
           what, fd, gu);
    if (getenv("SDC_SVR_JOINT_VERBOSE")) printf("%s: fd %.6g grad %.6g\n", what, fd, gu);
    free(u);
    free(keep);
}

static void test_gradients(void)
{
    svr_world w;
    svr_world_make(&w);
    sdc_encoder e;
    svr_enc_make(&e);
    sdc_din_model dec;
    sdc_nn_model m;
    nets(&w, &dec, &m);
    /* a heavy L_SDR weight, so that its share of the decoder's gradient is checked */
    sdc_svr_joint *t = joint(&w, &e, &dec, &m, 2, 5.0f);
    float *ge = malloc(e.nparams * sizeof *ge), *gd = malloc(dec.nparams * sizeof *gd);
    float *gs = malloc(m.nparams * sizeof *gs);
    sdc_svr_joint_terms tr;
    CHECK(ge && gd && gs && sdc_svr_joint_eval(t, 3, &tr, ge, gd, gs) == SDC_OK);
    CHECKF(tr.verts > 50 && tr.sdr > 0 && tr.d > 0 && tr.sdf > 0, "verts %zu sdr %g d %g",
           tr.verts, tr.sdr, tr.d);
    CHECK(fabs(tr.total - (tr.sdf + 5.0 * tr.sdr + 0.5 * tr.d)) < 1e-9 * tr.total);
    /* small steps: L_SDR's node set (within the band of the mesh) jumps with the mesh, which
     * 1e-3 already crosses on this grid */
    directional(t, dec.params, dec.nparams, gd, 1e-4, 0, "decoder");
    directional(t, e.params, e.nparams, ge, 1e-4, 0, "encoder");
    /* the SDC network's gradient is alpha_d dL_D alone */
    directional(t, m.params, m.nparams, gs, 1e-3, 1, "SDC network (L_D)");
    free(ge);
    free(gd);
    free(gs);
    sdc_svr_joint_free(t);
    sdc_nn_model_free(&m);
    sdc_din_free(&dec);
    sdc_encoder_free(&e);
    svr_world_free(&w);
}

static void test_threads_resume(void)
{
    svr_world w;
    svr_world_make(&w);
    sdc_encoder e[3];
    sdc_din_model dec[3];
    sdc_nn_model m[3];
    sdc_svr_joint *t[3];
    for (int k = 0; k < 3; k++) {
        svr_enc_make(&e[k]);
        nets(&w, &dec[k], &m[k]);
        t[k] = joint(&w, &e[k], &dec[k], &m[k], k == 1 ? 2 : 1, 1e-2f);
    }
    float e0 = e[0].params[e[0].nparams - 1], d0 = dec[0].params[7], m0 = m[0].params[5];
    sdc_svr_joint_terms tr;
    for (int s = 0; s < STEPS; s++) {
        CHECK(sdc_svr_joint_step(t[0], &tr) == SDC_OK && isfinite(tr.total));
        CHECK(sdc_svr_joint_step(t[1], NULL) == SDC_OK);
    }
    CHECK(sdc_svr_joint_steps(t[0]) == STEPS);
    CHECK(e[0].params[e[0].nparams - 1] != e0 && dec[0].params[7] != d0 && m[0].params[5] != m0);
    CHECK(memcmp(e[0].params, e[1].params, e[0].nparams * 4) == 0);
    CHECK(memcmp(dec[0].params, dec[1].params, dec[0].nparams * 4) == 0);
    CHECK(memcmp(m[0].params, m[1].params, m[0].nparams * 4) == 0);
    /* resume: 3 steps, saved, a fresh trainer (fresh networks) resumes and runs on */
    for (int s = 0; s < 3; s++) CHECK(sdc_svr_joint_step(t[2], NULL) == SDC_OK);
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    CHECK(sdc_svr_joint_save_sink(t[2], &sink) == SDC_OK);
    sdc_svr_joint_free(t[2]);
    sdc_encoder_free(&e[2]);
    sdc_din_free(&dec[2]);
    sdc_nn_model_free(&m[2]);
    svr_enc_make(&e[2]);
    nets(&w, &dec[2], &m[2]);
    t[2] = joint(&w, &e[2], &dec[2], &m[2], 2, 1e-2f);
    sdc_diag d;
    CHECKF(sdc_svr_joint_resume_mem(t[2], mb.data, mb.size, &d) == SDC_OK, "%s", d.msg);
    CHECK(sdc_svr_joint_steps(t[2]) == 3);
    while (sdc_svr_joint_steps(t[2]) < STEPS) CHECK(sdc_svr_joint_step(t[2], NULL) == SDC_OK);
    CHECK(memcmp(e[0].params, e[2].params, e[0].nparams * 4) == 0);
    CHECK(memcmp(dec[0].params, dec[2].params, dec[0].nparams * 4) == 0);
    CHECK(memcmp(m[0].params, m[2].params, m[0].nparams * 4) == 0);
    /* truncations and corruptions refused, the state untouched */
    float keep = dec[2].params[3];
    int all = 1;
    for (size_t n = 0; n < mb.size; n += (n < 80 ? 1 : 4099))
        all &= sdc_svr_joint_resume_mem(t[2], mb.data, n, &d) != SDC_OK;
    unsigned char *x = malloc(mb.size);
    for (size_t i = 0; x && i < mb.size; i += (i < 80 ? 1 : 2113)) {
        memcpy(x, mb.data, mb.size);
        x[i] ^= 0x08;
        all &= sdc_svr_joint_resume_mem(t[2], x, mb.size, &d) != SDC_OK;
    }
    CHECK(all && dec[2].params[3] == keep && sdc_svr_joint_steps(t[2]) == STEPS);
    free(x);
    /* another run's options: refused */
    sdc_svr_joint *t2 = joint(&w, &e[1], &dec[1], &m[1], 1, 2e-2f);
    CHECK(sdc_svr_joint_resume_mem(t2, mb.data, mb.size, &d) == SDC_ERR_INVALID);
    sdc_svr_joint_free(t2);
    sdc_membuf_free(&mb);
    for (int k = 0; k < 3; k++) {
        sdc_svr_joint_free(t[k]);
        sdc_encoder_free(&e[k]);
        sdc_din_free(&dec[k]);
        sdc_nn_model_free(&m[k]);
    }
    svr_world_free(&w);
}

static void test_bad_args(void)
{
    svr_world w;
    svr_world_make(&w);
    sdc_encoder e;
    svr_enc_make(&e);
    sdc_din_model dec;
    sdc_nn_model m, ndc;
    nets(&w, &dec, &m);
    CHECK(sdc_nn_model_builtin(&ndc, "ndc-default", NULL) == SDC_OK);
    sdc_svr_joint_options o;
    sdc_svr_joint_options_default(&o);
    sdc_svr_joint *t = NULL;
    sdc_diag d;
    CHECK(sdc_svr_joint_create(&t, &o, &e, &dec, &ndc, &w.views, w.samples, w.ids, 2, &d) ==
              SDC_ERR_INVALID && t == NULL);
    CHECK(strstr(d.msg, "NDC") != NULL);
    const char *one[1] = { "ball" };
    CHECK(sdc_svr_joint_create(&t, &o, &e, &dec, &m, &w.views, w.samples, one, 1, &d) ==
          SDC_ERR_INVALID);
    o.reg_views = o.batch + 1;
    CHECK(sdc_svr_joint_create(&t, &o, &e, &dec, &m, &w.views, w.samples, w.ids, 2, &d) ==
          SDC_ERR_INVALID);
    sdc_svr_joint_options_default(&o);
    o.res = 2;
    CHECK(sdc_svr_joint_create(&t, &o, &e, &dec, &m, &w.views, w.samples, w.ids, 2, &d) ==
          SDC_ERR_INVALID);
    o.res = 32;
    o.alpha_sdr = NAN;
    CHECK(sdc_svr_joint_create(&t, &o, &e, &dec, &m, &w.views, w.samples, w.ids, 2, &d) ==
          SDC_ERR_INVALID);
    CHECK(sdc_svr_joint_step(NULL, NULL) == SDC_ERR_INVALID);
    sdc_nn_model_free(&ndc);
    sdc_nn_model_free(&m);
    sdc_din_free(&dec);
    sdc_encoder_free(&e);
    svr_world_free(&w);
}

int main(void)
{
    RUN(test_gradients);
    RUN(test_threads_resume);
    RUN(test_bad_args);
    return check_report();
}
