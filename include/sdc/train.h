/* sdc/train.h - self-supervised training of the SDC vertex network (the paper's section 4.1;
 * docs/training.md is the manual: data flow, augmentation, checkpoints, files in the run folder).
 *
 * A training step on one grid (a training shape at one resolution):
 *   1. augmentation: one of NDC's 96 grid symmetries (sdc_train_augment) applied to the clean
 *      grid: the TARGET;
 *   2. noise: INPUT = target + N(0, (noise_std cells)^2) per node (counter-based stream);
 *   3. optional random crop (grids with >= crop_min_res cells: a window of at most `crop`
 *      cells per axis inside the bounding box of the active cells; the network sees 3 more
 *      real nodes per side, so a crop does not change the network's outputs);
 *   4. dual connectivity from the noisy INPUT's signs (sdc_dual_build);
 *   5. network on the INPUT at the dual's active cells: vertex = cell + offset (cell units);
 *   6. loss (the hook, by default the library's sdc_loss_eval) against the clean TARGET, with
 *      dL/dverts = dL/doffsets fed to sdc_nn_backward, then one Adam step.
 * An epoch visits every (training shape, resolution) pair once in a shuffled order; then the
 * validation pass (loss terms on the val split, clean input, no augmentation, with the same
 * loss of DC's vertices for comparison; CD/NC of a few val shapes against their ground-truth
 * mesh, or against DC's mesh when the manifest has none).
 *
 * Files in the run folder DIR (all written atomically except the two CSV logs, which are
 * appended and truncated back to the checkpoint's length on resume):
 *   config.txt       the configuration used (sdc_train_config_write)
 *   checkpoint.sdct  model + Adam state + RNG state + position + log lengths (docs/training.md)
 *   model.sdcnn      the latest model (no optimiser state): `sdc mesh --model`
 *   log.csv          one row per step: step,epoch,lr,loss,loss_d,loss_n,cells,seconds
 *   val.csv          one row per validation: epoch,step,loss,loss_d,loss_n, the same three
 *                    for DC's vertices, cd,nc,cd_dc,nc_dc,measured (docs/training.md)
 *   loss.png         loss curves, rewritten after every epoch
 *
 * Supervised mode (config key supervised = 1; the NDC baseline, docs/ndc.md): the head is
 * linear (NDC), and the loss of step 6 is the masked MSE (sdc_ndc_loss_forward) between the
 * network's offsets and ground-truth DC vertices computed from the manifest's `mesh` column
 * (sdc_ndc_targets on the clean grid, the mesh normalised as `sdc sdf` does), once per (shape,
 * resolution), kept in memory within cache_mb (recomputed per step when they do not fit).
 * The targets follow the step's symmetry (sdc_train_augment_cell/_offset); the connectivity
 * still comes from the noisy signs, and its cells without a clean target are masked out. The
 * loss hook is then used by the validation pass only. Training shapes without a mesh are
 * skipped with a warning. Extra files:
 *   gt_times.csv     one row per target computation: id,split,res,seconds,mesh_seconds,cells,
 *                    targets (appended; a timing log, not part of the deterministic state)
 * and val.csv gets a last column loss_sup (the mean supervised loss over val items with a
 * mesh); log.csv's loss is the supervised loss, loss_d and loss_n are nan (in STEP events:
 * loss.total = the supervised loss, loss.dist = loss.normal = NaN, loss.band_nodes = the cells
 * with a target).
 *
 * Determinism: the same data, configuration and seed give the same model bytes; every op
 * used is thread-count independent, so in practice any thread count gives the same bytes
 * (the CLI test checks 1 vs 2 threads). A run stopped at a checkpoint and resumed gives the
 * same bytes as an uninterrupted run. The library never prints: it reports through hooks. */
#ifndef SDC_TRAIN_H
#define SDC_TRAIN_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/io.h"
#include "sdc/grid.h"
#include "sdc/dual.h"
#include "sdc/loss.h"
#include "sdc/nn.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_TRAIN_MAX_RES 4

/* ---- Configuration (a key = value text file; docs/training.md lists the keys) ----------- */

typedef struct sdc_train_config {
    double lr;               /* lr        Adam learning rate (1e-4) */
    long lr_every;           /* lr_every  halve... every this many epochs (100; 0 = constant) */
    double lr_factor;        /* lr_factor ...by this factor (0.5) */
    double alpha_normal;     /* alpha_normal  weight of L_N, the paper's alpha_1 (0.01) */
    double band;             /* band      L_D band half-width in cells (1.5) */
    double noise_std;        /* noise_std input noise std in cells (1/3) */
    int width;               /* width     hidden channels (64) */
    double head_scale;       /* head_scale  sigmoid head scale (10) */
    int supervised;          /* supervised  1: NDC's supervised baseline (linear head, masked
                              * MSE against ground-truth DC vertices of the meshes); 0: SDC (0) */
    int nres;                /* resolutions  cells per axis of the grids used ("32,64") */
    int res[SDC_TRAIN_MAX_RES];
    long epochs;             /* epochs    (200) */
    long max_steps;          /* max_steps stop after this many steps in all (0 = no limit) */
    int augment;             /* augment   1: the 96 symmetries, 0: none (1) */
    int crop;                /* crop      max crop in cells per axis (0: no crop) */
    int crop_min_res;        /* crop_min_res  crop only grids with >= this many cells (64) */
    long checkpoint_steps;   /* checkpoint_steps    (1000; 0: only by time and epoch) */
    double checkpoint_seconds; /* checkpoint_seconds  (600; 0: only by steps and epoch) */
    long val_every;          /* val_every  validate every this many epochs (1; 0: never) */
    long val_max;            /* val_max    val shapes in the loss pass (0: all) */
    long val_metric_shapes;  /* val_metric_shapes  val shapes also measured by CD/NC (4) */
    long val_samples;        /* val_samples  surface samples per mesh for CD/NC (20000) */
    long max_shapes;         /* max_shapes  training shapes used, first in manifest order (0: all) */
    long cache_mb;           /* cache_mb  grids kept in memory up to this many MiB (2048) */
    uint64_t seed;           /* seed      initialisation, shuffling, augmentation, noise (1) */
    int residual;            /* residual  1: the residual head (a correction of the clamped
                              * QEF point, sdc/sdcmesh.h; last layer zero-initialised) (0) */
    int noise_uniform;       /* noise_uniform  1: each step's noise std is noise_std * u,
                              * u uniform in [0,1) (0: always noise_std) */
    double noise_clean;      /* noise_clean  fraction of steps with a clean input (0) */
    int lr_cosine;           /* lr_cosine  1: cosine decay from lr to lr_min over max_steps
                              * steps instead of the step schedule (needs max_steps) (0) */
    double lr_min;           /* lr_min    the cosine schedule's final rate (0) */
    int gate;                /* gate      1: the smooth-region gate in the loop (sdc/sdcmesh.h,
                              * default thresholds): each cell's vertex is blended toward its
                              * clamped QEF point on the (noisy) input as `sdc mesh` does, and
                              * the loss gradient reaches the network times the cell's weight;
                              * validation meshes with the gate too (0) */
    int batch;               /* batch     items (shape, resolution, symmetry, noise) per Adam
                              * step, their gradients averaged; the last batch of an epoch may
                              * be smaller (1: one item a step, as before the key existed) */
} sdc_train_config;

/* The defaults above. */
void sdc_train_config_default(sdc_train_config *cfg);
/* SDC_OK if every field is in range (diag says which is not). */
sdc_status sdc_train_config_check(const sdc_train_config *cfg, sdc_diag *diag);
/* Parses "key = value" lines into cfg (which keeps its values for keys not given): '#' starts
 * a comment, blank lines are ignored, an unknown key, a repeated key or a bad value is
 * SDC_ERR_FORMAT with diag->line set. text need not be NUL-terminated. */
sdc_status sdc_train_config_parse(sdc_train_config *cfg, const char *text, size_t len,
                                  sdc_diag *diag);
/* Sets one key from its text value (the CLI's overrides); errors as for a parsed line. */
sdc_status sdc_train_config_set(sdc_train_config *cfg, const char *key, const char *value,
                                sdc_diag *diag);
/* Writes every key (a file that parses back to the same config, bit for bit). */
sdc_status sdc_train_config_write_sink(const sdc_train_config *cfg, sdc_sink *sink);

/* ---- Manifest (data/dataset/manifest.tsv, docs/dataset.md) ------------------------------ */

typedef enum sdc_train_split {
    SDC_TRAIN_SPLIT_TRAIN = 0,
    SDC_TRAIN_SPLIT_VAL = 1,
    SDC_TRAIN_SPLIT_TEST = 2,
    SDC_TRAIN_SPLIT_OTHER = 3
} sdc_train_split;

typedef struct sdc_train_shape {
    char *id;
    sdc_train_split split;
    char *mesh;                       /* ground-truth mesh path or NULL (no `mesh` column/value) */
    char *grid[SDC_TRAIN_MAX_RES];    /* grid path per sdc_train_manifest.res, NULL if none */
} sdc_train_shape;

typedef struct sdc_train_manifest {
    size_t nshapes;
    sdc_train_shape *shapes;
    int nres;                          /* grid_N columns found (the first SDC_TRAIN_MAX_RES) */
    int res[SDC_TRAIN_MAX_RES];
} sdc_train_manifest;

/* Parses a tab-separated manifest with a header row naming the columns: `id` and `split` are
 * required; `mesh` and `grid_N` (N = cells per axis) are used when present, any other column
 * is ignored. Relative paths are resolved against base_dir (may be NULL: kept as they are);
 * empty fields mean "none". A NUL byte anywhere (binary content) is SDC_ERR_FORMAT. On
 * failure *m is zeroed. Free with sdc_train_manifest_free. */
sdc_status sdc_train_manifest_parse(sdc_train_manifest *m, const char *text, size_t len,
                                    const char *base_dir, sdc_diag *diag);
/* Reads the file; paths are relative to its directory. */
sdc_status sdc_train_manifest_read(sdc_train_manifest *m, const char *path, sdc_diag *diag);
void sdc_train_manifest_free(sdc_train_manifest *m);

/* ---- Augmentation ----------------------------------------------------------------------- */

#define SDC_TRAIN_SYMMETRIES 96

/* Symmetry `code` in 0..95 of NDC's augmentation: perm = code % 6 (output axis a reads input
 * axis P[perm][a], P = {012, 021, 102, 120, 201, 210}), flips = (code / 6) % 8 (bit a: output
 * axis a reversed), invert = code / 48 (values negated: inside and outside swap, so the dual
 * quads wind the other way and the SDF gradient flips with them: L_D and L_N are unchanged).
 * out gets the permuted dimensions and geometry (a flipped axis is mirrored through 0); any
 * previous contents of *out are freed (it must be a valid or zeroed grid). Code 0 is the
 * identity. */
sdc_status sdc_train_augment(sdc_grid *out, const sdc_grid *in, int code, int threads);
/* The cell a cell (i,j,k) of `in` (dims n) becomes under `code`, and the offset map: a cell
 * offset o of in becomes offset'[a] = flip_a ? 1 - o[P[a]] : o[P[a]]. */
void sdc_train_augment_cell(int code, const size_t n[3], const uint32_t in[3], uint32_t out[3]);
void sdc_train_augment_offset(int code, const float in[3], float out[3]);

/* Adds std * N(0, 1) to every value of g: the normal of node t is Box-Muller of two uniforms
 * from the splitmix64 hash of (key, t), so it depends on neither the thread count nor the
 * grid's other nodes. */
void sdc_train_add_noise(sdc_grid *g, double std, uint64_t key, int threads);

/* ---- Training --------------------------------------------------------------------------- */

/* The loss of one step. input: the (noisy) grid the connectivity came from; target: the clean
 * grid (same dims); verts: d->ncells*3 floats in cell units; grad (may be NULL) receives
 * dL/dverts, overwritten. Must be deterministic. */
typedef sdc_status (*sdc_train_loss_fn)(void *ctx, const sdc_grid *input,
                                        const sdc_grid *target, const sdc_dual *d,
                                        const float *verts, const sdc_loss_options *opt,
                                        sdc_loss_terms *out, float *grad);

typedef enum sdc_train_event_kind {
    SDC_TRAIN_EVENT_START = 0,      /* data loaded (fields: items, val_items, steps_total) */
    SDC_TRAIN_EVENT_STEP = 1,       /* a step is done */
    SDC_TRAIN_EVENT_VALIDATION = 2, /* a validation pass is done (val_* fields) */
    SDC_TRAIN_EVENT_CHECKPOINT = 3, /* a checkpoint was written */
    SDC_TRAIN_EVENT_WARNING = 4,    /* message: e.g. a missing grid file, skipped */
    SDC_TRAIN_EVENT_GT = 5          /* supervised: targets of one item computed (shape_id, res,
                                     * cells, gt_targets, gt_seconds, gt_mesh_seconds) */
} sdc_train_event_kind;

typedef struct sdc_train_event {
    sdc_train_event_kind kind;
    long long step;          /* steps done in all */
    long long steps_total;   /* epochs * items (or max_steps when smaller) */
    long epoch;              /* current epoch, 0-based */
    size_t items, val_items; /* (shape, resolution) pairs per epoch; in the val pass */
    double lr;
    sdc_loss_terms loss;     /* of this step (STEP) or the val mean (VALIDATION) */
    sdc_loss_terms val_loss_dc; /* VALIDATION: the same mean for DC's vertices (the bar) */
    size_t cells;            /* active cells of this step */
    double seconds;          /* training seconds so far (continues across resumes) */
    double steps_per_s;      /* since this process started */
    double val_cd, val_nc;   /* VALIDATION: mean CD / NC (NaN if not measured) */
    double val_cd_dc, val_nc_dc; /* the same for Dual Contouring on the same grids */
    size_t val_measured;     /* shapes in the CD/NC means */
    const char *message;     /* WARNING: one English sentence */
    double val_loss_sup;     /* VALIDATION, supervised: mean masked MSE over val items with a
                              * mesh (NaN otherwise) */
    const char *shape_id;    /* GT: the shape's id */
    int res;                 /* GT: its resolution */
    size_t gt_targets;       /* GT: cells with a target (of `cells` active cells) */
    double gt_seconds;       /* GT: preparation time (mesh read, normalisation, BVH, targets) */
    double gt_mesh_seconds;  /* GT: of which reading the mesh and building the BVH */
} sdc_train_event;

/* What the stop hook returns. */
enum {
    SDC_TRAIN_CONTINUE = 0,
    SDC_TRAIN_STOP = 1,     /* write a checkpoint and return (a time limit, SIGINT) */
    SDC_TRAIN_ABORT = 2     /* return at once without a checkpoint (tests: a simulated kill) */
};

typedef struct sdc_train_hooks {
    sdc_train_loss_fn loss;  /* NULL: the library's own loss, sdc_loss_eval (as `sdc train`) */
    void *loss_ctx;
    void (*event)(void *ctx, const sdc_train_event *ev);  /* may be NULL */
    int (*stop)(void *ctx, long long step);  /* polled before each step; may be NULL */
    void *ctx;               /* for event and stop */
    const sdc_nn_model *init; /* may be NULL: a fresh run starts from these weights instead of
                               * the seed's initialisation (fine-tuning; the width and head
                               * must be the configuration's); ignored on resume */
    /* Data-parallel training (docs/training.md, "Across processes"): ranks > 1 processes run
     * the same call (configuration, manifest, resume state), each in its own run folder; every
     * batch's items are dealt out by size (largest grid first to the least loaded rank, the
     * same deal on every rank; at most 4096 ranks), each rank
     * computes its items' gradients into its slots of a zeroed buffer, and allreduce must sum
     * that buffer in place across the ranks (MPI_Allreduce, MPI_SUM on floats). Every slot has
     * one contributor, so the sum is exact in any reduction order; the batch's gradient is then
     * summed in item order in double on every rank: R ranks give the bytes of one process with
     * the same batch. The stop decision and the checkpoint timing are rank 0's (sent the same
     * way). Ranks > 0 skip validation. ranks <= 1: one process (rank, allreduce unused). */
    int rank, ranks;
    sdc_status (*allreduce)(void *comm, float *data, size_t n);
    void *comm;
} sdc_train_hooks;

typedef struct sdc_train_result {
    long long steps;         /* steps done in all (after this call) */
    long epochs_done;
    int finished;            /* 1 if the configured epochs / max_steps are done */
    int resumed;             /* 1 if it continued from a checkpoint */
} sdc_train_result;

/* Trains in run folder `dir` (created by the caller) on the manifest's train split, validating
 * on its val split. resume = 0: starts afresh (writes dir/config.txt; an existing checkpoint is
 * overwritten at the first checkpoint). resume = 1: continues from dir/checkpoint.sdct with
 * cfg (the caller reads dir/config.txt; only epochs, max_steps, checkpoint_*, val_* may differ
 * from the checkpoint's run); the logs are truncated to the checkpoint. A resume whose
 * training items, grid file contents (every train and val grid is hashed once at start) or
 * run-defining keys differ from the checkpoint's is SDC_ERR_INVALID, naming the first changed
 * grid; a checkpoint with a field out of range (epoch past cfg->epochs, a step that is not
 * epoch x items + position, ...) is SDC_ERR_FORMAT even when its CRC is valid. Grids listed but
 * missing are skipped with a WARNING event; no usable training grid is SDC_ERR_INVALID.
 * Errors fill diag. */
sdc_status sdc_train_run(const char *manifest_path, const char *dir,
                         const sdc_train_config *cfg, int resume, int threads,
                         const sdc_train_hooks *hooks, sdc_train_result *result,
                         sdc_diag *diag);

/* ---- Checkpoint files (checkpoint.sdct; the layout is in docs/training.md) --------------- */

/* A checkpoint's header fields as stored, and views of its model and grid table into the
 * parsed buffer (valid while that buffer is). The fields are not range-checked here: what is
 * in range depends on the run (epochs, items), which sdc_train_run checks on resume. */
typedef struct sdc_train_checkpoint {
    uint32_t version;          /* 1 (no grid table) or 2 */
    uint64_t step;             /* steps done in all */
    uint64_t epoch;            /* current epoch, 0-based */
    uint64_t position;         /* items done in this epoch's order */
    uint64_t rng_state, rng_inc; /* the step RNG (PCG32) */
    double seconds;            /* training seconds so far (any bits: NaN possible) */
    uint64_t log_bytes, val_bytes; /* lengths of log.csv and val.csv */
    uint64_t items_hash, items; /* hash and count of the training items */
    uint64_t run_hash, seed;   /* hash of the run-defining configuration; its seed */
    uint64_t plotted;          /* training steps in the loss plot */
    const unsigned char *model; /* the model file with optimiser state (model_size bytes;
                                 * sdc_nn_model_read_mem reads it) */
    size_t model_size;
    const unsigned char *grid_table; /* version 2: grid_entries entries of 24 bytes, each u64
                                      * key, u64 file size, u64 content hash (little-endian);
                                      * NULL for version 1 */
    size_t grid_entries;
} sdc_train_checkpoint;

/* Parses a checkpoint file's bytes: magic, version (1 or 2, flags 0), exact length (the model
 * and grid table sizes against the buffer) and CRC-32; then fills *ck. Safe for untrusted
 * input; allocates nothing (ck points into data). Errors: SDC_ERR_FORMAT (not a checkpoint,
 * truncated or padded, CRC mismatch), SDC_ERR_UNSUPPORTED (another version or non-zero flags),
 * SDC_ERR_INVALID (NULL arguments); on failure *ck is zeroed and diag says why. sdc_train_run
 * reads dir/checkpoint.sdct with this on resume, the messages prefixed with the path. */
sdc_status sdc_train_checkpoint_parse(sdc_train_checkpoint *ck, const void *data, size_t size,
                                      sdc_diag *diag);

/* ---- PNG plot --------------------------------------------------------------------------- */

/* Writes a w*h RGB image (rgb: h rows of w*3 bytes, top row first) as a PNG: 8-bit palette
 * when the image has at most 256 colours (8-bit truecolour otherwise), no filtering, a zlib
 * stream of one fixed-Huffman deflate block whose only matches repeat the previous byte
 * (run-length coding: a plot shrinks ~50x), CRC-32 and Adler-32; no compression library. */
sdc_status sdc_train_png_write_sink(const unsigned char *rgb, int w, int h, sdc_sink *sink);

/* A loss-curve figure: the training series (step, value) smoothed (the mean of log10 over
 * each pixel column) and drawn on a log10 axis, and the validation series as points. x/y may
 * be NULL when n is 0. Writes `path` atomically by rename, without fsync (a plot can always
 * be regenerated; see docs/training.md). */
typedef struct sdc_train_plot_series {
    const double *x, *y;
    size_t n;
    unsigned char rgb[3];
    const char *label;       /* short: letters, digits, '_', ' ' */
    int points;              /* 1: markers (no smoothing); 0: a smoothed line */
} sdc_train_plot_series;
sdc_status sdc_train_plot_png(const char *path, const sdc_train_plot_series *series,
                              int nseries, int w, int h, sdc_diag *diag);

#ifdef __cplusplus
}
#endif
#endif
