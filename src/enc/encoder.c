/* The image encoder (sdc/enc.h): ResNet-18's structure over the encoder's ops, with the
 * activations the backward pass needs kept in a tape.
 *
 * Legend: N images, (h, w) a layer's spatial size, x a block's input, a = conv1(x), a2 =
 * relu(gn1(a)), b = conv2(a2), s = the shortcut's conv (proj blocks), out = relu(gn2(b) +
 * shortcut). Every op is deterministic for any thread count, so the encoder is too. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/enc.h"
#include "sdc/nn.h"
#include "core/checksum.h"
#include "core/diag.h"
#include "core/endian.h"
#include "core/rng.h"
#include "core/sink_fields.h"

void sdc_enc_config_resnet18(sdc_enc_config *c, int in_channels, int code)
{
    if (!c) return;
    c->in_channels = in_channels;
    c->width = 64;
    c->stages = 4;
    c->blocks = 2;
    c->groups = 32;
    c->code = code;
    c->gn_eps = 1e-5f;
}

sdc_status sdc_enc_config_check(const sdc_enc_config *c)
{
    if (!c || c->in_channels < 1 || c->in_channels > 4 || c->width < 1 || c->width > 4096 ||
        c->stages < 1 || c->stages > 4 || c->blocks < 1 ||
        c->stages * c->blocks > SDC_ENC_MAX_BLOCKS || c->groups < 1 || c->width % c->groups ||
        c->code < 1 || c->code > 65536 || !(c->gn_eps > 0) || !isfinite(c->gn_eps))
        return SDC_ERR_INVALID;
    return SDC_OK;
}

/* spatial size after the stem (conv s2, pool s2) and the strided stages */
static int out_size(const sdc_enc_config *c, int n)
{
    n = (n + 2 * 3 - 7) / 2 + 1;
    n = (n + 2 * 1 - 3) / 2 + 1;
    for (int s = 1; s < c->stages; s++) n = (n + 2 * 1 - 3) / 2 + 1;
    return n;
}

sdc_status sdc_enc_input_check(const sdc_enc_config *c, int H, int W)
{
    if (sdc_enc_config_check(c)) return SDC_ERR_INVALID;
    int need = 4 << (c->stages - 1); /* the stem's 4, then 2 per later stage */
    if (H < need || W < need || H > 65536 || W > 65536) return SDC_ERR_INVALID;
    return out_size(c, H) >= 1 && out_size(c, W) >= 1 ? SDC_OK : SDC_ERR_INVALID;
}

static sdc_enc_conv_at conv_at(size_t *off, int C, int OC, int K, int stride, int pad)
{
    sdc_enc_conv_at a = { { C, OC, K, K, stride, pad }, *off };
    *off += (size_t)K * K * C * OC;
    return a;
}

static sdc_enc_gn_at gn_at(size_t *off, int C)
{
    sdc_enc_gn_at g = { C, *off, *off + (size_t)C };
    *off += 2 * (size_t)C;
    return g;
}

/* He-uniform weights of one convolution (or the head: K 1) */
static void he_uniform(float *w, size_t n, size_t fan_in, sdc__pcg32 *rng)
{
    float bound = (float)sqrt(6.0 / (double)fan_in);
    for (size_t i = 0; i < n; i++) {
        float u = (float)(sdc__pcg32_next(rng) >> 8) * (1.0f / 16777216.0f);
        w[i] = bound * (2.0f * u - 1.0f);
    }
}

static void conv_init(float *p, const sdc_enc_conv_at *a, sdc__pcg32 *rng)
{
    const sdc_enc_conv2d *c = &a->c;
    size_t fan = (size_t)c->KH * c->KW * c->C;
    he_uniform(p + a->w, fan * (size_t)c->OC, fan, rng);
}

static void gn_init(float *p, const sdc_enc_gn_at *g)
{
    for (int k = 0; k < g->C; k++) p[g->gamma + (size_t)k] = 1.0f, p[g->beta + (size_t)k] = 0.0f;
}

/* The parameter layout of cfg into e (offsets, nparams), nothing allocated. */
static void enc_layout(sdc_encoder *e, const sdc_enc_config *cfg)
{
    memset(e, 0, sizeof *e);
    e->cfg = *cfg;
    size_t off = 0;
    int w = cfg->width;
    e->stem = conv_at(&off, cfg->in_channels, w, 7, 2, 3);
    e->stem_gn = gn_at(&off, w);
    int cin = w;
    for (int s = 0; s < cfg->stages; s++)
        for (int k = 0; k < cfg->blocks; k++) {
            sdc_enc_block *b = &e->block[e->nblocks++];
            b->cin = cin;
            b->cout = w << s;
            b->stride = s > 0 && k == 0 ? 2 : 1;
            b->proj = b->stride != 1 || b->cin != b->cout;
            b->c1 = conv_at(&off, b->cin, b->cout, 3, b->stride, 1);
            b->n1 = gn_at(&off, b->cout);
            b->c2 = conv_at(&off, b->cout, b->cout, 3, 1, 1);
            b->n2 = gn_at(&off, b->cout);
            if (b->proj) {
                b->cs = conv_at(&off, b->cin, b->cout, 1, b->stride, 0);
                b->ns = gn_at(&off, b->cout);
            }
            cin = b->cout;
        }
    e->head_w = off;
    off += (size_t)cin * (size_t)cfg->code;
    e->head_b = off;
    off += (size_t)cfg->code;
    e->nparams = off;
}

/* params and zeroed grads for e's layout */
static sdc_status enc_alloc(sdc_encoder *e)
{
    e->params = malloc(e->nparams * sizeof *e->params);
    e->grads = calloc(e->nparams, sizeof *e->grads);
    if (!e->params || !e->grads) {
        sdc_encoder_free(e);
        return SDC_ERR_NOMEM;
    }
    return SDC_OK;
}

sdc_status sdc_encoder_init(sdc_encoder *e, const sdc_enc_config *cfg, uint64_t seed)
{
    if (!e) return SDC_ERR_INVALID;
    memset(e, 0, sizeof *e);
    if (sdc_enc_config_check(cfg)) return SDC_ERR_INVALID;
    enc_layout(e, cfg);
    sdc_status st = enc_alloc(e);
    if (st) return st;
    sdc__pcg32 rng;
    sdc__pcg32_seed(&rng, seed, 0xe9c);
    float *p = e->params;
    conv_init(p, &e->stem, &rng);
    gn_init(p, &e->stem_gn);
    for (int i = 0; i < e->nblocks; i++) {
        sdc_enc_block *b = &e->block[i];
        conv_init(p, &b->c1, &rng);
        gn_init(p, &b->n1);
        conv_init(p, &b->c2, &rng);
        gn_init(p, &b->n2);
        if (b->proj) {
            conv_init(p, &b->cs, &rng);
            gn_init(p, &b->ns);
        }
    }
    /* the head at zero: every image starts at the code 0 (an auto-decoder's prior mean, where
     * its decoder answers sensibly); its weights get gradients at once, the body from the
     * second step on */
    size_t cin = (size_t)e->block[e->nblocks - 1].cout;
    memset(p + e->head_w, 0, (cin * (size_t)cfg->code + (size_t)cfg->code) * sizeof *p);
    return SDC_OK;
}

void sdc_encoder_free(sdc_encoder *e)
{
    if (!e) return;
    free(e->params);
    free(e->grads);
    memset(e, 0, sizeof *e);
}

void sdc_enc_tape_free(sdc_enc_tape *t)
{
    if (!t) return;
    free(t->stem_conv);
    free(t->stem_relu);
    free(t->stem_pool);
    for (int i = 0; i < SDC_ENC_MAX_BLOCKS; i++) {
        free(t->a[i]);
        free(t->a2[i]);
        free(t->b[i]);
        free(t->s[i]);
        free(t->out[i]);
    }
    free(t->pooled);
    memset(t, 0, sizeof *t);
}

/* ---- sizes ------------------------------------------------------------------------------ */

/* The spatial sizes: stem conv (h0), after the pool (h1), each block's output (hb[i]). */
typedef struct enc_dims {
    int h0, w0, h1, w1, hb[SDC_ENC_MAX_BLOCKS], wb[SDC_ENC_MAX_BLOCKS];
} enc_dims;

static sdc_status dims_of(const sdc_encoder *e, int N, int H, int W, enc_dims *d)
{
    if (sdc_enc_input_check(&e->cfg, H, W) || N < 1) return SDC_ERR_INVALID;
    if (sdc_enc_conv2d_shape(&e->stem.c, H, W, &d->h0, &d->w0)) return SDC_ERR_INVALID;
    if (sdc_enc_maxpool_shape(3, 2, 1, d->h0, d->w0, &d->h1, &d->w1)) return SDC_ERR_INVALID;
    int h = d->h1, w = d->w1;
    double most = (double)N * H * W * e->cfg.in_channels;
    most = fmax(most, (double)N * d->h0 * d->w0 * e->cfg.width);
    for (int i = 0; i < e->nblocks; i++) {
        if (sdc_enc_conv2d_shape(&e->block[i].c1.c, h, w, &h, &w)) return SDC_ERR_INVALID;
        d->hb[i] = h, d->wb[i] = w;
        most = fmax(most, (double)N * h * w * e->block[i].cout);
    }
    return most < 2147483648.0 ? SDC_OK : SDC_ERR_RANGE;
}

/* (Re)allocates a tape buffer of n floats unless the tape already has it at these sizes. */
static int tape_buf(float **p, size_t n, int keep)
{
    if (keep && *p) return 1;
    free(*p);
    *p = malloc((n ? n : 1) * sizeof **p);
    return *p != NULL;
}

static sdc_status tape_alloc(const sdc_encoder *e, const enc_dims *d, int N, int H, int W,
                             sdc_enc_tape *t)
{
    int keep = t->N == N && t->H == H && t->W == W;
    size_t n = (size_t)N;
    int ok = tape_buf(&t->stem_conv, n * d->h0 * d->w0 * e->cfg.width, keep) &&
             tape_buf(&t->stem_relu, n * d->h0 * d->w0 * e->cfg.width, keep) &&
             tape_buf(&t->stem_pool, n * d->h1 * d->w1 * e->cfg.width, keep);
    for (int i = 0; ok && i < e->nblocks; i++) {
        size_t m = n * (size_t)d->hb[i] * (size_t)d->wb[i] * (size_t)e->block[i].cout;
        ok = tape_buf(&t->a[i], m, keep) && tape_buf(&t->a2[i], m, keep) &&
             tape_buf(&t->b[i], m, keep) && tape_buf(&t->out[i], m, keep) &&
             (!e->block[i].proj || tape_buf(&t->s[i], m, keep));
    }
    ok = ok && tape_buf(&t->pooled, n * (size_t)e->block[e->nblocks - 1].cout, keep);
    if (!ok) {
        sdc_enc_tape_free(t);
        return SDC_ERR_NOMEM;
    }
    t->N = N, t->H = H, t->W = W;
    return SDC_OK;
}

/* ---- forward ---------------------------------------------------------------------------- */

static sdc_status gn_fwd(const sdc_encoder *e, const sdc_enc_gn_at *g, const float *x, int N,
                         int h, int w, float *y, int threads)
{
    const float *p = e->params;
    return sdc_enc_groupnorm_forward(x, N, h, w, g->C, e->cfg.groups, p + g->gamma, p + g->beta,
                                     e->cfg.gn_eps, y, threads);
}

/* One basic block: x [N][hi][wi][cin] -> t->out[i] [N][h][w][cout]; tmp: scratch of the
 * output's size. */
static sdc_status block_fwd(const sdc_encoder *e, int i, const float *x, int N, int hi, int wi,
                            int h, int w, sdc_enc_tape *t, float *tmp, int threads)
{
    const sdc_enc_block *b = &e->block[i];
    const float *p = e->params;
    size_t m = (size_t)N * (size_t)h * (size_t)w * (size_t)b->cout;
    sdc_status st = sdc_enc_conv2d_forward(&b->c1.c, x, N, hi, wi, p + b->c1.w, NULL, t->a[i],
                                           threads);
    if (!st) st = gn_fwd(e, &b->n1, t->a[i], N, h, w, t->a2[i], threads);
    if (st) return st;
    sdc_nn_leaky_forward(t->a2[i], t->a2[i], m, 0.0f, threads);
    st = sdc_enc_conv2d_forward(&b->c2.c, t->a2[i], N, h, w, p + b->c2.w, NULL, t->b[i], threads);
    if (!st) st = gn_fwd(e, &b->n2, t->b[i], N, h, w, t->out[i], threads);
    if (st) return st;
    const float *sc = x;
    if (b->proj) {
        st = sdc_enc_conv2d_forward(&b->cs.c, x, N, hi, wi, p + b->cs.w, NULL, t->s[i], threads);
        if (!st) st = gn_fwd(e, &b->ns, t->s[i], N, h, w, tmp, threads);
        if (st) return st;
        sc = tmp;
    }
    for (size_t k = 0; k < m; k++) t->out[i][k] += sc[k];
    sdc_nn_leaky_forward(t->out[i], t->out[i], m, 0.0f, threads);
    return SDC_OK;
}

static size_t largest(const sdc_encoder *e, const enc_dims *d, int N)
{
    size_t m = (size_t)N * (size_t)d->h0 * (size_t)d->w0 * (size_t)e->cfg.width;
    for (int i = 0; i < e->nblocks; i++) {
        size_t k = (size_t)N * (size_t)d->hb[i] * (size_t)d->wb[i] * (size_t)e->block[i].cout;
        if (k > m) m = k;
    }
    return m;
}

static sdc_enc_conv2d head_conv(const sdc_encoder *e)
{
    sdc_enc_conv2d c = { e->block[e->nblocks - 1].cout, e->cfg.code, 1, 1, 1, 0 };
    return c;
}

sdc_status sdc_encoder_forward(const sdc_encoder *e, const float *images, int N, int H, int W,
                               sdc_enc_tape *tape, float *code, int threads)
{
    if (!e || !e->params || !images || !code) return SDC_ERR_INVALID;
    enc_dims d;
    sdc_status st = dims_of(e, N, H, W, &d);
    if (st) return st;
    sdc_enc_tape own;
    memset(&own, 0, sizeof own);
    sdc_enc_tape *t = tape ? tape : &own;
    st = tape_alloc(e, &d, N, H, W, t);
    if (st) return st;
    t->image = images;
    float *tmp = malloc(largest(e, &d, N) * sizeof *tmp);
    if (!tmp) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    const float *p = e->params;
    size_t m0 = (size_t)N * (size_t)d.h0 * (size_t)d.w0 * (size_t)e->cfg.width;
    st = sdc_enc_conv2d_forward(&e->stem.c, images, N, H, W, p + e->stem.w, NULL, t->stem_conv,
                                threads);
    if (!st) st = gn_fwd(e, &e->stem_gn, t->stem_conv, N, d.h0, d.w0, t->stem_relu, threads);
    if (st) goto done;
    sdc_nn_leaky_forward(t->stem_relu, t->stem_relu, m0, 0.0f, threads);
    st = sdc_enc_maxpool_forward(t->stem_relu, N, d.h0, d.w0, e->cfg.width, 3, 2, 1,
                                 t->stem_pool, threads);
    const float *x = t->stem_pool;
    int hi = d.h1, wi = d.w1;
    for (int i = 0; !st && i < e->nblocks; i++) {
        st = block_fwd(e, i, x, N, hi, wi, d.hb[i], d.wb[i], t, tmp, threads);
        x = t->out[i], hi = d.hb[i], wi = d.wb[i];
    }
    int C = e->block[e->nblocks - 1].cout;
    if (!st) st = sdc_enc_avgpool_forward(x, N, hi, wi, C, t->pooled, threads);
    sdc_enc_conv2d hc = head_conv(e);
    if (!st) st = sdc_enc_conv2d_forward(&hc, t->pooled, N, 1, 1, p + e->head_w, p + e->head_b,
                                         code, threads);
done:
    free(tmp);
    if (st || !tape) sdc_enc_tape_free(t);
    return st;
}

/* ---- backward --------------------------------------------------------------------------- */

static sdc_status gn_bwd(sdc_encoder *e, const sdc_enc_gn_at *g, const float *x, int N, int h,
                         int w, const float *dy, float *dx, int threads)
{
    return sdc_enc_groupnorm_backward(x, N, h, w, g->C, e->cfg.groups, e->params + g->gamma,
                                      e->cfg.gn_eps, dy, dx, e->grads + g->gamma,
                                      e->grads + g->beta, threads);
}

/* One block's backward: dout (t->out[i]'s gradient, overwritten) -> dx (zeroed here, of the
 * block input's size). s1, s2: scratch of the output's size. */
static sdc_status block_bwd(sdc_encoder *e, int i, const float *x, int N, int hi, int wi, int h,
                            int w, const sdc_enc_tape *t, float *dout, float *dx, float *s1,
                            float *s2, int threads)
{
    const sdc_enc_block *b = &e->block[i];
    const float *p = e->params;
    size_t m = (size_t)N * (size_t)h * (size_t)w * (size_t)b->cout;
    size_t mi = (size_t)N * (size_t)hi * (size_t)wi * (size_t)b->cin;
    sdc_nn_leaky_backward(dout, dout, t->out[i], m, 0.0f, threads); /* d(sum) */
    memset(s1, 0, m * sizeof *s1);
    sdc_status st = gn_bwd(e, &b->n2, t->b[i], N, h, w, dout, s1, threads); /* d b */
    if (st) return st;
    memset(s2, 0, m * sizeof *s2);
    st = sdc_enc_conv2d_backward(&b->c2.c, t->a2[i], N, h, w, p + b->c2.w, s1, s2,
                                 e->grads + b->c2.w, NULL, threads); /* d a2 */
    if (st) return st;
    sdc_nn_leaky_backward(s2, s2, t->a2[i], m, 0.0f, threads);
    memset(s1, 0, m * sizeof *s1);
    st = gn_bwd(e, &b->n1, t->a[i], N, h, w, s2, s1, threads); /* d a */
    if (st) return st;
    memset(dx, 0, mi * sizeof *dx);
    st = sdc_enc_conv2d_backward(&b->c1.c, x, N, hi, wi, p + b->c1.w, s1, dx,
                                 e->grads + b->c1.w, NULL, threads);
    if (st) return st;
    if (!b->proj) {
        for (size_t k = 0; k < m; k++) dx[k] += dout[k];
        return SDC_OK;
    }
    memset(s1, 0, m * sizeof *s1);
    st = gn_bwd(e, &b->ns, t->s[i], N, h, w, dout, s1, threads);
    if (!st)
        st = sdc_enc_conv2d_backward(&b->cs.c, x, N, hi, wi, p + b->cs.w, s1, dx,
                                     e->grads + b->cs.w, NULL, threads);
    return st;
}

sdc_status sdc_encoder_backward(sdc_encoder *e, const sdc_enc_tape *t, const float *dcode,
                                int threads)
{
    if (!e || !e->params || !e->grads || !t || !t->image || !t->pooled || !dcode)
        return SDC_ERR_INVALID;
    enc_dims d;
    int N = t->N;
    sdc_status st = dims_of(e, N, t->H, t->W, &d);
    if (st) return st;
    size_t big = largest(e, &d, N);
    float *g = calloc(big, sizeof *g), *gx = calloc(big, sizeof *gx);
    float *s1 = malloc(big * sizeof *s1), *s2 = malloc(big * sizeof *s2);
    int C = e->block[e->nblocks - 1].cout;
    float *dp = calloc((size_t)N * (size_t)C, sizeof *dp);
    if (!g || !gx || !s1 || !s2 || !dp) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    const float *p = e->params;
    sdc_enc_conv2d hc = head_conv(e);
    st = sdc_enc_conv2d_backward(&hc, t->pooled, N, 1, 1, p + e->head_w, dcode, dp,
                                 e->grads + e->head_w, e->grads + e->head_b, threads);
    int L = e->nblocks - 1;
    if (!st) st = sdc_enc_avgpool_backward(N, d.hb[L], d.wb[L], C, dp, g, threads);
    /* g holds d(out[i]); each block turns it into d(its input) in gx, then they swap */
    for (int i = L; !st && i >= 0; i--) {
        const float *x = i ? t->out[i - 1] : t->stem_pool;
        int hi = i ? d.hb[i - 1] : d.h1, wi = i ? d.wb[i - 1] : d.w1;
        st = block_bwd(e, i, x, N, hi, wi, d.hb[i], d.wb[i], t, g, gx, s1, s2, threads);
        float *sw = g;
        g = gx, gx = sw;
    }
    if (st) goto done;
    /* the stem: pool, ReLU, GN, conv (no image gradient) */
    size_t m0 = (size_t)N * (size_t)d.h0 * (size_t)d.w0 * (size_t)e->cfg.width;
    memset(s1, 0, m0 * sizeof *s1);
    st = sdc_enc_maxpool_backward(t->stem_relu, N, d.h0, d.w0, e->cfg.width, 3, 2, 1, g, s1,
                                  threads);
    if (st) goto done;
    sdc_nn_leaky_backward(s1, s1, t->stem_relu, m0, 0.0f, threads);
    memset(s2, 0, m0 * sizeof *s2);
    st = gn_bwd(e, &e->stem_gn, t->stem_conv, N, d.h0, d.w0, s1, s2, threads);
    if (!st)
        st = sdc_enc_conv2d_backward(&e->stem.c, t->image, N, t->H, t->W, p + e->stem.w, s2,
                                     NULL, e->grads + e->stem.w, NULL, threads);
done:
    free(g);
    free(gx);
    free(s1);
    free(s2);
    free(dp);
    return st;
}

/* ---- the model file (.sdcenc) ---------------------------------------------------------- */

#define ENC_MAGIC "SDCENCMD"
#define ENC_VERSION 1u
#define ENC_HEAD 52 /* magic 8, version 4, flags 4, 6 config u32 24, eps 4, nparams 8 */

sdc_status sdc_encoder_write_sink(const sdc_encoder *e, sdc_sink *sink)
{
    if (!e || !e->params || !sink || sdc_enc_config_check(&e->cfg)) return SDC_ERR_INVALID;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink k = { sdc__crc_sink_write, &cs };
    const sdc_enc_config *c = &e->cfg;
    const uint32_t v[6] = { (uint32_t)c->in_channels, (uint32_t)c->width, (uint32_t)c->stages,
                            (uint32_t)c->blocks, (uint32_t)c->groups, (uint32_t)c->code };
    sdc_status st = k.write(k.ctx, ENC_MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&k, ENC_VERSION);
    if (!st) st = sdc__sink_put_u32(&k, 0);
    for (int i = 0; i < 6 && !st; i++) st = sdc__sink_put_u32(&k, v[i]);
    if (!st) st = sdc__sink_put_floats(&k, &c->gn_eps, 1);
    if (!st) st = sdc__sink_put_u64(&k, (uint64_t)e->nparams);
    if (!st) st = sdc__sink_put_floats(&k, e->params, e->nparams);
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit_encoder(sdc_sink *sink, const void *ctx)
{
    return sdc_encoder_write_sink(ctx, sink);
}

sdc_status sdc_encoder_write(const sdc_encoder *e, const char *path, sdc_diag *diag)
{
    if (!e || !e->params) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no encoder to write");
    return sdc_write_atomic(path, emit_encoder, e, diag);
}

sdc_status sdc_encoder_read_mem(sdc_encoder *e, const void *data, size_t size, sdc_diag *diag)
{
    if (!e) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no encoder given");
    memset(e, 0, sizeof *e);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no data given");
    const unsigned char *p = data;
    if (size < ENC_HEAD + 4 || memcmp(p, ENC_MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc encoder file (bad magic or size)");
    uint32_t ver = sdc__le32(p + 8), flags = sdc__le32(p + 12);
    if (ver != ENC_VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "encoder file version %u (expected %u)",
                         (unsigned)ver, ENC_VERSION);
    if (flags) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown encoder flags %u", (unsigned)flags);
    uint32_t v[6];
    for (int i = 0; i < 6; i++) {
        v[i] = sdc__le32(p + 16 + 4 * i);
        if (v[i] > 65536) v[i] = 0; /* out of every range: refused below */
    }
    sdc_enc_config c = { (int)v[0], (int)v[1], (int)v[2], (int)v[3], (int)v[4], (int)v[5], 0.0f };
    if (!sdc__get_floats(&c.gn_eps, p + 40, 1) || sdc_enc_config_check(&c))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "the encoder's configuration is out of range");
    sdc_encoder lay;
    enc_layout(&lay, &c);
    uint64_t np = sdc__le64(p + 44);
    size_t bytes;
    if (np != (uint64_t)lay.nparams || !sdc__mul_ok(lay.nparams, 4, &bytes) ||
        !sdc__add_ok(bytes, ENC_HEAD + 4, &bytes) || bytes != size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 44, "the encoder file has %zu bytes; its "
                         "configuration needs %zu parameters", size, lay.nparams);
    if (sdc__crc32(0, p, size - 4) != sdc__le32(p + size - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(size - 4), "checksum mismatch");
    *e = lay;
    if (enc_alloc(e)) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for %zu "
                                       "encoder parameters", lay.nparams);
    if (!sdc__get_floats(e->params, p + ENC_HEAD, e->nparams)) {
        sdc_encoder_free(e);
        return sdc__fail(diag, SDC_ERR_NUMERIC, 0, ENC_HEAD, "a parameter is not finite");
    }
    return SDC_OK;
}

sdc_status sdc_encoder_read(sdc_encoder *e, const char *path, sdc_diag *diag)
{
    if (e) memset(e, 0, sizeof *e);
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_encoder_read_mem(e, data, size, diag);
    free(data);
    return st;
}
