/* sdc/sdr.h - the mesh regulariser L_SDR of the SDC paper (its Sec. 3.2, eq. 7): how far a
 * predicted SDF grid is from being the distance field of the mesh a frozen learned mesher
 * extracts from it.
 *
 * For grid values f (an SDF sampled at the nodes of g, world units, level 0) the frozen network
 * (an SDC or NDC model, sdc/nn.h) gives one vertex per sign-changing cell, v = v(f), and Dual
 * Contouring's connectivity of f gives the mesh M(f). Then
 *
 *   L_SDR(f) = mean over the near-surface nodes g of (|f_c(g)| - d(g, M(f)))^2
 *
 * in cell units (f_c = f / h, d the exact point-to-triangle distance in cells; near-surface
 * nodes: those within band cells of M, the paper's "regular grid nodes close to the surface of
 * the mesh", or optionally |f_c(g)| < band, the nodes of L_D in sdc/loss.h, which this then is
 * with the target equal to the input). A learnt f need not be a distance away from its surface
 * (a clamped training loss leaves it small there): L_D's set would take such nodes with no
 * surface near, which is why the mesh's own neighbourhood is the default. Where the paper measures in world units, L_SDR here is that figure divided by h^2
 * (its weight scales accordingly). It is L_D with the target made the variable: the gradient
 * with respect to the values has two parts,
 *
 *   dL/df = dL_D/d target (direct: 2 (|f_c| - d) sgn f / (h |B|) at the band nodes)
 *         + (dL_D/dv) (dv/df)       (through the mesh: the network's input gradient),
 *
 * so training a function through it pulls f towards the distance to its own extracted surface
 * and moves the surface itself. The connectivity, the band and each node's nearest triangle
 * are piecewise constant in f and carry no gradient. The vertices are the network's alone (no
 * smooth-region gate, no untangling: the function the paper differentiates), unclipped.
 *
 * Deterministic: the same bits for any thread count (the network's and the loss's reductions
 * are fixed-order). tests/test_sdr.c checks the gradient by finite differences through the
 * network and the value against a brute-force reference. */
#ifndef SDC_SDR_H
#define SDC_SDR_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/grid.h"
#include "sdc/nn.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Which nodes are near the surface. */
typedef enum sdc_sdr_nodes {
    SDC_SDR_NODES_MESH = 0,  /* d(g, M) < band: nodes close to the extracted mesh (default) */
    SDC_SDR_NODES_VALUE = 1  /* |f_c(g)| < band: L_D's nodes (an SDF's own near-surface set) */
} sdc_sdr_nodes;

typedef struct sdc_sdr_options {
    double band;  /* near-surface distance in cells (<= 0 or NaN: 1.5, L_D's band) */
    int nodes;    /* sdc_sdr_nodes */
    int threads;  /* OpenMP threads (<= 0: 1); results do not depend on it */
} sdc_sdr_options;

/* band 1.5, nodes SDC_SDR_NODES_MESH, threads 1. */
void sdc_sdr_options_default(sdc_sdr_options *o);

typedef struct sdc_sdr_terms {
    double loss;      /* L_SDR (cells^2); 0 when the grid has no sign change */
    size_t nodes;     /* near-surface nodes in the mean */
    size_t verts;     /* mesh vertices (sign-changing cells) */
    size_t tris;      /* mesh triangles (two per quad) */
} sdc_sdr_terms;

/* Evaluates L_SDR of the values of g (has_geometry not required: the spacing must be positive;
 * level 0) under the frozen model `mesher`, and, when dvalues is not NULL, dL/d values into
 * dvalues (nx*ny*nz floats, the grid's layout, overwritten, world units of the values). The
 * model is only read except for its gradient buffers, which this allocates when missing
 * (sdc_nn_model_alloc_train) and overwrites; its parameters are not changed. o may be NULL.
 * A grid without a sign change gives loss 0 and a zero gradient. Errors (diag, may be NULL,
 * says why): SDC_ERR_INVALID (NULL, a grid smaller than 2 nodes on an axis), SDC_ERR_NUMERIC
 * (a non-finite value, or a non-finite network output), SDC_ERR_RANGE, SDC_ERR_NOMEM. Working
 * memory: the network's training workspace over the surface cells plus sdc_loss_distance's. */
sdc_status sdc_sdr_eval(const sdc_grid *g, sdc_nn_model *mesher, const sdc_sdr_options *o,
                        sdc_sdr_terms *out, float *dvalues, sdc_diag *diag);

/* The loss part alone for given vertices (cell units, one per active cell of g at level 0 in
 * sdc_dual_build's order, nverts of them), with dL/dverts (grad, nverts*3, may be NULL) and the
 * direct dL/dvalues (dvalues, may be NULL): what sdc_sdr_eval composes with the network.
 * SDC_ERR_INVALID also when nverts differs from the number of active cells. */
sdc_status sdc_sdr_eval_verts(const sdc_grid *g, const float *verts, size_t nverts,
                              const sdc_sdr_options *o, sdc_sdr_terms *out, float *grad,
                              float *dvalues, sdc_diag *diag);

/* ---- Point-sampled variants (the paper's sampling ablation) ----------------------------------
 * L_SDR at points that are not grid nodes, whose values the caller computes itself (a decoder
 * evaluated at them): points drawn on the extracted mesh ("surface", where d = 0 and the term
 * is f(p)^2 with p moving with the mesh), or drawn on it and moved along the normal ("near").
 * The mesh is built once (sdc_sdr_mesh_build), the point terms give dL/dverts
 * (sdc_sdr_points_loss), and sdc_sdr_mesh_backward carries that back to the grid values. */
typedef struct sdc_sdr_mesh {
    size_t nverts, ntris;
    float *verts;     /* nverts*3: the network's vertices in cell units (unclipped) */
    uint32_t *tris;   /* ntris*3: Dual Contouring's triangles of the grid's sign changes */
    void *priv;       /* the network's frame and workspace, kept for the backward */
} sdc_sdr_mesh;

/* The mesh of g under the frozen mesher (a zeroed *sm on failure; free with
 * sdc_sdr_mesh_free, safe on a zeroed one). A grid without a sign change gives 0 triangles.
 * Errors as sdc_sdr_eval. */
sdc_status sdc_sdr_mesh_build(sdc_sdr_mesh *sm, const sdc_grid *g, sdc_nn_model *mesher,
                              int threads, sdc_diag *diag);
/* dvalues (nx*ny*nz, overwritten) = (dL/dverts)(dverts/dvalues) through the network, for
 * dverts (nverts*3, cell units); the mesher's gradient buffers are overwritten with
 * (dL/dverts)(dverts/dparams), the same backward's parameter gradient (stage 3 of single-view
 * reconstruction trains the mesher with it, sdc/svr.h). */
sdc_status sdc_sdr_mesh_backward(sdc_sdr_mesh *sm, const sdc_grid *g, sdc_nn_model *mesher,
                                 const float *dverts, float *dvalues, int threads);
void sdc_sdr_mesh_free(sdc_sdr_mesh *sm);

/* loss = mean over the n points q (cell units, n*3) of (|fq| - d(q, M))^2, fq their values in
 * cells, d the exact distance to sm's triangles. dfq (n, may be NULL): dloss/dfq; dverts
 * (nverts*3, may be NULL, accumulated +=): dloss/dverts through each point's nearest triangle
 * (the point held fixed).
 * Same bits for any thread count. Errors:
 * SDC_ERR_INVALID (NULL, no triangles, n == 0), SDC_ERR_NUMERIC, SDC_ERR_NOMEM. */
sdc_status sdc_sdr_points_loss(const sdc_sdr_mesh *sm, const double *q, const double *fq,
                               size_t n, int threads, double *loss, double *dfq, double *dverts);

#ifdef __cplusplus
}
#endif
#endif
