/* Bit counting, internal and below every module (the meshers' per-row crossing and
 * active-cell masks). */
#ifndef SDC__CORE_BITS_H
#define SDC__CORE_BITS_H

#include <stdint.h>

/* Population count. Baseline x86-64 has no POPCNT instruction and gcc's fallback is a library
 * call, so without -mpopcnt the SWAR count (branch-free) is inlined. */
static inline unsigned sdc__popcount64(uint64_t x)
{
#if defined(__POPCNT__)
    return (unsigned)__builtin_popcountll(x);
#else
    x = x - ((x >> 1) & 0x5555555555555555ull);
    x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
    x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
    return (unsigned)((x * 0x0101010101010101ull) >> 56);
#endif
}

/* Trailing zeros of x != 0. */
static inline unsigned sdc__ctz64(uint64_t x)
{
#if defined(__GNUC__)
    return (unsigned)__builtin_ctzll(x);
#else
    unsigned n = 0;
    while (!(x & 1)) {
        x >>= 1;
        n++;
    }
    return n;
#endif
}

#endif
