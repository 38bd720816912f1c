/* sdc/enc.h - the image encoder's ops (single-view reconstruction, the SDC paper's Sec. 3.3: an
 * image -> latent code network of ResNet-18's structure). Its ops so far: the 2-D convolution,
 * group normalisation, max pooling and the global average, and the encoder made of them
 * (below; ReLU is sdc_nn_leaky_* with slope 0, the linear head a 1 x 1 convolution of a 1 x 1
 * image).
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
#include <stdint.h>
#include "sdc/io.h"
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

/* ---- the encoder: ResNet-18's structure with group normalisation -----------------------
 *
 * image [N][H][W][in] -> stem: conv 7x7 stride 2 pad 3 (in -> width), GN, ReLU, max pool 3x3
 * stride 2 pad 1 -> `stages` stages of `blocks` basic blocks, stage s at width << s, its first
 * block at stride 2 for s >= 1 -> the global average -> a linear layer to the code [N][code].
 * A basic block: conv 3x3 (stride), GN, ReLU, conv 3x3, GN, plus the shortcut (the input, or
 * where stride or width changes a 1x1 conv at the stride and a GN), then ReLU. The convolutions
 * have no bias (a GN follows each), the linear layer has one. Group normalisation instead of
 * ResNet's batch normalisation: its statistics are the image's own, so an image is encoded the
 * same way alone or in a batch, in training and at inference (sdc_enc_groupnorm_*). With
 * width 64, 4 stages of 2 blocks, 3 input channels and a 1000-long code the parameter count is
 * torchvision's ResNet-18's, 11,689,512 (tests/test_encoder.c). */
#define SDC_ENC_MAX_BLOCKS 16

typedef struct sdc_enc_config {
    int in_channels; /* image channels, 1..4 (1: greyscale, 3: RGB) */
    int width;       /* the first stage's channels (ResNet-18: 64) */
    int stages;      /* 1..4 */
    int blocks;      /* basic blocks per stage, >= 1, stages * blocks <= SDC_ENC_MAX_BLOCKS */
    int groups;      /* group norm groups; must divide width */
    int code;        /* latent code length, >= 1 */
    float gn_eps;    /* group norm's epsilon (1e-5) */
} sdc_enc_config;

/* ResNet-18's layout: width 64, 4 stages of 2 blocks, 32 groups (Wu and He's default), eps 1e-5. */
void sdc_enc_config_resnet18(sdc_enc_config *c, int in_channels, int code);
/* SDC_OK or SDC_ERR_INVALID (a field out of range, groups not dividing width). */
sdc_status sdc_enc_config_check(const sdc_enc_config *c);
/* The code size needs an image of at least 32 x 32 pixels for 4 stages (the stem divides by 4,
 * each later stage by 2); SDC_ERR_INVALID for a smaller one. */
sdc_status sdc_enc_input_check(const sdc_enc_config *c, int H, int W);

/* One convolution or group norm of the encoder and where its parameters are. */
typedef struct sdc_enc_conv_at { sdc_enc_conv2d c; size_t w; } sdc_enc_conv_at;
typedef struct sdc_enc_gn_at { int C; size_t gamma, beta; } sdc_enc_gn_at;
typedef struct sdc_enc_block {
    int cin, cout, stride, proj; /* proj: the shortcut is a 1x1 conv + GN */
    sdc_enc_conv_at c1, c2, cs;
    sdc_enc_gn_at n1, n2, ns;
} sdc_enc_block;

typedef struct sdc_encoder {
    sdc_enc_config cfg;
    size_t nparams;
    float *params, *grads; /* nparams each; grads accumulate (sdc_enc_backward) */
    sdc_enc_conv_at stem;
    sdc_enc_gn_at stem_gn;
    int nblocks;
    sdc_enc_block block[SDC_ENC_MAX_BLOCKS];
    size_t head_w, head_b;  /* linear [C_last][code], bias [code] */
} sdc_encoder;

/* Lays out the parameters (zeroed grads) and initialises them from seed: the convolutions
 * He-uniform (bound sqrt(6 / fan_in), fan_in = KH KW C), GN gamma 1, beta 0, the head's
 * weights and bias 0 (every image starts at the code 0, the prior mean of an auto-decoder's
 * codes, where its decoder answers sensibly). SDC_ERR_INVALID, SDC_ERR_NOMEM (then *e is
 * zeroed). */
sdc_status sdc_encoder_init(sdc_encoder *e, const sdc_enc_config *cfg, uint64_t seed);
void sdc_encoder_free(sdc_encoder *e);

/* The model file (.sdcenc, docs/svr.md): little-endian, magic "SDCENCMD", version 1, flags 0,
 * the configuration (in_channels, width, stages, blocks, groups, code as uint32; gn_eps as
 * float32), the parameter count (uint64, which must be the configuration's) and the parameters
 * (float32, finite), then a CRC-32 of every byte before it. Validated before allocation, written
 * atomically; on failure *e is zeroed and diag says why. */
sdc_status sdc_encoder_write_sink(const sdc_encoder *e, sdc_sink *sink);
sdc_status sdc_encoder_write(const sdc_encoder *e, const char *path, sdc_diag *diag);
sdc_status sdc_encoder_read_mem(sdc_encoder *e, const void *data, size_t size, sdc_diag *diag);
sdc_status sdc_encoder_read(sdc_encoder *e, const char *path, sdc_diag *diag);

/* The activations a backward pass needs, kept by sdc_encoder_forward; sized on first use and
 * reused while N, H, W stay the same. */
typedef struct sdc_enc_tape {
    int N, H, W;
    float *stem_conv, *stem_relu, *stem_pool;
    float *a[SDC_ENC_MAX_BLOCKS], *a2[SDC_ENC_MAX_BLOCKS], *b[SDC_ENC_MAX_BLOCKS];
    float *s[SDC_ENC_MAX_BLOCKS], *out[SDC_ENC_MAX_BLOCKS];
    float *pooled;
    const float *image; /* the forward's input (not owned; must outlive the backward) */
} sdc_enc_tape;
void sdc_enc_tape_free(sdc_enc_tape *t);

/* code [N][cfg.code] of images [N][H][W][in_channels]. tape (zeroed or from a previous call)
 * keeps the activations for sdc_encoder_backward; the results do not depend on threads.
 * Errors: SDC_ERR_INVALID (NULL, an image too small), SDC_ERR_RANGE (more than 2^31 values in
 * a layer), SDC_ERR_NOMEM. */
sdc_status sdc_encoder_forward(const sdc_encoder *e, const float *images, int N, int H, int W,
                               sdc_enc_tape *tape, float *code, int threads);
/* e->grads += d(sum dcode * code)/d(params) for the tape's last forward (same e->params). */
sdc_status sdc_encoder_backward(sdc_encoder *e, const sdc_enc_tape *tape, const float *dcode,
                                int threads);

#ifdef __cplusplus
}
#endif
#endif
