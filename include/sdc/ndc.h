/* sdc/ndc.h - the supervised NDC baseline: ground-truth Dual Contouring vertices from the
 * original mesh (NDC's preprocessing) and the supervised loss on the network's offsets.
 * docs/ndc.md is the manual (targets, regularisation, measured preparation times).
 *
 * Targets. For every active cell of a dual connectivity d (sdc_dual_build on the SDF grid g),
 * the exact crossings of the cell's 12 grid edges with the mesh triangles, each with the
 * crossed face's unit normal, are the Hermite data of a QEF solved in the cell's own frame
 * (cell units, the cell is [0,1]^3):
 *     x = argmin  sum_i (n_i . (x - p_i))^2 + lambda |x - m|^2,   m = mean of the p_i,
 * by least squares with lambda = SDC_NDC_DEFAULT_REG (a small Tikhonov pull toward m). If x
 * leaves the closed cell [0,1]^3, lambda is raised by factors of 10 until x is inside, then
 * bisected back (geometric mean) 10 times between the last lambda outside and the first inside,
 * keeping the inside end; a cell where no lambda up to 1e14 gives an inside x, or whose solve
 * is not finite, falls back to the cell centre (0.5, 0.5, 0.5). A cell with a sign change but
 * no crossing gets no target: mask 0 (its offset is set to the centre and must be ignored).
 * Normals are mapped to cell units with the grid spacing, so non-cubic cells are exact too.
 *
 * Frame. The mesh must be in the grid's world frame: node (i,j,k) of g is at
 * origin + spacing * (i,j,k). The dataset's grids (sdc sdf, docs/sdf.md) sample the mesh
 * normalised by sdc_sdf_normalize(mesh, SDC_SDF_DEFAULT_MARGIN) on [-0.5,0.5]^3, the geometry a
 * .npy grid gets by default: pass that transform to sdc_ndc_targets_mesh.
 *
 * Determinism: every cell is computed on its own from the same inputs, so the output is
 * bitwise identical for any thread count. */
#ifndef SDC_NDC_H
#define SDC_NDC_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/grid.h"
#include "sdc/mesh.h"
#include "sdc/dual.h"
#include "sdc/geom.h"
#include "sdc/sdf.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_NDC_DEFAULT_REG 1e-6

typedef struct sdc_ndc_options {
    double reg;    /* the starting Tikhonov weight lambda (cell units^2); <= 0 (or NaN) means
                    * SDC_NDC_DEFAULT_REG */
    int threads;   /* OpenMP threads; <= 0 means 1 */
} sdc_ndc_options;

/* reg SDC_NDC_DEFAULT_REG, 1 thread. */
void sdc_ndc_options_default(sdc_ndc_options *o);

typedef struct sdc_ndc_stats {
    size_t cells;          /* active cells of the dual */
    size_t targets;        /* cells with a target (mask 1) */
    size_t crossings;      /* edge/triangle crossings used, summed over cells (an edge is
                            * shared by up to 4 cells and counted in each) */
    size_t raised;         /* targets whose lambda had to be raised to stay in the cell */
    size_t fallbacks;      /* targets set to the cell centre */
} sdc_ndc_stats;

/* Targets of every active cell of d (built from g) against the triangles of bvh (built in g's
 * world frame, e.g. sdc_bvh_build_mesh with the normalising transform). offsets: d->ncells*3
 * floats (caller-owned), the target offset of cell c in cell units, in [0,1]; mask: d->ncells
 * bytes (caller-owned), 1 where cell c has a target. opt may be NULL (defaults); stats may be
 * NULL. Errors: SDC_ERR_INVALID (NULL, a d that does not match g's dims, bad geometry),
 * SDC_ERR_NOMEM (the per-thread candidate buffers). On failure offsets and mask are
 * unspecified. Working memory: a candidate-slot buffer per thread (grows with the triangles
 * in one cell). */
sdc_status sdc_ndc_targets(const sdc_grid *g, const sdc_dual *d, const sdc_bvh *bvh,
                           const sdc_ndc_options *opt, float *offsets, uint8_t *mask,
                           sdc_ndc_stats *stats);

/* The same from a mesh mapped by xf (x' = scale * x + translate; NULL = identity) into g's
 * frame: builds the BVH (freed before returning). Errors as sdc_ndc_targets and as
 * sdc_bvh_build_mesh (diag says why). */
sdc_status sdc_ndc_targets_mesh(const sdc_grid *g, const sdc_dual *d, const sdc_mesh *m,
                                const sdc_sdf_transform *xf, const sdc_ndc_options *opt,
                                float *offsets, uint8_t *mask, sdc_ndc_stats *stats,
                                sdc_diag *diag);

/* ---- Supervised loss (NDC's offset regression) ------------------------------------------
 * Masked mean squared error over the n cells' offsets (n*3 floats each, cell units):
 *     L = sum_c mask[c] sum_a (pred[3c+a] - target[3c+a])^2 / (3 * count),
 *     count = number of cells with mask[c] != 0; L = 0 when count = 0.
 * pred is the network's raw output (NDC's linear head; offsets are clipped to [0,1] only at
 * test time, never in the loss). Sums are in double over fixed chunks of cells reduced in
 * order: the result is bitwise identical for any thread count. */
typedef struct sdc_ndc_loss_terms {
    double loss;     /* L */
    size_t count;    /* cells in the mean */
    double max_err;  /* largest |pred - target| over the masked components */
} sdc_ndc_loss_terms;

/* Forward: fills *out. Errors: SDC_ERR_INVALID (NULL with n > 0), SDC_ERR_NUMERIC (a
 * non-finite pred or target component of a masked cell). */
sdc_status sdc_ndc_loss_forward(sdc_ndc_loss_terms *out, const float *pred, const float *target,
                                const uint8_t *mask, size_t n, int threads);
/* Backward: dpred[3c+a] += dloss * 2 (pred - target) / (3 * count) for masked cells (others
 * get nothing), count as returned by the forward pass (0: nothing is added). */
void sdc_ndc_loss_backward(float *dpred, double dloss, const float *pred, const float *target,
                           const uint8_t *mask, size_t n, size_t count, int threads);
/* Naive reference of both (one loop, double): returns L; grad (may be NULL) is overwritten with
 * dL/dpred. For tests. */
double sdc_ndc_loss_ref(const float *pred, const float *target, const uint8_t *mask, size_t n,
                        float *grad);

#ifdef __cplusplus
}
#endif
#endif
