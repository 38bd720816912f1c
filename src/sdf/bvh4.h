/* sdf/bvh4.h - private: a 4-wide BVH for fast exact nearest-triangle queries (sdc_sdf).
 *
 * Built from a binary sdc_bvh by collapsing it (every node takes up to four descendants: its
 * children, then the children of its largest internal child, ...). Each node stores the query
 * boxes of its (up to) four children lane by lane (the sdc_bvh_qnode frames and bounds,
 * oriented or axis-aligned), so one SIMD pass gives four lower bounds; each leaf is one or more
 * sdc__tri4 blocks (sdf/tri_fast.h) of consecutive slots. The query returns exactly what
 * sdc_bvh_nearest returns (no cutoff): the minimum of sdc_tri_closest_point over all triangles,
 * the lowest original index among equal distances. The fast paths only prune: every pruning
 * bound is a proven lower bound, and every surviving candidate is measured with the reference.
 *
 * The structure borrows the sdc_bvh's triangle arrays: free it before the sdc_bvh. */
#ifndef SDC_GEOM_BVH4_H
#define SDC_GEOM_BVH4_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/geom.h"
#include "sdf/tri_fast.h"

/* A child reference: a node index, or (leaf bit) first block << 4 | (blocks - 1). */
#define SDC__BVH4_LEAF 0x80000000u

/* The float frames and bounds of the binary nodes, widened to double once here (so a query
 * does no conversions); unused lanes are zero. */
typedef struct sdc__bvh4_node {
    double axis[9][4];      /* lane l's frame, row r component k at axis[3r+k][l] */
    double lo[3][4], hi[3][4];
    uint32_t child[4];
    uint32_t count;         /* children in use, 1..4 */
    uint32_t valid;         /* (1 << count) - 1 */
} sdc__bvh4_node;

typedef struct sdc__bvh4 {
    size_t n_nodes, n_blocks;
    sdc__bvh4_node *nodes;  /* nodes[0] is the root, children after their parent; owned */
    sdc__tri4 *blocks;      /* owned */
    const double *tri_verts;    /* borrowed from the sdc_bvh */
    const uint32_t *tri_index;  /* borrowed */
    size_t n_tris;
    int simd;               /* 1: AVX2 kernels */
} sdc__bvh4;

/* simd: -1 picks AVX2 when the CPU has it, 0 forces the scalar kernels, 1 asks for AVX2 (falls
 * back to scalar without it). Returns SDC_OK, SDC_ERR_INVALID (empty bvh), SDC_ERR_RANGE,
 * SDC_ERR_NOMEM; on failure *t is zeroed. Deterministic. */
sdc_status sdc__bvh4_build(sdc__bvh4 *t, const sdc_bvh *bvh, int simd);
void sdc__bvh4_free(sdc__bvh4 *t);

/* Nearest triangle to p (finite): its slot, and the reference squared distance. hint is a slot
 * (or SDC_BVH_NO_HINT) measured first to tighten the search; the result does not depend on it.
 * Read-only on t: any number of threads may query one structure at once. */
void sdc__bvh4_nearest(const sdc__bvh4 *t, const double p[3], uint32_t hint, uint32_t *slot,
                       double *dist2);
/* The same search cut off at squared distance bound2 (> 0; INFINITY: sdc__bvh4_nearest): if
 * some triangle lies within it, the same slot and dist2 as sdc__bvh4_nearest (every triangle at
 * the minimum is within the bound and no bound prunes it); else *slot = SDC_BVH_NO_HINT and
 * *dist2 = bound2. Far queries then open only the boxes within the bound (sdf --band). */
void sdc__bvh4_nearest_within(const sdc__bvh4 *t, const double p[3], uint32_t hint,
                              double bound2, uint32_t *slot, double *dist2);

#endif
