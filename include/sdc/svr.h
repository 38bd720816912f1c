/* sdc/svr.h - single-view reconstruction (the SDC paper's Sec. 3.3): image -> latent code
 * (sdc/enc.h's encoder) -> SDF decoder (sdc/din.h) -> SDC mesh. This part: the input views,
 * each shape rendered from seeded random viewpoints, and their file.
 *
 * A view is the mesh in the normalised frame of `sdc sdf` ([-0.5, 0.5]^3, y up) drawn by
 * sdc_render_mesh (sdc/render.h) with a perspective camera of SDC_SVR_FOV degrees fitted to the
 * box [-SDC_SVR_FIT, SDC_SVR_FIT]^3, whose bounding sphere (radius 0.61) holds every shape the
 * normalisation leaves within 0.61 of the centre (the cube's corners may leave the frame); the
 * camera's distance, and so a shape's apparent size, are the same for every shape;
 * 3 x 3 samples per pixel, flat shading with the renderer's headlight and fill light, light
 * grey on white, then turned into 8-bit luma, Y = (77 R + 150 G + 29 B + 128) >> 8: greyscale
 * renderings like DISN's. Viewpoint k of a shape: azimuth U[0, 360), elevation U[10, 40)
 * degrees, from splitmix64 of (seed, a 64-bit FNV-1a hash of the shape's id, k), so a shape's
 * views do not depend on which other shapes are rendered or in what order. */
#ifndef SDC_SVR_H
#define SDC_SVR_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/io.h"
#include "sdc/mesh.h"
#include "sdc/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_SVR_FOV 30.0
#define SDC_SVR_FIT 0.35
#define SDC_SVR_MAX_ID 255       /* bytes of a shape id (printable ASCII, no tab or newline) */
#define SDC_SVR_MAX_SIDE 1024    /* image side in pixels, at least 8 */
#define SDC_SVR_MAX_VIEWS (1u << 24)

/* Viewpoint k of the shape `id` for `seed` (degrees). */
void sdc_svr_viewpoint(const char *id, uint64_t seed, int k, float *az, float *el);

/* The greyscale view (size x size bytes, top row first) of m, a mesh in the normalised frame,
 * from (az, el). Errors as sdc_render_mesh's; SDC_ERR_INVALID for a size outside
 * 8..SDC_SVR_MAX_SIDE. */
sdc_status sdc_svr_render(const sdc_mesh *m, float az, float el, int size, int threads,
                          uint8_t *grey);

/* The views' luma of n 8-bit RGB pixels: Y = (77 R + 150 G + 29 B + 128) >> 8. */
void sdc_svr_luma(const uint8_t *rgb, size_t n, uint8_t *grey);

/* A picture (w x h greyscale bytes, top row first) made into a size x size view: padded to a
 * square with white (255, the views' background) centred on the picture, then resampled by
 * area averaging (each output pixel the exact mean of the square's pixels it covers; rounded),
 * so a picture of the views' size passes unchanged. The picture should show the object as the
 * views do (centred, on white, about as large in the frame). Errors: SDC_ERR_INVALID (NULL, w
 * or h outside 1..16384, size outside 8..SDC_SVR_MAX_SIDE), SDC_ERR_NOMEM (working memory:
 * max(w, h) * size doubles). */
sdc_status sdc_svr_image_fit(const uint8_t *grey, int w, int h, int size, uint8_t *out);

/* A set of views: count images of size x size, each with its shape's id and viewpoint. */
typedef struct sdc_svr_views {
    size_t count;
    int size;
    char (*id)[SDC_SVR_MAX_ID + 1]; /* NUL-terminated */
    float *az, *el;                 /* degrees */
    uint8_t *pixels;                /* count * size * size */
} sdc_svr_views;

/* Room for count views (ids empty, pixels zero). SDC_ERR_INVALID, SDC_ERR_NOMEM (v zeroed). */
sdc_status sdc_svr_views_alloc(sdc_svr_views *v, size_t count, int size);
void sdc_svr_views_free(sdc_svr_views *v);

/* The .sdcv file (docs/svr.md): little-endian, magic "SDCVIEWS", version 1, flags 0, count,
 * size, then per view: id length (1..255), id bytes, azimuth, elevation (float32), size^2
 * pixels; a CRC-32 of every byte before it. Validated field by field before anything is
 * allocated (sizes against the file's length, ids printable, angles finite), written
 * atomically. Errors: SDC_ERR_FORMAT / _UNSUPPORTED / _NUMERIC / _IO / _NOMEM with diag. */
sdc_status sdc_svr_views_write_sink(const sdc_svr_views *v, sdc_sink *sink);
sdc_status sdc_svr_views_write(const sdc_svr_views *v, const char *path, sdc_diag *diag);
sdc_status sdc_svr_views_read_mem(sdc_svr_views *out, const void *data, size_t size,
                                  sdc_diag *diag);
sdc_status sdc_svr_views_read(sdc_svr_views *out, const char *path, sdc_diag *diag);

/* ---- stage 1: the encoder trained through a frozen decoder on L_SDF ---------------------
 *
 * A step takes `batch` views (in a seeded permutation of all views, a new one per pass),
 * encodes them to codes z_b, evaluates the decoder (sdc/din.h, frozen: its own codes are not
 * used) at `points` of each view's shape's SDF samples (seeded, with replacement), and takes
 * one Adam step on the encoder's parameters for the mean L_SDF (sdc_din_sdf_loss_forward with
 * delta and eps) through dL/dz. Images enter as (pixel - 127.5) / 127.5. Everything a step does
 * is a function of (seed, step number), so the trainer's state is the encoder, its Adam moments
 * and the step count: a resumed run gives the bytes of an uninterrupted one. Results do not
 * depend on threads. */
struct sdc_din_model;
struct sdc_din_samples;
struct sdc_encoder;

typedef struct sdc_svr_train_options {
    int batch;      /* views per step, 1..4096 (8) */
    int points;     /* samples per view per step, 1..65536 (1024) */
    float lr;       /* Adam's rate (1e-4); betas 0.9, 0.999, eps 1e-8 */
    float delta;    /* L_SDF's clamp (0.1, DeepSDF's; <= 0: none) */
    float eps;      /* CSDF's hard-sample weight (0) */
    uint64_t seed;  /* (1) */
    int threads;    /* (1) */
} sdc_svr_train_options;
void sdc_svr_train_options_default(sdc_svr_train_options *o);

typedef struct sdc_svr_trainer sdc_svr_trainer;
/* The trainer over views (greyscale; their size must suit the encoder), with samples[k] the
 * SDF samples of the shape ids[k] (k < nshapes; every view's id must be among them). enc is
 * trained in place (greyscale input, code length the decoder's latent); enc, dec, views,
 * samples and ids are borrowed and must outlive the trainer. Errors (diag says why):
 * SDC_ERR_INVALID, SDC_ERR_NOMEM. */
sdc_status sdc_svr_trainer_create(sdc_svr_trainer **t, const sdc_svr_train_options *o,
                                  struct sdc_encoder *enc, const struct sdc_din_model *dec,
                                  const sdc_svr_views *views,
                                  const struct sdc_din_samples *samples, const char *const *ids,
                                  size_t nshapes, sdc_diag *diag);
void sdc_svr_trainer_free(sdc_svr_trainer *t);
/* One step; *loss (may be NULL) = its L_SDF before the update. */
sdc_status sdc_svr_trainer_step(sdc_svr_trainer *t, double *loss);
long long sdc_svr_trainer_steps(const sdc_svr_trainer *t);
/* The state (step count, the options' CRC, the encoder's parameters and Adam moments) in a
 * CRC-protected file ("SDCSVRCK" version 1), written atomically; resume refuses a file of other
 * options, another encoder layout or another view count. */
sdc_status sdc_svr_trainer_save(const sdc_svr_trainer *t, const char *path, sdc_diag *diag);
sdc_status sdc_svr_trainer_save_sink(const sdc_svr_trainer *t, sdc_sink *sink);
sdc_status sdc_svr_trainer_resume_mem(sdc_svr_trainer *t, const void *data, size_t size,
                                      sdc_diag *diag);
sdc_status sdc_svr_trainer_resume(sdc_svr_trainer *t, const char *path, sdc_diag *diag);

/* ---- stage 3: the joint fine-tuning with L_SVR (the paper's eq. 8) -----------------------
 *
 * Encoder, decoder and SDC network trained together on
 *   L_SVR = L_SDF + alpha_sdr L_SDR + alpha_d L_D:
 * a step takes the batch of stage 1 (the same views, points and L_SDF, whose gradient now also
 * reaches the decoder's parameters), and for the first reg_views views of the batch predicts
 * the shape's grid, f_b = decoder(z_b) at the (res + 1)^3 nodes of sdc_sdf_domain_ndc(res), and
 *   L_SDR(f_b) (sdc/sdr.h: the mesh near-surface nodes, the network frozen for this term):
 *     its gradient with respect to the values, direct and through the SDC mesh, goes back
 *     through the decoder at those nodes into the decoder's parameters and z_b, so into the
 *     encoder;
 *   L_D(f_b) (the same distance loss at the nodes with |f_b| < band cells, target = input: the
 *     SDC network's own training loss, eq. 3): its gradient goes into the SDC network's
 *     parameters only (f_b held fixed);
 * each averaged over the reg_views views. No L_N: the paper found it unstable on predicted
 * SDFs. L_SDR and L_D are in cells^2 (the paper's world-unit terms divided by h^2, h = 1/res):
 * the paper's alpha_3 = alpha_4 = 0.01 in world units is 0.01 h^2 here (1e-5 at res 32). Each
 * network has its own Adam (betas 0.9, 0.999, eps 1e-8) and rate. Every step is a function of
 * (seed, step number); the state is the three networks, their Adam moments and the step count,
 * so a resumed run gives the bytes of an uninterrupted one. Results do not depend on threads. */
struct sdc_nn_model;

typedef struct sdc_svr_joint_options {
    int batch;        /* views per step, 1..4096 (8) */
    int points;       /* L_SDF samples per view per step, 1..65536 (1024) */
    int reg_views;    /* views of each step whose grid is meshed, 0..batch (1) */
    int res;          /* cells per axis of those grids, 4..128 (32) */
    float lr_enc, lr_dec, lr_sdc; /* Adam rates (1e-5 each: a fine-tuning) */
    float delta, eps; /* L_SDF's clamp and hard-sample weight, as stage 1 (0.1, 0) */
    float alpha_sdr;  /* weight of L_SDR in cells^2 (1e-3, `sdc din`'s regulariser weight) */
    float alpha_d;    /* weight of L_D in cells^2 (1e-3); with Adam only its sign matters,
                       * since L_D alone reaches the SDC network */
    double band;      /* L_SDR's and L_D's band in cells (1.5) */
    uint64_t seed;    /* (1) */
    int threads;      /* (1) */
} sdc_svr_joint_options;
void sdc_svr_joint_options_default(sdc_svr_joint_options *o);

/* One step's terms (before the update). */
typedef struct sdc_svr_joint_terms {
    double sdf;       /* mean L_SDF */
    double sdr, d;    /* L_SDR and L_D, means over the meshed views (cells^2) */
    double total;     /* sdf + alpha_sdr sdr + alpha_d d */
    size_t verts;     /* vertices of the meshed views' SDC meshes, summed */
} sdc_svr_joint_terms;

typedef struct sdc_svr_joint sdc_svr_joint;
/* The trainer: enc, dec and sdc (an SDC model: a sigmoid or residual head) are
 * trained in place (sdc's Adam buffers allocated here if missing, and zeroed; the decoder's own codes are
 * not used); views, samples and ids as stage 1; all borrowed. Errors (diag says why):
 * SDC_ERR_INVALID, SDC_ERR_NOMEM. */
sdc_status sdc_svr_joint_create(sdc_svr_joint **t, const sdc_svr_joint_options *o,
                                struct sdc_encoder *enc, struct sdc_din_model *dec,
                                struct sdc_nn_model *sdc, const sdc_svr_views *views,
                                const struct sdc_din_samples *samples, const char *const *ids,
                                size_t nshapes, sdc_diag *diag);
void sdc_svr_joint_free(sdc_svr_joint *t);
/* One step; terms (may be NULL) gets its losses before the update. */
sdc_status sdc_svr_joint_step(sdc_svr_joint *t, sdc_svr_joint_terms *terms);
/* The losses and gradients of step `step` without updating anything: the three networks'
 * gradients (their layouts: enc->nparams, dec->nparams, sdc->nparams floats, each may be NULL)
 * are overwritten with d(total)/d(parameters) (the SDC network's: alpha_d dL_D/dparams). For
 * tests and diagnostics. */
sdc_status sdc_svr_joint_eval(sdc_svr_joint *t, long long step, sdc_svr_joint_terms *terms,
                              float *genc, float *gdec, float *gsdc);
long long sdc_svr_joint_steps(const sdc_svr_joint *t);
/* The state (step count, the options' CRC, the three networks' parameters and Adam moments) in
 * a CRC-protected file ("SDCSVRJT" version 1), written atomically; resume refuses a file of
 * other options, other network layouts or another view count. */
sdc_status sdc_svr_joint_save(const sdc_svr_joint *t, const char *path, sdc_diag *diag);
sdc_status sdc_svr_joint_save_sink(const sdc_svr_joint *t, sdc_sink *sink);
sdc_status sdc_svr_joint_resume_mem(sdc_svr_joint *t, const void *data, size_t size,
                                    sdc_diag *diag);
sdc_status sdc_svr_joint_resume(sdc_svr_joint *t, const char *path, sdc_diag *diag);

#ifdef __cplusplus
}
#endif
#endif
