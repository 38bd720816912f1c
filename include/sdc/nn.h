/* sdc/nn.h - the neural core: a sparse 3D CNN (NDC's "CNN_3d_rec7") evaluated only where it is
 * needed, with forward and backward passes, Adam, and model files.
 *
 * Network. A model is a chain of conv3d layers with kernel 3^3 (valid, no padding) or 1^3, each
 * followed by a bias and LeakyReLU, except the last, which is followed by the head: linear (NDC)
 * or the scaled sigmoid offset = sigmoid(head_scale * x) (SDC; see docs/nn.md for the choice).
 * sdc_nn_config_ndc() gives NDC's network: 1 -> 64 (3^3) -> 64 (3^3) -> 64 (3^3) -> 64 (1^3)
 * -> 64 (1^3) -> 3 (1^3), 231,619 parameters.
 *
 * Index convention (REFERENCE.md). The input is a grid of nx*ny*nz SDF nodes. Preprocessing
 * multiplies the SDF by `scale` (cell units: scale = N = n-1 for NDC's [-0.5,0.5]^3 grids, in
 * general 1/spacing), pads K nodes per side (K = number of 3^3 layers, 3 for NDC) with
 * +pad_value or -pad_value by the sign of node (0,0,0) (negative: -pad_value), and clips to
 * [-input_clip, input_clip]. The output at cell (i,j,k) (the cell spanning nodes i..i+1) depends
 * on nodes i-K..i+K per axis: exactly NDC's dense output voxel (i,j,k).
 *
 * Sparse evaluation. Features live channels-last on sorted sets of integer sites, one set per
 * "level": level K holds the requested output cells, level l-1 is level l dilated by one site in
 * each axis (the 3^3 neighbourhood), level 0 holds input nodes. A 3^3 layer maps level l-1 to
 * level l; a 1^3 layer stays on its level. Because every output depends only on its window, the
 * sparse result equals the dense network's output at those cells (to float rounding).
 *
 * Layouts. Sites are sorted by (i, j, k), i slowest. Features of a level with C channels are
 * [n][C]. A 3^3 weight is [27][C][OC] with kernel offset o = (a*3 + b)*3 + e for the PyTorch
 * kernel index (a, b, e) along (x, y, z) (PyTorch's Conv3d weight is [OC][C][a][b][e]); a 1^3
 * weight is [C][OC]. Parameters, gradients and the two Adam moments are each one flat float
 * block with the layout: for each layer, weight then bias.
 *
 * Determinism: every op gives bitwise identical results for any thread count (each output is
 * computed by one thread in a fixed order; weight gradients are owned by rows of the weight).
 * The GEMM kernel (scalar or AVX2+FMA, chosen at run time by the CPU) can differ from the other
 * in the last bits; sdc_nn_kernel_name() says which one runs.
 *
 * Ops follow llm.c: x_forward writes its output (=), x_backward accumulates (+=) into the
 * gradients it is given (pass NULL for a gradient that is not wanted). Outputs come first,
 * then inputs and parameters, then sizes. Shapes are in the comments. */
#ifndef SDC_NN_H
#define SDC_NN_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/io.h"
#include "sdc/grid.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_NN_MAX_LAYERS 16
#define SDC_NN_MAX_CHANNELS 1024
/* Largest grid extent per axis the sparse sites accept (coordinates are packed in 21 bits). */
#define SDC_NN_MAX_EXTENT ((size_t)1 << 20)

typedef enum sdc_nn_head {
    SDC_NN_HEAD_LINEAR = 0,  /* the last layer's output as is (NDC) */
    SDC_NN_HEAD_SIGMOID = 1, /* sigmoid(head_scale * x), in (0, 1) (SDC) */
    SDC_NN_HEAD_RESIDUAL = 2 /* the last layer's output as is here; the mesher turns it into
                              * offset = sigmoid(logit(base) + head_scale * x), a correction of
                              * the cell's clamped QEF point `base` (SDC; sdc/sdcmesh.h) */
} sdc_nn_head;

/* Architecture and fixed hyper-parameters; stored in model files. */
typedef struct sdc_nn_config {
    int nlayers;                        /* 1..SDC_NN_MAX_LAYERS */
    int kernel[SDC_NN_MAX_LAYERS];      /* 3 or 1 */
    int channels[SDC_NN_MAX_LAYERS + 1]; /* channels[0] = 1 (the SDF); layer i maps
                                           channels[i] -> channels[i+1] */
    float leaky_slope;   /* LeakyReLU negative slope after every layer but the last (0.01) */
    sdc_nn_head head;
    float head_scale;    /* sigmoid head: offset = sigmoid(head_scale * x); 10 by default */
    float input_clip;    /* preprocessed input clipped to [-input_clip, input_clip] (2) */
    float pad_value;     /* padding value before clipping (10) */
} sdc_nn_config;

/* NDC's CNN_3d_rec7 with `width` hidden channels (64 for NDC), 3 outputs, the given head
 * (head_scale 10, leaky 0.01, clip 2, pad 10). */
void sdc_nn_config_ndc(sdc_nn_config *cfg, int width, sdc_nn_head head);
/* SDC_OK if cfg is well formed (ranges above, channels[0] == 1, finite positive scales). */
sdc_status sdc_nn_config_check(const sdc_nn_config *cfg);
/* Number of 3^3 layers (the padding K and the number of levels above 0). */
int sdc_nn_config_conv3_count(const sdc_nn_config *cfg);
/* Number of parameters (0 for an invalid config). */
size_t sdc_nn_config_param_count(const sdc_nn_config *cfg);

/* ---- Sparse sites ---------------------------------------------------------------------- */

/* The site sets of one evaluation. Level l = 0..nlevels-1; level nlevels-1 = output cells. */
typedef struct sdc_nn_plan {
    int nlevels;           /* K + 1 */
    size_t nx, ny, nz;     /* the grid's node counts */
    size_t n[SDC_NN_MAX_LAYERS + 1];       /* sites per level */
    int32_t *coords[SDC_NN_MAX_LAYERS + 1]; /* n[l]*3 site coordinates, sorted (i slowest);
                                              level 0: node coordinates, -K..n-1+K */
    /* For l >= 1: n[l]*9 indices into level l-1. Entry (a*3+b) of site s is the index of the
     * site at s + (a-1, b-1, -1); its z-neighbours +0, +1 follow it consecutively. */
    uint32_t *nbr[SDC_NN_MAX_LAYERS + 1];
    /* Only for plans built for training, l < K: n[l]*27 indices into level l+1, entry o of site
     * t is the site at t - (a-1, b-1, e-1), or UINT32_MAX if that site is not in level l+1. */
    uint32_t *inv[SDC_NN_MAX_LAYERS + 1];
} sdc_nn_plan;

/* Builds the plan for the given output cells (ncells*3 cell coordinates, each cell (i,j,k)
 * with i <= nx-2 etc.; any order, duplicates allowed: the plan's outputs are the sorted,
 * de-duplicated cells, plan->coords[K]). nconv3 = K. for_training also builds the inverse maps
 * that backward needs. ncells may be 0. On failure *plan is zeroed. Free with sdc_nn_plan_free. */
sdc_status sdc_nn_plan_build(sdc_nn_plan *plan, int nconv3, size_t nx, size_t ny, size_t nz,
                             const uint32_t *cells, size_t ncells, int for_training,
                             int threads);
void sdc_nn_plan_free(sdc_nn_plan *plan);

/* The cells of g whose 8 corners are not all on the same side of 0 (inside: value < 0), sorted
 * (i slowest); the same cells as sdc_dual_build at level 0. *cells (ncells*3, malloc'ed, the
 * caller frees it) is NULL when there are none. */
sdc_status sdc_nn_surface_cells(const sdc_grid *g, uint32_t **cells, size_t *ncells);

/* ---- Ops (sparse, float). Sizes are sites (n), channels (C, OC). ------------------------- */

/* Preprocessing. x[t] for level-0 site t at node p: clip(scale * values[p]) inside the grid,
 * clip(+-pad) outside (sign of values[0]). Backward: dvalues[p] += dx[t] * scale where the
 * clip is not active (|scale*v| <= clip); padding nodes get nothing. */
void sdc_nn_input_forward(float *x, const sdc_grid *g, const sdc_nn_plan *plan, float scale,
                          float clip, float pad, int threads);
void sdc_nn_input_backward(float *dvalues, const float *dx, const sdc_grid *g,
                           const sdc_nn_plan *plan, float scale, float clip, int threads);

/* 3^3 valid conv from level l-1 to level l (no bias): out[s][oc] = sum_o,c
 * in[nbr(s,o)][c] * w[o][c][oc]. out [n_l][OC], in [n_{l-1}][C], w [27][C][OC].
 * Backward: dw += ..., din += ... (din [n_{l-1}][C] needs plan->inv[l-1]). The backward ops
 * allocate scratch (a transposed weight copy, gather panels): SDC_ERR_NOMEM if that fails. */
void sdc_nn_conv3_forward(float *out, const float *in, const float *w, const sdc_nn_plan *plan,
                          int l, int C, int OC, int threads);
sdc_status sdc_nn_conv3_backward(float *din, float *dw, const float *dout, const float *in,
                           const float *w, const sdc_nn_plan *plan, int l, int C, int OC,
                           int threads);
/* 1^3 conv: out[s][oc] = sum_c in[s][c] w[c][oc]; out [n][OC], in [n][C], w [C][OC]. */
void sdc_nn_conv1_forward(float *out, const float *in, const float *w, size_t n, int C, int OC,
                          int threads);
sdc_status sdc_nn_conv1_backward(float *din, float *dw, const float *dout, const float *in,
                           const float *w, size_t n, int C, int OC, int threads);
/* out[s][c] += b[c] (in place); backward db[c] += sum_s dout[s][c]. x [n][C]. */
void sdc_nn_bias_forward(float *x, const float *b, size_t n, int C, int threads);
void sdc_nn_bias_backward(float *db, const float *dout, size_t n, int C, int threads);
/* y = x > 0 ? x : slope*x over m values (out may alias in). Backward from the output y (same
 * sign as x): dx += dy * (y > 0 ? 1 : slope); with dx == dy the gradient is transformed in
 * place instead (dx = dy * (y > 0 ? 1 : slope)), which is what the model does. */
void sdc_nn_leaky_forward(float *out, const float *in, size_t m, float slope, int threads);
void sdc_nn_leaky_backward(float *dx, const float *dy, const float *y, size_t m, float slope,
                           int threads);
/* y = sigmoid(scale*x); backward dx += dy * scale * y * (1 - y). m values. */
void sdc_nn_sigmoid_forward(float *y, const float *x, size_t m, float scale, int threads);
void sdc_nn_sigmoid_backward(float *dx, const float *dy, const float *y, size_t m, float scale,
                             int threads);

/* "avx2+fma" or "scalar": the GEMM kernel this CPU runs. */
const char *sdc_nn_kernel_name(void);

/* ---- Model -------------------------------------------------------------------------------- */

typedef struct sdc_nn_model {
    sdc_nn_config cfg;
    size_t nparams;
    size_t w_off[SDC_NN_MAX_LAYERS], b_off[SDC_NN_MAX_LAYERS]; /* offsets in the flat blocks */
    float *params;   /* nparams, always allocated */
    float *grads;    /* nparams or NULL: sdc_nn_model_alloc_train allocates grads, m, v */
    float *m, *v;    /* Adam moments, same layout */
    long long step;  /* Adam steps taken (bias correction uses step) */
} sdc_nn_model;

/* Allocates a model for cfg with parameters zeroed (no training buffers). *m zeroed on failure.
 * Free with sdc_nn_model_free. */
sdc_status sdc_nn_model_init(sdc_nn_model *m, const sdc_nn_config *cfg);
void sdc_nn_model_free(sdc_nn_model *m);
/* Allocates (zeroed) grads, m and v if missing. */
sdc_status sdc_nn_model_alloc_train(sdc_nn_model *m);
/* PyTorch's default Conv3d init: weights and biases uniform in +-1/sqrt(fan_in), fan_in =
 * C*k^3, drawn from PCG32 (O'Neill's pcg32, XSH-RR, 64-bit state) seeded with `seed`, in flat
 * block order. Same seed, same parameters on every machine. */
void sdc_nn_model_init_params(sdc_nn_model *m, uint64_t seed);
/* grads = 0 (one memset). */
void sdc_nn_model_zero_grad(sdc_nn_model *m);

typedef struct sdc_nn_adam {
    float beta1, beta2, eps, weight_decay; /* 0.9, 0.999, 1e-8, 0 (L2 added to the gradient) */
} sdc_nn_adam;
void sdc_nn_adam_default(sdc_nn_adam *opt);
/* One Adam step with learning rate lr (PyTorch's torch.optim.Adam update, bias-corrected with
 * step+1); increments m->step. Needs training buffers (SDC_ERR_INVALID otherwise). */
sdc_status sdc_nn_adam_step(sdc_nn_model *m, const sdc_nn_adam *opt, float lr);
/* Step schedule: base * factor^floor(epoch / every) (NDC: base 1e-4, factor 0.5, every 100).
 * every <= 0 means constant. */
float sdc_nn_lr_step(float base, long epoch, long every, float factor);
/* Cosine schedule: lr_min + (base - lr_min) (1 + cos(pi step / steps)) / 2 for step in
 * [0, steps], lr_min after; base for steps <= 0. */
double sdc_nn_lr_cosine(double base, double lr_min, long long step, long long steps);

/* Activations and scratch of one evaluation. train = 1 keeps every layer's output for backward;
 * train = 0 (inference) keeps two level-sized buffers only, so memory follows the largest
 * level, not the number of layers. */
typedef struct sdc_nn_ws {
    int train;
    size_t cap[SDC_NN_MAX_LAYERS + 1]; /* floats per activation buffer */
    float *x;                          /* level-0 inputs [n0] */
    float *act[SDC_NN_MAX_LAYERS];     /* layer outputs (after LeakyReLU / head) */
    float *buf[2];                     /* inference ping-pong / training gradient ping-pong */
    float *dx;                         /* gradient w.r.t. x [n0] (training) */
    size_t xcap, bufcap;               /* floats allocated in x and in each buf */
} sdc_nn_ws;

sdc_status sdc_nn_ws_init(sdc_nn_ws *ws, const sdc_nn_model *m, const sdc_nn_plan *plan,
                          int train);
void sdc_nn_ws_free(sdc_nn_ws *ws);
/* Makes an inference workspace fit plan: a zeroed ws is initialised (sdc_nn_ws_init, train =
 * 0); one that already fits is left as it is; a smaller one has its buffers replaced by ones of
 * this plan's sizes. So one workspace serves a sequence of plans (the tiles of one grid) with
 * the memory of the largest and the page faults of it alone. SDC_ERR_INVALID for a training
 * workspace; on SDC_ERR_NOMEM / SDC_ERR_RANGE the workspace is freed (zeroed). */
sdc_status sdc_nn_ws_reserve(sdc_nn_ws *ws, const sdc_nn_model *m, const sdc_nn_plan *plan);
/* Bytes sdc_nn_ws_init would allocate (0 on overflow). */
size_t sdc_nn_ws_bytes(const sdc_nn_model *m, const sdc_nn_plan *plan, int train);

/* Forward pass at the plan's output cells. out [n_K][OC_last] (may be NULL: then read
 * ws->act[nlayers-1] in training mode). The plan must come from the same grid size and
 * m's number of 3^3 layers; a training workspace must be the plan's own (sdc_nn_ws_init), an
 * inference one may be larger (sdc_nn_ws_reserve). A site's outputs depend only on the grid
 * values around it, never on which other sites the plan holds: a plan over a subset of the
 * cells gives those cells' rows of the full plan bit for bit. */
sdc_status sdc_nn_forward(const sdc_nn_model *m, const sdc_nn_plan *plan, sdc_nn_ws *ws,
                          const sdc_grid *g, float scale, float *out, int threads);
/* Backward of the last sdc_nn_forward (ws in training mode, plan built for training): dout
 * [n_K][OC_last] is the loss gradient w.r.t. the outputs. Accumulates into m->grads and, when
 * dvalues (nx*ny*nz, the grid's layout) is not NULL, into the gradient w.r.t. the SDF values. */
sdc_status sdc_nn_backward(sdc_nn_model *m, const sdc_nn_plan *plan, sdc_nn_ws *ws,
                           const sdc_grid *g, float scale, const float *dout, float *dvalues,
                           int threads);

/* Scale that puts g's SDF into cell units: 1/spacing when the spacing is the same on all axes
 * (within 1e-6 relative); otherwise 1/(mean spacing). */
float sdc_nn_grid_scale(const sdc_grid *g);

/* ---- Model files (docs/model-format.md) -------------------------------------------------- */

/* Writes cfg + parameters, plus step, m and v when with_optimizer (and m has them). */
sdc_status sdc_nn_model_write_sink(const sdc_nn_model *m, int with_optimizer, sdc_sink *sink);
sdc_status sdc_nn_model_write(const sdc_nn_model *m, int with_optimizer, const char *path,
                              sdc_diag *diag);
/* Reads a model; safe for untrusted input (sizes are validated against the input before any
 * allocation; the CRC32 is checked). With optimiser state present, grads, m and v are
 * allocated (grads zeroed). On failure *m is zeroed and diag says why. */
sdc_status sdc_nn_model_read_mem(sdc_nn_model *m, const void *data, size_t size,
                                 sdc_diag *diag);
sdc_status sdc_nn_model_read(sdc_nn_model *m, const char *path, sdc_diag *diag);

/* ---- Built-in models ----------------------------------------------------------------------
 * The library carries the model files of the source tree's models/ folder, embedded at build
 * time (tools/embed/bin2c.c), under their base names:
 *   "sdc-default"  the default SDC model (sigmoid head), used by `sdc mesh` when no --model is
 *                  given; its training command, configuration and log: docs/default-model.md
 *   "ndc-default"  the supervised NDC baseline (linear head), when this build ships one.
 * sdc_nn_model_builtin reads one by name exactly as sdc_nn_model_read_mem reads a file (so the
 * same validation and CRC check apply; the result is owned by the caller: sdc_nn_model_free).
 * Errors: SDC_ERR_INVALID (NULL, or no built-in model of that name; diag lists those there
 * are), SDC_ERR_NOMEM, and SDC_ERR_FORMAT should the embedded bytes be corrupt. */
sdc_status sdc_nn_model_builtin(sdc_nn_model *m, const char *name, sdc_diag *diag);
/* Number of built-in models, and the name of the i-th (NULL for i >= the count). */
size_t sdc_nn_builtin_count(void);
const char *sdc_nn_builtin_name(size_t i);

#ifdef __cplusplus
}
#endif
#endif
