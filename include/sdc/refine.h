/* sdc/refine.h - test-time refinement of a dual mesh's vertices (sdc mesh --refine).
 *
 * A learned mesher predicts vertices from a local window of the grid; for the one grid being
 * meshed, the self-supervised objective itself can be minimised directly. Refinement starts
 * from given per-cell offsets (the network's, or any vertex in each cell) and runs Adam on the
 * offsets to lower L = L_D + alpha_normal * L_N of sdc/loss.h measured against the grid itself
 * (input = target: the grid the user gave is the truth here). Each step evaluates the loss and
 * its exact gradient, takes an Adam step whose rate decays by a cosine from lr to lr / 10, and
 * projects every offset back into [margin, 1 - margin] so each vertex stays strictly inside its
 * cell. The result is the offsets of the lowest loss seen (the start included), so refinement
 * never raises L. The connectivity does not change: refinement moves vertices only.
 *
 * Cost: one sdc_loss_eval per iteration (15-20 ms at 64^3 on one core; docs/refine.md).
 * Deterministic: identical output for any thread count. */
#ifndef SDC_REFINE_H
#define SDC_REFINE_H

#include "sdc/grid.h"
#include "sdc/dual.h"
#include "sdc/grid.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_REFINE_DEFAULT_ITERS 30
#define SDC_REFINE_DEFAULT_LR 0.02
#define SDC_REFINE_MARGIN 1e-3
/* Refinement takes the grid as the truth, so on a noisy grid it fits the noise; `sdc mesh
 * --refine` skips grids whose sdc_grid_noise_estimate is at least this many cells (exact SDFs
 * of meshes read 0.0003-0.03, 1/3-cell noise 0.33-0.35). */
#define SDC_REFINE_NOISY_SIGMA 0.1

typedef struct sdc_refine_options {
    int iters;            /* Adam steps (loss evaluations = iters + 1); <= 0 means none */
    double lr;            /* first Adam rate, cells per step; <= 0 (or NaN) means 0.02 */
    double alpha_normal;  /* weight of L_N; < 0 (or NaN) means 0.01 */
    double band;          /* L_D band half-width in cells; <= 0 means 1.5 */
    int threads;          /* OpenMP threads; <= 0 means 1 */
} sdc_refine_options;

/* iters 30, lr 0.02, alpha 0.01, band 1.5, threads 1. */
void sdc_refine_options_default(sdc_refine_options *opt);

typedef struct sdc_refine_stats {
    int iters;            /* Adam steps taken */
    double loss_start;    /* L of the starting offsets */
    double loss_end;      /* L of the returned offsets (<= loss_start) */
    int best_iter;        /* the step whose offsets were returned (0: the start) */
} sdc_refine_stats;

/* Refines offsets (d->ncells*3 floats, cell units; row c = cell c of d) in place for the dual
 * d built from g at level d->level; values the loss sees are g's minus the level, so pass the
 * grid d was built from. Offsets outside [margin, 1 - margin] are first projected into it.
 * stats may be NULL. Errors: those of sdc_loss_eval, SDC_ERR_INVALID for NULL arguments or a
 * non-finite offset, SDC_ERR_NOMEM; on an error the offsets are unchanged. Working memory: 4
 * floats per offset plus sdc_loss_eval's. */
sdc_status sdc_refine_offsets(const sdc_grid *g, const sdc_dual *d, const sdc_refine_options *opt,
                              float *offsets, sdc_refine_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
