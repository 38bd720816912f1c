/* sdc/loss.h - the self-supervised SDC mesh losses (the paper's section 4.1, eqs. 3-6).
 *
 * The mesh M is the dual mesh of a grid (sdc/dual.h): one vertex per active cell, in GRID
 * (cell) units - vertex of cell (i,j,k) = (i,j,k) + offset, offset in (0,1)^3 for the SDC
 * head - and two triangles per quad, (q0,q1,q2) and (q0,q2,q3). Working in cell units makes the
 * losses independent of the grid's world size: target values are converted to cell units by
 * h = 1/sdc_nn_grid_scale(target) (the spacing). On a grid whose spacing differs per axis,
 * positions are measured in the frame x = s * (index + offset), s[a] = spacing[a] / h, so that
 * distances stay true world distances / h; s = (1,1,1) on the usual cubic-cell grids.
 *
 * Two grids. `input` is the grid the connectivity d was built from and the network saw (during
 * training: the clean SDF plus noise); `target` is the SDF the losses measure against (the
 * clean SDF: the paper adds noise to the network's input only, and a target that is itself
 * noisy would teach the network to reproduce the noise). Both have the same dimensions and
 * geometry; pass the same grid twice when there is no noise.
 *
 *  L_D = mean over band nodes g of (|f(g) - level| - d(g, M))^2, f the target (cell units),
 *        d the exact point-to-triangle distance from g to M; band nodes: |f(g) - level| < band.
 *        The nearest triangle is found by an expanding search over the quads bucketed by their
 *        grid edge, stopped by a lower bound that holds for any vertex positions (vertices
 *        outside their cells widen it), so it is exact, not approximate.
 *  L_N = mean over the quads of d (one per sign-changing interior edge e of `input`) of
 *        1 - cos(n_q, n_e): n_q = (q2 - q0) x (q3 - q1), the quad's vector area (equal to the
 *        sum of its two triangles' area-weighted normals); n_e = (1 - t) n(g0) + t n(g1), the
 *        unit target gradients at the edge's endpoints (five-point stencil; central difference
 *        one node from the boundary, one-sided on it) interpolated at the input's linear zero
 *        crossing t = (level - f_in(g0)) / (f_in(g1) - f_in(g0)). Edges where n_e = 0 are left
 *        out of the mean; a zero-area quad counts 1 with zero gradient.
 *  L   = L_D + alpha_normal * L_N   (alpha_normal = 0.01 by default, the paper's alpha_1).
 * docs/sdc-losses.md has the choices, the search bound and the gradient derivations.
 *
 * The gradient dL/dverts is analytic and checked by finite differences in the tests. Sums are
 * in double over per-node / per-quad terms reduced in a fixed order: results are bitwise
 * identical for any thread count. */
#ifndef SDC_LOSS_H
#define SDC_LOSS_H

#include "sdc/grid.h"
#include "sdc/dual.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_LOSS_DEFAULT_BAND 1.5
#define SDC_LOSS_DEFAULT_ALPHA 0.01

/* sdc_loss_options_default() fills the defaults; NULL options mean the same. */
typedef struct sdc_loss_options {
    double band;          /* L_D band half-width in cells; <= 0 (or NaN) means 1.5 */
    double alpha_normal;  /* weight of L_N; < 0 (or NaN) means 0.01; 0 leaves L_N out of the
                           * total (it is still reported) */
    int threads;          /* OpenMP threads; <= 0 means 1 */
} sdc_loss_options;

/* band 1.5, alpha_normal 0.01, threads 1. */
void sdc_loss_options_default(sdc_loss_options *opt);

typedef struct sdc_loss_terms {
    double dist;          /* L_D */
    double normal;        /* L_N */
    double total;         /* L_D + alpha * L_N, with the alpha actually used */
    double alpha;         /* the alpha used */
    size_t band_nodes;    /* nodes in L_D's mean (0 when M has no triangle: L_D = 0) */
    size_t normal_edges;  /* edges in L_N's mean */
    double dist_max;      /* largest |(|f| - d)| over the band nodes (cells) */
    double search_radius; /* largest search radius needed (Chebyshev, in nodes) */
} sdc_loss_terms;

/* Evaluates the losses of the dual mesh d with per-cell vertices `verts` (d->ncells*3 floats,
 * cell units, any position: the search stays exact for vertices outside their cells) built from
 * `input` at level d->level, against `target` (same dims as d; same spacing as input). If grad
 * is non-NULL it receives dL/dverts (d->ncells*3 floats, cell units, overwritten). opt may be
 * NULL (defaults). out receives the terms (required).
 * Errors: SDC_ERR_INVALID (NULL, dims or spacing mismatch, a quad's cell index >= ncells, a
 * non-finite vertex, quads not in the builder's order), SDC_ERR_NUMERIC (a non-finite value in
 * either grid), SDC_ERR_RANGE (2^32 nodes or 2^31 quads and more), SDC_ERR_NOMEM.
 * Allocates working memory per call, nothing kept between calls: 4 bytes per grid node (quad
 * buckets), about 76 per band node, 112 per quad and 72 per vertex. On failure *out and grad are
 * unspecified. */
sdc_status sdc_loss_eval(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                         const float *verts, const sdc_loss_options *opt, sdc_loss_terms *out,
                         float *grad);

/* L_D alone (L_N is not computed: out->normal = 0, alpha 0) with its gradients w.r.t. both
 * the vertices and the target's values, for losses where the target is itself a function being
 * learnt (the mesh regulariser L_SDR of sdc/sdr.h). The band is L_D's (|f_c(g)| < band) when
 * band_by_mesh is 0; otherwise it is the nodes within band cells of M itself, d(g, M) < band
 * (the paper's "regular grid nodes close to the surface of the mesh": a learnt f may be small
 * far from its surface, where L_D's band would take nodes no surface is near). grad (may be
 * NULL): dL_D/dverts as sdc_loss_eval. dtarget (may be NULL): nx*ny*nz floats, overwritten,
 * dL_D/d target->values[g] in the values' own (world) units: 2 (|f_c(g)| - d(g, M))
 * sgn(f(g) - level) / (h |B|) at each band node g (f_c = (f - level) / h), 0 elsewhere (and 0
 * at a node exactly on the level). Band membership and the nearest triangle are held fixed:
 * both are piecewise constant (the loss jumps by a node's residual^2 / |B| where it enters or
 * leaves the band). band <= 0 means 1.5 cells. Errors as sdc_loss_eval. */
sdc_status sdc_loss_distance(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                             const float *verts, double band, int band_by_mesh, int threads,
                             sdc_loss_terms *out, float *grad, float *dtarget);

/* Converts world-coordinate vertices (e.g. from sdc_dc_solve) to cell units:
 * (v - origin) / spacing per axis, in double then rounded. n vertices; out may alias in. */
void sdc_loss_world_to_cell(const sdc_grid *g, const float *world, size_t n, float *cell);

#ifdef __cplusplus
}
#endif
#endif
