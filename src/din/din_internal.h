/* Internal to the deep implicit network (sdc/din.h): the decoder workspace, shared sampling and
 * byte helpers, and the naive double-precision references of every op (src/din/ref.c). */
#ifndef SDC__DIN_INTERNAL_H
#define SDC__DIN_INTERNAL_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/din.h"
#include "core/endian.h"
#include "core/rng.h"
#include "core/sink_fields.h"

struct sdc_din_ws {
    size_t cap;
    int train;
    sdc_din_config cfg;                 /* the model's, checked by forward/backward */
    size_t nparams;
    float *x0;                          /* [cap][L + 3] the input [z, p] */
    float *cat;                         /* [cap][W + L + 3] the skip layer's input, or NULL */
    float *act[SDC_DIN_MAX_DEPTH + 1];  /* [cap][OC_i] layer outputs after their activation */
    float *weff;                        /* [nparams] effective weights (weight_norm), else NULL */
    /* the last forward */
    const uint32_t *shape;
    size_t n;
    int have_fwd;
    /* training only */
    float *g[2];                        /* [cap][max dim] gradient ping-pong */
    float *dx0;                         /* [cap][L + 3] */
    float *dw;                          /* [max C * OC] dL/dW_eff of one layer (weight_norm) */
    float *scratch;                     /* sdc_field_linear_scratch of the largest layer */
};

/* K training points of s into pts [K][3] and tgt [K], DeepSDF's balanced subsample: the first
 * half inside and the second outside when s has both, each index uniform in its group (one
 * draw of r per point). What a training step and code inference both draw. */
void sdc__din_draw_balanced(const sdc_din_samples *s, size_t K, sdc__pcg32 *r, float *pts,
                            float *tgt);

/* [0, 1) with 53 bits, and one standard normal (Box-Muller, one draw pair per call). */
double sdc__din_unit(sdc__pcg32 *r);
double sdc__din_normal(sdc__pcg32 *r);

/* Adam's arithmetic as sdc__adam_update, the learning rate given per step. */

/* Little-endian fields, the CRC sink and the float reader: core/sink_fields.h, core/endian.h. */
/* The config's serialised form (6 u32) and its reader (SDC_ERR_FORMAT if out of range). */
sdc_status sdc__din_put_config(sdc_sink *s, const sdc_din_config *c);
sdc_status sdc__din_get_config(sdc_din_config *c, const unsigned char *p);
#define SDC__DIN_CONFIG_BYTES 24

/* ---- References (double; same layouts and semantics as the float ops) ------------------ */
void sdc__din_ref_wnorm_forward(double *w, const double *v, const double *g, int C, int OC);
void sdc__din_ref_wnorm_backward(double *dv, double *dg, const double *dw, const double *v,
                                 const double *g, int C, int OC);
double sdc__din_ref_sdf_loss_forward(const double *pred, const double *target, size_t n,
                                     double delta, double eps);
void sdc__din_ref_sdf_loss_backward(double *dpred, const double *pred, const double *target,
                                    size_t n, double delta, double eps, double scale);
double sdc__din_ref_prior_forward(const double *codes, size_t k, int L, double lambda);
void sdc__din_ref_prior_backward(double *dcodes, const double *codes, size_t k, int L,
                                 double lambda, double scale);
/* The whole decoder, point by point, with m's layout and config and the given (double)
 * parameters and codes: out [n]. Backward accumulates dparams, dcodes, dpts (each may be
 * NULL) for dout [n]. Return SDC_ERR_NOMEM or SDC_OK. */
sdc_status sdc__din_ref_forward(double *out, const sdc_din_model *m, const double *params,
                                const double *codes, const uint32_t *shape, const double *pts,
                                size_t n);
sdc_status sdc__din_ref_backward(const sdc_din_model *m, const double *params,
                                 const double *codes, const uint32_t *shape, const double *pts,
                                 size_t n, const double *dout, double *dparams, double *dcodes,
                                 double *dpts);

#endif

/* ---- The training run (train.c; its checkpoint in checkpoint.c) -------------------------- */
struct sdc_din_trainer {
    sdc_din_train_options o;
    const sdc_din_samples *shapes;   /* [S], borrowed */
    size_t S;
    sdc_din_model m;
    float *gp, *mp, *vp;             /* [P] gradient and Adam moments of the decoder */
    float *gc, *mc, *vc;             /* [S][L] the same for the codes */
    int epoch;                       /* epochs done */
    long long step;                  /* Adam steps done */
    sdc_din_ws *ws;                  /* micro_batch points */
    size_t B;                        /* points per step: shapes_per_batch * points_per_shape */
    float *pts, *tgt, *pred, *dpred; /* [B] the step's batch */
    uint32_t *shp;                   /* [B] */
    uint32_t *order;                 /* [S] this epoch's shape order */
    /* the regulariser's decoder passes (reg != none): [M] points, outputs, gradients, shapes */
    float *rpts, *rpred, *rdout;
    uint32_t *rshp;
};

/* The regularisers (reg.c): accumulate scale * d(term) into t->gp / t->gc, *term unweighted.
 * Eikonal over the K points pts[s * stride] (s < K) of shape j; mesh: L_SDR of shape j's grid. */
sdc_status sdc__din_reg_eikonal(sdc_din_trainer *t, uint32_t j, const float *pts, size_t K,
                                size_t stride, float scale, double *term);
sdc_status sdc__din_reg_mesh(sdc_din_trainer *t, uint32_t j, float scale, double *term);
/* The point-sampled variants (o.reg_sampling surface or near), which sdc__din_reg_mesh calls. */
sdc_status sdc__din_reg_mesh_points(sdc_din_trainer *t, uint32_t j, float scale, double *term);
/* Their terms at given points of the mesh sm of shape j's grid g: surface points (tri, bary,
 * following the current vertices; pw NULL) or points fixed in space (pw world, tri/bary NULL). */
struct sdc_sdr_mesh;
sdc_status sdc__din_reg_points_at(sdc_din_trainer *t, uint32_t j, const sdc_grid *g,
                                  struct sdc_sdr_mesh *sm, const uint32_t *tri, const double *bary,
                                  const double *pw, size_t n, float scale, double *term);
