/* sdc/metrics.h - evaluation of a predicted mesh against a ground-truth mesh: the metrics of
 * the SDC paper (CD, NC, ECD, SI, LSD-P, LSD-A, 3D IoU), NDC's F1 and edge F1, exact
 * point-to-surface distances, mesh quality statistics, and the signed offsets of predicted
 * vertices by region (flat, curved, sharp). docs/metrics.md pins every
 * definition; this header is the contract.
 *
 * Units: every distance in a result is in the meshes' own units (after the optional
 * normalisation below), NOT scaled; the paper reports CD, ECD and LSD x 1e3 and NC, IoU, F1 in
 * %, which is what `sdc eval` prints. Fractions here are in [0, 1].
 *
 * Determinism: results depend only on the meshes and the options; the same inputs and seed
 * give bitwise identical numbers for any thread count (sampling uses a counter-based random
 * stream, every query is independent, and every sum is taken over fixed chunks of 4096 items
 * reduced in order). The ground-truth samples come from a stream that depends only on the
 * seed, never on the predicted mesh, so every method is compared on the same GT samples.
 *
 * Meshes are read-only, must have every index < nv and finite coordinates; the functions
 * never print, exit or keep state between calls. */
#ifndef SDC_METRICS_H
#define SDC_METRICS_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- surface sampling ------------------------------------------------------------------- */

/* Draws n points uniformly by area on the triangles of m: sample i picks a triangle with
 * probability area / total area (binary search of the cumulative areas with a uniform u0) and a
 * point in it by (1 - sqrt(u1)) v0 + sqrt(u1) (1 - u2) v1 + sqrt(u1) u2 v2. The uniforms of
 * sample i are the splitmix64 hash of (seed, stream, 3 i + k), so sample i does not depend on n,
 * on the thread count or on other samples. Outputs (caller buffers; normals and tri may be
 * NULL): pts[3i..] the point, normals[3i..] the unit normal of its triangle (right-hand rule),
 * tri[i] its triangle. Zero-area triangles are never drawn. Coordinates are mapped by
 * x' = scale * x + translate (pass 1 and NULL for none). Errors: SDC_ERR_INVALID (NULL
 * arguments, n == 0, an empty mesh, zero total area, bad index), SDC_ERR_NUMERIC (non-finite
 * coordinate), SDC_ERR_NOMEM. Outputs are unspecified on failure. */
sdc_status sdc_surface_sample(const sdc_mesh *m, size_t n, uint64_t seed, uint64_t stream,
                              double scale, const double translate[3], int threads, double *pts,
                              double *normals, uint32_t *tri);

/* ---- self-intersections ------------------------------------------------------------------- */

/* Triangles intersecting a non-adjacent triangle, with exact predicates (docs/metrics.md).
 * For each pair of distinct, non-degenerate triangles whose closed bounding boxes overlap:
 *  - 0 shared vertex indices: they intersect when the closed triangles share a point
 *    (touching counts);
 *  - 1 shared vertex v, f = (v, a, b), g = (v, c, d): when the closed segment cd meets the
 *    closed triangle f, or ab meets g;
 *  - 2 shared (a shared edge pq, third vertices r and s): only when the four points are
 *    coplanar and r and s are strictly on the same side of the line pq (folded over);
 *  - 3 shared (a duplicated triangle): always.
 * A triangle is degenerate when its vertices are collinear (repeated indices included): it is
 * not tested against others and is counted in `degenerate`. These are the rules of CGAL's
 * Polygon_mesh_processing::self_intersections (5.5), which also reports each degenerate face
 * as a pair (f, f); bench/si_cgal.cpp checks the agreement. Adjacency is by vertex index:
 * weld duplicated vertices first if the file does not share them. */
typedef struct sdc_si_result {
    size_t pairs;      /* unordered pairs of distinct non-degenerate triangles that intersect */
    size_t triangles;  /* distinct triangles in at least one such pair */
    size_t degenerate; /* collinear triangles */
    size_t si;         /* the SI metric: triangles + degenerate (CGAL's distinct faces) */
    size_t tested;     /* pairs that passed the bounding-box culling (diagnostic) */
} sdc_si_result;

/* Counts self-intersections of m with up to `threads` OpenMP threads (<= 0 means 1).
 * flags (nt bytes, may be NULL) receives per triangle 0 (clean), 1 (in an intersecting pair)
 * or 2 (degenerate). If pairs is non-NULL, *pairs receives a malloc'd array of out->pairs
 * pairs (2 indices each, i < j, sorted), owned by the caller (free()); NULL when there are
 * none. An empty mesh gives zeros. Errors: SDC_ERR_INVALID (NULL, index >= nv),
 * SDC_ERR_NUMERIC (non-finite coordinate), SDC_ERR_RANGE (nt >= 2^32), SDC_ERR_NOMEM. */
sdc_status sdc_si_count(const sdc_mesh *m, int threads, sdc_si_result *out, uint8_t *flags,
                        uint32_t **pairs);

/* ---- mesh quality ---------------------------------------------------------------------- */

typedef struct sdc_angle_stats {
    size_t angles;     /* corners measured (3 per triangle, less skipped) */
    size_t skipped;    /* corners with a zero-length incident edge (no angle) */
    size_t below[3];   /* corners with angle < 10, < 20, < 30 degrees */
    double min_deg;    /* smallest measured angle in degrees (NaN if none) */
} sdc_angle_stats;

/* Triangle corner angles of m (atan2(|u x v|, u . v) in double). */
sdc_status sdc_angle_stats_compute(const sdc_mesh *m, int threads, sdc_angle_stats *out);

/* ---- evaluation ------------------------------------------------------------------------ */

/* Skip flags (sdc_eval_options.skip). */
enum {
    SDC_EVAL_SKIP_SI = 1u << 0,    /* no self-intersection count (of either mesh) */
    SDC_EVAL_SKIP_GT_SI = 1u << 1, /* no self-intersection count of the ground truth */
    SDC_EVAL_SKIP_IOU = 1u << 2,   /* no occupancy IoU (the winding numbers) */
    SDC_EVAL_SKIP_LSDP = 1u << 3   /* no LSD-P */
};

typedef enum sdc_eval_normalize {
    SDC_EVAL_NORMALIZE_NONE = 0,    /* evaluate in the meshes' own coordinates */
    SDC_EVAL_NORMALIZE_GT_DIAG = 1, /* map BOTH meshes by the similarity that centres the GT's
                                     * bounding box at 0 with diagonal 1 (NDC's convention) */
    SDC_EVAL_NORMALIZE_GT_SDF = 2   /* map only the GT, by sdc_sdf_normalize(gt, margin): the
                                     * transform `sdc sdf` applies, for a prediction meshed
                                     * from that normalised grid */
} sdc_eval_normalize;

/* Zero-initialised fields take the defaults noted. */
typedef struct sdc_eval_options {
    size_t samples;          /* points per mesh; 0 means 100000 */
    uint64_t seed;           /* sampling seed; GT stream 0, prediction stream 1 */
    int threads;             /* <= 0 means 1 */
    double f1_tau;           /* F1 threshold; <= 0 means 0.003 */
    double edge_radius;      /* edge-point neighbourhood radius; <= 0 means 0.004 */
    double edge_cos;         /* edge-point |cos| threshold; <= 0 means 0.2 */
    int lsdp_res;            /* LSD-P grid cells per axis; <= 0 means 64 */
    double lsdp_band;        /* LSD-P band half-width in cells; <= 0 means 2 */
    int iou_res;             /* IoU voxels per axis; <= 0 means 64 */
    double winding_beta;     /* fast winding number accuracy (sdc_bvh_winding); <= 0 means 2 */
    sdc_eval_normalize normalize;
    double margin;           /* for NORMALIZE_GT_SDF; <= 0 means SDC_SDF_DEFAULT_MARGIN (1/32) */
    unsigned skip;           /* SDC_EVAL_SKIP_* */
    /* Progress (sdc/status.h; NULL = none), in stages: called with (k, SDC_EVAL_STAGES) before
     * stage k ("sampling", "nearest samples", "sample to surface", "edge points", "LSD-P",
     * "IoU", "self-intersections", "mesh statistics"; skipped stages are still reported) and
     * (SDC_EVAL_STAGES, SDC_EVAL_STAGES, "done") on success. */
    sdc_progress_fn progress;
    void *progress_user;
} sdc_eval_options;

/* Every field at the default its comment names (samples 100000, seed 0, 1 thread, f1_tau
 * 0.003, edge_radius 0.004, edge_cos 0.2, lsdp_res 64, lsdp_band 2, iou_res 64, winding_beta
 * 2, NORMALIZE_NONE, margin 1/32, nothing skipped, no progress): what opt = NULL means. */
void sdc_eval_options_default(sdc_eval_options *o);

#define SDC_EVAL_STAGES 8

/* The finite-ness cases of ECD (docs/metrics.md). */
typedef enum sdc_ecd_case {
    SDC_ECD_OK = 0,            /* both sets have edge points */
    SDC_ECD_NO_GT_EDGES = 1,   /* the GT has no edge points: ecd = 0 (the convention), edge
                                * F1 and edge_to_surface NaN */
    SDC_ECD_NO_PRED_EDGES = 2  /* the GT has some, the prediction none: ecd = NaN, edge F1 = 0,
                                * edge_to_surface finite */
} sdc_ecd_case;

typedef struct sdc_eval_result {
    size_t samples;                   /* per mesh */
    double pred_scale, pred_translate[3]; /* x' = scale x + translate applied to each mesh */
    double gt_scale, gt_translate[3];
    /* sample-to-sample (k-d tree nearest neighbour; these have a sampling floor) */
    double cd;                        /* paper: cd_pred_to_gt + cd_gt_to_pred (unsquared) */
    double cd_pred_to_gt, cd_gt_to_pred; /* mean nearest-sample distances */
    double cd_squared;                /* NDC: mean squared distance, both ways, summed */
    double nc;                        /* mean |cos| to the nearest sample's normal, the mean of
                                       * the two directions, in [0, 1] */
    double precision, recall, f1;     /* at f1_tau, in [0, 1]; f1 = 0 when both are 0 */
    size_t edge_pred, edge_gt;        /* edge points among the samples */
    sdc_ecd_case ecd_case;
    double ecd;                       /* CD between the edge-point sets (see ecd_case) */
    double edge_precision, edge_recall, edge_f1;
    double edge_to_surface;           /* mean distance of GT edge points to the predicted
                                       * surface (finite whenever edge_gt > 0, else NaN) */
    /* sample-to-surface (exact nearest point on the other mesh; no sampling floor) */
    double p2s_pred_to_gt, p2s_gt_to_pred;
    double p2s;                       /* their sum: a floor-free Chamfer distance */
    double lsd_a;                     /* paper: GT samples to the predicted surface
                                       * (= p2s_gt_to_pred) */
    double lsd_p;                     /* mean | |d_gt| - |d_pred| | over the LSD-P nodes (NaN
                                       * if skipped or no node) */
    size_t lsd_p_nodes;
    double iou;                       /* |A and B| / |A or B| of the occupancy grids, [0, 1]
                                       * (NaN if skipped or both empty) */
    size_t occupied_pred, occupied_gt, occupied_both;
    double grid_lo[3], grid_cell;     /* the LSD-P / IoU cube: corner and cell size of its
                                       * lsdp_res grid (IoU voxels: side / iou_res) */
    /* the meshes */
    size_t pred_vertices, pred_triangles, gt_vertices, gt_triangles;
    sdc_si_result si_pred, si_gt;     /* zero if skipped */
    int si_done, si_gt_done;
    sdc_angle_stats angles_pred, angles_gt;
    sdc_mesh_topology topo_pred, topo_gt;
} sdc_eval_result;

/* Evaluates pred against gt. Errors (diag names which mesh and why): SDC_ERR_INVALID for NULL
 * arguments, an empty mesh (no triangles), a mesh of zero area, an index >= nv, or bad options;
 * SDC_ERR_NUMERIC for non-finite coordinates; SDC_ERR_RANGE; SDC_ERR_NOMEM. *out is filled
 * only on success. */
sdc_status sdc_eval(const sdc_mesh *pred, const sdc_mesh *gt, const sdc_eval_options *opt,
                    sdc_eval_result *out, sdc_diag *diag);

/* ---- vertex offsets: where predicted vertices go wrong (src/metrics/vertex_offsets.c) ---- */

/* The region of the ground truth around the GT point nearest to a predicted vertex. */
typedef enum sdc_region {
    SDC_REGION_FLAT = 0,   /* neither of the below */
    SDC_REGION_CURVED = 1, /* not sharp, and the GT normals within r turn by more than
                            * curved_deg */
    SDC_REGION_SHARP = 2,  /* within r of a sharp GT edge */
    SDC_REGION_COUNT = 3,
    SDC_REGION_NONE = 255  /* per-vertex output of a vertex no triangle references */
} sdc_region;

/* Zero-initialised fields take the defaults noted; radius has none. */
typedef struct sdc_vertex_offset_options {
    double radius;       /* r, in the evaluation frame (after normalisation): > 0, finite */
    double sharp_cos;    /* a GT edge is sharp when cos(angle between its faces' normals) <
                          * sharp_cos; <= 0 means 0.2, sdc_eval's edge_cos (a turn of more
                          * than 78.5 degrees); at most 1 */
    double curved_deg;   /* curved-region threshold in degrees; <= 0 means 2; below 90.
                          * Low on purpose: Marching Cubes is exact on planes, so "flat" means
                          * planar within r; a sphere of radius 22 cells turns by 3-4 degrees
                          * within r = 1 cell (and would be "flat" at 10) */
    double winding_beta; /* sign test accuracy (sdc_bvh_winding); <= 0 means 2 */
    int threads;         /* <= 0 means 1 */
    sdc_eval_normalize normalize; /* the frame, exactly as sdc_eval's option */
    double margin;       /* for NORMALIZE_GT_SDF; <= 0 means SDC_SDF_DEFAULT_MARGIN (1/32) */
} sdc_vertex_offset_options;

/* The defaults the comments name, with radius 0 (the caller must set a radius > 0). */
void sdc_vertex_offset_options_default(sdc_vertex_offset_options *o);

/* Signed offsets of one set of vertices. Every field but count is NaN when count is 0. */
typedef struct sdc_offset_stats {
    size_t count;
    double bias;     /* mean signed offset */
    double std;      /* spread: sqrt(mean (offset - bias)^2), the population deviation */
    double mean_abs; /* mean |offset| */
    double max_abs;  /* largest |offset| */
} sdc_offset_stats;

typedef struct sdc_vertex_offset_result {
    sdc_offset_stats region[SDC_REGION_COUNT]; /* indexed by sdc_region */
    sdc_offset_stats all;                      /* every measured vertex */
    size_t unreferenced;   /* predicted vertices no triangle references (not measured) */
    size_t gt_sharp_edges; /* undirected GT edges found sharp */
    double radius;         /* r as used */
    double pred_scale, pred_translate[3]; /* the frame: x' = scale x + translate per mesh */
    double gt_scale, gt_translate[3];
} sdc_vertex_offset_result;

/* The signed offset of every predicted vertex from the ground-truth surface, summarised by the
 * region of the GT it lands on (docs/metrics.md, "Vertex offsets").
 *
 * Both meshes are first mapped into the evaluation frame of opt->normalize (the transforms of
 * sdc_eval, reported in *out). For each vertex p of pred referenced by a triangle:
 *  - offset = the exact distance from p to the nearest GT triangle (sdc_bvh_nearest), negative
 *    when p is inside the GT: generalised winding number >= 0.5 (sdc_bvh_winding with
 *    winding_beta; robust to GT holes and soups). c is the nearest GT point.
 *  - region: SHARP when c is within r (<=) of a sharp GT edge: an edge with two or more
 *    non-degenerate faces, two of which have unit normals n_i, n_j with n_i . n_j < sharp_cos
 *    (a face pair traversing the edge in the same direction, misoriented, has one normal
 *    flipped first); boundary edges are never sharp. Edges join faces by vertex position
 *    (float equality), so unwelded copies of a vertex still share their edges. Else CURVED
 *    when some non-degenerate GT triangle within r of c has |n . n0| < cos(curved_deg), n0
 *    the normal of the GT triangle holding c (when that one has zero area, of the nearest
 *    non-degenerate triangle to c, lowest index on ties); |cos| so the far side of a wall
 *    thinner than r does not count. Else FLAT. Zero-area GT triangles have no normal and
 *    never count.
 * Per region and over all: count, bias (mean), std, mean |offset|, max |offset|, in the
 * evaluation frame's units. Sums are in double over fixed chunks in vertex order
 * (deterministic for any thread count; every vertex is independent).
 *
 * offset (pred->nv doubles) and region (pred->nv bytes) are optional caller buffers (NULL for
 * none) receiving the per-vertex values, NaN and SDC_REGION_NONE for unreferenced vertices.
 * Errors (diag names which mesh and why; outputs unspecified): SDC_ERR_INVALID for NULL
 * pred, gt, opt or out, an empty mesh (no triangles), an index >= nv, a GT without a
 * triangle of non-zero area, or bad options (radius not > 0 and finite, sharp_cos > 1,
 * curved_deg >= 90, margin >= 0.5, an unknown normalisation); SDC_ERR_NUMERIC for a
 * non-finite coordinate in either mesh; SDC_ERR_RANGE (2^32 triangles or more);
 * SDC_ERR_NOMEM. Read-only on both meshes; never prints. */
sdc_status sdc_vertex_offsets(const sdc_mesh *pred, const sdc_mesh *gt,
                              const sdc_vertex_offset_options *opt,
                              sdc_vertex_offset_result *out, double *offset, uint8_t *region,
                              sdc_diag *diag);

#ifdef __cplusplus
}
#endif
#endif
