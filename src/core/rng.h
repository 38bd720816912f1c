/* The library's random generator (initialisation, shuffling, augmentation, noise), internal
 * and below every module: PCG32 (XSH-RR), explicit state, no global state. */
#ifndef SDC__CORE_RNG_H
#define SDC__CORE_RNG_H

#include <stdint.h>

typedef struct sdc__pcg32 { uint64_t state, inc; } sdc__pcg32;
void sdc__pcg32_seed(sdc__pcg32 *r, uint64_t seed, uint64_t seq);
uint32_t sdc__pcg32_next(sdc__pcg32 *r);

#endif
