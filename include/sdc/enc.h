/* sdc/enc.h - the image encoder's ops (single-view reconstruction, the SDC paper's Sec. 3.3: an
 * image -> latent code network of ResNet-18's structure). Its ops so far: the 2-D convolution,
 * group normalisation, max pooling and the global average; residual blocks and the encoder
 * itself follow (ReLU is sdc_nn_leaky_* with slope 0, a linear layer a 1 x 1 convolution of a
 * 1 x 1 image).
 *
 * Layout: images are NHWC floats, [n][y][x][c] (channels fastest), so one row of a filter
 * window is KW * C contiguous floats. A convolution's weights are [KH][KW][C][OC] (output
 * channels fastest), its bias [OC]. Output size: OH = (H + 2 pad - KH) / stride + 1 (and the
 * same for W), zero padding.
 *
 * Ops follow the neural core: _forward writes (=), _backward accumulates (+=) into the gradients
 * it is given (NULL: not wanted); every result is bitwise identical for any thread count (an
 * output element, a weight-gradient element and an image of the input gradient each belong to
 * one thread and are summed in a fixed order). The forward is the library's gathered GEMM over
 * a zero-padded copy of the input; src/enc/ref.c is the naive double reference the tests
 * compare it with, and whose gradients they check by finite differences. */
#ifndef SDC_ENC_H
#define SDC_ENC_H

#include <stddef.h>
#include "sdc/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sdc_enc_conv2d {
    int C, OC;          /* input and output channels, >= 1 */
    int KH, KW;         /* kernel size, >= 1 */
    int stride, pad;    /* >= 1, >= 0 */
} sdc_enc_conv2d;

/* SDC_OK, or SDC_ERR_INVALID for a parameter out of range or an input smaller than the
 * (padded) kernel; *oh, *ow (may be NULL) receive the output size. */
sdc_status sdc_enc_conv2d_shape(const sdc_enc_conv2d *c, int H, int W, int *oh, int *ow);

/* out [N][OH][OW][OC] = conv(in [N][H][W][C], w, b) (b may be NULL: no bias). Errors:
 * SDC_ERR_INVALID (bad shape, NULL), SDC_ERR_RANGE (sizes beyond 2^31 elements),
 * SDC_ERR_NOMEM (the padded copy and the row pointers are allocated per call). */
sdc_status sdc_enc_conv2d_forward(const sdc_enc_conv2d *c, const float *in, int N, int H, int W,
                                  const float *w, const float *b, float *out, int threads);
/* Backward from dout [N][OH][OW][OC]: din [N][H][W][C] += dL/din, dw [KH][KW][C][OC] += dL/dw,
 * db [OC] += dL/db; each may be NULL. Errors as the forward. */
sdc_status sdc_enc_conv2d_backward(const sdc_enc_conv2d *c, const float *in, int N, int H, int W,
                                   const float *w, const float *dout, float *din, float *dw,
                                   float *db, int threads);

/* Group normalisation (Wu and He 2018) of x [N][H][W][C] with G groups of C / G consecutive
 * channels (G divides C; G = 1: layer norm, G = C: instance norm): per image and group, mean mu
 * and variance var (biased) over its H W C/G values, y = (x - mu) / sqrt(var + eps) gamma[c] +
 * beta[c]. Unlike batch norm it does not depend on the batch, so a single image is encoded the
 * same way in training and at inference. Sums in double, per (image, group) in a fixed order.
 * Backward: dx += (rstd / M) (M dxh - sum dxh - xh sum(dxh xh)), dxh = dy gamma, M = H W C/G;
 * dgamma[c] += sum dy xh, dbeta[c] += sum dy (over images in order). The forward keeps nothing:
 * the backward recomputes the statistics from x. Errors: SDC_ERR_INVALID (NULL, G not dividing
 * C, eps not positive, sizes < 1), SDC_ERR_RANGE (more than 2^31 values). */
sdc_status sdc_enc_groupnorm_forward(const float *x, int N, int H, int W, int C, int G,
                                     const float *gamma, const float *beta, float eps, float *y,
                                     int threads);
sdc_status sdc_enc_groupnorm_backward(const float *x, int N, int H, int W, int C, int G,
                                      const float *gamma, float eps, const float *dy, float *dx,
                                      float *dgamma, float *dbeta, int threads);

/* Max pooling over K x K windows at `stride`, the image padded by `pad` pixels that never win
 * (windows are clipped to the image; pad < K, so each holds a pixel): ResNet's stem uses K 3,
 * stride 2, pad 1. Output size as the convolution's; *oh, *ow may be NULL. SDC_ERR_INVALID for
 * K, stride < 1, pad < 0 or >= K, or an image smaller than the padded window. */
sdc_status sdc_enc_maxpool_shape(int K, int stride, int pad, int H, int W, int *oh, int *ow);
/* y [N][OH][OW][C] = the maximum of each window of x [N][H][W][C] per channel; NaN wins. */
sdc_status sdc_enc_maxpool_forward(const float *x, int N, int H, int W, int C, int K, int stride,
                                   int pad, float *y, int threads);
/* dx [N][H][W][C] += dy routed to each window's maximum (the first of equal values in window
 * order, rows then columns: the forward's choice, recomputed from x). Where windows overlap a
 * pixel sums the gradients of every window it wins, in output order. */
sdc_status sdc_enc_maxpool_backward(const float *x, int N, int H, int W, int C, int K, int stride,
                                    int pad, const float *dy, float *dx, int threads);

/* Global average pooling: y [N][C] = the mean of x [N][H][W][C] over H W per image and channel
 * (summed in double, pixels in order); backward dx [N][H][W][C] += dy [N][C] / (H W). */
sdc_status sdc_enc_avgpool_forward(const float *x, int N, int H, int W, int C, float *y,
                                   int threads);
sdc_status sdc_enc_avgpool_backward(int N, int H, int W, int C, const float *dy, float *dx,
                                    int threads);

#ifdef __cplusplus
}
#endif
#endif
