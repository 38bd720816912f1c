/* sdc/loss.h - the self-supervised SDC mesh losses (the paper's section 4.1, eqs. 3-6).
 *
 * The mesh M is the dual mesh of a grid (sdc/dual.h): one vertex per active cell, in GRID
 * (cell) units — vertex of cell (i,j,k) = (i,j,k) + offset, offset in (0,1)^3 — and two
 * triangles per quad. Working in cell units makes the losses independent of the grid's world
 * size; the target SDF is converted to cell units by dividing by the spacing.
 *
 *  L_D = mean over band nodes g of (|f(g)| - d(g, M))^2, where f is the target SDF (cell units),
 *        d the exact point-to-triangle distance from node g to M, and the band the nodes with
 *        |f(g)| < band (docs/sdc-losses.md documents the set and the local candidate search that
 *        provably finds the nearest triangle).
 *  L_N = mean over sign-changing interior edges e of 1 - cos(n_q(e), grad f(p_e)), where n_q is
 *        the normal of e's dual quad and grad f the SDF gradient (five-point stencil, two-point at
 *        the boundary) interpolated linearly at the edge's zero crossing p_e.
 *  L   = L_D + alpha_normal * L_N   (alpha_normal = 0.01 by default, the paper's alpha_1).
 *
 * The gradient dL/dverts is analytic (derivation in docs/sdc-losses.md) and checked by finite
 * differences in the tests. Results are identical for any thread count. */
#ifndef SDC_LOSS_H
#define SDC_LOSS_H

#include "sdc/grid.h"
#include "sdc/dual.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sdc_loss_options {
    double band;          /* band half-width in cells for L_D's node set (default 1.5 if <= 0) */
    double alpha_normal;  /* weight of L_N (default 0.01 if < 0) */
    int threads;          /* <= 0 means 1 */
} sdc_loss_options;

typedef struct sdc_loss_terms {
    double dist;          /* L_D */
    double normal;        /* L_N */
    double total;         /* L_D + alpha_normal * L_N */
    size_t band_nodes;    /* nodes in L_D's mean */
    size_t normal_edges;  /* edges in L_N's mean */
} sdc_loss_terms;

/* Evaluates the losses of the dual mesh d (built from the grid the network saw, which may be a
 * noisy copy) with per-cell vertices `verts` (d->ncells*3 floats, cell units) against the target
 * SDF `target` (same dimensions as the grid d was built from). If grad is non-NULL it receives
 * dL/dverts (d->ncells*3, overwritten). */
sdc_status sdc_loss_eval(const sdc_grid *target, const sdc_dual *d, const float *verts,
                         const sdc_loss_options *opt, sdc_loss_terms *out, float *grad);

#ifdef __cplusplus
}
#endif
#endif
