/* Internal to the training module. */
#ifndef SDC__TRAIN_INTERNAL_H
#define SDC__TRAIN_INTERNAL_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/train.h"

/* splitmix64's finaliser of x + golden ratio (a bijection of 64-bit words). */
uint64_t sdc__train_mix64(uint64_t x);

/* out = the sub-grid of nodes lo..hi (inclusive) of in, with in's spacing and the origin of
 * node lo. Any previous contents of out are freed. */
sdc_status sdc__train_crop(sdc_grid *out, const sdc_grid *in, const size_t lo[3],
                           const size_t hi[3]);
/* A deep copy. */
sdc_status sdc__train_grid_copy(sdc_grid *out, const sdc_grid *in);

#endif
