/* Internal: the SDC losses in double precision (what sdc_loss_eval wraps; the finite-difference
 * gradient checks call it directly so that the perturbations are not rounded to float). */
#ifndef SDC__LOSS_INTERNAL_H
#define SDC__LOSS_INTERNAL_H

#include "sdc/loss.h"

/* As sdc_loss_eval, with verts and grad in double (d->ncells*3 each; grad may be NULL). */
sdc_status sdc__loss_eval_d(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                            const double *verts, const sdc_loss_options *opt,
                            sdc_loss_terms *out, double *grad);

/* As sdc_loss_distance, in double (dtarget: nx*ny*nz doubles, may be NULL). */
sdc_status sdc__loss_distance_d(const sdc_grid *input, const sdc_grid *target, const sdc_dual *d,
                                const double *verts, double band, int band_by_mesh, int threads,
                                sdc_loss_terms *out, double *grad, double *dtarget);

#endif
