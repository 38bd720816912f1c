/* Signed distance at arbitrary points (sdc_sdf_points): the nearest-triangle distance of the
 * 4-wide BVH and the generalised winding number at every point.
 *
 * Legend: n query points in blocks of BLOCK consecutive points, the unit of parallel work.
 * Inside a block each query starts from the previous point's nearest triangle (a hint: the
 * result does not depend on it, only the speed), so callers that pass points in a coherent
 * order (neighbours in sequence) get the fast path. Every output depends only on its point. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "sdc/sdf.h"
#include "sdc/geom.h"
#include "core/diag.h"
#include "sdf/bvh4.h"
#include "sdf/sdf_internal.h"

#define BLOCK 64

sdc_status sdc_sdf_points(const sdc_mesh *m, const sdc_sdf_transform *xf, const double *p,
                          size_t n, const sdc_sdf_options *opt, double *out,
                          sdc_sdf_stats *stats, sdc_diag *diag)
{
    if (!m || m->nt == 0 || !m->tris || !m->verts)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the mesh has no triangles");
    if (n > 0 && (!p || !out))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no points or no output");
    sdc_sdf_options o;
    sdc_sdf_transform t;
    sdc_status st = sdc__sdf_resolve(opt, xf, &o, &t, diag);
    if (st) return st;
    xf = &t;
    for (size_t q = 0; q < n; q++)
        if (!isfinite(p[3 * q]) || !isfinite(p[3 * q + 1]) || !isfinite(p[3 * q + 2]))
            return sdc__fail(diag, SDC_ERR_NUMERIC, 0, -1, "query point %zu is not finite", q);

    sdc_sdf_stats s;
    sdc_bvh bvh;
    st = sdc__sdf_build_bvh(m, xf, &bvh, &s, diag);
    if (st) return st;
    sdc__bvh4 b4;
    st = sdc__bvh4_build(&b4, &bvh, -1);
    if (st) {
        sdc_bvh_free(&bvh);
        return sdc__fail(diag, st, 0, -1, "cannot build the query tree: %s", sdc_status_str(st));
    }
    int sign = o.sign != SDC_SDF_SIGN_NONE;
    if (sign) {
        int closed = sdc__sdf_closed(m);
        s.closed = closed == 1;
        st = closed < 0 ? SDC_ERR_NOMEM : sdc_bvh_prepare_winding(&bvh);
        if (st) {
            sdc__bvh4_free(&b4);
            sdc_bvh_free(&bvh);
            return sdc__fail(diag, st, 0, -1, "out of memory computing signs");
        }
    }
    s.sign_used = sign ? SDC_SDF_SIGN_WINDING : SDC_SDF_SIGN_NONE;
    long long nblocks = (long long)((n + BLOCK - 1) / BLOCK);
    size_t inside = 0;
    const double beta = o.beta;
#pragma omp parallel for num_threads(o.threads) schedule(dynamic, 4) reduction(+ : inside)
    for (long long b = 0; b < nblocks; b++) {
        size_t q0 = (size_t)b * BLOCK, q1 = q0 + BLOCK < n ? q0 + BLOCK : n;
        uint32_t hint = SDC_BVH_NO_HINT;
        for (size_t q = q0; q < q1; q++) {
            double d2;
            sdc__bvh4_nearest(&b4, p + 3 * q, hint, &hint, &d2);
            double d = sqrt(d2);
            if (sign && sdc_bvh_winding(&bvh, p + 3 * q, beta) >= 0.5) {
                d = -d;
                inside++;
            }
            out[q] = d;
        }
    }
    s.inside = inside;
    s.winding_evals = sign ? n : 0;
    sdc__bvh4_free(&b4);
    sdc_bvh_free(&bvh);
    if (stats) *stats = s;
    return SDC_OK;
}
