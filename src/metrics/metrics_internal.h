/* Internal helpers shared by the metric files. */
#ifndef SDC__METRICS_INTERNAL_H
#define SDC__METRICS_INTERNAL_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/mesh.h"
#include "sdc/metrics.h"
#include "core/sum.h"

/* Uniform double in [0, 1) for (key, counter): splitmix64's finaliser of
 * key + (counter + 1) * 0x9E3779B97F4A7C15. */
double sdc__uniform(uint64_t key, uint64_t counter);
/* The key of (seed, stream): splitmix64 finaliser of seed + finaliser(stream). */
uint64_t sdc__stream_key(uint64_t seed, uint64_t stream);

/* Edge points (NDC's rule): flag[i] = 1 if some sample j != i within distance r (<= r) has
 * |cos(n_i, n_j)| < cos_thr, else 0. Uses a hashed uniform grid of cell size >= r (sorted
 * cell keys, binary search; a small structure of its own because the k-d tree of sdc/geom.h
 * answers nearest-neighbour queries, not radius queries). */
sdc_status sdc__edge_points(const double *pts, const double *nrm, size_t n, double r,
                            double cos_thr, int threads, uint8_t *flag, size_t *count);

/* ---- the evaluation frame (frame.c), shared by sdc_eval and sdc_vertex_offsets ---- */

/* x' = s x + t. */
typedef struct sdc__xform {
    double s, t[3];
} sdc__xform;

/* NULL, no triangles, non-finite coordinates (SDC_ERR_NUMERIC), bad indices, too many
 * triangles; diag names `which` mesh ("predicted", "ground-truth"). */
sdc_status sdc__metrics_check_mesh(const sdc_mesh *m, const char *which, sdc_diag *diag);
/* Bounding box of the vertices that triangles reference, under x. */
void sdc__metrics_ref_bounds(const sdc_mesh *m, const sdc__xform *x, double lo[3], double hi[3]);
/* The maps of the prediction (xp) and the GT (xg) for a normalisation (sdc_eval_normalize;
 * margin already resolved). gt must have passed sdc__metrics_check_mesh. */
sdc_status sdc__metrics_frame(const sdc_mesh *gt, sdc_eval_normalize normalize, double margin,
                              sdc__xform *xp, sdc__xform *xg, sdc_diag *diag);

#endif
