/* Internal to the training loop (sdc_train_run): the session and its parts, one file each:
 *   train.c       the session's life and the loop (events, warnings, the run folder)
 *   items.c       the (shape, resolution) items, their caches (grids, supervised targets) and
 *                 the epoch order
 *   hash.c        the hashes: FNV-1a, the run-defining configuration, grid file contents
 *   network.c     the network on a dual (forward, the residual head, inference on a grid)
 *   step.c        one training step
 *   validate.c    the validation pass
 *   checkpoint.c  the checkpoint format (docs/training.md), writing and resuming
 *   logs.c        log.csv, val.csv, gt_times.csv, the plot series and loss.png
 * The short type names (session, item, series) are this header's: only those files include it. */
#ifndef SDC__TRAIN_SESSION_H
#define SDC__TRAIN_SESSION_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include "sdc/train.h"
#include "sdc/nn.h"
#include "sdc/mesh.h"
#include "sdc/metrics.h"
#include "core/diag.h"
#include "core/rng.h"
#include "train/train_internal.h"

/* One (shape, resolution) pair. */
typedef struct item {
    size_t shape;
    int res;
    const char *path;   /* owned by the manifest */
    sdc_grid grid;      /* cached grid (values NULL if not cached) */
    int bad;            /* the file failed to read once: skipped from then on */
    sdc__train_gt gt;   /* supervised: cached targets (gt.offsets NULL if not cached) */
    int gt_bad;         /* supervised: the targets could not be computed: skipped */
    uint64_t fsize;     /* the grid file's size and content hash at start (file_hash) */
    uint64_t fhash;
} item;

/* A step's random draws for one item (in this order from S->rng: the symmetry when augmenting,
 * the noise key, the crop's three uniforms): every rank draws them for every item of a batch,
 * so the stream stays the same whichever rank computes the item. */
typedef struct step_draws {
    uint32_t code;
    uint64_t noise_key;
    uint32_t crop_u[3];
} step_draws;

/* The largest batch (the config's range) and rank count of data-parallel training. */
#define SDC__TRAIN_MAX_BATCH 4096
#define SDC__TRAIN_MAX_RANKS 4096

/* A plot series: x and three y columns. */
typedef struct series {
    double *x, *y[3];
    size_t n, cap;
} series;

typedef struct session {
    sdc_train_config cfg;
    int threads;
    const sdc_train_hooks *hooks;
    sdc_train_loss_fn loss;     /* hooks->loss, or the library's (sdc_loss_eval) */
    void *loss_ctx;
    sdc_diag *diag;
    sdc_train_manifest man;
    item *train, *val;
    size_t ntrain, nval;
    size_t *order;
    long order_epoch;           /* the epoch `order` was drawn for (-1: none) */
    size_t cache_left;          /* bytes */
    sdc_nn_model model;
    sdc_nn_adam adam;
    int K;
    sdc__pcg32 rng;
    long long step;
    long epoch;
    size_t pos;
    double seconds_before, t0, t_ckpt;
    long long steps_this_run;
    uint64_t items_hash, run_hash;
    char *path_ckpt, *path_model, *path_log, *path_val, *path_png, *path_cfg, *path_gt;
    FILE *log, *valf, *gtf;
    series tr, va;              /* va.y[0] = val loss */
    /* CD/NC cache per metric shape: GT mesh and DC's numbers */
    size_t nmetric;
    size_t *metric_item;        /* index into val */
    sdc_mesh *gt;               /* GT mesh per metric shape (empty: none) */
    double *dc_cd, *dc_nc;
    int dc_done;
    double *dc_loss;            /* [nval][3]: the loss of DC's vertices per val item (NaN: none) */
    int dc_loss_done;
    /* batches and ranks (cfg.batch > 1 or hooks->ranks > 1) */
    int rank, ranks;
    float *bbuf;                /* batch * (nparams + 4) floats: per item gradient and terms */
    double *bacc;               /* nparams: the batch's gradient sum */
    step_draws *bdraws;         /* batch */
} session;

/* ---- train.c ---------------------------------------------------------------------------- */

/* Monotonic seconds. */
double sdc__train_now(void);
/* Passes ev to the event hook, if any. */
void sdc__train_emit(session *S, sdc_train_event *ev);
/* A WARNING event (one English sentence) at the current step. */
void sdc__train_warn(session *S, const char *fmt, ...) SDC__PRINTF(2, 3);

/* ---- hash.c ----------------------------------------------------------------------------- */

/* The FNV-1a offset basis; h = sdc__train_fnv(h, p, n) continues a hash over n more bytes. */
#define SDC__TRAIN_FNV_BASIS 0xcbf29ce484222325ull
uint64_t sdc__train_fnv(uint64_t h, const void *p, size_t n);
/* The hash of the run-defining configuration: the keys that may change on resume are reset
 * to their defaults first. */
uint64_t sdc__train_run_hash(const sdc_train_config *cfg);
/* A grid file's size and content hash (hash.c says how); a file that cannot be read gets
 * size UINT64_MAX and hash 0. SDC_ERR_NOMEM without a read buffer, else SDC_OK. */
sdc_status sdc__train_file_hash(const char *path, uint64_t *size, uint64_t *hash);

/* ---- items.c ---------------------------------------------------------------------------- */

/* 1 if p names a regular file. */
int sdc__train_file_exists(const char *p);
/* The key of an item in the checkpoint's grid table: a hash of its split, id and resolution. */
uint64_t sdc__train_item_key(const session *S, const item *it, int is_val);
/* The train and val items of the manifest at the configured resolutions (missing files are
 * warned about and skipped), their hashes, the order buffer and the cache budget. */
sdc_status sdc__train_build_items(session *S);
/* The grid of an item: the cached one, or read into *tmp (then *tmp owns it). NULL if the
 * file cannot be read (a warning, once per item), or with *err = SDC_ERR_NOMEM (the run fails:
 * skipping the item would change the result) if memory ran out. */
const sdc_grid *sdc__train_item_grid(session *S, item *it, sdc_grid *tmp, sdc_status *err);
/* Supervised mode: the targets of an item whose clean grid is g: the cached ones, or computed
 * into *tmp (then *tmp owns them); a GT event and a gt_times.csv row for each computation.
 * NULL if the item has no mesh or the computation failed (a warning, once per item), or with
 * *err = SDC_ERR_NOMEM if memory ran out (as sdc__train_item_grid). */
const sdc__train_gt *sdc__train_item_gt(session *S, item *it, int is_val, const sdc_grid *g,
                                        sdc__train_gt *tmp, sdc_status *err);
/* S->order = the order of epoch e: a Fisher-Yates shuffle from PCG32 seeded by (seed, e). */
void sdc__train_epoch_order(session *S, long e);

/* ---- network.c -------------------------------------------------------------------------- */

/* offsets [ncells][3] of the network on grid `in` at the dual's cells shifted by off (the
 * dual's grid sits at node off of `in`). With train, ws/plan stay alive for backward. */
sdc_status sdc__train_net_forward(session *S, const sdc_grid *in, const sdc_dual *d,
                                  const size_t off[3], int train, sdc_nn_plan *plan,
                                  sdc_nn_ws *ws, float *offsets);
/* The loss options of the configuration (band, alpha_normal, threads). */
void sdc__train_loss_options(const session *S, sdc_loss_options *o);
/* Residual head: base offsets of the dual's cells on grid g, then offsets = the head of the
 * raw outputs x (in place); base is scratch [ncells*3]. */
sdc_status sdc__train_residual_head(const session *S, const sdc_grid *g, const sdc_dual *d,
                                    float *x, float *base);
/* Network vertices of a clean grid: *d and *verts (cell units; malloc'ed) are the caller's.
 * offsets (may be NULL) receives a malloc'ed copy of the raw offsets (verts - cells, exact). */
sdc_status sdc__train_infer(session *S, const sdc_grid *g, sdc_dual *d, float **verts,
                            float **offsets);

/* ---- step.c ----------------------------------------------------------------------------- */

/* One training step on item `it`. *cells_out = active cells (0: nothing to learn, skipped). */
void sdc__train_step_draws(session *S, step_draws *d);
/* Item it's loss and parameter gradient under draws d, into S->model.grads (zeroed first; left
 * zero when *cells_out = 0: nothing to learn). */
sdc_status sdc__train_item_grad(session *S, item *it, const step_draws *d,
                                sdc_loss_terms *terms, size_t *cells_out);
sdc_status sdc__train_step(session *S, item *it, double lr, sdc_loss_terms *terms,
                           size_t *cells_out);

/* ---- validate.c ------------------------------------------------------------------------- */

/* Picks the metric shapes: the first val_metric_shapes val shapes, each at its highest
 * configured resolution; reads their GT meshes. */
sdc_status sdc__train_metric_setup(session *S);
/* The validation pass: fills ev's val fields (losses, CD/NC and DC's bars). */
sdc_status sdc__train_validate(session *S, sdc_train_event *ev);

/* ---- checkpoint.c ----------------------------------------------------------------------- */

/* Writes checkpoint.sdct and model.sdcnn (atomically; the logs flushed first so their lengths
 * are recorded) and emits a CHECKPOINT event. */
sdc_status sdc__train_checkpoint_write(session *S);
/* Resume: reads and checks checkpoint.sdct against the session (items, configuration, field
 * ranges, grid files), then restores the model, the counters and the RNG; *log_bytes and
 * *val_bytes are the logs' recorded lengths. */
sdc_status sdc__train_checkpoint_read(session *S, uint64_t *log_bytes, uint64_t *val_bytes);

/* ---- logs.c ----------------------------------------------------------------------------- */

/* Appends a point; -1 when out of memory (the series unchanged). */
int sdc__train_series_push(series *s, double x, double a, double b, double c);
void sdc__train_series_free(series *s);
/* A fresh run: creates log.csv and val.csv with their header rows. */
sdc_status sdc__train_logs_create(session *S, const char *dir);
/* Resume: truncates log.csv and val.csv to the checkpoint's lengths, opens them for appending
 * and rebuilds the plot series from them. */
sdc_status sdc__train_logs_resume(session *S, uint64_t log_bytes, uint64_t val_bytes);
/* Supervised: opens gt_times.csv (new with a new run, appended to on resume). */
sdc_status sdc__train_gt_log_open(session *S, int resume);
/* A log.csv row for a step. */
void sdc__train_log_step(session *S, double lr, const sdc_loss_terms *terms, size_t cells,
                         double secs);
/* A val.csv row for a validation event. */
void sdc__train_log_val(session *S, const sdc_train_event *ev);
/* Draws loss.png from the series. */
sdc_status sdc__train_plot_write(session *S);

#endif
