/* The image encoder (sdc/enc.h): ResNet-18's parameter count, the parameter gradient of the
 * whole network against central differences of its forward (a small configuration with a
 * projection shortcut in every later stage), the same bits for 1 and 2 threads, a tape reused
 * across calls, an image alone giving its code in a batch (group norm), bad arguments, and the
 * model file. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/enc.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rs = 77;
static float uf(void) { return (float)(2.0 * fixture_unit(&rs) - 1.0); }

static void test_resnet18_count(void)
{
    sdc_enc_config c;
    sdc_enc_config_resnet18(&c, 3, 1000);
    sdc_encoder e;
    CHECK(sdc_encoder_init(&e, &c, 1) == SDC_OK);
    CHECKF(e.nparams == 11689512, "ResNet-18 parameters: %zu", e.nparams);
    CHECK(e.nblocks == 8 && e.block[2].proj && !e.block[1].proj && e.block[2].stride == 2);
    sdc_encoder_free(&e);
}

static double loss(const sdc_encoder *e, const float *img, int N, int H, int W, const float *R)
{
    float code[2 * 5];
    CHECK(sdc_encoder_forward(e, img, N, H, W, NULL, code, 1) == SDC_OK);
    double l = 0;
    for (int i = 0; i < N * e->cfg.code; i++) l += (double)code[i] * R[i];
    return l;
}

static void test_gradient_fd(void)
{
    sdc_enc_config c = { 2, 4, 3, 1, 2, 5, 1e-5f };
    sdc_encoder e;
    CHECK(sdc_encoder_init(&e, &c, 3) == SDC_OK);
    /* away from the initialisation's symmetric values (GN gamma 1, beta 0) */
    for (size_t i = 0; i < e.nparams; i++) e.params[i] += 0.3f * uf();
    int N = 2, H = 16, W = 20;
    size_t ni = (size_t)N * H * W * 2;
    float *img = malloc(ni * sizeof *img), R[10], code[10];
    for (size_t i = 0; i < ni; i++) img[i] = uf();
    for (int i = 0; i < 10; i++) R[i] = uf();
    sdc_enc_tape t;
    memset(&t, 0, sizeof t);
    CHECK(sdc_encoder_forward(&e, img, N, H, W, &t, code, 1) == SDC_OK);
    CHECK(sdc_encoder_backward(&e, &t, R, 1) == SDC_OK);
    double gmax = 0;
    for (size_t i = 0; i < e.nparams; i++) gmax = fmax(gmax, fabs(e.grads[i]));
    CHECK(gmax > 0);
    /* every part of the network: sampled parameters of each, in float with a step of 1e-2 of
     * the parameter scale; ReLU and max-pool kinks may catch a few, so at most 3 of them may
     * disagree */
    int bad = 0, tested = 0;
    for (size_t i = 0; i < e.nparams; i += e.nparams / 150 + 1) {
        float p0 = e.params[i], h = 1e-2f;
        e.params[i] = p0 + h;
        double lp = loss(&e, img, N, H, W, R);
        e.params[i] = p0 - h;
        double lm = loss(&e, img, N, H, W, R);
        e.params[i] = p0;
        double fd = (lp - lm) / (2.0 * (double)h), g = e.grads[i];
        tested++;
        if (fabs(fd - g) > 2e-2 * gmax + 2e-2 * fabs(g)) {
            bad++;
            CHECKF(bad <= 3, "param %zu: fd %g, backward %g (max %g)", i, fd, g, gmax);
        }
    }
    CHECK(tested > 100);
    sdc_enc_tape_free(&t);
    free(img);
    sdc_encoder_free(&e);
}

static void test_threads_tape_batch(void)
{
    sdc_enc_config c = { 3, 8, 2, 2, 4, 6, 1e-5f };
    sdc_encoder a, b;
    CHECK(sdc_encoder_init(&a, &c, 5) == SDC_OK && sdc_encoder_init(&b, &c, 5) == SDC_OK);
    CHECK(memcmp(a.params, b.params, a.nparams * 4) == 0);
    int N = 3, H = 24, W = 24;
    size_t ni = (size_t)N * H * W * 3;
    float *img = malloc(ni * 4), c1[18], c2[18], c3[6], R[18];
    for (size_t i = 0; i < ni; i++) img[i] = uf();
    for (int i = 0; i < 18; i++) R[i] = uf();
    sdc_enc_tape t1, t2;
    memset(&t1, 0, sizeof t1);
    memset(&t2, 0, sizeof t2);
    CHECK(sdc_encoder_forward(&a, img, N, H, W, &t1, c1, 1) == SDC_OK);
    CHECK(sdc_encoder_forward(&b, img, N, H, W, &t2, c2, 2) == SDC_OK);
    CHECK(memcmp(c1, c2, sizeof c1) == 0);
    CHECK(sdc_encoder_backward(&a, &t1, R, 1) == SDC_OK);
    CHECK(sdc_encoder_backward(&b, &t2, R, 2) == SDC_OK);
    CHECK(memcmp(a.grads, b.grads, a.nparams * 4) == 0);
    /* the tape reused: the same code again; the second image alone: its row of the batch */
    CHECK(sdc_encoder_forward(&a, img, N, H, W, &t1, c2, 2) == SDC_OK);
    CHECK(memcmp(c1, c2, sizeof c1) == 0);
    CHECK(sdc_encoder_forward(&a, img + (size_t)H * W * 3, 1, H, W, NULL, c3, 1) == SDC_OK);
    CHECK(memcmp(c3, c1 + 6, sizeof c3) == 0);
    /* bad arguments */
    CHECK(sdc_encoder_forward(&a, img, N, 7, W, NULL, c1, 1) == SDC_ERR_INVALID); /* too small */
    CHECK(sdc_encoder_forward(&a, NULL, N, H, W, NULL, c1, 1) == SDC_ERR_INVALID);
    sdc_enc_tape empty;
    memset(&empty, 0, sizeof empty);
    CHECK(sdc_encoder_backward(&a, &empty, R, 1) == SDC_ERR_INVALID);
    sdc_enc_config bc = c;
    bc.groups = 3;
    sdc_encoder z;
    CHECK(sdc_encoder_init(&z, &bc, 1) == SDC_ERR_INVALID && z.params == NULL);
    bc = c;
    bc.stages = 5;
    CHECK(sdc_enc_config_check(&bc) == SDC_ERR_INVALID);
    sdc_enc_tape_free(&t1);
    sdc_enc_tape_free(&t2);
    free(img);
    sdc_encoder_free(&a);
    sdc_encoder_free(&b);
}

/* the .sdcenc file: round trip to the same bytes and codes; every truncation and a sweep of
 * single-byte corruptions refused with the encoder zeroed; a NaN parameter refused */
static void test_file(void)
{
    sdc_enc_config c = { 1, 4, 2, 1, 2, 3, 1e-5f };
    sdc_encoder e, r;
    CHECK(sdc_encoder_init(&e, &c, 9) == SDC_OK);
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    CHECK(sdc_encoder_write_sink(&e, &sink) == SDC_OK);
    sdc_diag d = { { 0 }, 0, -1 };
    CHECK(sdc_encoder_read_mem(&r, mb.data, mb.size, &d) == SDC_OK);
    CHECK(r.nparams == e.nparams && memcmp(r.params, e.params, e.nparams * 4) == 0 &&
          r.nblocks == e.nblocks && r.head_w == e.head_w);
    float img[16 * 16], c1[3], c2[3];
    for (int i = 0; i < 256; i++) img[i] = uf();
    CHECK(sdc_encoder_forward(&e, img, 1, 16, 16, NULL, c1, 1) == SDC_OK);
    CHECK(sdc_encoder_forward(&r, img, 1, 16, 16, NULL, c2, 1) == SDC_OK);
    CHECK(memcmp(c1, c2, sizeof c1) == 0);
    sdc_membuf m2 = { 0 };
    sdc_sink s2 = sdc_membuf_sink(&m2);
    CHECK(sdc_encoder_write_sink(&r, &s2) == SDC_OK);
    CHECK(m2.size == mb.size && memcmp(m2.data, mb.data, mb.size) == 0);
    sdc_membuf_free(&m2);
    sdc_encoder_free(&r);
    int all = 1;
    for (size_t n = 0; n < mb.size; n++) {
        all &= sdc_encoder_read_mem(&r, mb.data, n, &d) != SDC_OK && r.params == NULL;
    }
    CHECK(all);
    unsigned char *b = malloc(mb.size);
    for (size_t i = 0; i < mb.size; i += (i < 64 ? 1 : 97)) {
        memcpy(b, mb.data, mb.size);
        b[i] ^= 0x10;
        all &= sdc_encoder_read_mem(&r, b, mb.size, &d) != SDC_OK && r.params == NULL;
    }
    CHECK(all);
    free(b);
    e.params[5] = NAN;
    sdc_membuf m3 = { 0 };
    sdc_sink s3 = sdc_membuf_sink(&m3);
    CHECK(sdc_encoder_write_sink(&e, &s3) == SDC_OK);
    CHECK(sdc_encoder_read_mem(&r, m3.data, m3.size, &d) == SDC_ERR_NUMERIC && r.params == NULL);
    sdc_membuf_free(&m3);
    sdc_membuf_free(&mb);
    sdc_encoder_free(&e);
}

int main(void)
{
    RUN(test_resnet18_count);
    RUN(test_gradient_fd);
    RUN(test_threads_tape_batch);
    RUN(test_file);
    return check_report();
}
