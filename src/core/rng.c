/* PCG32 (core/rng.h): M. O'Neill, "PCG: a family of simple fast space-efficient statistically
 * good algorithms for random number generation", 2014; 64-bit LCG state, XSH-RR output. */
#include "core/rng.h"

uint32_t sdc__pcg32_next(sdc__pcg32 *r)
{
    uint64_t old = r->state;
    r->state = old * 6364136223846793005ULL + r->inc;
    uint32_t xs = (uint32_t)(((old >> 18) ^ old) >> 27);
    uint32_t rot = (uint32_t)(old >> 59);
    return (xs >> rot) | (xs << ((32 - rot) & 31));
}

void sdc__pcg32_seed(sdc__pcg32 *r, uint64_t seed, uint64_t seq)
{
    r->state = 0;
    r->inc = (seq << 1) | 1u;
    sdc__pcg32_next(r);
    r->state += seed;
    sdc__pcg32_next(r);
}
