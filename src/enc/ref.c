/* Naive double references of the encoder's ops (enc_internal.h). */
#include <math.h>
#include <stddef.h>
#include "enc/enc_internal.h"

void sdc__enc_ref_conv2d_forward(const sdc_enc_conv2d *c, const double *in, int N, int H, int W,
                                 const double *w, const double *b, double *out)
{
    int OH = (H + 2 * c->pad - c->KH) / c->stride + 1, OW = (W + 2 * c->pad - c->KW) / c->stride + 1;
    for (int n = 0; n < N; n++)
        for (int oy = 0; oy < OH; oy++)
            for (int ox = 0; ox < OW; ox++)
                for (int o = 0; o < c->OC; o++) {
                    double s = b ? b[o] : 0.0;
                    for (int ky = 0; ky < c->KH; ky++)
                        for (int kx = 0; kx < c->KW; kx++) {
                            int y = oy * c->stride + ky - c->pad, x = ox * c->stride + kx - c->pad;
                            if (y < 0 || y >= H || x < 0 || x >= W) continue;
                            for (int ci = 0; ci < c->C; ci++)
                                s += in[(((size_t)n * H + y) * W + x) * c->C + ci] *
                                     w[(((size_t)ky * c->KW + kx) * c->C + ci) * c->OC + o];
                        }
                    out[(((size_t)n * OH + oy) * OW + ox) * c->OC + o] = s;
                }
}

void sdc__enc_ref_conv2d_backward(const sdc_enc_conv2d *c, const double *in, int N, int H,
                                  int W, const double *w, const double *dout, double *din,
                                  double *dw, double *db)
{
    int OH = (H + 2 * c->pad - c->KH) / c->stride + 1, OW = (W + 2 * c->pad - c->KW) / c->stride + 1;
    for (int n = 0; n < N; n++)
        for (int oy = 0; oy < OH; oy++)
            for (int ox = 0; ox < OW; ox++)
                for (int o = 0; o < c->OC; o++) {
                    double g = dout[(((size_t)n * OH + oy) * OW + ox) * c->OC + o];
                    if (db) db[o] += g;
                    for (int ky = 0; ky < c->KH; ky++)
                        for (int kx = 0; kx < c->KW; kx++) {
                            int y = oy * c->stride + ky - c->pad, x = ox * c->stride + kx - c->pad;
                            if (y < 0 || y >= H || x < 0 || x >= W) continue;
                            for (int ci = 0; ci < c->C; ci++) {
                                size_t ii = (((size_t)n * H + y) * W + x) * c->C + ci;
                                size_t wi = (((size_t)ky * c->KW + kx) * c->C + ci) * c->OC + o;
                                if (din) din[ii] += g * w[wi];
                                if (dw) dw[wi] += g * in[ii];
                            }
                        }
                }
}

/* group norm, by the definition: the statistics of each (image, group), then each value */
static void gn_stats(const double *x, int n, int H, int W, int C, int cg, int g, double eps,
                     double *mu, double *rstd)
{
    double s = 0, s2 = 0, M = (double)H * W * cg;
    for (int p = 0; p < H * W; p++)
        for (int k = 0; k < cg; k++) s += x[((size_t)n * H * W + p) * C + g * cg + k];
    *mu = s / M;
    for (int p = 0; p < H * W; p++)
        for (int k = 0; k < cg; k++) {
            double d = x[((size_t)n * H * W + p) * C + g * cg + k] - *mu;
            s2 += d * d;
        }
    *rstd = 1.0 / sqrt(s2 / M + eps);
}

void sdc__enc_ref_groupnorm_forward(const double *x, int N, int H, int W, int C, int G,
                                    const double *gamma, const double *beta, double eps, double *y)
{
    int cg = C / G;
    for (int n = 0; n < N; n++)
        for (int g = 0; g < G; g++) {
            double mu, rstd;
            gn_stats(x, n, H, W, C, cg, g, eps, &mu, &rstd);
            for (int p = 0; p < H * W; p++)
                for (int k = 0; k < cg; k++) {
                    int c = g * cg + k;
                    size_t i = ((size_t)n * H * W + p) * C + c;
                    y[i] = (x[i] - mu) * rstd * gamma[c] + beta[c];
                }
        }
}

void sdc__enc_ref_groupnorm_backward(const double *x, int N, int H, int W, int C, int G,
                                     const double *gamma, double eps, const double *dy,
                                     double *dx, double *dgamma, double *dbeta)
{
    int cg = C / G;
    double M = (double)H * W * cg;
    for (int n = 0; n < N; n++)
        for (int g = 0; g < G; g++) {
            double mu, rstd, sd = 0, sdx = 0;
            gn_stats(x, n, H, W, C, cg, g, eps, &mu, &rstd);
            for (int p = 0; p < H * W; p++)
                for (int k = 0; k < cg; k++) {
                    int c = g * cg + k;
                    size_t i = ((size_t)n * H * W + p) * C + c;
                    double xh = (x[i] - mu) * rstd, d = dy[i] * gamma[c];
                    sd += d;
                    sdx += d * xh;
                    if (dgamma) dgamma[c] += dy[i] * xh;
                    if (dbeta) dbeta[c] += dy[i];
                }
            for (int p = 0; p < H * W && dx; p++)
                for (int k = 0; k < cg; k++) {
                    int c = g * cg + k;
                    size_t i = ((size_t)n * H * W + p) * C + c;
                    double xh = (x[i] - mu) * rstd, d = dy[i] * gamma[c];
                    dx[i] += rstd / M * (M * d - sd - xh * sdx);
                }
        }
}

/* max pooling, by the definition: each window's first largest value over the pixels it covers */
static size_t ref_argmax(const double *x, int H, int W, int C, int K, int stride, int pad,
                         int n, int oy, int ox, int c)
{
    size_t best = 0;
    int found = 0;
    for (int ky = 0; ky < K; ky++)
        for (int kx = 0; kx < K; kx++) {
            int y = oy * stride + ky - pad, xx = ox * stride + kx - pad;
            if (y < 0 || y >= H || xx < 0 || xx >= W) continue;
            size_t i = (((size_t)n * H + y) * W + xx) * C + c;
            if (!found || x[i] > x[best]) best = i, found = 1;
        }
    return best;
}

void sdc__enc_ref_maxpool_forward(const double *x, int N, int H, int W, int C, int K, int stride,
                                  int pad, double *y)
{
    int OH = (H + 2 * pad - K) / stride + 1, OW = (W + 2 * pad - K) / stride + 1;
    for (int n = 0; n < N; n++)
        for (int oy = 0; oy < OH; oy++)
            for (int ox = 0; ox < OW; ox++)
                for (int c = 0; c < C; c++)
                    y[(((size_t)n * OH + oy) * OW + ox) * C + c] =
                        x[ref_argmax(x, H, W, C, K, stride, pad, n, oy, ox, c)];
}

void sdc__enc_ref_maxpool_backward(const double *x, int N, int H, int W, int C, int K,
                                   int stride, int pad, const double *dy, double *dx)
{
    int OH = (H + 2 * pad - K) / stride + 1, OW = (W + 2 * pad - K) / stride + 1;
    for (int n = 0; n < N; n++)
        for (int oy = 0; oy < OH; oy++)
            for (int ox = 0; ox < OW; ox++)
                for (int c = 0; c < C; c++)
                    dx[ref_argmax(x, H, W, C, K, stride, pad, n, oy, ox, c)] +=
                        dy[(((size_t)n * OH + oy) * OW + ox) * C + c];
}

void sdc__enc_ref_avgpool_forward(const double *x, int N, int H, int W, int C, double *y)
{
    for (int n = 0; n < N; n++)
        for (int c = 0; c < C; c++) {
            double s = 0;
            for (int p = 0; p < H * W; p++) s += x[((size_t)n * H * W + p) * C + c];
            y[(size_t)n * C + c] = s / (H * W);
        }
}

void sdc__enc_ref_avgpool_backward(int N, int H, int W, int C, const double *dy, double *dx)
{
    for (int n = 0; n < N; n++)
        for (int p = 0; p < H * W; p++)
            for (int c = 0; c < C; c++)
                dx[((size_t)n * H * W + p) * C + c] += dy[(size_t)n * C + c] / (H * W);
}
