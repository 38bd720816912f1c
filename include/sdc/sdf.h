/* sdc/sdf.h - exact signed distance grids from triangle meshes.
 *
 * sdc_sdf_from_mesh samples, at every node of a regular grid, the exact Euclidean distance to
 * the nearest triangle (double precision, stored as float32) with the sign of the generalised
 * winding number w (Barill et al. 2018): a node is inside, and gets a negative value, iff
 * w >= 0.5. For a closed, consistently oriented mesh w is 1 inside and 0 outside; for meshes
 * with holes, duplicated or flipped faces and polygon soups w degrades gracefully.
 *
 * How the sign is found (SDC_SDF_SIGN_AUTO): if every undirected edge of the mesh is traversed
 * as often in one direction as in the other (a closed 2-cycle: watertight and consistently
 * oriented, non-manifold and self-intersecting meshes included), w is an integer that changes
 * only across the surface, so two neighbouring nodes p, q with |d(p)| + |d(q)| > |p - q| (their
 * distance balls cover the segment, which therefore misses the surface) have the same sign.
 * Nodes are joined into components by that rule and w is evaluated (hierarchically, exactly
 * near the surface) once per component. Otherwise w is evaluated at every node. Both are exact
 * decisions up to the far-field error of the hierarchical sum (beta = 2, second order), which
 * is far below 0.5 for closed meshes; see docs/sdf.md.
 *
 * The rule: propagation is used only when both of its assumptions hold. (1) The mesh is a
 * closed 2-cycle: tested exactly (sdc_sdf_mesh_is_closed); self-intersections do not break
 * it, so they are allowed. (2) No distance exceeds the true one: a single overestimate (a
 * missed nearest triangle) can join an inside node to an outside one across the surface and
 * flip a whole region (this happened: BVH boxes of nearly axis-aligned flat nodes, fixed).
 * (2) is what the search guarantees and the tests verify; at run time it is checked: after
 * propagating, w is evaluated at a lattice of nodes (every s-th node per axis from s/2, s = 8
 * when the shortest axis has at least 64 cells, 4 from 32, else 2: 1/512 of a large grid,
 * 0.5-3% of the time at 128^3) and compared with the propagated sign. Any disagreement discards the
 * propagation and evaluates w at every node (stats.fell_back, stats.check_failed), so a
 * disagreement it sees never reaches the output; callers should report a fallback (sdc sdf
 * warns), as it means a distance was wrong. The check catches any wrongly signed region that
 * contains a lattice node.
 *
 * Normalisation (sdc_sdf_normalize): x' = scale * x + translate with the centre of the
 * bounding box of the referenced vertices mapped to the origin and the bounding sphere (radius
 * = half the box diagonal) scaled to radius 0.5 - margin, so with the NDC domain [-0.5, 0.5]^3
 * the surface stays at least `margin` inside every face of the grid. margin is a fraction of
 * the grid's side (default 1/32: 2 cells at 64^3, 1 at 32^3), independent of the resolution,
 * so grids of one shape at several resolutions share one transform. */
#ifndef SDC_SDF_H
#define SDC_SDF_H

#include <stddef.h>
#include "sdc/status.h"
#include "sdc/io.h"
#include "sdc/grid.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_SDF_DEFAULT_MARGIN (1.0 / 32.0)

/* x' = scale * x + translate; the inverse is x = (x' - translate) / scale. */
typedef struct sdc_sdf_transform {
    double scale;
    double translate[3];
} sdc_sdf_transform;

/* The grid to sample: nodes[a] >= 2 nodes per axis spanning [lo[a], hi[a]] (node i at
 * lo + (hi - lo) * i / (nodes - 1)), in the transformed (x') coordinates. */
typedef struct sdc_sdf_domain {
    size_t nodes[3];
    double lo[3], hi[3];
} sdc_sdf_domain;

typedef enum sdc_sdf_sign {
    SDC_SDF_SIGN_AUTO = 0,    /* propagate when the mesh is a closed 2-cycle and the result
                               * passes its check, else SIGN_WINDING */
    SDC_SDF_SIGN_WINDING = 1, /* evaluate the winding number at every node */
    SDC_SDF_SIGN_NONE = 2     /* unsigned distance */
} sdc_sdf_sign;

typedef struct sdc_sdf_options {
    int threads;          /* OpenMP threads; <= 0 means 1. Results do not depend on it. */
    double beta;          /* far-field criterion of the winding number; <= 0 means 2 */
    sdc_sdf_sign sign;
    /* Progress (sdc/status.h; NULL = none) of sdc_sdf_from_mesh, in grid nodes: total is the
     * node count N, times 2 unless SIGN_NONE; stage "distance" goes from 0 to N in slabs of
     * nodes, then "sign" from N to 2N (propagation reports when it is done). sdc_sdf_points
     * does not call it. */
    sdc_progress_fn progress;
    void *progress_user;
    /* Narrow band (sdc_sdf_from_mesh only): 0 = the exact distance at every node [default];
     * band > 0 (finite, in cells) = the exact distance only where it is at most band * h (h the
     * grid's smallest spacing), so nodes farther away cost a search cut off at that distance.
     * Every node then holds sign * min(d, (float)(band * h)), d its exact distance as float32:
     * the bytes of the full grid with each magnitude clamped at (float)(band * h), the sign
     * unchanged (far nodes keep their inside/outside sign; only the magnitude is clamped). */
    double band;
} sdc_sdf_options;

typedef struct sdc_sdf_stats {
    int closed;              /* 1 if the mesh is a closed 2-cycle (see above) */
    sdc_sdf_sign sign_used;  /* SIGN_AUTO resolved to the method used: AUTO = propagated,
                              * WINDING = w at every node (also after a fallback) */
    size_t components;       /* sign components (propagation, also when it fell back), else 0 */
    size_t winding_evals;    /* winding number evaluations (all of them, checks included) */
    size_t inside;           /* nodes marked inside */
    size_t bvh_nodes;
    size_t checked;          /* propagation: check nodes where w was evaluated, else 0 */
    size_t check_failed;     /* of those, nodes whose propagated sign disagreed with w */
    int fell_back;           /* 1: check_failed > 0, so w was evaluated at every node */
    double band;             /* the band used, in cells (0: none) */
    size_t band_nodes;       /* band > 0: nodes within it (exact distance), else 0 */
} sdc_sdf_stats;

/* Defaults: threads 1, beta 2, SIGN_AUTO, no progress, no band (exact everywhere). */
void sdc_sdf_options_default(sdc_sdf_options *opt);

/* NDC domain: res cells per axis (res + 1 nodes), [-0.5, 0.5]^3. SDC_ERR_INVALID for res < 1,
 * SDC_ERR_RANGE if (res + 1)^3 exceeds SDC_GRID_MAX_NODES. */
sdc_status sdc_sdf_domain_ndc(sdc_sdf_domain *dom, size_t res);

/* Checks dom: at least 2 nodes per axis, finite non-empty bounds, at most SDC_GRID_MAX_NODES
 * nodes (SDC_ERR_RANGE), a geometry float32 coordinates can carry (sdc_grid_check_bounds);
 * SDC_ERR_INVALID otherwise, with the reason in diag (may be NULL). */
sdc_status sdc_sdf_domain_check(const sdc_sdf_domain *dom, sdc_diag *diag);
/* sdc_sdf_domain_check, then *out = a grid of dom's nodes and bounds (values uninitialised).
 * *out is zeroed first and left empty on failure (SDC_ERR_NOMEM too). What sdc_sdf_grid, the
 * neural field's and the DIN decoder's grid samplers allocate. */
sdc_status sdc_sdf_domain_grid(const sdc_sdf_domain *dom, sdc_grid *out, sdc_diag *diag);

/* The normalising transform described above. margin in [0, 0.5). Errors: SDC_ERR_INVALID (no
 * triangles, bad margin, index out of range), SDC_ERR_NUMERIC (non-finite vertex, or all
 * referenced vertices coincide). */
sdc_status sdc_sdf_normalize(const sdc_mesh *m, double margin, sdc_sdf_transform *xf,
                             sdc_diag *diag);

/* Fills *out (initialised here; the caller frees it with sdc_grid_free) with the signed
 * distance of mesh m, mapped by xf (NULL = identity), at the nodes of dom. out's geometry is
 * dom's (has_geometry = 1), in transformed coordinates. stats may be NULL.
 * Errors (out zeroed, diag says why): SDC_ERR_INVALID (NULL, no triangles, bad domain or
 * transform), SDC_ERR_FORMAT (an index out of range), SDC_ERR_NUMERIC (non-finite vertex),
 * SDC_ERR_RANGE (too many nodes or triangles, or a domain sdc_grid_check_bounds refuses:
 * nodes beyond the float32 range, a spacing below FLT_MIN), SDC_ERR_NOMEM. Identical bytes for
 * any thread count. */
sdc_status sdc_sdf_from_mesh(const sdc_mesh *m, const sdc_sdf_transform *xf,
                             const sdc_sdf_domain *dom, const sdc_sdf_options *opt,
                             sdc_grid *out, sdc_sdf_stats *stats, sdc_diag *diag);

/* Point queries: out[q] = the signed distance of mesh m, mapped by xf (NULL = identity), at the
 * n points p (n * 3 doubles, transformed coordinates), by sdc_sdf_from_mesh's rule: the exact
 * distance to the nearest triangle, negative iff the generalised winding number w >= 0.5.
 * Sign propagation needs a grid, so SIGN_AUTO and SIGN_WINDING both evaluate w at every point
 * (for a closed mesh the decision is the one propagation makes); SIGN_NONE gives unsigned
 * distances. The BVH is built once per call, so pass many points at a time. stats (may be
 * NULL): closed, sign_used (WINDING or NONE), winding_evals, inside (points), bvh_nodes.
 * Errors as sdc_sdf_from_mesh, plus SDC_ERR_INVALID for NULL p/out with n > 0 and
 * SDC_ERR_NUMERIC for a non-finite point (out unspecified on failure). Identical results for
 * any thread count. */
sdc_status sdc_sdf_points(const sdc_mesh *m, const sdc_sdf_transform *xf, const double *p,
                          size_t n, const sdc_sdf_options *opt, double *out,
                          sdc_sdf_stats *stats, sdc_diag *diag);

/* Is m a closed 2-cycle (every undirected edge used equally often in both directions; edges of
 * repeated-index triangles ignored)? Returns 1 or 0; 0 also for invalid input. */
int sdc_sdf_mesh_is_closed(const sdc_mesh *m);

/* The JSON sidecar written next to a grid (format in docs/sdf.md, version 1). */
typedef struct sdc_sdf_meta {
    const char *source;        /* source mesh path (may be NULL) */
    size_t triangles, vertices;
    size_t res;                /* cells per axis (nodes - 1 of axis 0) */
    sdc_sdf_domain domain;
    sdc_sdf_transform transform;
    int normalized;            /* 1 if the transform came from sdc_sdf_normalize */
    double margin;             /* the margin used (normalized only) */
    sdc_sdf_stats stats;
} sdc_sdf_meta;

sdc_status sdc_sdf_write_meta_sink(const sdc_sdf_meta *meta, sdc_sink *sink);
/* Writes atomically (sdc/io.h). */
sdc_status sdc_sdf_write_meta(const sdc_sdf_meta *meta, const char *path, sdc_diag *diag);

#ifdef __cplusplus
}
#endif
#endif
