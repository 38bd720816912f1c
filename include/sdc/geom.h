/* sdc/geom.h - exact point-to-triangle distance, a BVH over triangles (nearest triangle,
 * generalised winding number, triangles in a box, segment crossings) and a k-d tree over
 * points (nearest neighbour).
 *
 * All geometry is double precision. Queries are read-only on a built structure, so any number
 * of threads may query one structure at once; the *_many front ends parallelise over queries
 * with OpenMP and give bitwise identical results for any thread count (every query is
 * independent, and ties are broken by the lowest original index, never by traversal order).
 *
 * Triangle conventions: vertices (v0, v1, v2); edge e is the segment v_e -> v_(e+1 mod 3), so
 * edge 0 = v0v1, edge 1 = v1v2, edge 2 = v2v0. The normal (v1-v0) x (v2-v0) points outward for a
 * counter-clockwise (seen from outside) triangle. A point q of the triangle has barycentric
 * coordinates (b0, b1, b2), q = b0 v0 + b1 v1 + b2 v2, each >= 0, summing to 1. */
#ifndef SDC_GEOM_H
#define SDC_GEOM_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- point to triangle -------------------------------------------------------------------- */

/* Which feature of the triangle holds the closest point. For a point on the triangle (distance
 * 0) several features qualify; any one of them may be reported. */
typedef enum sdc_tri_feature {
    SDC_TRI_FEATURE_FACE = 0,  /* interior of the face */
    SDC_TRI_FEATURE_EDGE0 = 1, /* interior of edge e is SDC_TRI_FEATURE_EDGE0 + e */
    SDC_TRI_FEATURE_EDGE1 = 2,
    SDC_TRI_FEATURE_EDGE2 = 3,
    SDC_TRI_FEATURE_VERT0 = 4, /* vertex v is SDC_TRI_FEATURE_VERT0 + v */
    SDC_TRI_FEATURE_VERT1 = 5,
    SDC_TRI_FEATURE_VERT2 = 6
} sdc_tri_feature;

typedef struct sdc_tri_closest {
    double point[3];         /* closest point of the triangle */
    double bary[3];          /* its barycentric coordinates (>= 0, sum 1 up to rounding) */
    double dist2;            /* squared distance from the query */
    sdc_tri_feature feature; /* face, edge or vertex holding point */
} sdc_tri_closest;

/* Closest point of triangle (a, b, c) to p; returns the squared distance. out may be NULL.
 * Robust for degenerate triangles (repeated or collinear vertices: the closest point of the
 * segment or point they span is returned) and slivers. Accuracy: machine precision for
 * ordinary triangles; for a sliver of flatness s (height / longest edge) about 1e-16 / s of
 * the query distance, and never worse than 1e-8 of the longest edge (below s = 1e-8 the
 * triangle is measured as its three edges). Non-finite input gives non-finite output. */
double sdc_tri_closest_point(const double p[3], const double a[3], const double b[3],
                             const double c[3], sdc_tri_closest *out);

/* Signed solid angle (steradians, in [-2pi, 2pi]) of triangle (a, b, c) seen from p: positive
 * when p is behind the triangle (on the side opposite its normal), so the solid angles of a
 * closed outward-oriented mesh sum to 4pi inside and 0 outside. 0 for p on the triangle's plane
 * outside it and for degenerate triangles. (Van Oosterom and Strackee 1983.) */
double sdc_tri_solid_angle(const double p[3], const double a[3], const double b[3],
                           const double c[3]);

/* ---- BVH over triangles ------------------------------------------------------------------- */

/* Node of the flat BVH array. count > 0: a leaf holding slots [first, first+count) of the
 * triangle arrays. count == 0: an internal node whose children are nodes first and first+1.
 * The box (float, rounded outward) contains every vertex of every triangle below the node. */
typedef struct sdc_bvh_node {
    float lo[3], hi[3];
    uint32_t first;
    uint32_t count;
} sdc_bvh_node;

/* Far-field expansion of one node for the fast winding number (Barill et al. 2018): the
 * Taylor expansion, to second order, of the dipole field of the node's triangles about `centre`
 * (their area-weighted centroid). With N_t = area vector of triangle t (half the cross product),
 * d = vertex - centre, s = d0 + d1 + d2:
 *   n1[i]       = sum_t N_t[i]
 *   m[3i+j]     = sum_t N_t[i] (centroid_t - centre)[j]
 *   t2[6i+jk]   = sum_t N_t[i] (d0 d0^T + d1 d1^T + d2 d2^T + s s^T)[j][k] / 12, jk in the
 *                 order xx, yy, zz, xy, xz, yz (the area mean of (x-c)(x-c)^T times the area)
 * radius bounds the distance from centre to any vertex below the node (exact at leaves; at
 * internal nodes max over children of |child centre - centre| + child radius). Internal nodes
 * are combined from their children by the parallel-axis shifts of m and t2. */
typedef struct sdc_bvh_expansion {
    double centre[3];
    double radius;
    double area;      /* total triangle area below the node */
    double n1[3];
    double m[9];
    double t2[18];
} sdc_bvh_expansion;

/* Query form of a node (what the nearest-triangle search reads: one 64-byte record): a box
 * in the frame `axis` (rows, orthonormal up to float rounding), lo/hi bounding the projections
 * of the node's vertices on each row (rounded outward), and the node's first/count. For nearly
 * coplanar nodes (|sum of area vectors| >= half their total area) the frame's first row is the
 * mean normal: such a thin oriented box prunes the many coplanar triangles beside the nearest
 * one that an axis-aligned box of a tilted face cannot. Other nodes use the identity frame
 * (their axis-aligned box). */
typedef struct sdc_bvh_qnode {
    float axis[9];
    float lo[3], hi[3];
    uint32_t first, count;
} sdc_bvh_qnode;

typedef struct sdc_bvh {
    size_t n_nodes;          /* nodes[0] is the root */
    size_t n_tris;           /* triangles (slots) */
    sdc_bvh_node *nodes;     /* n_nodes, owned */
    sdc_bvh_qnode *qnodes;   /* n_nodes, owned */
    double *tri_verts;       /* n_tris * 9: the three vertices of each slot, owned */
    uint32_t *tri_index;     /* n_tris: original triangle index of each slot, owned */
    sdc_bvh_expansion *expansion; /* n_nodes, or NULL until sdc_bvh_prepare_winding */
    size_t depth;            /* deepest leaf (root = 0); the build keeps it <= SDC_BVH_MAX_DEPTH */
} sdc_bvh;

#define SDC_BVH_MAX_DEPTH 96

/* Build parameters. Zero-initialised fields take the defaults noted. */
typedef struct sdc_bvh_options {
    int leaf_size;   /* most triangles per leaf; <= 0 means 4, at most 64 */
    int sah_bins;    /* binned SAH bins per axis; <= 0 means 16; 1 means median split */
} sdc_bvh_options;

/* leaf_size 4, sah_bins 16 (what opt = NULL means). */
void sdc_bvh_options_default(sdc_bvh_options *o);

/* Builds a BVH over nt triangles `tris` (3 indices each, < nv) of vertices `verts` (nv * 3
 * doubles). Deterministic (single-threaded binned SAH, ties broken by axis then position).
 * Zero-area triangles are kept (they have distances, but no winding contribution).
 * Errors: SDC_ERR_INVALID (NULL, nt == 0), SDC_ERR_FORMAT (an index >= nv; diag names the
 * triangle), SDC_ERR_NUMERIC (a non-finite coordinate), SDC_ERR_RANGE (nt >= 2^32),
 * SDC_ERR_NOMEM. On failure *bvh is zeroed. Free with sdc_bvh_free. */
sdc_status sdc_bvh_build(sdc_bvh *bvh, const double *verts, size_t nv, const uint32_t *tris,
                         size_t nt, const sdc_bvh_options *opt, sdc_diag *diag);
/* The same over an sdc_mesh, its vertices mapped by x' = scale * x + translate (pass 1 and
 * NULL for the mesh's own coordinates). */
sdc_status sdc_bvh_build_mesh(sdc_bvh *bvh, const sdc_mesh *m, double scale,
                              const double translate[3], const sdc_bvh_options *opt,
                              sdc_diag *diag);
/* Frees everything and zeroes *bvh. Safe on a zeroed bvh. */
void sdc_bvh_free(sdc_bvh *bvh);

typedef struct sdc_bvh_hit {
    size_t tri;              /* original triangle index */
    uint32_t slot;           /* slot in the BVH's triangle arrays (usable as a hint) */
    sdc_tri_closest closest; /* closest point, feature, barycentrics, squared distance */
} sdc_bvh_hit;

#define SDC_BVH_NO_HINT UINT32_MAX

/* Nearest triangle to p among those at distance <= max_dist (pass INFINITY for no cutoff).
 * Returns 1 and fills *hit if one exists, else 0 (*hit untouched). Among triangles at the same
 * computed distance the lowest original index wins. `hint` (a slot from an earlier hit, or
 * SDC_BVH_NO_HINT) is evaluated first to tighten the search: coherent queries (neighbouring
 * points in sequence) are much faster with the previous hit's slot; the result is the same. */
int sdc_bvh_nearest(const sdc_bvh *bvh, const double p[3], double max_dist, uint32_t hint,
                    sdc_bvh_hit *hit);

/* nq queries p (nq * 3 doubles), parallel over queries with `threads` OpenMP threads (<= 0
 * means 1). Outputs (each may be NULL): dist2[q] the squared distance (INFINITY if none within
 * max_dist), tri[q] the triangle index (SIZE_MAX if none), closest[q*3..] the closest point
 * (NaN if none). Returns SDC_ERR_INVALID for bad arguments, else SDC_OK. */
sdc_status sdc_bvh_nearest_many(const sdc_bvh *bvh, const double *p, size_t nq, double max_dist,
                                int threads, double *dist2, size_t *tri, double *closest);

/* Computes the far-field expansions (sdc_bvh_expansion) of every node; needed before
 * sdc_bvh_winding. Returns SDC_ERR_NOMEM or SDC_OK. Idempotent. */
sdc_status sdc_bvh_prepare_winding(sdc_bvh *bvh);

/* Generalised winding number at p: (1/4pi) sum of the triangles' signed solid angles, 1 inside
 * and 0 outside a closed outward-oriented mesh, fractional near holes. Nodes whose centre is
 * farther than beta * radius from p use their second-order expansion (beta <= 0 means 2; the
 * error then is well under 1e-2 in practice); nearer nodes recurse, and leaves are summed
 * exactly. beta = INFINITY gives the exact sum. Requires sdc_bvh_prepare_winding. */
double sdc_bvh_winding(const sdc_bvh *bvh, const double p[3], double beta);

/* ---- segment against triangles (src/geom/segment.c) ----------------------------------------- */

/* Where a segment crosses a triangle. */
typedef struct sdc_tri_segment_hit {
    double t;          /* parameter of the crossing along p -> q, in [0, 1] */
    double point[3];   /* p + t (q - p): on the segment's line exactly where q - p has zeros
                        * (an axis-aligned segment keeps its two transverse coordinates) */
    double bary[3];    /* barycentric coordinates of the crossing in (a, b, c), >= 0, sum 1 */
} sdc_tri_segment_hit;

/* Does the closed segment p -> q cross the closed triangle (a, b, c)? Returns 1 and fills *out
 * (may be NULL) when it does, else 0. Only transversal crossings count: a segment in the
 * triangle's plane, a degenerate triangle (zero area) and p == q give 0. The inside test is the
 * sign of the three triple products d . ((v_i - p) x (v_j - p)), d = q - p, one per edge, each
 * evaluated with the edge's endpoints in a canonical (lexicographic) order and negated as
 * needed: the two triangles sharing an edge see bitwise opposite values, so a segment crossing
 * a closed mesh at a shared edge or vertex is never missed (it then hits every triangle
 * touching that point, each with the same point). Double precision throughout: exact
 * geometry up to rounding (about 1e-16 relative), no tolerance. */
int sdc_tri_segment_intersect(const double p[3], const double q[3], const double a[3],
                              const double b[3], const double c[3], sdc_tri_segment_hit *out);

/* Slots (positions in bvh->tri_verts / tri_index) of the triangles whose bounding box meets the
 * closed box [lo, hi], in a fixed traversal order (left child first). Writes the first
 * min(count, cap) of them to slots (may be NULL when cap is 0) and returns count: a caller
 * whose buffer was too small grows it to the returned count and asks again. Read-only on the
 * BVH (any number of threads may query at once); allocates nothing. */
size_t sdc_bvh_box_triangles(const sdc_bvh *bvh, const double lo[3], const double hi[3],
                             uint32_t *slots, size_t cap);

typedef struct sdc_bvh_segment_hit {
    size_t tri;                /* original triangle index */
    uint32_t slot;             /* its slot in the BVH */
    sdc_tri_segment_hit hit;
} sdc_bvh_segment_hit;

/* Every triangle the closed segment p -> q crosses (sdc_tri_segment_intersect), ordered by t,
 * then by triangle index. Writes the first min(count, cap) of that order to hits and returns
 * count. Allocates nothing. */
size_t sdc_bvh_segment_hits(const sdc_bvh *bvh, const double p[3], const double q[3],
                            sdc_bvh_segment_hit *hits, size_t cap);

/* ---- k-d tree over points ----------------------------------------------------------------- */

typedef struct sdc_kdtree_node {
    double split;     /* internal: the splitting coordinate */
    uint32_t first;   /* leaf: first slot; internal: left child (right child is first + 1) */
    uint32_t count;   /* leaf: number of points (> 0); internal: 0 */
    int axis;         /* internal: 0, 1 or 2 */
} sdc_kdtree_node;

typedef struct sdc_kdtree {
    size_t n;              /* points */
    size_t n_nodes;
    sdc_kdtree_node *nodes; /* nodes[0] is the root, owned */
    double *pts;           /* n * 3, in slot order, owned */
    uint32_t *index;       /* n: original index of each slot, owned */
} sdc_kdtree;

/* Builds a k-d tree over n points (n * 3 doubles). Deterministic (median split on the widest
 * axis, ties ordered by original index). Errors: SDC_ERR_INVALID (NULL, n == 0),
 * SDC_ERR_NUMERIC (non-finite coordinate), SDC_ERR_RANGE (n >= 2^32), SDC_ERR_NOMEM. On
 * failure *t is zeroed. */
sdc_status sdc_kdtree_build(sdc_kdtree *t, const double *pts, size_t n);
void sdc_kdtree_free(sdc_kdtree *t);

/* Nearest point to q at distance <= max_dist (INFINITY for none); the lowest original index
 * wins ties. Returns 1 and sets *idx, *dist2 if found, else 0. */
int sdc_kdtree_nearest(const sdc_kdtree *t, const double q[3], double max_dist, size_t *idx,
                       double *dist2);
/* nq queries (nq * 3 doubles), parallel with `threads` threads (<= 0 means 1). idx and dist2
 * (each may be NULL) receive SIZE_MAX and INFINITY where nothing is within max_dist. */
sdc_status sdc_kdtree_nearest_many(const sdc_kdtree *t, const double *q, size_t nq,
                                   double max_dist, int threads, size_t *idx, double *dist2);

#ifdef __cplusplus
}
#endif
#endif
