/* Shared test fixtures: a splitmix64 RNG with explicit state, analytic test geometry
 * (icosphere, box, cubic-cell grid bounds), mesh measures and temporary folders used by several
 * test programs.
 * Compiled into every test program with check.c. */
#ifndef SDC_TEST_FIXTURES_H
#define SDC_TEST_FIXTURES_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/sdc.h"
#include "sdc/din.h"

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

/* m = the mesh of nv vertices v (3 * nv doubles, rounded to float) and nt triangles t (3 * nt
 * indices); m's old contents are dropped, not freed. CHECKs the allocation. */
void fixture_mesh_from(sdc_mesh *m, const double *v, size_t nv, const uint32_t *t, size_t nt);
/* m = fixture_icosphere(level, r, ctr) as an sdc_mesh. */
void fixture_icosphere_mesh(sdc_mesh *m, int level, double r, const double ctr[3]);
/* m = the axis-aligned box [lo, hi] as 12 outward triangles. Vertex v has x from bit 2 of v,
 * y from bit 1, z from bit 0; each face's quad is oriented by its centre. */
void fixture_box_mesh(sdc_mesh *m, const double lo[3], const double hi[3]);

/* 1 if the files a and b (up to 1 GiB each) both read and have the same bytes, else 0. */
int fixture_same_file(const char *a, const char *b);
/* Creates a fresh folder /tmp/sdc-test-NAME-XXXXXX (mkdtemp) and stores its path in dir (n
 * bytes); on failure says why on stderr (perror) and returns -1. */
int fixture_temp_dir(char *dir, size_t n, const char *name);
/* Removes the folder dir and everything below it (rm -rf); says so on stderr when it cannot. */
void fixture_rm_rf(const char *dir);

/* DIN training samples (sdc_din_sample_mesh, count points) of an icosphere of radius r at the
 * origin, in the identity frame. Returns 0 on success. */
int fixture_din_sphere_samples(sdc_din_samples *s, double r, size_t count, int threads);

#endif
