/* Internal to the learned meshers (src/sdcmesh). */
#ifndef SDC__SDCMESH_INTERNAL_H
#define SDC__SDCMESH_INTERNAL_H

#include "sdc/sdcmesh.h"

/* sdc_sdc_base_offsets, and with spread/defect non-NULL also each cell's normal spread and
 * gradient defect (sdc_dc_normal_spread's) from the same pass over the Hermite data, which the
 * smooth-region gate needs beside the base. */
sdc_status sdc__sdc_base_spread(const sdc_grid *g, const sdc_dual *d, int threads, float *base,
                                float *spread, float *defect);

#endif
