/* sdc/dual.h - dual (Dual Contouring) connectivity and the classic Dual Contouring mesher.
 *
 * Connectivity (shared by DC, NDC and SDC; REFERENCE.md "Dual Contouring connectivity",
 * conventions in docs/dc.md): a node is inside when its value < level, so a node exactly at
 * the level is outside. A cell (i,j,k), spanning nodes i..i+1 per axis, is active when its 8
 * corners are not all on the same side; each active cell gets one vertex. Every interior grid
 * edge (all 4 incident cells inside the grid) whose endpoints are on different sides emits one
 * quad over its 4 incident cells, split into two triangles along a fixed diagonal,
 * counter-clockwise seen from outside (outward normals for an SDF negative inside).
 * Sign-changing edges on the grid's boundary faces emit nothing. An edge along axis a is
 * interior only when its other two coordinates are neither 0 nor the last, so a grid with 2
 * nodes along an axis has interior edges only along that axis (2 x 3 x 3: the x edge through
 * the middle) and one with 2 nodes along two axes (2 x 2 x N) has none. Such a grid is too thin
 * for dual connectivity wherever the level set crosses no interior edge: its cells are active
 * (sdc_dual.ncells > 0, a vertex each) but nquads = 0 and the mesh has no triangles, where
 * Marching Cubes, which triangulates inside each cell, gives some.
 *
 * Dual Contouring (Ju et al. 2002, as the SDC paper's baseline on SDF grids): Hermite data from
 * the grid (the linear zero crossing on each sign-changing edge and the normalised central-
 * difference gradient interpolated there), one QEF per active cell solved centred on the mass
 * point with a symmetric eigen decomposition and a relative eigenvalue cutoff; a cell whose QEF
 * is degenerate falls back to the mass point. Vertices are unconstrained by default; with
 * clamp = 1 they are clamped into their cells.
 *
 * All functions are deterministic: the output is bitwise identical for any thread count.
 * Grid values must be finite (the grid readers guarantee it); a NaN or infinity is
 * SDC_ERR_NUMERIC. */
#ifndef SDC_DUAL_H
#define SDC_DUAL_H

#include <stdint.h>
#include "sdc/grid.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One quad of the dual mesh: the interior sign-changing grid edge it crosses and its four
 * cells (indices into sdc_dual.cells). For an edge along `axis` with transverse axes
 * u = (axis+1)%3, v = (axis+2)%3 and lower endpoint n, the cells are A = n - e_u - e_v,
 * B = n - e_u, C = n, D = n - e_v (a cell named by its lowest node). q = (A,B,C,D) when the
 * lower endpoint is outside, (A,D,C,B) when it is inside; the triangles are (q[0],q[1],q[2])
 * and (q[0],q[2],q[3]), so the diagonal is always A-C and both are counter-clockwise seen from
 * outside. For an x-edge this is REFERENCE.md's a=(i,j-1,k-1), b=(i,j-1,k), c=(i,j,k),
 * d=(i,j,k-1). */
typedef struct sdc_dual_quad {
    uint32_t q[4];
    uint32_t node[3];     /* lower endpoint of the edge (node indices) */
    uint8_t axis;         /* 0 = x, 1 = y, 2 = z */
    uint8_t lower_inside; /* 1 if the lower endpoint is inside (value < level) */
} sdc_dual_quad;

typedef struct sdc_dual {
    size_t dims[3];         /* node counts (nx, ny, nz) of the grid it was built from */
    float level;            /* the level it was built at */
    size_t ncells;          /* active cells */
    uint32_t *cells;        /* ncells*3 cell coordinates (i,j,k), in x-slowest linear order */
    size_t nquads;
    sdc_dual_quad *quads;   /* ordered by the lower endpoint's x-slowest node index, then by
                             * axis (x, y, z): the order of a scan over nodes */
} sdc_dual;

/* Builds the connectivity of g at `level` with up to `threads` OpenMP threads (<= 0 means 1).
 * On success *out owns new arrays (free with sdc_dual_free); on failure *out is zeroed (its
 * previous contents are not freed). Returns SDC_ERR_INVALID for NULL arguments, an empty grid
 * or a non-finite level, SDC_ERR_NUMERIC for a non-finite grid value, SDC_ERR_NOMEM.
 * Working memory besides the output: about 2.5 bits per node (sign and active-cell bit sets
 * and a rank index over them; 5 MB at 256^3), no dense per-cell map. Output: 12 bytes per
 * active cell, 32 per quad. */
sdc_status sdc_dual_build(const sdc_grid *g, float level, int threads, sdc_dual *out);
/* Frees the arrays and zeroes *d. Safe on a zeroed sdc_dual and on NULL. */
void sdc_dual_free(sdc_dual *d);
/* Index of cell (i,j,k) in d->cells, or -1 if it is not active (binary search, O(log n)). */
long long sdc_dual_find_cell(const sdc_dual *d, uint32_t i, uint32_t j, uint32_t k);
/* Makes a mesh from per-cell vertex positions (ncells*3 floats, world coordinates): vertex c of
 * the mesh is cell c, triangles 2 per quad in quad order, (q[0],q[1],q[2]) then
 * (q[0],q[2],q[3]). Any previous contents of *out are freed (it must be a valid mesh, e.g.
 * zero-initialised); on failure *out is left empty. */
sdc_status sdc_dual_to_mesh(const sdc_dual *d, const float *cell_verts, sdc_mesh *out);

/* Default relative eigenvalue cutoff: 0.01 on the eigenvalues of A^T A is 0.1 on the singular
 * values of A (docs/dc.md has the measurements behind the choice). */
#define SDC_DC_DEFAULT_CUTOFF 0.01

typedef struct sdc_dc_options {
    float level;       /* iso-level (0 for an SDF) */
    int clamp;         /* 1: clamp each vertex into its cell */
    double cutoff;     /* relative eigenvalue cutoff of the QEF solve: eigenvalues of A^T A
                        * below cutoff * the largest are dropped; <= 0 (or NaN) means
                        * SDC_DC_DEFAULT_CUTOFF; > 1 drops all (every cell falls back) */
    int threads;       /* OpenMP threads; <= 0 means 1 */
} sdc_dc_options;

/* level 0, no clamp, cutoff SDC_DC_DEFAULT_CUTOFF, 1 thread (what opt = NULL means). */
void sdc_dc_options_default(sdc_dc_options *o);

typedef struct sdc_dc_stats {
    size_t cells;       /* active cells (= vertices) */
    size_t quads;       /* quads (triangles = 2 * quads) */
    size_t fallbacks;   /* cells that used the mass point because the QEF was degenerate
                         * (every eigenvalue dropped, or a non-finite solution) */
    size_t clamped;     /* cells whose solution left the cell (clamped if opt->clamp) */
} sdc_dc_stats;

/* DC vertex of every active cell of d (built from g at opt->level): writes d->ncells*3 floats,
 * world coordinates, to cell_verts (caller-owned). stats (may be NULL) gets cells, quads,
 * fallbacks, clamped. Returns SDC_ERR_INVALID for NULL arguments or a d that does not match g
 * (dims, level), and sdc_grid_check_geometry's status for a geometry it refuses (SDC_ERR_RANGE
 * for nodes beyond the float32 range, whose vertices would be infinite). Allocates nothing. */
sdc_status sdc_dc_solve(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                        float *cell_verts, sdc_dc_stats *stats);

/* The mass point of every active cell (the mean of its edge crossings, inside the cell): the
 * vertex DC falls back to, and a baseline of its own. Same contract as sdc_dc_solve;
 * opt->cutoff and opt->clamp are not used; stats->fallbacks and clamped are 0. */
sdc_status sdc_dc_mass_points(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                              float *cell_verts, sdc_dc_stats *stats);

/* The normal spread of every active cell: the largest angle (radians, in [0, pi]) between
 * one of its edge-crossing normals (the Hermite normals sdc_dc_solve uses) and their
 * normalised mean. Near 0 where the cell sees one smooth sheet, large at sharp features, thin
 * parts and noise; pi where a crossing normal or the mean vanishes. defect (may be NULL)
 * receives the gradient defect of each cell: the largest | |grad f| - 1 | over the nodes of
 * its sign-changing edges (the unnormalised finite differences, world units), about 0 where
 * g is a distance field sampled away from its kinks, large near the medial axis (thin parts,
 * concave edges) and for fields that are not distances (1 where a gradient vanishes).
 * spread and defect have d->ncells entries. Same contract as sdc_dc_solve (d built from g at
 * `level`); allocates nothing. */
sdc_status sdc_dc_normal_spread(const sdc_grid *g, const sdc_dual *d, float level, int threads,
                                float *spread, float *defect);
/* sdc_dc_solve and sdc_dc_normal_spread in one pass over the same Hermite data (the smooth-
 * region gate needs both): cell_verts as sdc_dc_solve, spread and defect (d->ncells each, both
 * required) as sdc_dc_normal_spread, bit for bit. */
sdc_status sdc_dc_solve_spread(const sdc_grid *g, const sdc_dual *d, const sdc_dc_options *opt,
                               float *cell_verts, float *spread, float *defect,
                               sdc_dc_stats *stats);

/* Dual Contouring of g: sdc_dual_build + sdc_dc_solve + sdc_dual_to_mesh. Any previous
 * contents of *out are freed; on failure *out is left empty. stats may be NULL. opt may be
 * NULL (level 0, defaults). The mesh is in world coordinates (origin + spacing * index). */
sdc_status sdc_dc_extract(const sdc_grid *g, const sdc_dc_options *opt, sdc_mesh *out,
                          sdc_dc_stats *stats);

/* ---- Manifold dual connectivity (docs/manifold.md) -----------------------------------------
 * One vertex per surface patch of a cell instead of one per cell. The contour of the level set
 * on a cell's 6 faces is a set of segments joining its sign-changing edges: 1 per face with 2
 * sign-changing edges, 2 on an ambiguous face (two diagonally opposite corners inside, the other
 * two outside), paired by the asymptotic decider on the face's 4 values a_i = value - level:
 * the two inside corners are joined (the segments cut off the outside corners) iff the product
 * of their a's is larger than the product of the outside corners' (the bilinear saddle is
 * inside; a tie is outside, like a node at the level). Both cells sharing a face compute it
 * from the same values in the same order, so they agree. Following segments from edge to edge
 * gives closed loops; each sign-changing edge of the cell is on exactly one. A *patch* is a
 * loop: it gets a vertex, and the quad of every interior sign-changing edge joins, in each of
 * its 4 cells, the patch whose loop holds the edge. Where two patches across an ambiguous face
 * both hold both of its segments (they would be joined by two quads' worth of edges, a tube
 * collapsed to 2 edges), a *face vertex* is inserted on each segment: the quad side crossing
 * that segment becomes a path through it and the quads become pentagons (or more), fanned from
 * their first face vertex. On a level set closed inside the grid the mesh is a closed, oriented
 * 2-manifold: every edge is used by exactly 2 triangles in opposite directions and the
 * triangles around every vertex form one fan (the argument is in docs/manifold.md). Where every
 * cell has one patch and no face vertex is inserted, the mesh is that of sdc_dual_to_mesh,
 * byte for byte. */

/* A vertex inserted on an ambiguous face: the face between cell `cell` (index into
 * sdc_dual.cells, the lower of the two) and its neighbour along `axis`, on the segment that
 * joins the cell's local edges edge[0] and edge[1] (0..11, sdc_dual_cell_edge's numbering). */
typedef struct sdc_dual_face_vertex {
    uint32_t cell;
    uint8_t axis;
    uint8_t edge[2];
} sdc_dual_face_vertex;

/* The polygon of quad q of the connectivity: v[i] is the patch of cell dual.quads[q].q[i]
 * that holds the quad's edge; side[i] is the vertex inserted between v[i] and v[(i+1)%4]
 * (a mesh vertex index, npatches + face vertex) or UINT32_MAX. */
typedef struct sdc_dual_mpoly {
    uint32_t v[4];
    uint32_t side[4];
} sdc_dual_mpoly;

typedef struct sdc_dual_manifold {
    sdc_dual dual;            /* the per-cell connectivity it refines (cells, quads) */
    size_t npatches;          /* patch vertices: mesh vertices 0..npatches-1 */
    uint32_t *patch_cell;     /* npatches: its cell (index into dual.cells); a cell's patches
                               * are consecutive, in cell order, ordered by lowest edge */
    uint16_t *patch_edges;    /* npatches: bit e = local edge e (0..11) is on its loop */
    uint32_t *cell_first;     /* dual.ncells + 1: first patch of each cell (exclusive scan) */
    size_t multi_cells;       /* cells with more than one patch */
    size_t nface;             /* face vertices: mesh vertices npatches..npatches+nface-1 */
    sdc_dual_face_vertex *face; /* ordered by cell, then axis, then lowest edge */
    sdc_dual_mpoly *polys;    /* dual.nquads, parallel to dual.quads */
    size_t ntris;             /* triangles of the mesh: 2 per quad + 1 per inserted vertex */
} sdc_dual_manifold;

/* Local edge e (0..11) of a cell: lower corner (0..7, corner c at offset ((c>>2)&1,
 * (c>>1)&1, c&1) from the cell's lowest node) and axis. Edges 0-3 run along x, 4-7 along y,
 * 8-11 along z. */
void sdc_dual_cell_edge(int e, int *corner, int *axis);

/* Builds the manifold connectivity of g at `level` (sdc_dual_build, then patches, face vertices
 * and polygons) with up to `threads` threads. On success *out owns new arrays (free with
 * sdc_dual_manifold_free); on failure *out is zeroed. Errors as sdc_dual_build. Output:
 * sdc_dual's, plus 6 bytes per patch, 4 per cell, 32 per quad, 8 per face vertex; working
 * memory 9 bytes per active cell. Deterministic: the same bytes for any thread count. */
sdc_status sdc_dual_manifold_build(const sdc_grid *g, float level, int threads,
                                   sdc_dual_manifold *out);
/* Frees the arrays and zeroes *m. Safe on a zeroed value and on NULL. */
void sdc_dual_manifold_free(sdc_dual_manifold *m);
/* Mesh vertices: npatches + nface. */
size_t sdc_dual_manifold_nverts(const sdc_dual_manifold *m);
/* World positions of the face vertices (rows npatches.. of verts, which has
 * sdc_dual_manifold_nverts rows): the midpoint of the two linear edge crossings of the
 * vertex's segment, on the face. m built from g. SDC_ERR_INVALID for NULL or a mismatch. */
sdc_status sdc_dual_manifold_face_points(const sdc_grid *g, const sdc_dual_manifold *m,
                                         float *verts);
/* Makes the mesh: vertex i = verts row i (sdc_dual_manifold_nverts rows, world coordinates);
 * per quad in quad order, (v0,v1,v2),(v0,v2,v3) when no vertex is inserted on its sides, else
 * its polygon (v0, side0, v1, side1, ...) fanned from its first inserted vertex. Any previous
 * contents of *out are freed; on failure *out is left empty. */
sdc_status sdc_dual_manifold_to_mesh(const sdc_dual_manifold *m, const float *verts,
                                     sdc_mesh *out);

/* DC vertex of every patch (rows 0..npatches-1 of verts: one QEF over the Hermite data of its
 * loop's edges, as sdc_dc_solve; a patch of a cell with several patches is always clamped into
 * the cell, the sole patch of a cell follows opt->clamp, which makes it bitwise the vertex
 * sdc_dc_solve gives the cell) and the face vertices (sdc_dual_manifold_face_points). stats
 * counts cells = patches. Same errors as sdc_dc_solve. */
sdc_status sdc_dc_solve_manifold(const sdc_grid *g, const sdc_dual_manifold *m,
                                 const sdc_dc_options *opt, float *verts, sdc_dc_stats *stats);
/* The mass point of every patch (the mean of its loop's edge crossings) and the face vertices;
 * opt->cutoff and clamp are not used. */
sdc_status sdc_dc_mass_points_manifold(const sdc_grid *g, const sdc_dual_manifold *m,
                                       const sdc_dc_options *opt, float *verts,
                                       sdc_dc_stats *stats);
/* What a manifold mesher made (for its report). */
typedef struct sdc_dual_manifold_stats {
    size_t cells;        /* active cells */
    size_t patches;      /* patch vertices */
    size_t multi_cells;  /* cells with more than one patch */
    size_t face_vertices; /* vertices inserted on ambiguous faces */
} sdc_dual_manifold_stats;

/* Dual Contouring with manifold connectivity: sdc_dual_manifold_build + sdc_dc_solve_manifold
 * + sdc_dual_manifold_to_mesh. Contract as sdc_dc_extract; stats->cells counts patches,
 * stats->quads quads; mstats (may be NULL) gets the counts above. */
sdc_status sdc_dc_extract_manifold(const sdc_grid *g, const sdc_dc_options *opt, sdc_mesh *out,
                                   sdc_dc_stats *stats, sdc_dual_manifold_stats *mstats);

/* Dual Marching Cubes (Nielson 2004), the manifold dual reference: the manifold connectivity
 * above with every patch vertex at the mean of its loop's linear edge crossings, which is
 * FlexiCubes' vertex at its initial (uniform) weights, before any optimisation (the SDC
 * paper's "DMC" row). Contract as sdc_dc_extract_manifold; opt->clamp and cutoff unused. */
sdc_status sdc_dmc_extract(const sdc_grid *g, const sdc_dc_options *opt, sdc_mesh *out,
                           sdc_dc_stats *stats, sdc_dual_manifold_stats *mstats);

#ifdef __cplusplus
}
#endif
#endif
