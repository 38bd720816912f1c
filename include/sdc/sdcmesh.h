/* sdc/sdcmesh.h - the neural dual meshers: SDC (Self-Supervised Dual Contouring, sigmoid head)
 * and NDC (Neural Dual Contouring, linear head), one vertex per active cell from the sparse CNN
 * of sdc/nn.h on the dual connectivity of sdc/dual.h.
 *
 * Pipeline: the signs of the grid give the connectivity (sdc_dual_build: a node is inside when
 * value < level); the network is evaluated only at the active cells (sdc_nn_plan_build over
 * sdc_dual.cells, whose order it shares, so output row c is cell c); the vertex of cell
 * (i,j,k) is (i,j,k) + offset in cell units, and origin + spacing * that in world units.
 *  - Sigmoid head (SDC): offset = sigmoid(head_scale * x) is in (0,1) in exact arithmetic, but
 *    float sigmoid rounds to exactly 0 or 1 beyond |head_scale * x| ~ 17, so the mesher clamps
 *    offsets to [SDC_SDC_OFFSET_EPS, 1 - SDC_SDC_OFFSET_EPS] and, after rounding the world
 *    coordinate to float, steps it back inside if rounding put it on the cell's face: every
 *    vertex is strictly inside its cell (compared in double with origin + spacing * index).
 *  - Residual head (SDC): offset = sigmoid(logit(base) + head_scale * x), base the cell's
 *    clamped QEF point (below); the same strict-inside rule as the sigmoid head.
 *  - Linear head (NDC): offsets are clipped to [0, 1] (NDC's test-time rule), so a vertex may
 *    lie on its cell's boundary; stats->clipped counts the clipped cells.
 * The network sees the grid's values minus the level, in cell units (sdc_nn_grid_scale).
 * Works at any grid size: the network is fully convolutional with a 7^3 window.
 * Output bytes are identical for any thread count. */
#ifndef SDC_SDCMESH_H
#define SDC_SDCMESH_H

#include "sdc/grid.h"
#include "sdc/mesh.h"
#include "sdc/dual.h"
#include "sdc/nn.h"
#include "sdc/refine.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Smallest distance (cells) of a sigmoid-head vertex from its cell's faces. */
#define SDC_SDC_OFFSET_EPS 1e-6
/* The residual head's base offsets are clamped to [eps, 1 - eps] (a finite logit). */
#define SDC_SDC_BASE_EPS 0.01

/* The smooth-region gate's default thresholds in degrees (sdc_sdc_smooth_blend), chosen on
 * validation shapes (docs/gate.md). */
#define SDC_SDC_GATE_LO 20.0
#define SDC_SDC_GATE_HI 45.0
/* ... and of the gradient-defect test (| |grad f| - 1 |, dimensionless). */
#define SDC_SDC_GATE_DEFECT_LO 0.1
#define SDC_SDC_GATE_DEFECT_HI 0.3
/* ... and its fade with the grid's noise (sdc_grid_noise_estimate, cells): the gate acts fully
 * on grids whose estimate is at most LO and not at all from HI, since the QEF point is built
 * from the grid's finite-difference gradients, which noise scatters. A noise of std s reads
 * about s; exact SDFs of meshes 0.0003 to 0.1 (fine detail reads as noise). LO is the level
 * from which `--refine` takes a grid for noisy (SDC_REFINE_NOISY_SIGMA). */
#define SDC_SDC_GATE_NOISE_LO 0.1
#define SDC_SDC_GATE_NOISE_HI 0.2

typedef struct sdc_sdc_options {
    float level;  /* iso-level (0 for an SDF) */
    int threads;  /* OpenMP threads; <= 0 means 1 */
    int refine;   /* test-time refinement steps after the network (sdc/refine.h; 0: none) */
    double refine_lr; /* refinement's first Adam rate in cells per step (<= 0: the default) */
    double gate_lo, gate_hi; /* smooth-region gate in degrees (sdc_sdc_smooth_blend), applied
                              * after the network and before refinement; gate_hi <= 0: off;
                              * not applied to a linear head (NDC, the supervised baseline) */
    double gate_defect_lo, gate_defect_hi; /* its gradient-defect test (gate_defect_hi <= 0:
                                            * spread alone) */
    double gate_noise_lo, gate_noise_hi; /* its fade with the grid's noise estimate sigma
                                          * (cells): every cell's network weight w becomes
                                          * w + (1 - w) t, t = smoothstep of sigma from lo to
                                          * hi; gate_noise_hi <= 0: no fade */
    int tile;     /* the network runs over cubes of tile^3 cells, one at a time (<= 0:
                   * SDC_SDC_TILE): memory follows the largest tile's surface, not the grid's.
                   * The mesh does not depend on it (a cell's vertex depends only on the grid
                   * around it); smaller tiles cost time (each recomputes a rim of its
                   * neighbours' sites, 3 cells deep for the built-in networks) */
} sdc_sdc_options;

/* The default inference tile edge (cells): a grid of up to 64^3 cells is one tile. Measured on
 * an off-centre sphere (docs/RESULTS.md): at 256^3 the overlap's extra work is within the
 * noise of the CPU time while the peak memory falls from 330 to 110 MB and the time from 0.88
 * to 0.68 s (2 threads; fewer fresh pages to fault in); at 512^3 1.53 GB -> 0.70 GB. */
#define SDC_SDC_TILE 64

/* level 0, 1 thread, no refinement, the gate at SDC_SDC_GATE_LO..SDC_SDC_GATE_HI degrees,
 * SDC_SDC_GATE_DEFECT_LO..HI and SDC_SDC_GATE_NOISE_LO..HI (what sdc_sdc_extract uses for opt = NULL and `sdc mesh` for
 * an SDC model). */
void sdc_sdc_options_default(sdc_sdc_options *o);

typedef struct sdc_sdc_stats {
    size_t cells;    /* active cells (= vertices) */
    size_t quads;    /* quads (triangles = 2 * quads) */
    size_t clipped;  /* cells with an offset component clamped (linear head: outside [0,1];
                      * sigmoid head: saturated beyond the eps margin) */
    double loss_start, loss_end;  /* with refine: L before and after refinement */
    size_t gated;    /* with the gate: cells whose vertex moved toward the QEF point (w < 1) */
    double noise;    /* with the gate's noise fade: the grid's noise estimate (cells), else 0 */
    double gate_fade; /* the fade t applied (0: the gate in full, 1: the network alone) */
} sdc_sdc_stats;

/* Meshes g with the network `model` (3 outputs; sigmoid head = SDC, linear head = NDC). Any
 * previous contents of *out are freed; on failure *out is left empty. opt may be NULL
 * (sdc_sdc_options_default); stats may be NULL. The mesh is sdc_dual_to_mesh of the predicted vertices, in
 * world coordinates. Errors: SDC_ERR_INVALID (NULL, a model whose last layer does not have 3
 * channels, a non-finite level, bad geometry), SDC_ERR_NUMERIC (a non-finite grid value or
 * network output), SDC_ERR_RANGE (grid larger than the network's site limit), SDC_ERR_NOMEM.
 * Working memory: the dual connectivity, and the sparse plan and inference activations
 * (sdc_nn_ws_bytes) of the largest tile (sdc_sdc_options.tile), plus a shifted copy of the
 * grid when level != 0. */
sdc_status sdc_sdc_extract(const sdc_grid *g, const sdc_nn_model *model,
                           const sdc_sdc_options *opt, sdc_mesh *out, sdc_sdc_stats *stats);

/* As sdc_sdc_extract, with manifold dual connectivity (sdc/dual.h's sdc_dual_manifold_build,
 * docs/manifold.md): one vertex per surface patch (contour loop) of a cell instead of one per
 * cell. The network still gives one offset per cell (after the gate and refinement, as
 * sdc_sdc_extract); the sole patch of a cell takes the cell's vertex, so a grid where every cell
 * has one patch and no face vertex is inserted gives the bytes of sdc_sdc_extract. Each patch of
 * a cell with several takes the QEF point of its loop's Hermite data clamped into the cell
 * (sdc_dc_solve_manifold; strictly inside for the sigmoid heads, by SDC_SDC_OFFSET_EPS), which
 * measured closer to the surface than the cell's network offset moved by (patch mass point -
 * cell mass point) or the patch mass point. Face vertices (rare) lie on their face, at the
 * midpoint of their segment's edge crossings: the only vertices not strictly inside a cell. On a
 * level set closed inside the grid the mesh is a closed, oriented 2-manifold. mstats (may be
 * NULL) receives the connectivity's statistics. */
sdc_status sdc_sdc_extract_manifold(const sdc_grid *g, const sdc_nn_model *model,
                                    const sdc_sdc_options *opt, sdc_mesh *out,
                                    sdc_sdc_stats *stats, sdc_dual_manifold_stats *mstats);

/* Vertices from network offsets (ncells*3 each, row c = cell c of d), in cell units:
 * verts = cells + offsets, with the test-time rule of `head` applied when clip != 0 (sigmoid:
 * the eps margin; linear: [0,1]); clip = 0 adds the offsets as they are (training: the loss
 * gradient w.r.t. a vertex is then exactly the gradient w.r.t. its offset). Returns the number
 * of cells with a clipped component. verts may alias offsets. */
size_t sdc_sdc_offsets_to_cell(const sdc_dual *d, const float *offsets, sdc_nn_head head,
                               int clip, float *verts);

/* Cell-unit vertices to world coordinates, origin + spacing * v per axis, computed in double.
 * With strict != 0, each coordinate that rounding to float put on or outside its cell's face
 * (v strictly inside in cell units) is stepped back inside with nextafterf; with strict = 0 a
 * vertex inside or on its closed cell is kept in the closed cell the same way (vertices outside
 * their cell are converted as they are). n = d->ncells; world may alias cell. */
void sdc_sdc_cell_to_world(const sdc_grid *g, const sdc_dual *d, const float *cell, int strict,
                           float *world);

/* ---- The residual head (SDC_NN_HEAD_RESIDUAL) ----------------------------------------------
 * The network corrects a classical vertex instead of predicting one from nothing:
 *   base   = the cell's Dual Contouring point (QEF of the grid's Hermite data, clamped into the
 *            cell: sdc_dc_solve with clamp = 1), in cell units, clamped to
 *            [SDC_SDC_BASE_EPS, 1 - SDC_SDC_BASE_EPS];
 *   offset = sigmoid(logit(base) + head_scale * x), x the network's output.
 * x = 0 gives the base itself; any x keeps the vertex strictly inside the cell (the sigmoid
 * head's rule applies at test time). On smooth surfaces the QEF point is already accurate, so
 * the network only has to learn the corrections (noise, sharp and thin features). The base is
 * a constant of the input grid here: its gradient with respect to the grid values is not
 * propagated (sdc_nn_backward's dvalues holds only the network's part). */

/* base [ncells][3] of every active cell of d (built from g at level 0). Allocates nothing
 * besides sdc_dc_solve's working memory; SDC_ERR_INVALID for NULL or a d not built from g. */
sdc_status sdc_sdc_base_offsets(const sdc_grid *g, const sdc_dual *d, int threads, float *base);
/* offsets[t] = sigmoid(logit(base[t]) + head_scale * x[t]), t < 3n (computed in double).
 * offsets may alias x. */
void sdc_sdc_residual_forward(const float *base, const float *x, float head_scale, size_t n,
                              float *offsets);
/* dx[t] = doffsets[t] * head_scale * o (1 - o), o = offsets[t] of the forward pass; dx may
 * alias doffsets. */
void sdc_sdc_residual_backward(const float *offsets, const float *doffsets, float head_scale,
                               size_t n, float *dx);

/* ---- The smooth-region gate ---------------------------------------------------------------
 * A learned vertex is no more precise than the network's fit, which scatters by a few hundredths
 * of a cell on smooth surfaces, where the classical estimate is already second-order accurate.
 * The gate keeps the network where it helps and the classical point where it is exact
 * (docs/gate.md):
 *   s = sdc_dc_normal_spread of the cell (the largest angle between a Hermite normal and their
 *       mean), in degrees; e = its gradient defect (the largest | |grad f| - 1 | at the nodes
 *       of its sign-changing edges);
 *   w = max(smoothstep((s - lo) / (hi - lo)), smoothstep((e - defect_lo) / (defect_hi -
 *       defect_lo))), each 0 below its lo and 1 above its hi (the second term only when
 *       defect_hi > 0);
 *   offset = w * network offset + (1 - w) * base, base as for the residual head (the clamped QEF
 *   point, kept SDC_SDC_BASE_EPS inside the cell).
 * On exact SDFs of smooth shapes most cells pass both tests; sharp edges, corners and thin parts
 * spread their normals by tens of degrees, the finite differences that straddle the medial axis
 * (thin walls, concave edges) are shorter than 1, and noise of a tenth of a cell or more fails
 * both, so the network keeps those cells. A field that is not a distance (a scaled SDF, an
 * occupancy) fails the defect test everywhere and is meshed by the network alone. The blend is
 * a convex combination: the vertex stays in its cell. The gate is a fixed rule of the input
 * grid, not trained. */

/* The smoothstep above: 0 for x <= lo, 1 for x >= hi (also for a NaN x: 0). */
double sdc_sdc_gate_weight(double x, double lo, double hi);
/* The gate's two ingredients for the cells of d (built from g at level 0): w [ncells], the
 * network's weight per cell, and base [ncells][3], the clamped QEF offsets (cell units).
 * Errors as sdc_sdc_smooth_blend. Used by training with the gate in the loop
 * (docs/training.md, key gate), whose loss gradient then reaches the network times w. */
sdc_status sdc_sdc_gate_weights(const sdc_grid *g, const sdc_dual *d, double lo_deg,
                                double hi_deg, double defect_lo, double defect_hi, int threads,
                                double *w, float *base);
/* offsets[c] = w[c] offsets[c] + (1 - w[c]) base[c] per cell (computed in double; cells with
 * w >= 1 untouched), c < n. */
void sdc_sdc_gate_apply(const double *w, const float *base, size_t n, float *offsets);
/* Applies the gate to offsets [ncells][3] (cell units, after the head) of the cells of d
 * (built from g at level 0). gated (may be NULL) receives the number of cells with w < 1.
 * SDC_ERR_INVALID for NULL, non-finite or unordered thresholds (need 0 <= lo < hi, and
 * 0 <= defect_lo < defect_hi unless defect_hi <= 0); SDC_ERR_NOMEM. Working memory: 28 bytes
 * per active cell. */
sdc_status sdc_sdc_smooth_blend(const sdc_grid *g, const sdc_dual *d, double lo_deg,
                                double hi_deg, double defect_lo, double defect_hi, int threads,
                                float *offsets, size_t *gated);

/* ---- Training helper ---------------------------------------------------------------------
 * One shape's forward pass, laid out for a training step:
 *   sdc_sdc_frame f;  sdc_sdc_frame_build(&f, model, input, 1, threads);
 *   sdc_nn_ws ws;     sdc_nn_ws_init(&ws, model, &f.plan, 1);
 *   sdc_sdc_frame_forward(&f, model, &ws, input, threads);        // f.offsets, f.verts
 *   sdc_loss_eval(input, target, &f.dual, f.verts, &lo, &terms, f.grad);
 *   sdc_nn_backward(model, &f.plan, &ws, input, f.scale, f.grad, NULL, threads);
 * verts = cells + offsets without clipping, so dL/doffset = dL/dverts = f.grad. The level is 0
 * (an SDF). */
typedef struct sdc_sdc_frame {
    sdc_dual dual;        /* connectivity of the input at level 0 */
    sdc_nn_plan plan;     /* sparse plan over dual.cells (output row c = cell c) */
    float scale;          /* sdc_nn_grid_scale(input) */
    float *offsets;       /* dual.ncells*3: the network's outputs after the head */
    float *verts;         /* dual.ncells*3: cells + offsets (cell units, unclipped) */
    float *grad;          /* dual.ncells*3: scratch for dL/dverts (the caller fills it) */
    float *base;          /* residual head only (else NULL): dual.ncells*3 base offsets; the
                           * caller turns f.grad into the network's gradient with
                           * sdc_sdc_residual_backward(f.offsets, f.grad, scale, n, f.grad) */
} sdc_sdc_frame;

/* Builds the connectivity and the plan (for_training: with the inverse maps backward needs)
 * and allocates the three arrays. On failure *f is zeroed. Free with sdc_sdc_frame_free. */
sdc_status sdc_sdc_frame_build(sdc_sdc_frame *f, const sdc_nn_model *model,
                               const sdc_grid *input, int for_training, int threads);
/* Runs the network (ws built for f->plan; training mode keeps activations for backward) and
 * fills f->offsets and f->verts. SDC_ERR_NUMERIC if an output is not finite. */
sdc_status sdc_sdc_frame_forward(sdc_sdc_frame *f, const sdc_nn_model *model, sdc_nn_ws *ws,
                                 const sdc_grid *input, int threads);
/* Frees everything and zeroes *f. Safe on a zeroed frame and on NULL. */
void sdc_sdc_frame_free(sdc_sdc_frame *f);

#ifdef __cplusplus
}
#endif
#endif
