/* The image encoder's ops (sdc/enc.h): the 2-D convolution against its double reference over
 * random shapes (strides, paddings, kernel sizes, channel counts), group normalisation, max
 * pooling and the global average against their references; the references' gradients by finite differences, the accumulate semantics,
 * thread determinism and bad arguments. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/enc.h"
#include "enc/enc_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rs = 2024;
static double u(void) { return 2.0 * fixture_unit(&rs) - 1.0; }
static int irand(int lo, int hi) { return lo + (int)(fixture_unit(&rs) * (hi - lo + 1)); }

static float *fr(size_t n) { float *p = malloc(n * sizeof *p); for (size_t i = 0; i < n; i++) p[i] = (float)u(); return p; }
static double *td(const float *p, size_t n) { double *q = malloc(n * sizeof *q); for (size_t i = 0; i < n; i++) q[i] = p[i]; return q; }

static double max_err(const float *a, const double *b, size_t n, double *scale)
{
    double e = 0, m = 1e-30;
    for (size_t i = 0; i < n; i++) {
        e = fmax(e, fabs((double)a[i] - b[i]));
        m = fmax(m, fabs(b[i]));
    }
    *scale = m;
    return e;
}

static void test_conv2d_vs_ref(void)
{
    for (int rep = 0; rep < 24; rep++) {
        sdc_enc_conv2d c = { irand(1, 5), irand(1, 9), irand(1, 4), irand(1, 4), irand(1, 3),
                             irand(0, 2) };
        if (rep == 0) c = (sdc_enc_conv2d){ 3, 8, 7, 7, 2, 3 }; /* ResNet's stem */
        int N = irand(1, 3), H = irand(c.KH, c.KH + 9), W = irand(c.KW, c.KW + 9), OH, OW;
        CHECK(sdc_enc_conv2d_shape(&c, H, W, &OH, &OW) == SDC_OK);
        size_t ni = (size_t)N * H * W * c.C, nw = (size_t)c.KH * c.KW * c.C * c.OC;
        size_t no = (size_t)N * OH * OW * c.OC;
        float *in = fr(ni), *w = fr(nw), *b = fr((size_t)c.OC), *out = malloc(no * sizeof *out);
        double *din_ = td(in, ni), *dw_ = td(w, nw), *db_ = td(b, (size_t)c.OC);
        double *ro = malloc(no * sizeof *ro);
        CHECK(sdc_enc_conv2d_forward(&c, in, N, H, W, w, b, out, 1) == SDC_OK);
        sdc__enc_ref_conv2d_forward(&c, din_, N, H, W, dw_, db_, ro);
        double sc, e = max_err(out, ro, no, &sc);
        CHECKF(e <= 1e-5 * sc, "rep %d forward err %g of %g", rep, e, sc);
        /* backward, accumulating onto nonzero gradients */
        float *go = fr(no), *gi = fr(ni), *gw = fr(nw), *gb = fr((size_t)c.OC);
        double *rgi = td(gi, ni), *rgw = td(gw, nw), *rgb = td(gb, (size_t)c.OC), *rgo = td(go, no);
        CHECK(sdc_enc_conv2d_backward(&c, in, N, H, W, w, go, gi, gw, gb, 2) == SDC_OK);
        sdc__enc_ref_conv2d_backward(&c, din_, N, H, W, dw_, rgo, rgi, rgw, rgb);
        e = max_err(gi, rgi, ni, &sc);
        CHECKF(e <= 1e-5 * sc, "rep %d din err %g of %g", rep, e, sc);
        e = max_err(gw, rgw, nw, &sc);
        CHECKF(e <= 1e-5 * sc, "rep %d dw err %g of %g", rep, e, sc);
        e = max_err(gb, rgb, (size_t)c.OC, &sc);
        CHECKF(e <= 1e-5 * sc, "rep %d db err %g of %g", rep, e, sc);
        free(in); free(w); free(b); free(out); free(din_); free(dw_); free(db_); free(ro);
        free(go); free(gi); free(gw); free(gb); free(rgi); free(rgw); free(rgb); free(rgo);
    }
}

/* the reference's gradients of L = sum(out * R) against central differences */
static void test_conv2d_ref_fd(void)
{
    sdc_enc_conv2d c = { 2, 3, 3, 2, 2, 1 };
    int N = 2, H = 5, W = 6, OH, OW;
    CHECK(sdc_enc_conv2d_shape(&c, H, W, &OH, &OW) == SDC_OK);
    size_t ni = (size_t)N * H * W * c.C, nw = (size_t)c.KH * c.KW * c.C * c.OC, no = (size_t)N * OH * OW * c.OC;
    double *in = malloc(ni * sizeof *in), *w = malloc(nw * sizeof *w), *b = malloc(3 * sizeof *b);
    double *R = malloc(no * sizeof *R), *out = malloc(no * sizeof *out);
    for (size_t i = 0; i < ni; i++) in[i] = u();
    for (size_t i = 0; i < nw; i++) w[i] = u();
    for (int i = 0; i < 3; i++) b[i] = u();
    for (size_t i = 0; i < no; i++) R[i] = u();
    double *gi = calloc(ni, sizeof *gi), *gw = calloc(nw, sizeof *gw), gb[3] = { 0, 0, 0 };
    sdc__enc_ref_conv2d_backward(&c, in, N, H, W, w, R, gi, gw, gb);
    double worst = 0;
    for (int k = 0; k < 3; k++) {
        double *arr = k == 0 ? in : k == 1 ? w : b, *g = k == 0 ? gi : k == 1 ? gw : gb;
        size_t n = k == 0 ? ni : k == 1 ? nw : 3;
        for (size_t i = 0; i < n; i += (n > 20 ? n / 20 : 1)) {
            double x0 = arr[i], l[2];
            for (int s = 0; s < 2; s++) {
                arr[i] = x0 + (s ? -1e-6 : 1e-6);
                sdc__enc_ref_conv2d_forward(&c, in, N, H, W, w, b, out);
                l[s] = 0;
                for (size_t j = 0; j < no; j++) l[s] += out[j] * R[j];
            }
            arr[i] = x0;
            worst = fmax(worst, fabs((l[0] - l[1]) / 2e-6 - g[i]));
        }
    }
    CHECKF(worst < 1e-6, "finite differences: worst error %g", worst);
    free(in); free(w); free(b); free(R); free(out); free(gi); free(gw);
}

static void test_conv2d_threads_and_errors(void)
{
    sdc_enc_conv2d c = { 4, 6, 3, 3, 1, 1 };
    int N = 3, H = 17, W = 13, OH, OW;
    CHECK(sdc_enc_conv2d_shape(&c, H, W, &OH, &OW) == SDC_OK && OH == 17 && OW == 13);
    size_t ni = (size_t)N * H * W * c.C, nw = 3 * 3 * 4 * 6, no = (size_t)N * OH * OW * 6;
    float *in = fr(ni), *w = fr(nw), *go = fr(no);
    float *a = calloc(ni, 4), *b = calloc(ni, 4), *wa = calloc(nw, 4), *wb = calloc(nw, 4);
    CHECK(sdc_enc_conv2d_backward(&c, in, N, H, W, w, go, a, wa, NULL, 1) == SDC_OK);
    CHECK(sdc_enc_conv2d_backward(&c, in, N, H, W, w, go, b, wb, NULL, 2) == SDC_OK);
    CHECK(memcmp(a, b, ni * 4) == 0 && memcmp(wa, wb, nw * 4) == 0);
    float *o1 = malloc(no * 4), *o2 = malloc(no * 4);
    CHECK(sdc_enc_conv2d_forward(&c, in, N, H, W, w, NULL, o1, 1) == SDC_OK);
    CHECK(sdc_enc_conv2d_forward(&c, in, N, H, W, w, NULL, o2, 2) == SDC_OK);
    CHECK(memcmp(o1, o2, no * 4) == 0);
    free(o1);
    free(o2);
    sdc_enc_conv2d bad = c;
    bad.stride = 0;
    CHECK(sdc_enc_conv2d_shape(&bad, H, W, NULL, NULL) == SDC_ERR_INVALID);
    bad = c;
    bad.KH = 20;
    CHECK(sdc_enc_conv2d_shape(&bad, H, W, NULL, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_enc_conv2d_forward(&c, NULL, N, H, W, w, NULL, a, 1) == SDC_ERR_INVALID);
    CHECK(sdc_enc_conv2d_forward(&c, in, 0, H, W, w, NULL, a, 1) == SDC_ERR_INVALID);
    free(in); free(w); free(go); free(a); free(b); free(wa); free(wb);
}

/* group norm against its reference (forward, and the accumulating backward), the reference's
 * gradients by finite differences, thread determinism and bad arguments */
static void test_groupnorm(void)
{
    const int shapes[][5] = { { 2, 5, 4, 6, 2 }, { 1, 3, 7, 8, 8 }, { 3, 4, 4, 6, 1 } };
    for (int s = 0; s < 3; s++) {
        int N = shapes[s][0], H = shapes[s][1], W = shapes[s][2], C = shapes[s][3], G = shapes[s][4];
        size_t n = (size_t)N * H * W * C;
        float *x = fr(n), *g = fr((size_t)C), *b = fr((size_t)C), *y = malloc(n * 4);
        for (size_t i = 0; i < n; i++) x[i] = 3.0f * x[i] + 0.5f;
        double *xd = td(x, n), *gd = td(g, (size_t)C), *bd = td(b, (size_t)C), *yd = malloc(n * 8);
        CHECK(sdc_enc_groupnorm_forward(x, N, H, W, C, G, g, b, 1e-5f, y, 1) == SDC_OK);
        sdc__enc_ref_groupnorm_forward(xd, N, H, W, C, G, gd, bd, 1e-5, yd);
        double sc, e = max_err(y, yd, n, &sc);
        CHECKF(e <= 1e-5 * sc, "shape %d forward err %g", s, e);
        float *dy = fr(n), *dx = fr(n), *dg = fr((size_t)C), *db = fr((size_t)C);
        double *dyd = td(dy, n), *dxd = td(dx, n), *dgd = td(dg, (size_t)C), *dbd = td(db, (size_t)C);
        CHECK(sdc_enc_groupnorm_backward(x, N, H, W, C, G, g, 1e-5f, dy, dx, dg, db, 2) == SDC_OK);
        sdc__enc_ref_groupnorm_backward(xd, N, H, W, C, G, gd, 1e-5, dyd, dxd, dgd, dbd);
        e = max_err(dx, dxd, n, &sc);
        CHECKF(e <= 1e-4 * sc, "shape %d dx err %g of %g", s, e, sc);
        e = max_err(dg, dgd, (size_t)C, &sc);
        CHECKF(e <= 1e-5 * sc, "shape %d dgamma err %g", s, e);
        e = max_err(db, dbd, (size_t)C, &sc);
        CHECKF(e <= 1e-5 * sc, "shape %d dbeta err %g", s, e);
        /* the reference's dx and dgamma by central differences of sum(y * R) */
        double *R = malloc(n * 8), *gx = calloc(n, 8), *gg = calloc((size_t)C, 8);
        for (size_t i = 0; i < n; i++) R[i] = u();
        sdc__enc_ref_groupnorm_backward(xd, N, H, W, C, G, gd, 1e-5, R, gx, gg, NULL);
        double worst = 0;
        for (int k = 0; k < 2; k++) {
            double *arr = k ? gd : xd, *gr = k ? gg : gx;
            size_t m = k ? (size_t)C : n;
            for (size_t i = 0; i < m; i += (m > 15 ? m / 15 : 1)) {
                double x0 = arr[i], l[2];
                for (int t = 0; t < 2; t++) {
                    arr[i] = x0 + (t ? -1e-6 : 1e-6);
                    sdc__enc_ref_groupnorm_forward(xd, N, H, W, C, G, gd, bd, 1e-5, yd);
                    l[t] = 0;
                    for (size_t q = 0; q < n; q++) l[t] += yd[q] * R[q];
                }
                arr[i] = x0;
                worst = fmax(worst, fabs((l[0] - l[1]) / 2e-6 - gr[i]));
            }
        }
        CHECKF(worst < 1e-5, "shape %d finite differences: %g", s, worst);
        /* 1 and 2 threads */
        float *dx1 = calloc(n, 4), *dx2 = calloc(n, 4);
        CHECK(sdc_enc_groupnorm_backward(x, N, H, W, C, G, g, 1e-5f, dy, dx1, NULL, NULL, 1) == SDC_OK);
        CHECK(sdc_enc_groupnorm_backward(x, N, H, W, C, G, g, 1e-5f, dy, dx2, NULL, NULL, 2) == SDC_OK);
        CHECK(memcmp(dx1, dx2, n * 4) == 0);
        free(x); free(g); free(b); free(y); free(xd); free(gd); free(bd); free(yd); free(dy);
        free(dx); free(dg); free(db); free(dyd); free(dxd); free(dgd); free(dbd); free(R);
        free(gx); free(gg); free(dx1); free(dx2);
    }
    float v[24] = { 0 }, gm[6] = { 1, 1, 1, 1, 1, 1 }, out[24];
    CHECK(sdc_enc_groupnorm_forward(v, 1, 2, 2, 6, 4, gm, gm, 1e-5f, out, 1) == SDC_ERR_INVALID);
    CHECK(sdc_enc_groupnorm_forward(v, 1, 2, 2, 6, 3, gm, gm, 0.0f, out, 1) == SDC_ERR_INVALID);
    /* a constant image: y = beta (x - mu = 0), finite */
    CHECK(sdc_enc_groupnorm_forward(v, 1, 2, 2, 6, 3, gm, gm, 1e-5f, out, 1) == SDC_OK && out[5] == 1.0f);
}

/* max pooling and the global average against their references (forward, the accumulating
 * backward), the references' gradients by finite differences (distinct values, so the maxima
 * are isolated), 1 and 2 threads, ties, NaN and bad arguments */
static void test_pool(void)
{
    const int shapes[][7] = { /* N H W C K stride pad */
        { 2, 9, 8, 3, 3, 2, 1 }, { 1, 7, 7, 2, 2, 2, 0 }, { 3, 5, 6, 4, 3, 1, 1 },
        { 1, 4, 9, 1, 4, 3, 2 } };
    for (int s = 0; s < 4; s++) {
        int N = shapes[s][0], H = shapes[s][1], W = shapes[s][2], C = shapes[s][3];
        int K = shapes[s][4], S = shapes[s][5], P = shapes[s][6], OH, OW;
        CHECK(sdc_enc_maxpool_shape(K, S, P, H, W, &OH, &OW) == SDC_OK);
        size_t n = (size_t)N * H * W * C, no = (size_t)N * OH * OW * C, na = (size_t)N * C;
        float *x = fr(n), *y = malloc(no * 4), *dy = fr(no), *dx = fr(n), *ya = malloc(na * 4);
        float *dya = fr(na), *dxa = fr(n);
        double *xd = td(x, n), *yd = malloc(no * 8), *dyd = td(dy, no), *dxd = td(dx, n);
        double *yad = malloc(na * 8), *dyad = td(dya, na), *dxad = td(dxa, n);
        CHECK(sdc_enc_maxpool_forward(x, N, H, W, C, K, S, P, y, 2) == SDC_OK);
        sdc__enc_ref_maxpool_forward(xd, N, H, W, C, K, S, P, yd);
        double sc, e = max_err(y, yd, no, &sc);
        CHECKF(e == 0, "shape %d maxpool forward err %g", s, e);
        CHECK(sdc_enc_maxpool_backward(x, N, H, W, C, K, S, P, dy, dx, 2) == SDC_OK);
        sdc__enc_ref_maxpool_backward(xd, N, H, W, C, K, S, P, dyd, dxd);
        e = max_err(dx, dxd, n, &sc);
        CHECKF(e <= 1e-6 * sc, "shape %d maxpool dx err %g", s, e);
        CHECK(sdc_enc_avgpool_forward(x, N, H, W, C, ya, 2) == SDC_OK);
        sdc__enc_ref_avgpool_forward(xd, N, H, W, C, yad);
        e = max_err(ya, yad, na, &sc);
        CHECKF(e <= 1e-6 * sc, "shape %d avgpool forward err %g", s, e);
        CHECK(sdc_enc_avgpool_backward(N, H, W, C, dya, dxa, 2) == SDC_OK);
        sdc__enc_ref_avgpool_backward(N, H, W, C, dyad, dxad);
        e = max_err(dxa, dxad, n, &sc);
        CHECKF(e <= 1e-6 * sc, "shape %d avgpool dx err %g", s, e);
        /* the references' gradients of sum(y * R) by central differences */
        double *R = malloc(no * 8), *Ra = malloc(na * 8), *g = calloc(n, 8), *ga = calloc(n, 8);
        for (size_t i = 0; i < no; i++) R[i] = u();
        for (size_t i = 0; i < na; i++) Ra[i] = u();
        sdc__enc_ref_maxpool_backward(xd, N, H, W, C, K, S, P, R, g);
        sdc__enc_ref_avgpool_backward(N, H, W, C, Ra, ga);
        double worst = 0;
        for (size_t i = 0; i < n; i += (n > 40 ? n / 40 : 1)) {
            double x0 = xd[i], l[2], la[2];
            for (int t = 0; t < 2; t++) {
                xd[i] = x0 + (t ? -1e-7 : 1e-7);
                sdc__enc_ref_maxpool_forward(xd, N, H, W, C, K, S, P, yd);
                sdc__enc_ref_avgpool_forward(xd, N, H, W, C, yad);
                l[t] = la[t] = 0;
                for (size_t q = 0; q < no; q++) l[t] += yd[q] * R[q];
                for (size_t q = 0; q < na; q++) la[t] += yad[q] * Ra[q];
            }
            xd[i] = x0;
            worst = fmax(worst, fabs((l[0] - l[1]) / 2e-7 - g[i]));
            worst = fmax(worst, fabs((la[0] - la[1]) / 2e-7 - ga[i]));
        }
        CHECKF(worst < 1e-6, "shape %d finite differences: %g", s, worst);
        /* 1 and 2 threads: the same bits */
        float *d1 = calloc(n, 4), *d2 = calloc(n, 4), *y1 = malloc(no * 4);
        CHECK(sdc_enc_maxpool_backward(x, N, H, W, C, K, S, P, dy, d1, 1) == SDC_OK);
        CHECK(sdc_enc_maxpool_backward(x, N, H, W, C, K, S, P, dy, d2, 2) == SDC_OK);
        CHECK(sdc_enc_maxpool_forward(x, N, H, W, C, K, S, P, y1, 1) == SDC_OK);
        CHECK(memcmp(d1, d2, n * 4) == 0 && memcmp(y1, y, no * 4) == 0);
        free(x); free(y); free(dy); free(dx); free(ya); free(dya); free(dxa); free(xd); free(yd);
        free(dyd); free(dxd); free(yad); free(dyad); free(dxad); free(R); free(Ra); free(g);
        free(ga); free(d1); free(d2); free(y1);
    }
    /* a tie goes to the first pixel of the window; NaN wins and propagates */
    float t[4] = { 1.0f, 1.0f, 0.5f, 1.0f }, o, d[4] = { 0, 0, 0, 0 }, one = 1.0f;
    CHECK(sdc_enc_maxpool_forward(t, 1, 2, 2, 1, 2, 2, 0, &o, 1) == SDC_OK && o == 1.0f);
    CHECK(sdc_enc_maxpool_backward(t, 1, 2, 2, 1, 2, 2, 0, &one, d, 1) == SDC_OK);
    CHECK(d[0] == 1.0f && d[1] == 0.0f && d[3] == 0.0f);
    t[2] = NAN;
    CHECK(sdc_enc_maxpool_forward(t, 1, 2, 2, 1, 2, 2, 0, &o, 1) == SDC_OK && isnan(o));
    /* bad arguments */
    CHECK(sdc_enc_maxpool_shape(3, 2, 3, 8, 8, NULL, NULL) == SDC_ERR_INVALID); /* pad >= K */
    CHECK(sdc_enc_maxpool_shape(0, 2, 0, 8, 8, NULL, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_enc_maxpool_shape(5, 1, 0, 4, 8, NULL, NULL) == SDC_ERR_INVALID); /* too small */
    CHECK(sdc_enc_maxpool_forward(NULL, 1, 2, 2, 1, 2, 2, 0, &o, 1) == SDC_ERR_INVALID);
    CHECK(sdc_enc_maxpool_backward(t, 1, 2, 2, 1, 2, 2, 0, NULL, d, 1) == SDC_ERR_INVALID);
    CHECK(sdc_enc_avgpool_forward(t, 0, 2, 2, 1, &o, 1) == SDC_ERR_INVALID);
    CHECK(sdc_enc_avgpool_backward(1, 2, 2, 1, &one, NULL, 1) == SDC_ERR_INVALID);
}

int main(void)
{
    RUN(test_conv2d_vs_ref);
    RUN(test_conv2d_ref_fd);
    RUN(test_conv2d_threads_and_errors);
    RUN(test_groupnorm);
    RUN(test_pool);
    return check_report();
}
