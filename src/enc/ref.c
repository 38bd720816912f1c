/* Naive double references of the encoder's ops (enc_internal.h). */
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
