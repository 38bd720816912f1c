/* Shared test fixtures: a splitmix64 RNG with explicit state, analytic test geometry
 * (icosphere, cubic-cell grid bounds) and mesh measures used by several test programs.
 * Compiled into every test program with check.c. */
#ifndef SDC_TEST_FIXTURES_H
#define SDC_TEST_FIXTURES_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/sdc.h"

/* splitmix64: advances *s and returns the next 64-bit value. */
uint64_t fixture_splitmix64(uint64_t *s);
/* Uniform double in [0, 1): the top 53 bits of fixture_splitmix64. */
double fixture_unit(uint64_t *s);

/* Signed volume of a closed mesh (divergence theorem, summed in double): positive when outward. */
double fixture_signed_volume(const sdc_mesh *m);

/* Sets g's bounds so its cells are cubes of side h = 1/(max(nx, ny, nz) - 1), centred on the
 * origin (the longest axis spans [-0.5, 0.5]). */
void fixture_cubic_bounds(sdc_grid *g);

/* Icosphere of radius r about ctr: 20 * 4^level triangles, outward, in double. Returns malloc'd
 * arrays *pv (3 * *pnv coordinates) and *pt (3 * *pnt indices); the caller frees both. */
void fixture_icosphere(int level, double r, const double ctr[3], double **pv, size_t *pnv,
                       uint32_t **pt, size_t *pnt);

#endif
