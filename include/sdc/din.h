/* sdc/din.h - a deep implicit network (DIN): a latent-conditioned SDF decoder trained as an
 * auto-decoder (DeepSDF, Park et al. 2019), with Curriculum DeepSDF's schedule (Duan et al.
 * 2020) as options. It is the network f_theta(lambda, p) of the SDC paper's Sec. 3.2, whose
 * L_SDF this module implements; L_SDR (the SDC-mesh regulariser) builds on it later.
 *
 * Network. One latent code z (L floats) per training shape, a point p (3 floats, the grid frame
 * of sdc_sdf_normalize: shapes inside [-0.5, 0.5]^3). The input is x0 = [z, p] (L + 3 values, z
 * first). depth hidden layers of width units with ReLU, then a linear output layer to one value,
 * optionally squashed by tanh: nl = depth + 1 linear layers. The skip layer s (1..depth) takes
 * [h_{s-1}, x0] (W + L + 3 values, h first) as its input: the input re-enters the middle of the
 * network. (DeepSDF instead narrows layer s-1 to W - L - 3 units so the concatenation is W wide;
 * we append, so any W works, at (L + 3) * W more weights.) With weight normalisation each
 * layer's weight is W[c][o] = g[o] v[c][o] / ||v[:, o]|| (Salimans & Kingma 2016: a direction
 * per output unit and its length), learnt as v and g.
 *
 * DeepSDF's decoder, for reference: 8 hidden layers of 512 (depth 8, width 512), ReLU, weight
 * normalisation, dropout 0.2 (not implemented here), the input re-concatenated at the 4th
 * layer's input (skip 4), a tanh output, latent size 256. Its loss is the L1 distance of the
 * clamped values, |clamp(f, delta) - clamp(s, delta)|, clamp(v, d) = min(max(v, -d), d), with
 * delta = 0.1 (in its unit-sphere frame), plus a zero-mean Gaussian prior on the codes,
 * (1 / sigma^2) ||z||^2 with sigma = 0.01 in the paper. Training uses Adam, 5e-4 for the
 * decoder and 1e-3 for the codes, both halved every 500 epochs; a batch is 64 shapes x 16384
 * points. Curriculum DeepSDF keeps that network and changes the loss over training: the clamp
 * delta shrinks in stages (e.g. 0.025 -> 0.01 -> 0.0025), and each L1 error is weighted by
 * (1 + eps sgn(s) sgn(s - f)), eps growing in stages (0 -> 0.1 -> 0.2 -> 0.5), which weights up
 * the samples the network places on the wrong side of the target towards the surface; it also
 * grows the network layer by layer (not implemented here). Defaults here are those values,
 * scaled to a CPU (sdc_din_config_default, sdc_din_train_options_default).
 *
 * Layouts. A batch of n points: points [n][3], shape indices [n] (uint32, into the codes),
 * outputs [n]. Codes [S][L], S shapes. A weight is [C][OC] (in-channels slowest), as in
 * sdc/field.h. Parameters are one flat float block: per layer, v (or W) [C][OC], then g [OC]
 * with weight normalisation, then b [OC] (sdc_din_model's w_off, g_off, b_off); gradients and
 * the Adam moments use the same layout, and the codes a second block of their own.
 *
 * Ops follow sdc/field.h (whose linear and ReLU ops they call): x_forward writes (=),
 * x_backward accumulates (+=) into the gradients it is given (NULL: not wanted). Every result
 * is bitwise identical for any thread count: rows of a batch are owned by one thread each,
 * weight gradients are owned by rows of the weight and summed over the points in order, code
 * gradients are summed over the points in order by one thread. The float kernels sit beside
 * naive double references (src/din/ref.c); tests/test_din.c compares them and checks every
 * gradient by finite differences. docs/din.md has the formats, options and timings. */
#ifndef SDC_DIN_H
#define SDC_DIN_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/io.h"
#include "sdc/grid.h"
#include "sdc/mesh.h"
#include "sdc/sdf.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_DIN_MAX_DEPTH 16     /* hidden layers */
#define SDC_DIN_MAX_WIDTH 2048
#define SDC_DIN_MAX_LATENT 1024
#define SDC_DIN_MAX_SHAPES (1u << 24)

typedef struct sdc_din_config {
    int latent;      /* L, 0..SDC_DIN_MAX_LATENT (0: no code, one shape) */
    int width;       /* W, 1..SDC_DIN_MAX_WIDTH */
    int depth;       /* hidden layers, 2..SDC_DIN_MAX_DEPTH */
    int skip;        /* linear layer (1..depth) whose input is [h, z, p]; 0: none */
    int weight_norm; /* 1: W = g v / ||v|| per output unit; 0: plain weights */
    int tanh_out;    /* 1: f = tanh(last linear layer); 0: f = the linear output */
} sdc_din_config;

/* latent 64, width 256, depth 5, skip 3, weight_norm 1, tanh_out 1 (DeepSDF's structure at
 * the minimum size; DeepSDF itself: 256, 512, 8, 4). */
void sdc_din_config_default(sdc_din_config *cfg);
/* SDC_OK if every field is in range, else SDC_ERR_INVALID. */
sdc_status sdc_din_config_check(const sdc_din_config *cfg);
/* Number of decoder parameters (0 for an invalid config). */
size_t sdc_din_param_count(const sdc_din_config *cfg);

typedef struct sdc_din_model {
    sdc_din_config cfg;
    int nlayers;                               /* depth + 1 */
    int in_dim[SDC_DIN_MAX_DEPTH + 1];         /* C of layer i */
    int out_dim[SDC_DIN_MAX_DEPTH + 1];        /* OC of layer i (W, ..., W, 1) */
    size_t nparams;
    size_t w_off[SDC_DIN_MAX_DEPTH + 1];       /* v (weight_norm) or W, [C][OC] */
    size_t g_off[SDC_DIN_MAX_DEPTH + 1];       /* g [OC] (weight_norm only, else unused) */
    size_t b_off[SDC_DIN_MAX_DEPTH + 1];       /* b [OC] */
    float *params;                             /* nparams, owned */
    size_t nshapes;                            /* S (may be 0) */
    float *codes;                              /* [S][L], owned (NULL when S * L == 0) */
} sdc_din_model;

/* Allocates a model for cfg and nshapes codes, all zero. On failure *m is zeroed
 * (SDC_ERR_INVALID for a bad config or nshapes > SDC_DIN_MAX_SHAPES, SDC_ERR_NOMEM). Free
 * with sdc_din_free (safe on a zeroed model). */
sdc_status sdc_din_init(sdc_din_model *m, const sdc_din_config *cfg, size_t nshapes);
void sdc_din_free(sdc_din_model *m);
/* Seeded, deterministic initialisation (PCG32, sdc core): per layer, v (or W) and b uniform in
 * +-1/sqrt(C) (PyTorch's nn.Linear default), but the output layer's weights in +-0.01/sqrt(C)
 * and its bias 0, so f starts near 0 inside the clamp (an output beyond +-delta gets no
 * gradient at all: the clamp is flat there; measured: a 4 x 64 decoder with PyTorch's scale
 * started at f = 0.075..0.10 everywhere and never moved), and, with weight normalisation, g = ||v[:, o]|| so the
 * effective weights start as the plain ones; codes N(0, code_std^2) (DeepSDF: 1/sqrt(L);
 * code_std <= 0 means that). */
void sdc_din_init_params(sdc_din_model *m, uint64_t seed, double code_std);

/* ---- Ops ------------------------------------------------------------------------------------ */

/* Weight normalisation: w [C][OC] = g[o] v[c][o] / ||v[:, o]|| (norm in double). Backward from
 * dw: with u = v / ||v|| per column, dg[o] += sum_c dw[c][o] u[c][o] and
 * dv[c][o] += (g[o] / ||v[:, o]||) (dw[c][o] - (dw[:, o] . u[:, o]) u[c][o]). A zero column
 * gives w = 0 and no gradient. */
void sdc_din_wnorm_forward(float *w, const float *v, const float *g, int C, int OC);
void sdc_din_wnorm_backward(float *dv, float *dg, const float *dw, const float *v,
                            const float *g, int C, int OC);

/* y = tanh(x) over m values (out may alias in). Backward from the output: dx += dy (1 - y^2);
 * dx may alias dy (then it is overwritten). */
void sdc_din_tanh_forward(float *out, const float *in, size_t m, int threads);
void sdc_din_tanh_backward(float *dx, const float *dy, const float *y, size_t m, int threads);

/* The batch workspace of the decoder (activations, effective weights, gradient buffers) for up
 * to cap points. train = 0 allows forward only; 1 also backward. */
typedef struct sdc_din_ws sdc_din_ws;
sdc_status sdc_din_ws_create(sdc_din_ws **ws, const sdc_din_model *m, size_t cap, int train);
void sdc_din_ws_free(sdc_din_ws *ws);

/* out [n] = f(codes[shape[s]], pts[s]) for n <= cap points (codes [.][L], shape [n]; both may
 * be NULL when L == 0). The caller keeps codes, shape and pts unchanged until the backward of
 * this forward. SDC_ERR_INVALID for NULL arguments, n > cap, or a model the workspace was not
 * made for (different config). */
sdc_status sdc_din_forward(const sdc_din_model *m, sdc_din_ws *ws, const float *codes,
                           const uint32_t *shape, const float *pts, size_t n, float *out,
                           int threads);
/* Backward of the last forward on ws: dout [n] = dLoss/df. Accumulates dparams [nparams],
 * dcodes [.][L] (row shape[s] += dL/dz for each point, in point order) and dpts [n][3]; each
 * may be NULL. SDC_ERR_INVALID for a forward-only workspace or n different from the
 * forward's. */
sdc_status sdc_din_backward(const sdc_din_model *m, sdc_din_ws *ws, const float *dout,
                            float *dparams, float *dcodes, float *dpts, size_t n, int threads);

/* ---- Losses --------------------------------------------------------------------------------- */

/* L_SDF with DeepSDF's clamp and CSDF's hard-sample weighting, the mean over n points of
 *   w_s |c(f_s) - c(t_s)|,  c(v) = min(max(v, -delta), delta) (delta <= 0: c(v) = v),
 *   w_s = 1 + eps sgn(t_s) sgn(t_s - f_s)   (eps = 0: plain clamped L1),
 * summed in double. Backward: dpred[s] += scale * w_s sgn(c(f) - c(t)) [|f| < delta] / n, w_s
 * held constant (it is piecewise constant), the subgradient 0 at a tie. */
double sdc_din_sdf_loss_forward(const float *pred, const float *target, size_t n, float delta,
                                float eps);
void sdc_din_sdf_loss_backward(float *dpred, const float *pred, const float *target, size_t n,
                               float delta, float eps, float scale);
/* The code prior over k codes of L floats: lambda * mean_j ||z_j||^2 (in double). Backward:
 * dz += scale * 2 lambda z / k. DeepSDF's per-shape (1 / sigma^2) ||z||^2 added to a sum over
 * K samples is lambda = 1 / (sigma^2 K) once the sum is made a mean. */
double sdc_din_prior_forward(const float *codes, size_t k, int L, float lambda);
void sdc_din_prior_backward(float *dcodes, const float *codes, size_t k, int L, float lambda,
                            float scale);

/* ---- Samples of a shape ------------------------------------------------------------------- */

/* Training points of one shape with their exact signed distances: n points, the first nneg
 * with a negative distance (inside), then the rest, each group in drawing order. */
typedef struct sdc_din_samples {
    size_t n, nneg;
    float *pts;    /* [n][3], grid frame; owned */
    float *sdf;    /* [n]; owned */
    sdc_sdf_transform xf; /* the mesh -> grid-frame transform they were drawn in */
} sdc_din_samples;

void sdc_din_samples_free(sdc_din_samples *s);

typedef struct sdc_din_sample_options {
    size_t count;       /* points (100000; DeepSDF ~500000, the SDC paper 400000) */
    double sigma[2];    /* near-surface noise stds, grid-frame units (0.025, 0.0079: DeepSDF's
                           variances 0.0025 and 0.00025 in its unit sphere, halved for our
                           radius-0.5 frame); a zero entry is skipped */
    double uniform;     /* share uniform in [-0.5, 0.5]^3 (0.06) */
    uint64_t seed;      /* (1) */
    int threads;        /* (1); results do not depend on it */
    double margin;      /* sdc_sdf_normalize's margin (SDC_SDF_DEFAULT_MARGIN) */
} sdc_din_sample_options;

void sdc_din_sample_options_default(sdc_din_sample_options *o);

/* Draws DeepSDF's recipe for mesh m (normalised by sdc_sdf_normalize with o->margin, or by xf
 * when xf != NULL): points of the surface (sdc_surface_sample) plus N(0, sigma_k^2 I) offsets,
 * the near points split evenly among the non-zero sigmas, and a share uniform in the box; their
 * targets are the exact signed distances of sdc_sdf_points (winding-number sign). *out is
 * initialised here (free it with sdc_din_samples_free). Errors (out zeroed, diag says why):
 * SDC_ERR_INVALID (bad options, an empty mesh, zero area), sdc_sdf_points' errors,
 * SDC_ERR_NOMEM. Same seed, same bytes for any thread count. */
sdc_status sdc_din_sample_mesh(const sdc_mesh *m, const sdc_sdf_transform *xf,
                               const sdc_din_sample_options *o, sdc_din_samples *out,
                               sdc_diag *diag);

/* The sample cache file (docs/din.md, "SDCDINSP" version 1): header, the transform, n records
 * of x y z s (float32), CRC-32. The reader is safe for untrusted input: the size is checked
 * against the header before anything is allocated, every value must be finite and the first
 * nneg distances negative, the rest not. Writers write atomically; on failure out is zeroed. */
sdc_status sdc_din_samples_write_sink(const sdc_din_samples *s, sdc_sink *sink);
sdc_status sdc_din_samples_write(const sdc_din_samples *s, const char *path, sdc_diag *diag);
sdc_status sdc_din_samples_read_mem(sdc_din_samples *out, const void *data, size_t size,
                                    sdc_diag *diag);
sdc_status sdc_din_samples_read(sdc_din_samples *out, const char *path, sdc_diag *diag);

/* ---- Model and checkpoint files ------------------------------------------------------------ */

/* Model file ("SDCDINMD" version 1, docs/din.md): the config, the parameters and the codes,
 * CRC-32. Reader safe for untrusted input (sizes against the real size before allocation,
 * values finite); on failure *m is zeroed. */
sdc_status sdc_din_model_write_sink(const sdc_din_model *m, sdc_sink *sink);
sdc_status sdc_din_model_write(const sdc_din_model *m, const char *path, sdc_diag *diag);
sdc_status sdc_din_model_read_mem(sdc_din_model *m, const void *data, size_t size,
                                  sdc_diag *diag);
sdc_status sdc_din_model_read(sdc_din_model *m, const char *path, sdc_diag *diag);

/* ---- Training (auto-decoder) -------------------------------------------------------------- */

#define SDC_DIN_MAX_STAGES 8

/* One curriculum stage: from epoch `epoch` on (until the next stage), the clamp and the
 * hard-sample weight. */
typedef struct sdc_din_stage {
    int epoch;
    float delta; /* clamp, grid-frame units; <= 0: no clamp */
    float eps;   /* hard-sample weight, in [0, 1] (so every weight 1 +- eps stays >= 0) */
} sdc_din_stage;

/* The regulariser a run adds from epoch reg_from on (the SDC paper trains CSDF plainly and adds
 * it for the last tenth of the epochs), to the first reg_shapes shapes of every step:
 *   SDC_DIN_REG_EIKONAL: IGR's unit-gradient term, mean over reg_points of the shape's drawn
 *     points of (|grad_p f| - 1)^2, the gradient by central differences of step reg_fd (six
 *     decoder evaluations per point; a documented finite-difference form of the second-order
 *     term, exact for the decoder's piecewise-linear ReLU parts up to O(reg_fd^2) from tanh);
 *   SDC_DIN_REG_MESH: L_SDR (sdc/sdr.h) of the shape's predicted grid at reg_res cells per axis
 *     over sdc_sdf_domain_ndc(reg_res), meshed by the frozen model reg_mesher (an SDC or NDC
 *     network), its gradient back into the decoder and the code at every node where it is not
 *     zero. L_SDR is in cell units of that grid.
 * Each adds reg_weight * (mean over the reg shapes) to the step's loss. */
typedef enum sdc_din_reg {
    SDC_DIN_REG_NONE = 0,
    SDC_DIN_REG_EIKONAL = 1,
    SDC_DIN_REG_MESH = 2
} sdc_din_reg;

/* Where the mesh regulariser is evaluated (the paper's sampling ablation): the regular grid
 * nodes near the extracted mesh (its best, and what the SDF grid already holds), points drawn by
 * area on the mesh (the term is then f(p)^2 and the points move with the mesh), or those points
 * moved along their triangle's normal by N(0, (reg_sigma cells)^2) (held fixed; the term is
 * (|f(p)| - d(p, M))^2). The two point variants take reg_points points per shape and one more
 * decoder pass at them. */
typedef enum sdc_din_sdr_sampling {
    SDC_DIN_SDR_GRID = 0,
    SDC_DIN_SDR_SURFACE = 1,
    SDC_DIN_SDR_NEAR = 2
} sdc_din_sdr_sampling;

struct sdc_nn_model;

typedef struct sdc_din_train_options {
    sdc_din_config cfg;   /* architecture (sdc_din_config_default) */
    int epochs;           /* passes over the shapes (200) */
    int shapes_per_batch; /* shapes per Adam step (8; DeepSDF 64) */
    int points_per_shape; /* points of each shape per step (2048; DeepSDF 16384), half inside
                             and half outside when the shape has both */
    int micro_batch;      /* points per forward/backward pass (4096): memory, not results */
    float lr_net;         /* Adam on the decoder (5e-4) */
    float lr_code;        /* Adam on the codes (1e-3) */
    int lr_halve_every;   /* both rates halve every this many epochs (0: never; DeepSDF 500) */
    float code_reg;       /* lambda of sdc_din_prior_forward over the batch's shapes (1e-4) */
    double code_std;      /* code init std (<= 0: 1/sqrt(L)) */
    int nstages;          /* curriculum stages used (1: delta 0.05, eps 0 -- DeepSDF's 0.1
                             in its unit sphere) */
    sdc_din_stage stage[SDC_DIN_MAX_STAGES]; /* epochs strictly increasing from 0 */
    uint64_t seed;        /* initialisation, shape order, point draws (1) */
    int threads;          /* OpenMP threads (1); results do not depend on it */
    /* the regulariser (see sdc_din_reg above; defaults: none, epoch 0, weight 1, 1 shape,
     * 32 cells, band 1.5 cells, 512 points, step 1e-3, grid nodes, sigma 0.5) */
    int reg;                          /* sdc_din_reg */
    int reg_from;                     /* first epoch with the regulariser (0..epochs) */
    float reg_weight;                 /* its weight (> 0) */
    int reg_shapes;                   /* shapes of each step regularised (>= 1) */
    int reg_res;                      /* mesh: cells per axis of the predicted grid (4..256) */
    double reg_band;                  /* mesh: L_SDR's band in cells */
    int reg_points;                   /* eikonal, and the mesh regulariser's point
                                         variants: points per regularised shape (>= 1) */
    int reg_sampling;                 /* mesh: sdc_din_sdr_sampling (grid) */
    float reg_sigma;                  /* mesh, near points: offset std in cells (0.5) */
    float reg_fd;                     /* eikonal: central-difference step, grid-frame units */
    struct sdc_nn_model *reg_mesher;  /* mesh: the frozen mesher (borrowed; its gradient
                                         buffers are used as scratch); the checkpoint's
                                         option CRC covers its parameters */
} sdc_din_train_options;

void sdc_din_train_options_default(sdc_din_train_options *o);
/* Sets CSDF's surface-accuracy and sample-difficulty curriculum over o->epochs: 5 stages at
 * 0, 1/5, 2/5, 3/5, 4/5 of the epochs with delta (grid-frame units, CSDF's values halved as
 * the sigmas) 0.05, 0.0125, 0.005, 0.00125, 0.00125 and eps 0, 0, 0.1, 0.2, 0.5. (CSDF's
 * stage boundaries are its own choice; these fractions are ours.) */
void sdc_din_curriculum_csdf(sdc_din_train_options *o);
/* SDC_OK, or SDC_ERR_INVALID with diag saying which option is bad. */
sdc_status sdc_din_train_options_check(const sdc_din_train_options *o, sdc_diag *diag);

/* An auto-decoder run over a fixed list of shapes' samples (borrowed: they must outlive it). */
typedef struct sdc_din_trainer sdc_din_trainer;

typedef struct sdc_din_epoch_stats {
    int epoch;         /* the epoch just run, 0-based */
    long long step;    /* Adam steps so far */
    double loss;       /* mean total loss of the epoch's steps */
    double sdf_loss;   /* mean L_SDF part */
    double reg_loss;   /* mean regulariser term, unweighted (0 when none was applied) */
    double lr_net, lr_code;
    float delta, eps;  /* the stage's */
} sdc_din_epoch_stats;

/* Creates a run: the model (S = nshapes codes) initialised from o->seed, Adam moments zero.
 * Every shape needs at least one sample. Errors: SDC_ERR_INVALID (options, no shapes, an
 * empty shape), SDC_ERR_NOMEM. */
sdc_status sdc_din_trainer_create(sdc_din_trainer **t, const sdc_din_train_options *o,
                                  const sdc_din_samples *shapes, size_t nshapes,
                                  sdc_diag *diag);
void sdc_din_trainer_free(sdc_din_trainer *t);
/* Runs the next epoch (shapes in a seeded order per epoch, batches of shapes_per_batch, point
 * draws seeded by epoch and batch, so a resumed run repeats an uninterrupted one bit for bit).
 * st may be NULL. SDC_ERR_NUMERIC if the loss becomes non-finite (the model is then
 * unspecified), SDC_ERR_RANGE when all o->epochs are done. */
sdc_status sdc_din_trainer_epoch(sdc_din_trainer *t, sdc_din_epoch_stats *st);
/* Epochs done so far. */
int sdc_din_trainer_epochs_done(const sdc_din_trainer *t);
/* The model being trained (owned by the trainer, valid until it is freed). */
const sdc_din_model *sdc_din_trainer_model(const sdc_din_trainer *t);

/* Checkpoint ("SDCDINCK" version 1): the model, both Adam moment blocks, the epoch and step
 * counters, the seed and a CRC-32 of the training options, CRC-32. Resuming needs a trainer
 * created with the same options (all but the thread count: the reader checks the config, the
 * seed, the shape count and the options' CRC) and the same samples (not checked). The
 * writer is atomic; the reader safe for untrusted input and, on failure, leaves t unchanged. */
sdc_status sdc_din_trainer_save_sink(const sdc_din_trainer *t, sdc_sink *sink);
sdc_status sdc_din_trainer_save(const sdc_din_trainer *t, const char *path, sdc_diag *diag);
sdc_status sdc_din_trainer_resume_mem(sdc_din_trainer *t, const void *data, size_t size,
                                      sdc_diag *diag);
sdc_status sdc_din_trainer_resume(sdc_din_trainer *t, const char *path, sdc_diag *diag);

/* ---- Inference ------------------------------------------------------------------------------ */

typedef struct sdc_din_infer_options {
    int iters;         /* Adam steps on the code (800, DeepSDF's) */
    int points;        /* samples per step (4096; DeepSDF 8000), half inside when possible */
    float lr;          /* (5e-3), divided by 10 after iters / 2 steps (DeepSDF's) */
    float delta;       /* clamp (0.05) */
    float code_reg;    /* prior lambda (1e-4) */
    double init_std;   /* initial code N(0, init_std^2) (0.01) */
    uint64_t seed;     /* (1) */
    int threads;       /* (1); results do not depend on it */
} sdc_din_infer_options;

void sdc_din_infer_options_default(sdc_din_infer_options *o);

/* Recovers the code of an unseen shape from its samples with the decoder frozen (CSDF's eq. 4,
 * DeepSDF's auto-decoding): z = argmin sum_s |c(f(z, p_s)) - c(s_s)| + lambda ||z||^2 by Adam
 * on z alone. code [L] is written. loss_out (may be NULL): the mean L_SDF of the last step.
 * Errors: SDC_ERR_INVALID (NULL, no samples, bad options, L == 0), SDC_ERR_NUMERIC (non-finite
 * loss), SDC_ERR_NOMEM. */
sdc_status sdc_din_infer_code(const sdc_din_model *m, const sdc_din_samples *s,
                              const sdc_din_infer_options *o, float *code, double *loss_out);

/* out [n] = f(code, pts[s]) for n points (pts [n][3], grid frame; code [L], NULL when L == 0),
 * in passes of 4096 points: a workspace of its own, the bytes of sdc_din_predict_grid at the
 * same points, identical for any thread count. SDC_ERR_INVALID, SDC_ERR_NOMEM. */
sdc_status sdc_din_eval(const sdc_din_model *m, const float *code, const float *pts, size_t n,
                        float *out, int threads);

/* Evaluates f(code, p) at every node of dom (node i at lo + (hi - lo) i / (nodes - 1), as
 * sdc_sdf_from_mesh) into *out (initialised here, has_geometry = 1; free with sdc_grid_free),
 * ready for sdc_sdc_extract / sdc_mc_extract. code [L] (NULL when L == 0). Errors:
 * SDC_ERR_INVALID (bad domain or model), SDC_ERR_RANGE (too many nodes, or bounds
 * sdc_grid_check_bounds refuses), SDC_ERR_NUMERIC (a non-finite value: out is freed),
 * SDC_ERR_NOMEM. Identical for any thread count. */
sdc_status sdc_din_predict_grid(const sdc_din_model *m, const float *code,
                                const sdc_sdf_domain *dom, int threads, sdc_grid *out);

#ifdef __cplusplus
}
#endif
#endif
