/* Internal to the neural field: the batch workspace, the model's forward/backward over a batch,
 * and the naive double-precision references of every op (src/field/ref.c). */
#ifndef SDC__FIELD_INTERNAL_H
#define SDC__FIELD_INTERNAL_H

#include <stddef.h>
#include "sdc/field.h"

/* Activations of one batch of up to cap samples. act[i] [cap][dims[i+1]] is layer i's output
 * (after the ReLU for hidden layers; act[nlayers-1] [cap][1] is the prediction). train = 1 also
 * allocates the gradient ping-pong g[0], g[1] [cap][max dim] and the linear ops' scratch. */
typedef struct sdc__field_ws {
    size_t cap;
    int train;
    float *enc;                          /* [cap][E] the encoded inputs */
    float *act[SDC_FIELD_MAX_DEPTH + 1];
    float *g[2];
    float *scratch;
} sdc__field_ws;

sdc_status sdc__field_ws_init(sdc__field_ws *ws, const sdc_field *f, size_t cap, int train);
void sdc__field_ws_free(sdc__field_ws *ws);

/* Forward of n <= cap samples whose encoding is in ws->enc; the prediction is ws->act[nl-1]. */
void sdc__field_forward(const sdc_field *f, sdc__field_ws *ws, size_t n, int threads);
/* Backward of the last forward: dpred [n] is dL/dprediction; accumulates into grads (the flat
 * parameter layout). ws must be a training workspace. */
void sdc__field_backward(const sdc_field *f, sdc__field_ws *ws, const float *dpred,
                         float *grads, size_t n, int threads);

/* ---- References (double; same layouts and semantics as the float ops) ----------------- */
void sdc__field_ref_encode_forward(double *out, const double *pos, size_t n, int bands);
void sdc__field_ref_encode_backward(double *dpos, const double *dout, const double *pos,
                                    size_t n, int bands);
void sdc__field_ref_linear_forward(double *out, const double *in, const double *w,
                                   const double *b, size_t n, int C, int OC);
void sdc__field_ref_linear_backward(double *din, double *dw, double *db, const double *dout,
                                    const double *in, const double *w, size_t n, int C, int OC);
void sdc__field_ref_relu_forward(double *out, const double *in, size_t m);
void sdc__field_ref_relu_backward(double *dx, const double *dy, const double *y, size_t m);
double sdc__field_ref_loss_forward(const double *pred, const double *target, size_t n,
                                   double delta);
void sdc__field_ref_loss_backward(double *dpred, const double *pred, const double *target,
                                  size_t n, double delta, double scale);
/* The whole network at n positions: params in the flat layout (double), out [n]. */
void sdc__field_ref_net_forward(double *out, const sdc_field *f, const double *params,
                                const double *pos, size_t n);

#endif
