/* The 2-D convolution (sdc/enc.h). Forward: the input copied once with its zero border, then
 * one gathered GEMM (core/gemm.h) whose row m (an output pixel) gathers the KH window rows of
 * KW * C contiguous floats, against the weights as a [(KH KW C)][OC] matrix. Backward: the
 * bias and weight gradients summed over the output pixels in order (a weight-gradient row per
 * thread), the input gradient into a padded buffer an image per thread, then cropped. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/enc.h"
#include "core/gemm.h"

sdc_status sdc_enc_conv2d_shape(const sdc_enc_conv2d *c, int H, int W, int *oh, int *ow)
{
    if (!c || c->C < 1 || c->OC < 1 || c->KH < 1 || c->KW < 1 || c->stride < 1 || c->pad < 0 ||
        H < 1 || W < 1 || c->pad > 4096 || c->KH > 4096 || c->KW > 4096)
        return SDC_ERR_INVALID;
    long hh = (long)H + 2L * c->pad - c->KH, ww = (long)W + 2L * c->pad - c->KW;
    if (hh < 0 || ww < 0) return SDC_ERR_INVALID;
    if (oh) *oh = (int)(hh / c->stride + 1);
    if (ow) *ow = (int)(ww / c->stride + 1);
    return SDC_OK;
}

/* sizes of one call, checked against 2^31 elements per array */
typedef struct conv_dims {
    int OH, OW, PH, PW;
    size_t M, K, P, in_n, pad_n, out_n, w_n;
} conv_dims;

static sdc_status dims_of(const sdc_enc_conv2d *c, int N, int H, int W, conv_dims *d)
{
    if (N < 1 || sdc_enc_conv2d_shape(c, H, W, &d->OH, &d->OW)) return SDC_ERR_INVALID;
    const double lim = 2147483648.0;
    d->PH = H + 2 * c->pad;
    d->PW = W + 2 * c->pad;
    double in_n = (double)N * H * W * c->C, pad_n = (double)N * d->PH * d->PW * c->C;
    double out_n = (double)N * d->OH * d->OW * c->OC, w_n = (double)c->KH * c->KW * c->C * c->OC;
    if (in_n >= lim || pad_n >= lim || out_n >= lim || w_n >= lim) return SDC_ERR_RANGE;
    d->M = (size_t)N * (size_t)d->OH * (size_t)d->OW;
    d->K = (size_t)c->KW * (size_t)c->C;
    d->P = (size_t)c->KH;
    d->in_n = (size_t)in_n;
    d->pad_n = (size_t)pad_n;
    d->out_n = (size_t)out_n;
    d->w_n = (size_t)w_n;
    return SDC_OK;
}

/* the input with its zero border [N][PH][PW][C] */
static float *padded(const sdc_enc_conv2d *c, const conv_dims *d, const float *in, int N, int H,
                     int W)
{
    float *p = calloc(d->pad_n ? d->pad_n : 1, sizeof *p);
    if (!p) return NULL;
    size_t row = (size_t)W * (size_t)c->C;
    for (int n = 0; n < N; n++)
        for (int y = 0; y < H; y++)
            memcpy(p + (((size_t)n * d->PH + (size_t)(y + c->pad)) * d->PW + (size_t)c->pad) * c->C,
                   in + ((size_t)n * H + y) * row, row * sizeof *p);
    return p;
}

/* arows[m][ky]: window row ky of output pixel m */
static const float **window_rows(const sdc_enc_conv2d *c, const conv_dims *d, const float *pad,
                                 int N)
{
    const float **r = malloc((d->M ? d->M : 1) * d->P * sizeof *r);
    if (!r) return NULL;
    size_t m = 0;
    for (int n = 0; n < N; n++)
        for (int oy = 0; oy < d->OH; oy++)
            for (int ox = 0; ox < d->OW; ox++, m++)
                for (int ky = 0; ky < c->KH; ky++)
                    r[m * d->P + (size_t)ky] =
                        pad + (((size_t)n * d->PH + (size_t)(oy * c->stride + ky)) * d->PW +
                               (size_t)(ox * c->stride)) * c->C;
    return r;
}

sdc_status sdc_enc_conv2d_forward(const sdc_enc_conv2d *c, const float *in, int N, int H, int W,
                                  const float *w, const float *b, float *out, int threads)
{
    conv_dims d;
    if (!in || !w || !out) return SDC_ERR_INVALID;
    sdc_status st = dims_of(c, N, H, W, &d);
    if (st) return st;
    if (threads < 1) threads = 1;
    float *pad = padded(c, &d, in, N, H, W);
    const float **rows = pad ? window_rows(c, &d, pad, N) : NULL;
    if (!pad || !rows) {
        free(pad);
        free((void *)rows);
        return SDC_ERR_NOMEM;
    }
    /* row blocks of the output, one GEMM each: every output element is one sum in a fixed
     * order whatever block it is in, so the bits do not depend on the thread count */
    sdc__epi epi = { b, SDC__ACT_NONE, 0.0f };
    const size_t blk = 256, nblk = (d.M + blk - 1) / blk;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long k = 0; k < (long long)nblk; k++) {
        size_t m0 = (size_t)k * blk, mb = d.M - m0 < blk ? d.M - m0 : blk;
        sdc__gemm_gather_epi(mb, (size_t)c->OC, d.P, d.K, rows + m0 * d.P, w, (size_t)c->OC,
                             out + m0 * (size_t)c->OC, (size_t)c->OC, 0, SDC__GEMM_AUTO, &epi);
    }
    free(pad);
    free((void *)rows);
    return SDC_OK;
}

sdc_status sdc_enc_conv2d_backward(const sdc_enc_conv2d *c, const float *in, int N, int H, int W,
                                   const float *w, const float *dout, float *din, float *dw,
                                   float *db, int threads)
{
    conv_dims d;
    if (!in || !w || !dout) return SDC_ERR_INVALID;
    sdc_status st = dims_of(c, N, H, W, &d);
    if (st) return st;
    if (threads < 1) threads = 1;
    const size_t OC = (size_t)c->OC, K = d.K, P = d.P;
    if (db)
        for (size_t m = 0; m < d.M; m++)
            for (size_t o = 0; o < OC; o++) db[o] += dout[m * OC + o];
    float *pad = NULL, *dpad = NULL;
    const float **rows = NULL;
    if (dw) {
        pad = padded(c, &d, in, N, H, W);
        rows = pad ? window_rows(c, &d, pad, N) : NULL;
        if (!pad || !rows) {
            st = SDC_ERR_NOMEM;
            goto done;
        }
        /* dw[p K + t][o] += sum_m A[m][p][t] dout[m][o]: one (p, t) row per iteration */
        long long nrow = (long long)(P * K);
#pragma omp parallel for num_threads(threads) schedule(static)
        for (long long r = 0; r < nrow; r++) {
            size_t p = (size_t)r / K, t = (size_t)r % K;
            float *g = dw + (size_t)r * OC;
            for (size_t m = 0; m < d.M; m++) {
                float a = rows[m * P + p][t];
                const float *go = dout + m * OC;
                for (size_t o = 0; o < OC; o++) g[o] += a * go[o];
            }
        }
    }
    if (din) {
        dpad = calloc(d.pad_n ? d.pad_n : 1, sizeof *dpad);
        if (!dpad) {
            st = SDC_ERR_NOMEM;
            goto done;
        }
        const size_t per = (size_t)d.OH * (size_t)d.OW;
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int n = 0; n < N; n++) {
            for (size_t q = 0; q < per; q++) {
                size_t m = (size_t)n * per + q;
                int oy = (int)(q / (size_t)d.OW), ox = (int)(q % (size_t)d.OW);
                const float *go = dout + m * OC;
                for (int ky = 0; ky < c->KH; ky++) {
                    float *dr = dpad + (((size_t)n * d.PH + (size_t)(oy * c->stride + ky)) * d.PW +
                                        (size_t)(ox * c->stride)) * c->C;
                    const float *wr = w + (size_t)ky * K * OC;
                    for (size_t t = 0; t < K; t++) {
                        float s = 0.0f;
                        for (size_t o = 0; o < OC; o++) s += wr[t * OC + o] * go[o];
                        dr[t] += s;
                    }
                }
            }
        }
        size_t row = (size_t)W * (size_t)c->C;
        for (int n = 0; n < N; n++)
            for (int y = 0; y < H; y++) {
                const float *src = dpad + (((size_t)n * d.PH + (size_t)(y + c->pad)) * d.PW +
                                           (size_t)c->pad) * c->C;
                float *dst = din + ((size_t)n * H + y) * row;
                for (size_t i = 0; i < row; i++) dst[i] += src[i];
            }
    }
done:
    free(pad);
    free(dpad);
    free((void *)rows);
    return st;
}
