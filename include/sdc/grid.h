/* sdc/grid.h - signed distance grids and their file formats.
 *
 * An sdc_grid holds float32 values at nx*ny*nz nodes, x slowest: the value of node (i,j,k) is
 * values[(i*ny + j)*nz + k], the layout of a C-order numpy array of shape (nx, ny, nz). Node
 * (i,j,k) sits at world position origin + spacing * (i,j,k). The SDF is negative inside.
 *
 * Formats read (all readers are safe for untrusted input: sizes are validated against the real
 * input size before anything is allocated, and every failure fills `diag`):
 *  - NumPy .npy, header versions 1.0, 2.0 and 3.0; dtypes <f4 >f4 <f8 >f8 (float64 is converted;
 *    a value beyond the float32 range is an error); '=f4' (byte order not recorded), integer,
 *    float16, complex and structured dtypes are SDC_ERR_UNSUPPORTED; C or Fortran order (Fortran
 *    is transposed to x slowest); 3-D arrays only; the data must fill the rest of the file
 *    exactly. A .npy carries no geometry: the reader sets the NDC
 *    convention, the grid spanning [-0.5, 0.5]^3 with spacing 1/(n-1) per axis, and
 *    has_geometry = 0.
 *  - SDFGen/NDC binary .sdf: text lines "#sdf 1", "dim NX NY NZ", "data", then NX*NY*NZ float32
 *    little-endian values, x slowest. No geometry (as .npy).
 *  - Batty's SDFGen text .sdf: "NI NJ NK", "OX OY OZ", "DX", then NI*NJ*NK values with i
 *    fastest. Carries geometry (has_geometry = 1), which must pass sdc_grid_check_geometry
 *    (SDC_ERR_RANGE otherwise, e.g. an origin of 1e39).
 * Non-finite values (SDC_ERR_NUMERIC, naming the first bad node), dimensions < 2 in any axis
 * (SDC_ERR_UNSUPPORTED), and more than SDC_GRID_MAX_NODES nodes (SDC_ERR_RANGE) are errors;
 * malformed, truncated or empty input is SDC_ERR_FORMAT. docs/formats.md has the details. */
#ifndef SDC_GRID_H
#define SDC_GRID_H

#include <stddef.h>
#include "sdc/status.h"
#include "sdc/io.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Largest grid accepted: 2^31 nodes (8 GiB of float32, more than 1290^3). */
#define SDC_GRID_MAX_NODES ((size_t)1 << 31)

/* Largest grid file read from a path: a .npy of the largest grid in float64 with its header
 * (16 GiB + 1 MiB; a .npy header is at most 1 MiB). Text .sdf files, parsed in memory, keep the
 * readers' SDC_MAX_FILE_BYTES (4 GiB). */
#define SDC_GRID_MAX_FILE_BYTES (SDC_GRID_MAX_NODES * 8 + ((size_t)1 << 20))
#define SDC_NPY_MAX_HEADER_BYTES ((size_t)1 << 20)

typedef struct sdc_grid {
    size_t nx, ny, nz;   /* node counts per axis, each >= 2 */
    double origin[3];    /* world position of node (0,0,0) */
    double spacing[3];   /* world distance between neighbouring nodes, per axis, > 0 */
    int has_geometry;    /* 1 if origin/spacing came from the file, 0 if defaulted */
    float *values;       /* nx*ny*nz values, x slowest; owned by the grid */
    void *mapping;       /* NULL; or the file mapping values point into (sdc_grid_read_mapped),
                            mapping_bytes long, owned by the grid: sdc_grid_free unmaps it */
    size_t mapping_bytes;
} sdc_grid;

/* A zeroed sdc_grid is a valid empty grid; functions that fill one follow the output-struct
 * rule of sdc/status.h. */

/* Allocates a grid of nx*ny*nz zero values with the default geometry ([-0.5,0.5]^3).
 * On failure *g is zeroed. Free with sdc_grid_free. */
sdc_status sdc_grid_init(sdc_grid *g, size_t nx, size_t ny, size_t nz);
/* Frees the values and zeroes *g. Safe on a zeroed grid. */
void sdc_grid_free(sdc_grid *g);
/* Sets origin and spacing so the grid spans [lo, hi] per axis, has_geometry = 1. Fails, leaving
 * *g unchanged, with sdc_grid_check_bounds's status: SDC_ERR_INVALID for NULL arguments,
 * non-finite bounds or hi <= lo, SDC_ERR_RANGE for a geometry sdc_grid_check_geometry refuses. */
sdc_status sdc_grid_set_bounds(sdc_grid *g, const double lo[3], const double hi[3]);

/* The geometry a grid may have: per axis a finite origin, a finite spacing >= FLT_MIN (the
 * smallest normal float32) and every node position origin + spacing * i within the float32
 * range (|x| <= FLT_MAX), since meshes store float32 vertices and a node beyond it would make
 * an infinite vertex. Needs nx, ny, nz >= 2, origin and spacing only (values are not read).
 * Returns SDC_OK; SDC_ERR_INVALID (NULL, < 2 nodes on an axis, a non-finite origin, a spacing
 * that is not finite and > 0) or SDC_ERR_RANGE (a spacing below FLT_MIN, a node beyond the
 * float32 range), with diag (may be NULL) naming the axis and the numbers, e.g. "nodes along x
 * span [0, 1e+308], beyond the float32 range (|x| <= 3.40282347e+38) of mesh coordinates".
 * The readers (SDFGen text .sdf), sdc_grid_set_bounds and the meshers apply it. */
sdc_status sdc_grid_check_geometry(const sdc_grid *g, sdc_diag *diag);
/* What sdc_grid_set_bounds(g, lo, hi) would return, with the reason in diag (may be NULL):
 * SDC_ERR_INVALID for NULL arguments, a non-finite bound or hi <= lo on an axis, else
 * sdc_grid_check_geometry's verdict on the geometry it would set. Changes nothing. */
sdc_status sdc_grid_check_bounds(const sdc_grid *g, const double lo[3], const double hi[3],
                                 sdc_diag *diag);

static inline size_t sdc_grid_index(const sdc_grid *g, size_t i, size_t j, size_t k)
{
    return (i * g->ny + j) * g->nz + k;
}

/* Readers. On success *g owns new storage; on failure *g is zeroed and diag says why.
 * The _mem variants parse a buffer (not retained). */
sdc_status sdc_grid_read_npy_mem(sdc_grid *g, const void *data, size_t size, sdc_diag *diag);
sdc_status sdc_grid_read_sdf_mem(sdc_grid *g, const void *data, size_t size, sdc_diag *diag);
/* Reads a file, choosing the format by content (".npy" magic, "#sdf" header, else SDFGen text).
 * A .npy is streamed: header validated first, then the data read straight into the grid
 * (little-endian float32, C order) or through a 1 MiB buffer (other layouts), so peak memory
 * is the grid's size; the grid and diagnostics are those of sdc_grid_read_npy_mem on the
 * file's bytes, prefixed with "'PATH': ". The .sdf formats are read whole, then parsed. */
sdc_status sdc_grid_read(sdc_grid *g, const char *path, sdc_diag *diag);
/* As sdc_grid_read (same grid, same checks, same diagnostics), except that a little-endian
 * float32 C-order .npy whose data start 4-byte aligned (every file NumPy writes) is not copied:
 * the file is mapped copy-on-write and g->values points into the mapping (g->mapping), which
 * sdc_grid_free unmaps. Writing values changes the process's copy only, never the file. The
 * file must not be truncated while the grid lives (reading a page past its end would raise
 * SIGBUS); replacing it by rename, as the sdc writers do, is safe. Where mapping is not
 * possible (another layout, a mapping failure, no mmap) it reads as sdc_grid_read does. Free
 * the grid with sdc_grid_free only (never free(g->values)). */
sdc_status sdc_grid_read_mapped(sdc_grid *g, const char *path, sdc_diag *diag);

/* As sdc_grid_read, on a buffer: ".npy" magic (first byte 0x93) -> sdc_grid_read_npy_mem,
 * anything else -> sdc_grid_read_sdf_mem (which tells "#sdf" binary from SDFGen text). */
sdc_status sdc_grid_read_mem(sdc_grid *g, const void *data, size_t size, sdc_diag *diag);

/* Writers: .npy (version 1.0, '<f4', C order, shape (nx,ny,nz), the bytes np.save writes) and
 * the NDC binary .sdf. Neither stores geometry. A grid with NULL values or < 2 nodes on an axis
 * is SDC_ERR_INVALID, one with a non-finite value SDC_ERR_NUMERIC, both before any byte is
 * written. The path variants write atomically (sdc/io.h) and fill diag. */
sdc_status sdc_grid_write_npy_sink(const sdc_grid *g, sdc_sink *sink);
sdc_status sdc_grid_write_npy(const sdc_grid *g, const char *path, sdc_diag *diag);
sdc_status sdc_grid_write_sdf_sink(const sdc_grid *g, sdc_sink *sink);
sdc_status sdc_grid_write_sdf(const sdc_grid *g, const char *path, sdc_diag *diag);

/* Summary of a grid at an iso-level (what `sdc info` prints). */
typedef struct sdc_grid_summary {
    size_t nodes;             /* nx*ny*nz */
    size_t cells;             /* (nx-1)*(ny-1)*(nz-1) */
    double min, max;          /* smallest and largest finite value (0, 0 if there is none) */
    size_t nonfinite;         /* NaN/Inf nodes (always 0 for a grid returned by a reader) */
    size_t inside;            /* nodes with value < level (NaN counts as outside) */
    size_t sign_change_cells; /* cells whose 8 corners are not all inside or all outside */
} sdc_grid_summary;

/* Computes *out for g at `level` (finite) in one pass over the values (and one over a bit per
 * node, nodes/8 bytes allocated here). OpenMP-parallel over node rows; the result does not
 * depend on the thread count. SDC_ERR_INVALID for a NULL/empty grid or a non-finite level,
 * SDC_ERR_NOMEM. */
sdc_status sdc_grid_stats(const sdc_grid *g, double level, sdc_grid_summary *out);

/* The summary of a grid file at `level` (sdc_grid_stats of sdc_grid_read's grid) without
 * holding the grid: a little-endian float32 C-order .npy (what NumPy writes) is streamed
 * through a 1 MiB buffer, one pass over its values (other files are read whole). *g receives
 * the dims and geometry with values NULL (sdc_grid_free is still safe). The checks and
 * diagnostics are sdc_grid_read's: a non-finite value is refused with the reader's message
 * naming its node (the file is then read again to find it). On failure *g and *s are zeroed.
 * `sdc info` uses it. */
sdc_status sdc_grid_read_summary(sdc_grid *g, const char *path, double level,
                                 sdc_grid_summary *s, sdc_diag *diag);

/* Noise level of a signed distance grid. An SDF is linear along any line away from its kinks,
 * so the second difference of its values along an axis, in cell units, is near 0 (about the
 * level set's curvature times a cell); independent noise of std s per node adds s * sqrt(6).
 * sigma = median |second difference| / (0.6745 sqrt(6)) over the three axes at the interior
 * nodes within 2 cells of the level (the median ignores the kinks at sharp edges): about the
 * noise std in cells for a noisy SDF, and under 0.02-0.05 for exact SDFs of meshes (more for
 * shapes whose curvature radius is a few cells). Read from a histogram of bin 1/1024 cell.
 * `sdc mesh --refine` uses it to skip noisy grids (SDC_REFINE_NOISY_SIGMA, sdc/refine.h). */
typedef struct sdc_grid_noise {
    double sigma;      /* the estimate, in cells (0 when samples = 0) */
    double median_d2;  /* median |second difference|, cells */
    size_t samples;    /* second differences in the median (3 per band node) */
} sdc_grid_noise;

/* Fills *out for g at `level`. Thread-count independent. Errors: SDC_ERR_INVALID (NULL, bad
 * spacing, non-finite level), SDC_ERR_NUMERIC (a non-finite interior value),
 * SDC_ERR_NOMEM. Grids with fewer than 3 nodes on an axis give samples = 0. Working memory:
 * 32 KiB per thread. */
sdc_status sdc_grid_noise_estimate(const sdc_grid *g, double level, int threads,
                                   sdc_grid_noise *out);

/* How steep the field is at its level set: the median |grad f| (per axis the steeper of the
 * two one-sided differences, value units per world unit) over the interior nodes with a
 * neighbour on the other side of the level (on a grid of more than 2^22 nodes, those of every
 * k-th x-slab, k = nodes / 2^22 + 1: one pass costs as much as meshing), to 1/256 (up to 16).
 * A signed distance field reads
 * about 1 (0.998-1.12 over the dataset's exact grids, 559 at 32^3, 562 at 64^3, 61 at 128^3,
 * thin walls included; 1.6 with 1/3-cell noise; bench/grid_scale). A decoder's prediction trained with a clamped loss (0.25-
 * 0.69 measured), a density or a field in other units read otherwise, and the learned meshers,
 * which read value / spacing as a distance in cells, misplace their vertices on them (`sdc
 * mesh` warns below 0.75 or above 2.5 and points to --field density, which meshes
 * sdc_grid_distance_estimate's distance). Errors: SDC_ERR_INVALID (NULL, bad spacing,
 * non-finite level), SDC_ERR_NUMERIC (a non-finite value next to the level set), SDC_ERR_NOMEM.
 * Thread-count independent. */
#define SDC_GRID_SDF_SCALE_LO 0.75 /* a gradient scale within these reads as a distance */
#define SDC_GRID_SDF_SCALE_HI 2.5
typedef struct sdc_grid_gradient {
    double median;   /* 0 when samples = 0 */
    size_t samples;  /* nodes in the median */
} sdc_grid_gradient;
sdc_status sdc_grid_gradient_scale(const sdc_grid *g, double level, int threads,
                                   sdc_grid_gradient *out);

/* ---- Thin features -----------------------------------------------------------------------
 * A sheet or wire thinner than a cell that lies between the nodes changes no edge's sign, so
 * every contouring method (MC, DC, SDC) drops it: on the dataset's CAD parts at 64^3, package
 * leads, tabs and thin blades, the largest errors of every method (docs/thin.md). A distance
 * field still shows it at the nodes around it, which sdc_grid_thin_close reads:
 *   node n closes when, with f = value - level and h the smallest spacing,
 *   - 0 < f(n) < radius * h,
 *   - none of its axis neighbours (those inside the grid) has f <= 0 (a node within h/sqrt(3)
 *     of the flat surface of a solid thicker than a cell always has one), and
 *   - along some axis the field rises on both sides: both neighbours are higher by more than
 *     flat = SDC_THIN_FLAT * h, or (a sheet near the midpoint between two nodes) the node and
 *     one neighbour are within flat of each other, both outer neighbours higher by more than
 *     flat, and it is the lower of the two (the upper one on a tie). A value constant along an
 *     axis (beside a convex edge, to rounding) is no valley;
 *   a closed node's value becomes level - depth * h, so the feature gets a sign change on each
 *   side of it and a surface at about that node (within half a cell of the true sheet).
 * Every decision reads the original values; the result is the same for any thread count.
 * Meant for distance fields with little noise: noise makes such valleys (on 1/3-cell noise it
 * raised SDC's CD by 9 %), so `sdc mesh` applies it only when sdc_grid_noise_estimate is below
 * SDC_THIN_NOISE_MAX cells and its sdc_grid_gradient_scale, where it can be measured, is
 * within SDC_GRID_SDF_SCALE_LO..HI (a decoder's flatter prediction, 0.25-0.69, would close
 * nodes up to two cells from its surface). Errors: SDC_ERR_INVALID (NULL, bad spacing, non-finite level,
 * radius or depth outside (0, 1]), SDC_ERR_NUMERIC (a non-finite value; g unchanged),
 * SDC_ERR_RANGE (level - depth * h rounds to level), SDC_ERR_NOMEM (g unchanged). *closed
 * (may be NULL) gets the number of nodes changed. Working memory: 9 bytes per node of a slab
 * (ny * nz). */
#define SDC_THIN_RADIUS 0.5     /* cells: a zero-thickness sheet midway between nodes */
#define SDC_THIN_DEPTH 0.05     /* cells */
#define SDC_THIN_FLAT 0.01      /* cells */
#define SDC_THIN_NOISE_MAX 0.1  /* cells (exact SDFs of meshes read 0.0003-0.03) */
sdc_status sdc_grid_thin_close(sdc_grid *g, double level, double radius, double depth,
                               int threads, size_t *closed);
/* The nodes sdc_grid_thin_close would change, counted without changing g (to decide whether a
 * copy is needed); the same errors. */
sdc_status sdc_grid_thin_count(const sdc_grid *g, double level, double radius, double depth,
                               int threads, size_t *closed);

/* ---- Fields that are not distances -------------------------------------------------------
 * A density, an occupancy probability or any smooth monotone function of the distance has the
 * right zero set but not the values the learned meshers were trained on (an SDF in world units:
 * the network reads value / spacing in cells). sdc_grid_distance_estimate gives
 *   d = (v - level) / |grad v|    (central differences, one-sided at the grid's faces),
 * the first-order distance to the level set, clamped to +-SDC_GRID_DISTANCE_CAP cells, with the
 * sign of v - level kept exactly (0 stays 0), so the mesh connectivity does not change and the
 * result is meshed at level 0. Near the surface of a density such as sigmoid(-sdf / w) it is
 * the SDF to second order; a 0/1 occupancy grid stays a staircase (its gradient carries no
 * position). `sdc mesh --field density` applies it (docs/conventions.md has the measurements).
 * *out is initialised here (sdc_grid_free it), with g's geometry. Errors: SDC_ERR_INVALID
 * (NULL, non-finite level, bad geometry), SDC_ERR_NUMERIC (a non-finite value), SDC_ERR_NOMEM.
 * Identical bytes for any thread count. */
#define SDC_GRID_DISTANCE_CAP 4.0
sdc_status sdc_grid_distance_estimate(const sdc_grid *g, double level, int threads,
                                      sdc_grid *out);

/* Whether a grid looks like it follows another sign convention than ours (negative inside),
 * so that meshing it at `level` would give an inside-out surface or none. Computed from one
 * pass over the six boundary faces; the interior is read only to confirm a suspicion, stopping
 * at the first node that settles it (so an ordinary SDF costs the boundary pass alone). */
typedef struct sdc_grid_orient {
    size_t boundary;        /* nodes on the six boundary faces, each counted once */
    size_t boundary_inside; /* of them, those with value < level */
    int interior_outside;   /* 1 if some interior node has value >= level (read only when
                             * inside_out may hold, else 0) */
    int unit_range;         /* 1 if every value lies in [0, 1] (read only when level == 0 and
                             * the boundary does, else 0) */
    int inside_out;         /* boundary_inside > 90% of boundary and interior_outside: a
                             * positive-inside SDF, or an occupancy/density grid at a level
                             * in its range (inside = above the level), meshed inside out */
    int occupancy;          /* level == 0 and unit_range with some value > 0: a 0/1 occupancy
                             * or [0,1] density grid, which has no node inside at level 0 */
} sdc_grid_orient;

/* Fills *out for g at `level` (finite). The verdicts are heuristics for a warning, not errors:
 * a genuine SDF whose shape fills nearly the whole box around interior cavities also reads as
 * inside_out. SDC_ERR_INVALID for NULL arguments, a grid without values or < 2 nodes on an
 * axis, or a non-finite level; *out is then zeroed. Single-threaded; reads at most every node
 * once. */
sdc_status sdc_grid_orientation(const sdc_grid *g, double level, sdc_grid_orient *out);

#ifdef __cplusplus
}
#endif
#endif
