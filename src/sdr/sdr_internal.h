/* Internal to the mesh regulariser (sdc/sdr.h): its naive double-precision reference. */
#ifndef SDC__SDR_INTERNAL_H
#define SDC__SDR_INTERNAL_H

#include "sdc/sdr.h"
#include "sdc/dual.h"
#include "sdc/sdcmesh.h"

/* sdc_sdr_mesh's private part: the network's frame (its dual, vertices and gradient scratch)
 * and the workspace of its forward, kept for the backward. */
typedef struct sdc__sdr_priv {
    sdc_sdc_frame f;
    sdc_nn_ws ws;
} sdc__sdr_priv;

/* sdc_sdr_mesh_build with the frame made for a backward (train = 1) or for the forward only. */
sdc_status sdc__sdr_mesh_build(sdc_sdr_mesh *sm, const sdc_grid *g, sdc_nn_model *mesher,
                               int train, int threads, sdc_diag *diag);

/* L_SDR of per-cell vertices verts (d->ncells*3 doubles, cell units) of the dual d of g (a
 * grid with the same spacing on every axis), by brute force: every band node against every
 * triangle (sdc_tri_closest_point, the lowest triangle index among equal distances), in double;
 * band nodes: |f_c| < band, or with by_mesh every node whose distance to M is below band.
 * dverts (d->ncells*3) and dvalues (nx*ny*nz) may be NULL; both are overwritten. *nodes (may be
 * NULL) receives the band size. Returns SDC_ERR_NOMEM or SDC_OK. */
sdc_status sdc__sdr_ref_loss(const sdc_grid *g, const sdc_dual *d, const double *verts,
                             double band, int by_mesh, double *loss, size_t *nodes,
                             double *dverts, double *dvalues);

#endif
