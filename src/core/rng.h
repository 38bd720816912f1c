/* The library's random generators (initialisation, shuffling, augmentation, noise, sampling),
 * internal and below every module: PCG32 (XSH-RR), explicit state, no global state; and
 * splitmix64's mixing function, for counter-based streams and keys. */
#ifndef SDC__CORE_RNG_H
#define SDC__CORE_RNG_H

#include <stdint.h>

typedef struct sdc__pcg32 { uint64_t state, inc; } sdc__pcg32;
void sdc__pcg32_seed(sdc__pcg32 *r, uint64_t seed, uint64_t seq);
uint32_t sdc__pcg32_next(sdc__pcg32 *r);

/* splitmix64's golden-ratio increment and its finaliser (Steele, Lea, Flood, "Fast splittable
 * pseudorandom number generators", 2014): a bijection of 64-bit words. */
#define SDC__GOLDEN64 0x9E3779B97F4A7C15ull
static inline uint64_t sdc__splitmix64_mix(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
/* One splitmix64 output for state x: the finaliser of x + the golden ratio. */
static inline uint64_t sdc__splitmix64(uint64_t x)
{
    return sdc__splitmix64_mix(x + SDC__GOLDEN64);
}

#endif
