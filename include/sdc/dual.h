/* sdc/dual.h - dual (Dual Contouring) connectivity and the classic Dual Contouring mesher.
 *
 * Connectivity (shared by DC, NDC and SDC; REFERENCE.md "Dual Contouring connectivity"):
 * a node is inside when its value < level. A cell (i,j,k), spanning nodes i..i+1 per axis, is
 * active when its 8 corners are not all on the same side; each active cell gets one vertex.
 * Every interior grid edge (all 4 incident cells inside the grid) whose endpoints are on
 * different sides emits one quad over its 4 incident cells, split into two triangles along a
 * fixed diagonal, counter-clockwise seen from outside.
 *
 * Dual Contouring (Ju et al. 2002, as the SDC paper's baseline on SDF grids): Hermite data from
 * the grid (the linear zero crossing on each sign-changing edge and the normalised central-
 * difference gradient interpolated there), one QEF per active cell solved centred on the mass
 * point with a symmetric eigen decomposition and a relative eigenvalue cutoff; a cell whose QEF
 * is degenerate falls back to the mass point. Vertices are unconstrained by default; with
 * clamp = 1 they are clamped into their cells. */
#ifndef SDC_DUAL_H
#define SDC_DUAL_H

#include <stdint.h>
#include "sdc/grid.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One quad of the dual mesh: the interior sign-changing grid edge it crosses and its four
 * cells (indices into sdc_dual.cells), ordered so that the triangles (q[0],q[1],q[2]) and
 * (q[0],q[2],q[3]) are counter-clockwise seen from outside. */
typedef struct sdc_dual_quad {
    uint32_t q[4];
    uint32_t node[3];   /* lower endpoint of the edge (node indices) */
    uint8_t axis;       /* 0 = x, 1 = y, 2 = z */
    uint8_t lower_inside; /* 1 if the lower endpoint is inside (value < level) */
} sdc_dual_quad;

typedef struct sdc_dual {
    size_t ncells;          /* active cells */
    uint32_t *cells;        /* ncells*3 cell coordinates (i,j,k), in x-slowest linear order */
    size_t nquads;
    sdc_dual_quad *quads;   /* in a deterministic order (see docs/conventions.md) */
} sdc_dual;

/* Builds the connectivity of g at `level`. Identical for any thread count. */
sdc_status sdc_dual_build(const sdc_grid *g, float level, int threads, sdc_dual *out);
void sdc_dual_free(sdc_dual *d);
/* Index of cell (i,j,k) in d->cells, or -1 if it is not active (binary search). */
long long sdc_dual_find_cell(const sdc_dual *d, uint32_t i, uint32_t j, uint32_t k);
/* Makes a mesh from per-cell vertex positions (ncells*3 floats, world coordinates): vertex c of
 * the mesh is cell c, triangles 2 per quad in quad order. *out is replaced. */
sdc_status sdc_dual_to_mesh(const sdc_dual *d, const float *cell_verts, sdc_mesh *out);

typedef struct sdc_dc_options {
    float level;       /* iso-level (0 for an SDF) */
    int clamp;         /* 1: clamp each vertex into its cell */
    double cutoff;     /* relative eigenvalue cutoff of the QEF solve (default 0.1 if <= 0) */
    int threads;       /* <= 0 means 1 */
} sdc_dc_options;

typedef struct sdc_dc_stats {
    size_t cells;       /* active cells (= vertices) */
    size_t quads;
    size_t fallbacks;   /* cells that used the mass point because the QEF was degenerate */
    size_t clamped;     /* cells whose QEF solution left the cell (clamped if opt->clamp) */
} sdc_dc_stats;

sdc_status sdc_dc_extract(const sdc_grid *g, const sdc_dc_options *opt, sdc_mesh *out,
                          sdc_dc_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
