/* Internal: Marching Cubes entry point with skimage's behaviour on degenerate input. */
#ifndef SDC__MC_INTERNAL_H
#define SDC__MC_INTERNAL_H

#include <stdint.h>
#include "sdc/mc.h"

/* sdc_mc_extract with compat = 0. compat = 1 reproduces skimage 0.19 also where only values
 * exactly at the level can lead: its face test answers "yes" to both questions when the face's
 * test corner equals the level, so two cells sharing the face can disagree (a hole), and it
 * emits nothing for the case-13 face outcomes its tables call impossible. Used by the tests to
 * compare with skimage on grids full of exact level values. */
sdc_status sdc__mc_extract(const sdc_grid *g, const sdc_mc_options *opt, int compat,
                           sdc_mesh *out, sdc_mc_stats *stats);

/* Sign bits of a row of n values (bit k of out[k/64]: p[k] > level; unused bits zero); returns
 * 0 when none is set, 1 when all are, 2 otherwise. simd = 0 forces the scalar path. */
int sdc__mc_sign_bits(const float *p, size_t n, float level, uint64_t *out, int simd);

#endif
