/* sdc/mc.h - Marching Cubes (topologically consistent, Lewiner et al. 2003 / Chernyaev MC33).
 *
 * sdc_mc_extract tiles every cell with the MC33 subcase Lewiner's algorithm selects (what
 * skimage.measure.marching_cubes(method='lewiner') runs): face ambiguities resolved by the
 * asymptotic decider, interior ambiguities by Lewiner's interior test, so the mesh of a closed
 * level set strictly inside the grid is a closed oriented 2-manifold. Vertex and triangle counts
 * equal skimage's on the same grid and level (tests/test_mc.c checks thousands of grids).
 *
 * Conventions (details and derivations in docs/mc.md):
 *  - a node is positive when its value is strictly above the level; a value equal to the level
 *    counts as non-positive (skimage's rule);
 *  - one vertex per crossed grid edge, shared by the cells around it, at the linear crossing
 *    t = (level - f(a)) / (f(b) - f(a)) (at node a itself when f(a) equals the level, so such
 *    meshes can hold zero-area triangles and coincident vertices, as skimage's);
 *  - subcases 6.1.2, 7.3, 10.2, 12.2, 13.3 and 13.4 add one interior vertex to their cell, at
 *    the mean of the cell's edge crossings;
 *  - triangles are counter-clockwise seen from the positive side (outward for an SDF negative
 *    inside); the mesh is in world coordinates (origin + spacing * index).
 * Vertex order: by node row (i, j), then crossed +i, +j, +k edges by k, then the row's interior
 * vertices; triangles by cell (i, j, k). The output is identical for any thread count.
 * Thread safety: reentrant; g is only read. */
#ifndef SDC_MC_H
#define SDC_MC_H

#include "sdc/grid.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sdc_mc_options {
    float level;        /* iso-level (0 for an SDF); must be finite */
    int threads;        /* OpenMP threads; <= 0 means 1 */
} sdc_mc_options;

/* level 0, 1 thread (what opt = NULL means). */
void sdc_mc_options_default(sdc_mc_options *o);

typedef struct sdc_mc_stats {
    size_t cells_active;      /* cells the surface crosses */
    size_t interior_vertices; /* interior vertices added by MC33 tilings (one per such cell) */
    size_t ambiguous_cells;   /* active cells that needed a face or interior test */
} sdc_mc_stats;

/* Extracts the level set of g into *out (previous contents are replaced; their storage is
 * reused when large enough; out must be a valid sdc_mesh, e.g. zero-initialised). opt may be NULL (level 0, one thread); stats may be NULL.
 * Returns SDC_ERR_INVALID for NULL arguments, a grid with a dimension < 2 or a non-finite level;
 * sdc_grid_check_geometry's status for a geometry it refuses (SDC_ERR_RANGE for nodes beyond the
 * float32 range, which would make infinite vertices);
 * SDC_ERR_NUMERIC if a crossed edge has a non-finite end value (NaN counts as not above the
 * level elsewhere); SDC_ERR_RANGE if the mesh would need more than 2^32-1 vertices;
 * SDC_ERR_NOMEM on allocation failure. On any failure *out is left empty. A level outside the
 * value range gives an empty mesh and SDC_OK. Temporary memory: about nx*ny*nz/8 bytes plus
 * 16 bytes per node row. */
sdc_status sdc_mc_extract(const sdc_grid *g, const sdc_mc_options *opt, sdc_mesh *out,
                          sdc_mc_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
