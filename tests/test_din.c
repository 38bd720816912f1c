/* The deep implicit network (sdc/din.h): every op and the whole decoder against the naive double
 * references (forward and each gradient: parameters, codes, points), finite-difference
 * gradients of the references, thread-count determinism, the losses, sampling of a mesh, the
 * three file formats (round trips, truncation and corruption sweeps), checkpoint/resume equal
 * to an uninterrupted run, and a small end-to-end run: train on three shapes, recover a
 * training shape's code with the decoder frozen, predict its grid and mesh it with SDC. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "sdc/sdc.h"
#include "din/din_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng = 424242;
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

static void random_config(sdc_din_config *c)
{
    c->latent = irand(0, 5);
    c->width = irand(3, 9);
    c->depth = irand(2, 5);
    c->skip = irand(0, c->depth);
    c->weight_norm = irand(0, 1);
    c->tanh_out = irand(0, 1);
}

/* ---- config and layout -------------------------------------------------------------------- */

static void test_config(void)
{
    sdc_din_config c;
    sdc_din_config_default(&c);
    CHECK(sdc_din_config_check(&c) == SDC_OK);
    /* 5 x 256, L = 64, skip 3, weight norm: (67*256 + 2*256) + 2*(256*256 + 2*256) +
     * ((256 + 67)*256 + 2*256) + (256*256 + 2*256) + (256 + 2) */
    size_t want = (67 * 256 + 512) + 2 * (256 * 256 + 512) + (323 * 256 + 512) +
                  (256 * 256 + 512) + 258;
    CHECKF(sdc_din_param_count(&c) == want, "%zu vs %zu", sdc_din_param_count(&c), want);
    sdc_din_model m;
    CHECK(sdc_din_init(&m, &c, 3) == SDC_OK);
    CHECK(m.nparams == want && m.nlayers == 6 && m.in_dim[3] == 256 + 67 && m.out_dim[5] == 1);
    CHECK(m.b_off[5] + 1 == m.nparams && m.codes != NULL);
    sdc_din_init_params(&m, 7, 0);
    /* weight norm starts at g = ||v||, so the effective weights are v */
    float *w = malloc((size_t)m.in_dim[1] * (size_t)m.out_dim[1] * sizeof *w);
    sdc_din_wnorm_forward(w, m.params + m.w_off[1], m.params + m.g_off[1], m.in_dim[1], m.out_dim[1]);
    double e = 0;
    for (size_t k = 0; k < (size_t)m.in_dim[1] * (size_t)m.out_dim[1]; k++)
        e = fmax(e, fabs(w[k] - m.params[m.w_off[1] + k]));
    CHECKF(e < 1e-6, "wnorm init %g", e);
    free(w);
    /* deterministic init */
    sdc_din_model m2;
    CHECK(sdc_din_init(&m2, &c, 3) == SDC_OK);
    sdc_din_init_params(&m2, 7, 0);
    CHECK(memcmp(m.params, m2.params, m.nparams * 4) == 0);
    CHECK(memcmp(m.codes, m2.codes, 3 * 64 * 4) == 0);
    sdc_din_free(&m2);
    sdc_din_free(&m);
    sdc_din_config bad = c;
    bad.depth = 1;
    CHECK(sdc_din_config_check(&bad) == SDC_ERR_INVALID && sdc_din_param_count(&bad) == 0);
    bad = c;
    bad.skip = 6;
    CHECK(sdc_din_config_check(&bad) == SDC_ERR_INVALID);
    CHECK(sdc_din_init(&m, &bad, 1) == SDC_ERR_INVALID && m.params == NULL);
}

/* ---- weight normalisation ----------------------------------------------------------------- */

static void test_wnorm(void)
{
    for (int trial = 0; trial < 6; trial++) {
        int C = irand(1, 9), OC = irand(1, 7);
        size_t nw = (size_t)C * (size_t)OC;
        float *v = frand(nw, 1), *g = frand((size_t)OC, 2), *w = malloc(nw * sizeof *w);
        double *vd = to_d(v, nw), *gd = to_d(g, (size_t)OC), *wr = malloc(nw * sizeof *wr);
        sdc_din_wnorm_forward(w, v, g, C, OC);
        sdc__din_ref_wnorm_forward(wr, vd, gd, C, OC);
        CHECKF(rel_err(w, wr, nw, 1) < 1e-6, "wnorm forward C=%d OC=%d", C, OC);
        float *dw = frand(nw, 1), *dv = frand(nw, 1), *dg = frand((size_t)OC, 1);
        double *dwd = to_d(dw, nw), *dvr = to_d(dv, nw), *dgr = to_d(dg, (size_t)OC);
        sdc_din_wnorm_backward(dv, dg, dw, v, g, C, OC);
        sdc__din_ref_wnorm_backward(dvr, dgr, dwd, vd, gd, C, OC);
        CHECKF(rel_err(dv, dvr, nw, 1) < 1e-5 && rel_err(dg, dgr, (size_t)OC, 1) < 1e-5,
               "wnorm backward");
        /* finite differences of the reference: d/d(v, g) of sum dw . w(v, g) */
        double *gv = calloc(nw, sizeof *gv), *gg = calloc((size_t)OC, sizeof *gg);
        sdc__din_ref_wnorm_backward(gv, gg, dwd, vd, gd, C, OC);
        double h = 1e-6, *t = malloc(nw * sizeof *t), fd_err = 0, mx = 1e-3;
        for (size_t k = 0; k < nw + (size_t)OC; k++) {
            double *x = k < nw ? &vd[k] : &gd[k - nw], x0 = *x, fp = 0, fm = 0;
            *x = x0 + h;
            sdc__din_ref_wnorm_forward(t, vd, gd, C, OC);
            for (size_t i = 0; i < nw; i++) fp += dwd[i] * t[i];
            *x = x0 - h;
            sdc__din_ref_wnorm_forward(t, vd, gd, C, OC);
            for (size_t i = 0; i < nw; i++) fm += dwd[i] * t[i];
            *x = x0;
            double fd = (fp - fm) / (2 * h), an = k < nw ? gv[k] : gg[k - nw];
            fd_err = fmax(fd_err, fabs(fd - an));
            mx = fmax(mx, fabs(an));
        }
        CHECKF(fd_err / mx < 1e-6, "wnorm finite differences %g", fd_err / mx);
        free(v); free(g); free(w); free(vd); free(gd); free(wr); free(dw); free(dv); free(dg);
        free(dwd); free(dvr); free(dgr); free(gv); free(gg); free(t);
    }
}

/* ---- the decoder ----------------------------------------------------------------------- */

typedef struct fixture {
    sdc_din_model m;
    size_t n, S;
    float *pts;
    uint32_t *shape;
} fixture;

static void fixture_make(fixture *f, const sdc_din_config *c, size_t n, size_t S, uint64_t seed)
{
    CHECK(sdc_din_init(&f->m, c, S) == SDC_OK);
    sdc_din_init_params(&f->m, seed, 0.3);
    /* non-trivial g and biases, so every term of the gradient is exercised */
    for (size_t k = 0; k < f->m.nparams; k++) f->m.params[k] += (float)(0.05 * srand1());
    f->n = n;
    f->S = S;
    f->pts = frand(3 * n, 0.5);
    f->shape = malloc(n * sizeof *f->shape);
    for (size_t s = 0; s < n; s++) f->shape[s] = (uint32_t)irand(0, (int)S - 1);
}

static void fixture_free(fixture *f)
{
    sdc_din_free(&f->m);
    free(f->pts);
    free(f->shape);
}

/* The float decoder == the reference: outputs and all three gradients. */
static void test_decoder_vs_ref(void)
{
    for (int trial = 0; trial < 12; trial++) {
        sdc_din_config c;
        random_config(&c);
        size_t n = (size_t)irand(1, 60), S = (size_t)irand(1, 4);
        fixture f;
        fixture_make(&f, &c, n, S, (uint64_t)trial);
        size_t P = f.m.nparams, NC = S * (size_t)c.latent;
        sdc_din_ws *ws = NULL;
        CHECK(sdc_din_ws_create(&ws, &f.m, n + 3, 1) == SDC_OK);
        float *out = malloc(n * sizeof *out);
        CHECK(sdc_din_forward(&f.m, ws, f.m.codes, f.shape, f.pts, n, out, 2) == SDC_OK);
        double *pd = to_d(f.m.params, P), *cd = to_d(f.m.codes, NC), *xd = to_d(f.pts, 3 * n);
        double *ref = malloc(n * sizeof *ref);
        CHECK(sdc__din_ref_forward(ref, &f.m, pd, cd, f.shape, xd, n) == SDC_OK);
        CHECKF(rel_err(out, ref, n, 1e-2) < 1e-5, "forward L%d W%d D%d skip%d wn%d tanh%d: %g",
               c.latent, c.width, c.depth, c.skip, c.weight_norm, c.tanh_out,
               rel_err(out, ref, n, 1e-2));
        float *dout = frand(n, 1), *dp = frand(P, 0.1), *dc = frand(NC, 0.1), *dx = frand(3 * n, 0.1);
        double *dod = to_d(dout, n), *dpr = to_d(dp, P), *dcr = to_d(dc, NC), *dxr = to_d(dx, 3 * n);
        CHECK(sdc_din_backward(&f.m, ws, dout, dp, dc, dx, n, 2) == SDC_OK);
        CHECK(sdc__din_ref_backward(&f.m, pd, cd, f.shape, xd, n, dod, dpr, dcr, dxr) == SDC_OK);
        CHECKF(rel_err(dp, dpr, P, 1e-2) < 1e-4, "dparams %g", rel_err(dp, dpr, P, 1e-2));
        CHECKF(rel_err(dc, dcr, NC, 1e-2) < 1e-4, "dcodes %g", rel_err(dc, dcr, NC, 1e-2));
        CHECKF(rel_err(dx, dxr, 3 * n, 1e-2) < 1e-4, "dpts %g", rel_err(dx, dxr, 3 * n, 1e-2));
        /* the codes-only and points-only paths (inference, Eikonal) give the same numbers */
        float *dc2 = calloc(NC ? NC : 1, sizeof *dc2), *dx2 = calloc(3 * n, sizeof *dx2);
        CHECK(sdc_din_backward(&f.m, ws, dout, NULL, dc2, NULL, n, 1) == SDC_OK);
        CHECK(sdc_din_backward(&f.m, ws, dout, NULL, NULL, dx2, n, 1) == SDC_OK);
        double *dcz = calloc(NC ? NC : 1, sizeof *dcz), *dxz = calloc(3 * n, sizeof *dxz);
        sdc__din_ref_backward(&f.m, pd, cd, f.shape, xd, n, dod, NULL, dcz, dxz);
        CHECK(rel_err(dc2, dcz, NC, 1e-2) < 1e-4 && rel_err(dx2, dxz, 3 * n, 1e-2) < 1e-4);
        /* errors */
        CHECK(sdc_din_forward(&f.m, ws, f.m.codes, f.shape, f.pts, n + 4, out, 1) == SDC_ERR_INVALID);
        CHECK(sdc_din_backward(&f.m, ws, dout, dp, dc, dx, n + 1, 1) == SDC_ERR_INVALID);
        sdc_din_ws_free(ws);
        fixture_free(&f);
        free(out); free(pd); free(cd); free(xd); free(ref); free(dout); free(dp); free(dc);
        free(dx); free(dod); free(dpr); free(dcr); free(dxr); free(dc2); free(dx2); free(dcz);
        free(dxz);
    }
}

/* Finite differences of the reference decoder against its backward, for a random projection
 * of the outputs, over parameters, codes and points. */
static void test_decoder_fd(void)
{
    for (int trial = 0; trial < 10; trial++) {
        sdc_din_config c;
        random_config(&c);
        size_t n = (size_t)irand(1, 6), S = (size_t)irand(1, 3);
        fixture f;
        fixture_make(&f, &c, n, S, 100 + (uint64_t)trial);
        size_t P = f.m.nparams, NC = S * (size_t)c.latent;
        double *pd = to_d(f.m.params, P), *cd = to_d(f.m.codes, NC), *xd = to_d(f.pts, 3 * n);
        double *proj = malloc(n * sizeof *proj), *out = malloc(n * sizeof *out);
        for (size_t s = 0; s < n; s++) proj[s] = srand1();
        double *gp = calloc(P, sizeof *gp), *gc = calloc(NC ? NC : 1, sizeof *gc),
               *gx = calloc(3 * n, sizeof *gx);
        CHECK(sdc__din_ref_backward(&f.m, pd, cd, f.shape, xd, n, proj, gp, gc, gx) == SDC_OK);
        double h = 1e-6, err = 0, mx = 1e-3;
        int kinks = 0;
        size_t tot = P + NC + 3 * n;
        for (size_t k = 0; k < tot; k++) {
            double *x = k < P ? &pd[k] : k < P + NC ? &cd[k - P] : &xd[k - P - NC];
            double an = k < P ? gp[k] : k < P + NC ? gc[k - P] : gx[k - P - NC];
            double x0 = *x, fp = 0, fm = 0;
            *x = x0 + h;
            sdc__din_ref_forward(out, &f.m, pd, cd, f.shape, xd, n);
            for (size_t s = 0; s < n; s++) fp += proj[s] * out[s];
            *x = x0 - h;
            sdc__din_ref_forward(out, &f.m, pd, cd, f.shape, xd, n);
            for (size_t s = 0; s < n; s++) fm += proj[s] * out[s];
            *x = x0;
            double fd = (fp - fm) / (2 * h), e = fabs(fd - an);
            /* a ReLU kink inside +-h (rare) makes the one-sided slopes differ: skip it */
            if (e > 1e-4 * fmax(1.0, fabs(an))) {
                kinks++;
                continue;
            }
            err = fmax(err, e);
            mx = fmax(mx, fabs(an));
        }
        CHECKF(kinks <= (int)(tot / 50), "%d of %zu entries off (kinks?)", kinks, tot);
        CHECKF(err / mx < 1e-5, "decoder finite differences %g (L%d W%d D%d skip%d wn%d)",
               err / mx, c.latent, c.width, c.depth, c.skip, c.weight_norm);
        fixture_free(&f);
        free(pd); free(cd); free(xd); free(proj); free(out); free(gp); free(gc); free(gx);
    }
}

/* Bytes-equal outputs and gradients on 1 and 2 threads, at a size where the ops split rows. */
static void test_decoder_threads(void)
{
    sdc_din_config c = { 16, 64, 4, 2, 1, 1 };
    fixture f;
    size_t n = 700, S = 5;
    fixture_make(&f, &c, n, S, 9);
    size_t P = f.m.nparams, NC = S * 16;
    float *o[2], *gp[2], *gc[2], *gx[2];
    float *dout = frand(n, 1);
    for (int r = 0; r < 2; r++) {
        sdc_din_ws *ws = NULL;
        CHECK(sdc_din_ws_create(&ws, &f.m, n, 1) == SDC_OK);
        o[r] = malloc(n * 4);
        gp[r] = calloc(P, 4);
        gc[r] = calloc(NC, 4);
        gx[r] = calloc(3 * n, 4);
        CHECK(sdc_din_forward(&f.m, ws, f.m.codes, f.shape, f.pts, n, o[r], r + 1) == SDC_OK);
        CHECK(sdc_din_backward(&f.m, ws, dout, gp[r], gc[r], gx[r], n, r + 1) == SDC_OK);
        sdc_din_ws_free(ws);
    }
    CHECK(memcmp(o[0], o[1], n * 4) == 0);
    CHECK(memcmp(gp[0], gp[1], P * 4) == 0);
    CHECK(memcmp(gc[0], gc[1], NC * 4) == 0);
    CHECK(memcmp(gx[0], gx[1], 3 * n * 4) == 0);
    for (int r = 0; r < 2; r++) {
        free(o[r]);
        free(gp[r]);
        free(gc[r]);
        free(gx[r]);
    }
    free(dout);
    fixture_free(&f);
}

/* ---- losses ------------------------------------------------------------------------------- */

static void test_losses(void)
{
    for (int trial = 0; trial < 8; trial++) {
        size_t n = (size_t)irand(1, 80);
        float delta = trial % 3 == 0 ? 0.0f : (float)(0.05 + 0.2 * fixture_unit(&rng));
        float eps = trial % 2 ? (float)(0.5 * fixture_unit(&rng)) : 0.0f;
        float *pred = frand(n, 0.3), *tgt = frand(n, 0.3);
        double *pd = to_d(pred, n), *td = to_d(tgt, n);
        double lf = sdc_din_sdf_loss_forward(pred, tgt, n, delta, eps);
        double lr = sdc__din_ref_sdf_loss_forward(pd, td, n, delta, eps);
        CHECKF(fabs(lf - lr) < 1e-6 * fmax(1, fabs(lr)), "sdf loss %g vs %g", lf, lr);
        float *g = calloc(n, sizeof *g);
        double *gr = calloc(n, sizeof *gr);
        sdc_din_sdf_loss_backward(g, pred, tgt, n, delta, eps, 1.5f);
        sdc__din_ref_sdf_loss_backward(gr, pd, td, n, delta, eps, 1.5);
        CHECKF(rel_err(g, gr, n, 1e-3) < 1e-5, "sdf loss backward");
        /* finite differences away from the kinks (|f| = delta, f = t, f = 0) */
        double h = 1e-7, err = 0;
        for (size_t i = 0; i < n; i++) {
            double x0 = pd[i];
            if (fabs(fabs(x0) - delta) < 1e-5 || fabs(x0 - td[i]) < 1e-5 ||
                fabs(fabs(td[i]) - delta) < 1e-5)
                continue;
            pd[i] = x0 + h;
            double fp = sdc__din_ref_sdf_loss_forward(pd, td, n, delta, eps);
            pd[i] = x0 - h;
            double fm = sdc__din_ref_sdf_loss_forward(pd, td, n, delta, eps);
            pd[i] = x0;
            err = fmax(err, fabs(1.5 * (fp - fm) / (2 * h) - gr[i]));
        }
        CHECKF(err < 1e-6, "sdf loss finite differences %g", err);
        /* the prior */
        int L = irand(1, 9);
        size_t k = (size_t)irand(1, 5);
        float *z = frand(k * (size_t)L, 1), *gz = calloc(k * (size_t)L, sizeof *gz);
        double *zd = to_d(z, k * (size_t)L), *gzr = calloc(k * (size_t)L, sizeof *gzr);
        double pf = sdc_din_prior_forward(z, k, L, 0.7f), prf = sdc__din_ref_prior_forward(zd, k, L, 0.7);
        CHECK(fabs(pf - prf) < 1e-6 * fmax(1, prf));
        sdc_din_prior_backward(gz, z, k, L, 0.7f, 2.0f);
        sdc__din_ref_prior_backward(gzr, zd, k, L, 0.7, 2.0);
        CHECK(rel_err(gz, gzr, k * (size_t)L, 1e-3) < 1e-6);
        double perr = 0;
        for (size_t i = 0; i < k * (size_t)L; i++) {
            double x0 = zd[i];
            zd[i] = x0 + 1e-6;
            double fp = sdc__din_ref_prior_forward(zd, k, L, 0.7);
            zd[i] = x0 - 1e-6;
            double fm = sdc__din_ref_prior_forward(zd, k, L, 0.7);
            zd[i] = x0;
            perr = fmax(perr, fabs(2.0 * (fp - fm) / 2e-6 - gzr[i]));
        }
        CHECKF(perr < 1e-6, "prior finite differences %g", perr);
        free(pred); free(tgt); free(pd); free(td); free(g); free(gr); free(z); free(gz);
        free(zd); free(gzr);
    }
    /* the hard-sample weight: f between the surface and t (t > 0, f < t) weighs 1 + eps */
    float f1 = 0.02f, t1 = 0.05f, f2 = 0.08f;
    CHECK(fabs(sdc_din_sdf_loss_forward(&f1, &t1, 1, 0.1f, 0.5f) - 1.5 * 0.03) < 1e-7);
    CHECK(fabs(sdc_din_sdf_loss_forward(&f2, &t1, 1, 0.1f, 0.5f) - 0.5 * 0.03) < 1e-7);
}

/* ---- samples ---------------------------------------------------------------------------- */

static void sphere_samples(sdc_din_samples *s, double r, size_t count, int threads)
{
    CHECK(fixture_din_sphere_samples(s, r, count, threads) == 0);
}

static void test_sampling(void)
{
    sdc_din_samples a, b;
    sphere_samples(&a, 0.3, 5000, 1);
    sphere_samples(&b, 0.3, 5000, 2);
    CHECK(a.n == 5000 && a.nneg > 0 && a.nneg < a.n);
    CHECK(a.n == b.n && a.nneg == b.nneg && memcmp(a.pts, b.pts, a.n * 12) == 0 &&
          memcmp(a.sdf, b.sdf, a.n * 4) == 0);
    double err = 0;
    size_t uni = 0, near = 0;
    for (size_t q = 0; q < a.n; q++) {
        const float *p = a.pts + 3 * q;
        double d = sqrt((double)p[0] * p[0] + (double)p[1] * p[1] + (double)p[2] * p[2]) - 0.3;
        err = fmax(err, fabs(d - a.sdf[q])); /* the icosphere's facets are within 1e-3 */
        CHECK((q < a.nneg) == (a.sdf[q] < 0));
        CHECK(fabs(p[0]) <= 0.5 + 0.2 && fabs(p[1]) <= 0.7 && fabs(p[2]) <= 0.7);
        if (fabs(a.sdf[q]) < 0.06) near++;
        else uni++;
    }
    CHECKF(err < 2e-3, "sample distances off by %g", err);
    CHECKF(near > 4500, "only %zu of 5000 near the surface", near);
    /* the cache file: memory round trip, every truncation, a flipped byte */
    sdc_membuf mb = { 0 };
    sdc_sink sk = sdc_membuf_sink(&mb);
    CHECK(sdc_din_samples_write_sink(&a, &sk) == SDC_OK);
    CHECK(mb.size == 64 + 16 * a.n + 4);
    sdc_din_samples c;
    CHECK(sdc_din_samples_read_mem(&c, mb.data, mb.size, NULL) == SDC_OK);
    CHECK(c.n == a.n && c.nneg == a.nneg && memcmp(c.pts, a.pts, a.n * 12) == 0 &&
          memcmp(c.sdf, a.sdf, a.n * 4) == 0 && c.xf.scale == 1);
    sdc_din_samples_free(&c);
    int bad = 0;
    for (size_t len = 0; len < mb.size; len += len < 128 ? 1 : 97) {
        sdc_diag d;
        if (sdc_din_samples_read_mem(&c, mb.data, len, &d) == SDC_OK) bad++;
        if (c.pts) bad++;
    }
    CHECK(bad == 0);
    for (size_t at = 0; at < mb.size; at += 1 + mb.size / 61) {
        mb.data[at] ^= 0x10;
        if (sdc_din_samples_read_mem(&c, mb.data, mb.size, NULL) == SDC_OK) bad++;
        mb.data[at] ^= 0x10;
    }
    CHECK(bad == 0);
    /* a header claiming 2^32 points in a tiny file is refused before allocating */
    unsigned char big[68];
    memcpy(big, mb.data, 64);
    big[16] = 0; big[17] = 0; big[18] = 0; big[19] = 0; big[20] = 1;
    memset(big + 64, 0, 4);
    CHECK(sdc_din_samples_read_mem(&c, big, sizeof big, NULL) == SDC_ERR_FORMAT);
    /* the file front end, atomic */
    char dir[256], path[300];
    if (fixture_temp_dir(dir, sizeof dir, "din") == 0) {
        snprintf(path, sizeof path, "%s/s.sdcdin", dir);
        CHECK(sdc_din_samples_write(&a, path, NULL) == SDC_OK);
        CHECK(sdc_din_samples_read(&c, path, NULL) == SDC_OK && c.n == a.n);
        sdc_din_samples_free(&c);
        fixture_rm_rf(dir);
    }
    sdc_membuf_free(&mb);
    sdc_din_samples_free(&a);
    sdc_din_samples_free(&b);
}

/* ---- model file ----------------------------------------------------------------------------- */

static void test_model_file(void)
{
    sdc_din_config c = { 4, 8, 3, 2, 1, 1 };
    sdc_din_model m, r;
    CHECK(sdc_din_init(&m, &c, 3) == SDC_OK);
    sdc_din_init_params(&m, 5, 0);
    sdc_membuf mb = { 0 };
    sdc_sink sk = sdc_membuf_sink(&mb);
    CHECK(sdc_din_model_write_sink(&m, &sk) == SDC_OK);
    CHECK(sdc_din_model_read_mem(&r, mb.data, mb.size, NULL) == SDC_OK);
    CHECK(r.nparams == m.nparams && r.nshapes == 3 && memcmp(r.params, m.params, m.nparams * 4) == 0 &&
          memcmp(r.codes, m.codes, 12 * 4) == 0 && r.cfg.skip == 2);
    sdc_din_free(&r);
    int bad = 0;
    for (size_t len = 0; len < mb.size; len++)
        if (sdc_din_model_read_mem(&r, mb.data, len, NULL) == SDC_OK || r.params) bad++;
    for (size_t at = 0; at < mb.size; at++) {
        mb.data[at] ^= 0x01;
        if (sdc_din_model_read_mem(&r, mb.data, mb.size, NULL) == SDC_OK) bad++;
        sdc_din_free(&r);
        mb.data[at] ^= 0x01;
    }
    CHECK(bad == 0);
    sdc_membuf_free(&mb);
    sdc_din_free(&m);
}

/* ---- training ------------------------------------------------------------------------------ */

static void small_options(sdc_din_train_options *o)
{
    sdc_din_train_options_default(o);
    sdc_din_config c = { 8, 32, 3, 2, 1, 1 };
    o->cfg = c;
    o->epochs = 6;
    o->shapes_per_batch = 2;
    o->points_per_shape = 300;
    o->micro_batch = 256;
    o->lr_net = 1e-3f;
    o->lr_code = 1e-3f;
    o->lr_halve_every = 3;
    sdc_din_curriculum_csdf(o);
}

static void test_train_resume(void)
{
    sdc_din_samples sh[3];
    sphere_samples(&sh[0], 0.2, 3000, 1);
    sphere_samples(&sh[1], 0.3, 3000, 1);
    sphere_samples(&sh[2], 0.4, 3000, 1);
    sdc_din_train_options o;
    small_options(&o);
    CHECK(o.nstages == 5 && o.stage[4].epoch == 4 && o.stage[4].eps == 0.5f);
    /* uninterrupted, 1 thread */
    sdc_din_trainer *a = NULL, *b = NULL, *c = NULL;
    CHECK(sdc_din_trainer_create(&a, &o, sh, 3, NULL) == SDC_OK);
    sdc_din_epoch_stats es;
    for (int e = 0; e < 6; e++) CHECK(sdc_din_trainer_epoch(a, &es) == SDC_OK);
    CHECK(es.epoch == 5 && es.step == 12 && fabs(es.lr_net - 5e-4) < 1e-9 && es.eps == 0.5f);
    CHECK(sdc_din_trainer_epoch(a, &es) == SDC_ERR_RANGE);
    /* 3 epochs on 2 threads, checkpoint, resume in a fresh run, 3 more */
    o.threads = 2;
    CHECK(sdc_din_trainer_create(&b, &o, sh, 3, NULL) == SDC_OK);
    for (int e = 0; e < 3; e++) CHECK(sdc_din_trainer_epoch(b, NULL) == SDC_OK);
    sdc_membuf mb = { 0 };
    sdc_sink sk = sdc_membuf_sink(&mb);
    CHECK(sdc_din_trainer_save_sink(b, &sk) == SDC_OK);
    CHECK(sdc_din_trainer_create(&c, &o, sh, 3, NULL) == SDC_OK);
    /* truncations leave the run untouched */
    int bad = 0;
    for (size_t len = 0; len < mb.size; len += 1 + len / 8)
        if (sdc_din_trainer_resume_mem(c, mb.data, len, NULL) == SDC_OK) bad++;
    CHECK(bad == 0 && sdc_din_trainer_epochs_done(c) == 0);
    CHECK(sdc_din_trainer_resume_mem(c, mb.data, mb.size, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_epochs_done(c) == 3);
    for (int e = 0; e < 3; e++) CHECK(sdc_din_trainer_epoch(c, NULL) == SDC_OK);
    const sdc_din_model *ma = sdc_din_trainer_model(a), *mc = sdc_din_trainer_model(c);
    CHECK(memcmp(ma->params, mc->params, ma->nparams * 4) == 0);
    CHECK(memcmp(ma->codes, mc->codes, 3 * 8 * 4) == 0);
    /* a checkpoint of other options or another seed is refused */
    sdc_din_trainer *d = NULL, *e2 = NULL;
    o.lr_code = 2e-3f;
    CHECK(sdc_din_trainer_create(&e2, &o, sh, 3, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_resume_mem(e2, mb.data, mb.size, NULL) == SDC_ERR_INVALID);
    sdc_din_trainer_free(e2);
    o.lr_code = 1e-3f;
    o.seed = 2;
    CHECK(sdc_din_trainer_create(&d, &o, sh, 3, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_resume_mem(d, mb.data, mb.size, NULL) == SDC_ERR_INVALID);
    sdc_membuf_free(&mb);
    sdc_din_trainer_free(a);
    sdc_din_trainer_free(b);
    sdc_din_trainer_free(c);
    sdc_din_trainer_free(d);
    for (int k = 0; k < 3; k++) sdc_din_samples_free(&sh[k]);
}

/* Three shapes (two spheres and a box), a few hundred Adam steps: the loss drops; the code of a
 * training shape recovered from its samples with the decoder frozen gives a grid whose SDC
 * mesh is close to the shape. */
static void test_end_to_end(void)
{
    sdc_din_samples sh[3];
    sphere_samples(&sh[0], 0.25, 8000, 2);
    sphere_samples(&sh[1], 0.38, 8000, 2);
    sdc_mesh box;
    memset(&box, 0, sizeof box);
    const double lo[3] = { -0.3, -0.2, -0.25 }, hi[3] = { 0.3, 0.2, 0.25 };
    fixture_box_mesh(&box, lo, hi);
    sdc_din_sample_options so;
    sdc_din_sample_options_default(&so);
    so.count = 8000;
    sdc_sdf_transform id = { 1, { 0, 0, 0 } };
    CHECK(sdc_din_sample_mesh(&box, &id, &so, &sh[2], NULL) == SDC_OK);

    sdc_din_train_options o;
    sdc_din_train_options_default(&o);
    sdc_din_config c = { 8, 32, 4, 2, 1, 1 };
    o.cfg = c;
    o.epochs = 300;
    o.shapes_per_batch = 3;
    o.points_per_shape = 512;
    o.lr_net = 2e-3f;
    o.lr_code = 2e-3f;
    o.lr_halve_every = 150;
    o.threads = 2;
    sdc_din_trainer *t = NULL;
    CHECK(sdc_din_trainer_create(&t, &o, sh, 3, NULL) == SDC_OK);
    double first = 0, last = 0;
    sdc_din_epoch_stats es;
    for (int e = 0; e < o.epochs; e++) {
        CHECK(sdc_din_trainer_epoch(t, &es) == SDC_OK);
        if (e == 0) first = es.sdf_loss;
        if (e >= o.epochs - 10) last += es.sdf_loss / 10;
    }
    CHECKF(last < 0.5 * first, "the loss went from %g to %g only", first, last);
    const sdc_din_model *m = sdc_din_trainer_model(t);

    /* recover shape 1's code from its samples, decoder frozen */
    sdc_din_infer_options io;
    sdc_din_infer_options_default(&io);
    io.iters = 500;
    io.lr = 8e-3f;
    io.points = 2048;
    io.threads = 2;
    float code[8];
    double iloss = 0;
    CHECK(sdc_din_infer_code(m, &sh[1], &io, code, &iloss) == SDC_OK);
    CHECKF(iloss < 1.5 * last, "inference loss %g (training %g)", iloss, last);
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 32) == SDC_OK);
    sdc_grid g, g1;
    CHECK(sdc_din_predict_grid(m, code, &dom, 2, &g) == SDC_OK);
    CHECK(sdc_din_predict_grid(m, code, &dom, 1, &g1) == SDC_OK);
    CHECK(g.nx == 33 && memcmp(g.values, g1.values, 33 * 33 * 33 * 4) == 0);
    /* sdc_din_eval at some nodes: the grid's bytes */
    float node[3 * 5], ev[5];
    for (int q = 0; q < 5; q++) {
        size_t i = (size_t)(3 + 7 * q), j = (size_t)(31 - 5 * q), k = (size_t)(4 * q);
        node[3 * q] = (float)(g.origin[0] + g.spacing[0] * (double)i);
        node[3 * q + 1] = (float)(g.origin[1] + g.spacing[1] * (double)j);
        node[3 * q + 2] = (float)(g.origin[2] + g.spacing[2] * (double)k);
    }
    CHECK(sdc_din_eval(m, code, node, 5, ev, 1) == SDC_OK);
    for (int q = 0; q < 5; q++) {
        size_t i = (size_t)(3 + 7 * q), j = (size_t)(31 - 5 * q), k = (size_t)(4 * q);
        CHECK(memcmp(&ev[q], &g.values[sdc_grid_index(&g, i, j, k)], 4) == 0);
    }
    /* mesh it with SDC and compare with the sphere */
    sdc_nn_model net;
    sdc_mesh pred, gt;
    memset(&pred, 0, sizeof pred);
    memset(&gt, 0, sizeof gt);
    CHECK(sdc_nn_model_builtin(&net, "sdc-default", NULL) == SDC_OK);
    CHECK(sdc_sdc_extract(&g, &net, NULL, &pred, NULL) == SDC_OK);
    const double ctr[3] = { 0, 0, 0 };
    fixture_icosphere_mesh(&gt, 4, 0.38, ctr);
    sdc_eval_options eo;
    sdc_eval_options_default(&eo);
    eo.samples = 20000;
    eo.skip = SDC_EVAL_SKIP_SI | SDC_EVAL_SKIP_IOU | SDC_EVAL_SKIP_LSDP;
    sdc_eval_result er;
    if (pred.nt > 0) {
        CHECK(sdc_eval(&pred, &gt, &eo, &er, NULL) == SDC_OK);
        /* p2s in the unit frame of sdc_eval (x 1000 is the paper's CD) */
        CHECKF(er.p2s < 0.015, "the inferred shape's mesh is far from the sphere: p2s %g", er.p2s);
        fprintf(stderr, "din end-to-end: loss %.4f -> %.4f, inference %.4f, p2s %.4f, %zu tris\n",
                first, last, iloss, er.p2s, pred.nt);
    } else {
        CHECK(pred.nt > 0);
    }
    sdc_nn_model_free(&net);
    sdc_mesh_free(&pred);
    sdc_mesh_free(&gt);
    sdc_mesh_free(&box);
    sdc_grid_free(&g);
    sdc_grid_free(&g1);
    sdc_din_trainer_free(t);
    for (int k = 0; k < 3; k++) sdc_din_samples_free(&sh[k]);
}

int main(void)
{
    RUN(test_config);
    RUN(test_wnorm);
    RUN(test_decoder_vs_ref);
    RUN(test_decoder_fd);
    RUN(test_decoder_threads);
    RUN(test_losses);
    RUN(test_sampling);
    RUN(test_model_file);
    RUN(test_train_resume);
    RUN(test_end_to_end);
    return check_report();
}
