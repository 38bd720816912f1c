/* sdc/mc.h - Marching Cubes (topologically consistent, Lewiner et al. 2003 / Chernyaev MC33).
 *
 * sdc_mc_extract produces the same triangulation as Lewiner's MC33 tables (the algorithm of
 * skimage.measure.marching_cubes(method='lewiner')): face ambiguities resolved by the asymptotic
 * decider, interior ambiguities by Lewiner's interior test, so the mesh of a closed level set
 * strictly inside the grid is a closed oriented 2-manifold. Vertices are the linear zero
 * crossings on grid edges, one per edge and shared, plus one interior vertex for the cube cases
 * whose tiling needs it. Triangles are counter-clockwise seen from the positive side (outward
 * for an SDF negative inside). The exact-zero rule is documented in docs/conventions.md.
 * The output is in world coordinates (origin + spacing * index) and identical for any thread
 * count. */
#ifndef SDC_MC_H
#define SDC_MC_H

#include "sdc/grid.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sdc_mc_options {
    float level;   /* iso-level (0 for an SDF) */
    int threads;   /* OpenMP threads; <= 0 means 1 */
} sdc_mc_options;

typedef struct sdc_mc_stats {
    size_t cells_active;     /* cells the surface crosses */
    size_t interior_vertices; /* extra cube-centre vertices added by MC33 tilings */
} sdc_mc_stats;

/* Extracts the level set of g into *out (any previous contents are freed). stats may be NULL.
 * Returns SDC_ERR_INVALID for bad arguments, SDC_ERR_RANGE if the mesh would need more than
 * 2^32-1 vertices, SDC_ERR_NOMEM on allocation failure (out left empty). */
sdc_status sdc_mc_extract(const sdc_grid *g, const sdc_mc_options *opt, sdc_mesh *out,
                          sdc_mc_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
