/* sdc/untangle.h - self-intersection removal for dual meshes (DC, NDC, SDC), docs/untangle.md.
 *
 * Any dual mesh (one vertex per active cell, two triangles per quad: sdc_dual_to_mesh) can be
 * made free of self-intersections by moving vertices inside their cells: with every vertex at
 * its cell's centre the mesh consists of faces of the dual lattice, which meet only where they
 * share vertices, so the exact test of sdc_si_count (sdc/metrics.h) finds nothing. The pass
 * moves only the vertices of triangles that test intersecting or degenerate: each of the first
 * SDC_UNTANGLE_SHRINK_ROUNDS rounds moves them a tenth of the way to the centre (starting from
 * the vertex clamped into its cell), each later round puts them on the centre, until none is
 * flagged. Vertices already inside their cell stay
 * inside it (the centre and the halfway points are inside). */
#ifndef SDC_UNTANGLE_H
#define SDC_UNTANGLE_H

#include "sdc/grid.h"
#include "sdc/mesh.h"
#include "sdc/dual.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_UNTANGLE_SHRINK_ROUNDS 16
/* The fraction of a flagged vertex's offset from its cell centre kept by a shrinking round
 * (chosen on validation shapes with 1/3-cell noise: 0.5 cost 2.6 % CD, 0.75 0.9 %, 0.9 0.45 %;
 * docs/untangle.md). */
#define SDC_UNTANGLE_KEEP 0.9

typedef struct sdc_untangle_stats {
    size_t si_before;  /* sdc_si_count's si (intersecting + degenerate triangles) at the start */
    size_t si_after;   /* at the end: 0, except for cells narrower than a float step */
    size_t moved;      /* vertices moved */
    size_t centred;    /* of those, on their cell's centre at the end */
    int rounds;        /* rounds that moved vertices */
} sdc_untangle_stats;

/* Moves vertices of m, the mesh of d (sdc_dual_to_mesh: vertex c = cell c, world coordinates
 * of g's geometry), until it has no self-intersecting or degenerate triangle by
 * sdc_si_count's rules. The connectivity is unchanged. threads as sdc_si_count (the result
 * does not depend on it). Errors: SDC_ERR_INVALID (NULL, m->nv != d->ncells),
 * sdc_grid_check_geometry's and sdc_si_count's errors, SDC_ERR_NOMEM; on an error the
 * vertices may be partly moved. Working memory: sdc_si_count's plus 3 bytes per vertex and
 * 1 per triangle. Cost: one sdc_si_count per round (most meshes need 1-6 rounds). */
sdc_status sdc_dual_untangle(const sdc_grid *g, const sdc_dual *d, int threads, sdc_mesh *m,
                             sdc_untangle_stats *stats);
/* As sdc_dual_untangle, moving each flagged vertex c toward targets[3c..3c+2] (world
 * coordinates, m->nv rows) instead of its cell centre; targets = NULL is sdc_dual_untangle.
 * The guarantee above holds for the cell centres only: with other targets the pass ends when
 * every flagged vertex sits on its target, and si_after says what is left. The manifold
 * mesher's use: each patch vertex heads for its patch's mass point (Dual Marching Cubes'
 * vertex), since a cell with several patches has no single safe centre (docs/untangle.md). */
sdc_status sdc_dual_untangle_to(const sdc_grid *g, const sdc_dual *d, const float *targets,
                                int threads, sdc_mesh *m, sdc_untangle_stats *stats);
/* The whole pass on a mesh of g made by a dual mesher at `level` (DC, NDC, SDC; manifold = 1:
 * their --manifold connectivity, or DMC): rebuilds that connectivity (the meshers' is
 * deterministic) and calls sdc_dual_untangle, or with manifold sdc_dual_untangle_to toward the
 * patches' mass points. SDC_ERR_INVALID when m is not such a mesh (vertex count); else the
 * errors above. What `sdc mesh --no-self-intersections` runs. */
sdc_status sdc_dual_untangle_mesh(const sdc_grid *g, float level, int manifold, int threads,
                                  sdc_mesh *m, sdc_untangle_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
