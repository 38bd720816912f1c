/* Internal to the mesh regulariser (sdc/sdr.h): its naive double-precision reference. */
#ifndef SDC__SDR_INTERNAL_H
#define SDC__SDR_INTERNAL_H

#include "sdc/sdr.h"
#include "sdc/dual.h"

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
