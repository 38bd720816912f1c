/* sdc/field.h - SDFs predicted by a neural field: a small MLP fitted to one mesh (the paper's
 * NGLOD experiment, Sec. 5.2), then sampled on a grid. Nothing is learnt across shapes.
 *
 * Network. f(x) = L_D(relu(... relu(L_1(relu(L_0(gamma(x))))))) for a position x (the
 * transformed coordinates of sdc_sdf_normalize, the grid's frame), with D = depth hidden layers
 * of `width` units, L_i(h) = h W_i + b_i, and the positional (Fourier) encoding of L bands
 *   gamma(x) = (x, sin(2^l pi x_a), cos(2^l pi x_a) for l = 0..L-1, a = 0..2),
 * E = 3 + 6L values, in the order x0 x1 x2, then per band l: sin x0, sin x1, sin x2, cos x0,
 * cos x1, cos x2. The output is the signed distance (negative inside), in coordinate units.
 * Defaults (sdc_field_config_default): 6 bands (E = 39), 3 hidden layers of 64, 10,945 params.
 *
 * Layouts. A batch of n samples is channels-last: positions [n][3], features [n][C]. A weight
 * is [C][OC] (in-channels slowest), a bias [OC]. Parameters are one flat float block: for each
 * layer, weight then bias (sdc_field's w_off / b_off); gradients and the two Adam moments of a
 * fit use the same layout.
 *
 * Ops follow llm.c and sdc/nn.h: x_forward writes its output (=), x_backward accumulates (+=)
 * into the gradients it is given (NULL: not wanted). Outputs first, then inputs and
 * parameters, then sizes. Every op gives bitwise identical results for any thread count: each
 * output element is computed by one thread in a fixed order (weight and bias gradients are
 * owned by rows of the weight and summed over the samples in order). The float kernels sit
 * beside naive double references (src/field/ref.c) and tests/test_field.c compares them and
 * checks every gradient by finite differences.
 *
 * Fitting (sdc_field_fit, docs/field.md). A fixed pool of samples is drawn once: per near
 * surface scale sigma_s, points of the mesh's surface (sdc_surface_sample) plus
 * N(0, sigma_s^2 I) offsets, and a share of points uniform in the grid's box; their targets are
 * the exact signed distances of sdc_sdf_points (the rule of sdc_sdf_from_mesh). Adam then
 * minimises the DeepSDF clamped L1 loss over random minibatches of the pool, with a cosine
 * learning-rate schedule over `iters` steps; `stop_at` < iters ends the fit early (the paper's
 * "prematurely terminated" noisier field). Same seed and options, same parameters, for any
 * thread count. */
#ifndef SDC_FIELD_H
#define SDC_FIELD_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/grid.h"
#include "sdc/mesh.h"
#include "sdc/sdf.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_FIELD_MAX_DEPTH 8   /* hidden layers */
#define SDC_FIELD_MAX_BANDS 12  /* Fourier bands (2^11 pi: far above any grid we sample) */
#define SDC_FIELD_MAX_WIDTH 512

typedef struct sdc_field_config {
    int bands;  /* L, 0..SDC_FIELD_MAX_BANDS (0: the raw position only) */
    int width;  /* hidden units, 1..SDC_FIELD_MAX_WIDTH */
    int depth;  /* hidden layers, 1..SDC_FIELD_MAX_DEPTH */
} sdc_field_config;

/* bands 6, width 64, depth 3. */
void sdc_field_config_default(sdc_field_config *cfg);
/* SDC_OK if every field is in range, else SDC_ERR_INVALID. */
sdc_status sdc_field_config_check(const sdc_field_config *cfg);
/* E = 3 + 6 * bands. */
static inline int sdc_field_encoding_dim(int bands) { return 3 + 6 * bands; }
/* Number of parameters (0 for an invalid config). */
size_t sdc_field_param_count(const sdc_field_config *cfg);

typedef struct sdc_field {
    sdc_field_config cfg;
    int nlayers;                            /* depth + 1 linear layers */
    int dims[SDC_FIELD_MAX_DEPTH + 2];      /* layer i maps dims[i] -> dims[i+1]; dims[0] = E,
                                               dims[nlayers] = 1 */
    size_t nparams;
    size_t w_off[SDC_FIELD_MAX_DEPTH + 1], b_off[SDC_FIELD_MAX_DEPTH + 1];
    float *params;                          /* nparams, owned */
} sdc_field;

/* Allocates a field for cfg with zero parameters. On failure *f is zeroed (SDC_ERR_INVALID for
 * a bad config, SDC_ERR_NOMEM). Free with sdc_field_free (safe on a zeroed field). */
sdc_status sdc_field_init(sdc_field *f, const sdc_field_config *cfg);
void sdc_field_free(sdc_field *f);
/* PyTorch's default nn.Linear init: weights and biases uniform in +-1/sqrt(fan_in), drawn
 * from PCG32 seeded with `seed`, in flat block order. */
void sdc_field_init_params(sdc_field *f, uint64_t seed);

/* Evaluates f at n points p (n * 3 doubles, the field's frame) into out[n] (float), in blocks
 * of samples, OpenMP-parallel over blocks; identical for any thread count. SDC_ERR_INVALID for
 * NULL arguments (n > 0), SDC_ERR_NOMEM. */
sdc_status sdc_field_eval(const sdc_field *f, const double *p, size_t n, float *out, int threads);

/* Samples f at the nodes of dom (node i at lo + (hi - lo) * i / (nodes - 1), computed as
 * sdc_sdf_from_mesh computes it) into *out (initialised here, has_geometry = 1; free it with
 * sdc_grid_free). Errors: SDC_ERR_INVALID (bad domain or field), SDC_ERR_RANGE (too many
 * nodes, or a domain sdc_grid_check_bounds refuses), SDC_ERR_NUMERIC (the field is not finite
 * somewhere: out is freed), SDC_ERR_NOMEM. */
sdc_status sdc_field_sample(const sdc_field *f, const sdc_sdf_domain *dom, int threads,
                            sdc_grid *out);

/* ---- Fitting ------------------------------------------------------------------------------ */

typedef struct sdc_field_options {
    sdc_field_config cfg;  /* architecture (sdc_field_config_default) */
    int iters;             /* Adam steps of the schedule (2000) */
    int stop_at;           /* stop after this many steps; 0 or >= iters: run all (0) */
    int batch;             /* samples per step (4096) */
    size_t samples;        /* size of the sample pool (262144) */
    float lr;              /* peak learning rate (2e-3); cosine decay to lr / 20 at iters */
    float clamp;           /* DeepSDF clamp delta, coordinate units (0.1); <= 0: plain L1 */
    double sigma[3];       /* near-surface offset stds, coordinate units (0.002, 0.01, 0.05);
                              a zero entry is skipped */
    double uniform;        /* share of the pool uniform in the box (0.2); the rest is split
                              evenly among the non-zero sigmas */
    uint64_t seed;         /* samples, initialisation, minibatch order (1) */
    int threads;           /* OpenMP threads (1); results do not depend on it */
    sdc_sdf_sign sign;     /* how the targets are signed (SDC_SDF_SIGN_AUTO, see sdc_sdf_points) */
    /* Optional progress report every `report_every` steps (and after the last): the mean
     * loss of the steps since the last report. The callback must not touch the field. */
    void (*report)(void *ctx, int step, double loss);
    void *report_ctx;
    int report_every;      /* <= 0: 100 */
} sdc_field_options;

void sdc_field_options_default(sdc_field_options *opt);

typedef struct sdc_field_stats {
    int steps;             /* Adam steps taken */
    size_t samples;        /* pool size; near + uniform */
    size_t uniform;
    double loss_first;     /* mean loss of the first min(100, steps) steps */
    double loss_last;      /* mean loss of the last min(100, steps) steps */
    double lr_last;        /* learning rate of the last step */
    sdc_sdf_stats targets; /* sdc_sdf_points' stats for the pool */
} sdc_field_stats;

/* Fits *f (initialised here; free with sdc_field_free) to mesh m mapped by xf (NULL =
 * identity), uniform samples drawn in the box [dom->lo, dom->hi] (the grid that will be
 * sampled). stats may be NULL. Errors (f zeroed, diag says why): SDC_ERR_INVALID (NULL, bad
 * options or config, an empty mesh or one of zero area, a bad domain or transform),
 * SDC_ERR_FORMAT / SDC_ERR_NUMERIC (bad mesh, as sdc_sdf_points), SDC_ERR_NUMERIC (the loss
 * became non-finite), SDC_ERR_NOMEM. */
sdc_status sdc_field_fit(sdc_field *f, const sdc_mesh *m, const sdc_sdf_transform *xf,
                         const sdc_sdf_domain *dom, const sdc_field_options *opt,
                         sdc_field_stats *stats, sdc_diag *diag);

/* Fit quality on a grid: nodes with |exact| <= band (in cells of the mean spacing h) count. */
typedef struct sdc_field_error {
    size_t nodes;          /* nodes in the band */
    double mean_abs;       /* mean |pred - exact| / h over the band, in cells */
    double rms;            /* root mean square, in cells */
    double max_abs;        /* largest |pred - exact| / h in the band */
    size_t sign_flips;     /* nodes of the whole grid where pred < 0 and exact >= 0 or back */
} sdc_field_error;

/* Compares two grids of the same dimensions (pred's spacing gives h). band > 0 (cells).
 * Accumulated in double, in node order. SDC_ERR_INVALID for mismatched or empty grids. */
sdc_status sdc_field_compare(const sdc_grid *pred, const sdc_grid *exact, double band,
                             sdc_field_error *err);

/* ---- Ops (float, batch of n samples) -------------------------------------------------------- */

/* out [n][E] = gamma(pos [n][3]) (computed in double, stored as float). Backward:
 * dpos [n][3] += sum_e dout[s][e] dgamma_e/dpos. */
void sdc_field_encode_forward(float *out, const float *pos, size_t n, int bands, int threads);
void sdc_field_encode_backward(float *dpos, const float *dout, const float *pos, size_t n,
                               int bands, int threads);

/* out [n][OC] = in [n][C] w [C][OC] + b [OC] (b may be NULL). */
void sdc_field_linear_forward(float *out, const float *in, const float *w, const float *b,
                              size_t n, int C, int OC, int threads);
/* Floats of scratch sdc_field_linear_backward needs: n*C + C*OC (in and w transposed). */
size_t sdc_field_linear_scratch(size_t n, int C, int OC);
/* dw [C][OC] += in^T dout, db [OC] += sum_s dout[s], din [n][C] += dout w^T; each may be
 * NULL. dout [n][OC]. scratch: sdc_field_linear_scratch(n, C, OC) floats, caller-owned. */
void sdc_field_linear_backward(float *din, float *dw, float *db, const float *dout,
                               const float *in, const float *w, float *scratch, size_t n,
                               int C, int OC, int threads);

/* y = max(x, 0) over m values (out may alias in). Backward from the output y: dx += dy *
 * (y > 0); with dx == dy the gradient is masked in place instead. */
void sdc_field_relu_forward(float *out, const float *in, size_t m, int threads);
void sdc_field_relu_backward(float *dx, const float *dy, const float *y, size_t m, int threads);

/* Clamped L1 (DeepSDF): mean_s |c(pred[s]) - c(target[s])|, c(v) = min(max(v, -delta), delta)
 * (delta <= 0: c(v) = v), summed in double. Backward: dpred[s] += scale * sgn(c(pred) -
 * c(target)) [|pred| < delta] / n (the subgradient 0 at a tie). */
double sdc_field_loss_forward(const float *pred, const float *target, size_t n, float delta);
void sdc_field_loss_backward(float *dpred, const float *pred, const float *target, size_t n,
                             float delta, float scale);

#ifdef __cplusplus
}
#endif
#endif
