/* Internal to src/enc: the naive double references of the encoder's ops. */
#ifndef SDC__ENC_INTERNAL_H
#define SDC__ENC_INTERNAL_H

#include "sdc/enc.h"

/* The definitions, loop by loop, in double; same layouts and semantics as the float ops
 * (backward accumulates; NULL gradients are skipped). The shape must be valid. */
void sdc__enc_ref_conv2d_forward(const sdc_enc_conv2d *c, const double *in, int N, int H, int W,
                                 const double *w, const double *b, double *out);
void sdc__enc_ref_conv2d_backward(const sdc_enc_conv2d *c, const double *in, int N, int H,
                                  int W, const double *w, const double *dout, double *din,
                                  double *dw, double *db);

void sdc__enc_ref_groupnorm_forward(const double *x, int N, int H, int W, int C, int G,
                                    const double *gamma, const double *beta, double eps,
                                    double *y);
void sdc__enc_ref_groupnorm_backward(const double *x, int N, int H, int W, int C, int G,
                                     const double *gamma, double eps, const double *dy,
                                     double *dx, double *dgamma, double *dbeta);

void sdc__enc_ref_maxpool_forward(const double *x, int N, int H, int W, int C, int K, int stride,
                                  int pad, double *y);
void sdc__enc_ref_maxpool_backward(const double *x, int N, int H, int W, int C, int K,
                                   int stride, int pad, const double *dy, double *dx);
void sdc__enc_ref_avgpool_forward(const double *x, int N, int H, int W, int C, double *y);
void sdc__enc_ref_avgpool_backward(int N, int H, int W, int C, const double *dy, double *dx);

#endif
