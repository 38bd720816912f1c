/* Internal to the neural core: the gathered GEMM and the dense double-precision reference. */
#ifndef SDC__NN_INTERNAL_H
#define SDC__NN_INTERNAL_H

#include <stddef.h>
#include <math.h>
#include <stdint.h>
#include "sdc/nn.h"
#include "core/checksum.h"
#include "core/rng.h"
#include "core/gemm.h"

/* Fused forward of one layer: out = act(conv(in, w) + b) (3^3 from level l-1 to l, or 1^3
 * over n sites), the same bits as the separate conv, bias and activation ops. */
void sdc__conv3_forward_fused(float *out, const float *in, const float *w, const sdc__epi *epi,
                              const sdc_nn_plan *plan, int l, int C, int OC, int threads);
void sdc__conv1_forward_fused(float *out, const float *in, const float *w, const sdc__epi *epi,
                              size_t n, int C, int OC, int threads);

/* A chain of nl 1^3 layers over n sites fused into one pass per block of sites: layer i maps
 * ch[i] -> ch[i+1] channels with weight w[i] [ch[i]][ch[i+1]] and epilogue epi[i]; its output
 * goes to outs[i] [n][ch[i+1]] or, when outs[i] is NULL (i < nl-1), stays in a per-block
 * scratch. outs[nl-1] must not be NULL; no out may alias in. Same bits as nl separate
 * sdc__conv1_forward_fused calls. SDC_ERR_NOMEM if the scratch cannot be allocated. */
sdc_status sdc__conv1_chain_forward(float *const *outs, const float *in, const float *const *w,
                                   const sdc__epi *epi, const int *ch, int nl, size_t n,
                                   int threads);


/* ---- Dense reference (double, channels-last, x slowest). -------------------------------
 * A dense volume of X*Y*Z sites with C channels is [X][Y][Z][C]. */

/* Valid conv with kernel ks (1 or 3): out [X-ks+1][Y-ks+1][Z-ks+1][OC], in [X][Y][Z][C],
 * w [ks^3][C][OC] (the sparse layout). No bias. */
void sdc__ref_conv_forward(double *out, const double *in, const double *w, size_t X, size_t Y,
                           size_t Z, int C, int OC, int ks);
void sdc__ref_conv_backward(double *din, double *dw, const double *dout, const double *in,
                            const double *w, size_t X, size_t Y, size_t Z, int C, int OC,
                            int ks);

/* The whole network, densely, in double: the input padded by K nodes, every layer valid.
 * params in the model's flat layout (double). out [nx][ny][nz][OC_last] (NDC's output volume:
 * voxel (i,j,k) = cell (i,j,k); the last voxel per axis is outside the grid's cells).
 * The reference keeps every activation in `ref` for backward. */
typedef struct sdc__ref_net {
    sdc_nn_config cfg;
    size_t nx, ny, nz;
    size_t dim[SDC_NN_MAX_LAYERS + 1][3]; /* dims of the input (0) and of each layer's output */
    double *x;                            /* padded, clipped input */
    double *pre[SDC_NN_MAX_LAYERS];       /* conv + bias */
    double *act[SDC_NN_MAX_LAYERS];       /* after activation / head */
} sdc__ref_net;

int sdc__ref_net_forward(sdc__ref_net *r, const sdc_nn_config *cfg, const size_t *w_off,
                         const size_t *b_off, const double *params, const double *values,
                         size_t nx, size_t ny, size_t nz, double scale);
/* dout [nx][ny][nz][OC_last]; accumulates into dparams and dvalues (may be NULL). */
int sdc__ref_net_backward(sdc__ref_net *r, const size_t *w_off, const size_t *b_off,
                          const double *params, const double *dout, double *dparams,
                          double *dvalues, double scale, const double *values);
void sdc__ref_net_free(sdc__ref_net *r);

#endif
