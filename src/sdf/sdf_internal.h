/* Internal: what sdc_sdf_from_mesh (sdf.c) and sdc_sdf_points (points.c) share. */
#ifndef SDC__SDF_INTERNAL_H
#define SDC__SDF_INTERNAL_H

#include "sdc/geom.h"
#include "sdc/sdf.h"

/* The argument checks both entry points make: *o gets opt (the defaults when NULL) with
 * threads raised to at least 1 and a non-positive beta replaced by 2, *t gets xf (the
 * identity when NULL). Fails with SDC_ERR_INVALID on an unknown sign mode or a transform
 * that is not finite with a positive scale. */
sdc_status sdc__sdf_resolve(const sdc_sdf_options *opt, const sdc_sdf_transform *xf,
                            sdc_sdf_options *o, sdc_sdf_transform *t, sdc_diag *diag);
/* Builds the BVH of m in the frame xf (the nearest-triangle search of both) and zeroes *s
 * but for s->bvh_nodes. */
sdc_status sdc__sdf_build_bvh(const sdc_mesh *m, const sdc_sdf_transform *xf, sdc_bvh *bvh,
                              sdc_sdf_stats *s, sdc_diag *diag);
/* The sign pass of sdc_sdf_from_mesh for a closed 2-cycle: signs the unsigned distances in g
 * (node positions from g's geometry) of the mesh of bvh (sdc_bvh_prepare_winding done) by
 * propagation, checks the result against w at the check lattice and, if any check node
 * disagrees, evaluates w at every node instead (s->fell_back = 1, s->sign_used = WINDING).
 * Fills s's sign fields (sign_used, components, winding_evals, inside, checked, check_failed,
 * fell_back); the others are left alone. Separate so tests can feed it wrong distances.
 * SDC_ERR_NOMEM (g then unsigned) or SDC_OK. */
/* sdc_sdf_mesh_is_closed, telling out of memory apart: 1 closed, 0 not (or invalid input),
 * -1 an allocation failed (so the callers fail instead of signing by another method and
 * reporting the mesh open). */
int sdc__sdf_closed(const sdc_mesh *m);
sdc_status sdc__sdf_sign_closed(const sdc_bvh *bvh, sdc_grid *g, double beta, int threads,
                                sdc_sdf_stats *s);

#endif
