/* Internal to the training module. */
#ifndef SDC__TRAIN_INTERNAL_H
#define SDC__TRAIN_INTERNAL_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/train.h"

/* out = the sub-grid of nodes lo..hi (inclusive) of in, with in's spacing and the origin of
 * node lo. Any previous contents of out are freed. */
sdc_status sdc__train_crop(sdc_grid *out, const sdc_grid *in, const size_t lo[3],
                           const size_t hi[3]);
/* A deep copy. */
sdc_status sdc__train_grid_copy(sdc_grid *out, const sdc_grid *in);

/* The cell of `in` (dims n, the grid before augmentation) that cell `out` of the augmented grid
 * came from: the inverse of sdc_train_augment_cell. */
void sdc__train_augment_cell_inverse(int code, const size_t n[3], const uint32_t out[3],
                                     uint32_t in[3]);

/* ---- supervised mode (src/train/supervised.c) ------------------------------------------- */

/* Ground-truth DC vertices of one (shape, resolution) item: the active cells of the clean
 * grid's dual (x-slowest, for sdc_dual_find_cell; no quads), their target offsets and masks. */
typedef struct sdc__train_gt {
    sdc_dual cells;        /* cells only (nquads = 0) */
    float *offsets;        /* cells.ncells * 3, cell units */
    uint8_t *mask;         /* cells.ncells */
    size_t targets;        /* cells with mask 1 */
    double seconds;        /* preparation time: mesh read + normalisation + BVH + targets */
    double mesh_seconds;   /* of which reading and normalising the mesh and building the BVH */
} sdc__train_gt;

/* Computes *gt for the clean grid g from the mesh file at mesh_path, normalised as `sdc sdf`
 * does (sdc_sdf_normalize with SDC_SDF_DEFAULT_MARGIN). On failure *gt is zeroed and diag says
 * why. */
sdc_status sdc__train_gt_compute(sdc__train_gt *gt, const sdc_grid *g, const char *mesh_path,
                                 int threads, sdc_diag *diag);
void sdc__train_gt_free(sdc__train_gt *gt);
/* Bytes held by *gt (for the cache budget). */
size_t sdc__train_gt_bytes(const sdc__train_gt *gt);
/* Targets of the cells of d, a dual built on the augmented (symmetry `code`) grid cropped at
 * cell lo (lo = 0 without a crop); n = the clean grid's node counts. A cell of d that is not
 * active in the clean grid, or has no target there, gets mask 0 (target offsets 0.5). The
 * target offsets are mapped by the symmetry (sdc_train_augment_offset). Returns the number of
 * masked-in cells. */
size_t sdc__train_gt_gather(const sdc__train_gt *gt, int code, const size_t n[3],
                            const sdc_dual *d, const size_t lo[3], float *target, uint8_t *mask);

#endif
