/* The evaluation frame shared by sdc_eval and sdc_vertex_offsets: the input checks and the
 * similarity x' = s x + t that --normalize applies to each mesh (docs/metrics.md, "Frame"). */
#include <math.h>
#include <string.h>
#include "sdc/sdf.h"
#include "core/diag.h"
#include "metrics/metrics_internal.h"

sdc_status sdc__metrics_check_mesh(const sdc_mesh *m, const char *which, sdc_diag *diag)
{
    if (!m) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no %s mesh", which);
    if (m->nt == 0)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the %s mesh is empty (no triangles)",
                         which);
    if (m->nv && m->verts)
        for (size_t i = 0; i < 3 * m->nv; i++)
            if (!isfinite(m->verts[i]))
                return sdc__fail(diag, SDC_ERR_NUMERIC, 0, -1,
                                 "the %s mesh is invalid: vertex %zu has a non-finite coordinate",
                                 which, i / 3);
    sdc_diag d;
    memset(&d, 0, sizeof d);
    sdc_status st = sdc_mesh_validate(m, &d);
    if (st) return sdc__fail(diag, st, 0, -1, "the %s mesh is invalid: %s", which, d.msg);
    if (m->nt >= UINT32_MAX)
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1, "the %s mesh has too many triangles", which);
    return SDC_OK;
}

void sdc__metrics_ref_bounds(const sdc_mesh *m, const sdc__xform *x, double lo[3], double hi[3])
{
    for (int a = 0; a < 3; a++) {
        lo[a] = INFINITY;
        hi[a] = -INFINITY;
    }
    for (size_t i = 0; i < 3 * m->nt; i++) {
        const float *p = m->verts + 3 * (size_t)m->tris[i];
        for (int a = 0; a < 3; a++) {
            double v = x->s * (double)p[a] + x->t[a];
            lo[a] = fmin(lo[a], v);
            hi[a] = fmax(hi[a], v);
        }
    }
}

sdc_status sdc__metrics_frame(const sdc_mesh *gt, sdc_eval_normalize normalize, double margin,
                              sdc__xform *xp, sdc__xform *xg, sdc_diag *diag)
{
    const sdc__xform id = { 1, { 0, 0, 0 } };
    *xp = *xg = id;
    if (normalize == SDC_EVAL_NORMALIZE_GT_DIAG) {
        double lo[3], hi[3];
        sdc__metrics_ref_bounds(gt, xg, lo, hi);
        double d2 = 0;
        for (int a = 0; a < 3; a++) d2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);
        if (!(d2 > 0))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "the ground-truth mesh has an empty bounding box");
        xg->s = 1.0 / sqrt(d2);
        for (int a = 0; a < 3; a++) xg->t[a] = -0.5 * (lo[a] + hi[a]) * xg->s;
        *xp = *xg;
    } else if (normalize == SDC_EVAL_NORMALIZE_GT_SDF) {
        sdc_sdf_transform xf;
        sdc_status st = sdc_sdf_normalize(gt, margin, &xf, diag);
        if (st) return st;
        xg->s = xf.scale;
        for (int a = 0; a < 3; a++) xg->t[a] = xf.translate[a];
    } else if (normalize != SDC_EVAL_NORMALIZE_NONE) {
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "unknown normalisation %d", (int)normalize);
    }
    return SDC_OK;
}
