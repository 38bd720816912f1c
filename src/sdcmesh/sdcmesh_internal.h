/* Internal to the learned meshers (src/sdcmesh). */
#ifndef SDC__SDCMESH_INTERNAL_H
#define SDC__SDCMESH_INTERNAL_H

#include "sdc/sdcmesh.h"

/* The smooth-region gate's blend (gate.c) with its weights faded toward the network by fade
 * in [0, 1) (sdc_sdc_smooth_blend is fade 0; sdc_sdc_extract's noise fade passes its t). */
sdc_status sdc__sdc_gate_blend(const sdc_grid *g, const sdc_dual *d, double lo_deg,
                               double hi_deg, double defect_lo, double defect_hi, double fade,
                               int threads, float *offsets, size_t *gated);

/* sdc_sdc_base_offsets, and with spread/defect non-NULL also each cell's normal spread and
 * gradient defect (sdc_dc_normal_spread's) from the same pass over the Hermite data, which the
 * smooth-region gate needs beside the base. */
sdc_status sdc__sdc_base_spread(const sdc_grid *g, const sdc_dual *d, int threads, float *base,
                                float *spread, float *defect);

/* The network's offsets [ncells][3] (after the head's activation, before the residual base)
 * of every cell of d, computed over tiles of tile^3 cells (tiles.c; tile 0: SDC_SDC_TILE); the
 * bits do not depend on the tile. */
sdc_status sdc__sdc_forward_tiled(const sdc_nn_model *m, const sdc_grid *in, const sdc_dual *d,
                                  float scale, size_t tile, int threads, float *offsets);

#endif
