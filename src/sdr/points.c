/* The point-sampled variants of L_SDR (sdc/sdr.h): the extracted mesh kept with the network's
 * frame for a later backward, and the distance terms at arbitrary points (the library's BVH:
 * exact nearest triangles, ties to the lowest index). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdr.h"
#include "sdc/geom.h"
#include "sdc/sdcmesh.h"
#include "core/diag.h"
#include "sdr/sdr_internal.h"

void sdc_sdr_mesh_free(sdc_sdr_mesh *sm)
{
    if (!sm) return;
    sdc__sdr_priv *p = sm->priv;
    if (p) {
        sdc_nn_ws_free(&p->ws);
        sdc_sdc_frame_free(&p->f);
        free(p);
    }
    free(sm->tris);
    memset(sm, 0, sizeof *sm);
}

sdc_status sdc_sdr_mesh_build(sdc_sdr_mesh *sm, const sdc_grid *g, sdc_nn_model *mesher,
                              int threads, sdc_diag *diag)
{
    return sdc__sdr_mesh_build(sm, g, mesher, 1, threads, diag);
}

sdc_status sdc__sdr_mesh_build(sdc_sdr_mesh *sm, const sdc_grid *g, sdc_nn_model *mesher,
                               int train, int threads, sdc_diag *diag)
{
    if (!sm) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output given");
    memset(sm, 0, sizeof *sm);
    if (!g || !g->values || g->nx < 2 || g->ny < 2 || g->nz < 2 || !mesher || !mesher->params)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "a grid of at least 2 nodes per axis and a mesher are needed");
    if (threads < 1) threads = 1;
    sdc_status st;
    if (train && !mesher->grads && (st = sdc_nn_model_alloc_train(mesher)))
        return sdc__fail(diag, st, 0, -1, "cannot allocate the mesher's gradients");
    sdc__sdr_priv *p = calloc(1, sizeof *p);
    if (!p) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    sm->priv = p;
    st = sdc_sdc_frame_build(&p->f, mesher, g, train, threads);
    if (!st && p->f.dual.ncells) {
        st = sdc_nn_ws_init(&p->ws, mesher, &p->f.plan, train);
        if (!st) st = sdc_sdc_frame_forward(&p->f, mesher, &p->ws, g, threads);
    }
    size_t nq = p->f.dual.nquads;
    if (!st) {
        sm->tris = malloc((nq ? 2 * nq : 1) * 3 * sizeof *sm->tris);
        if (!sm->tris) st = SDC_ERR_NOMEM;
    }
    if (st) {
        sdc_sdr_mesh_free(sm);
        return sdc__fail(diag, st, 0, -1, "L_SDR: %s", st == SDC_ERR_NUMERIC
                                                           ? "a grid value or the mesher's output is not finite"
                                                           : sdc_status_str(st));
    }
    for (size_t q = 0; q < nq; q++) {
        const uint32_t *c = p->f.dual.quads[q].q;
        uint32_t *t = sm->tris + 6 * q;
        t[0] = c[0], t[1] = c[1], t[2] = c[2];
        t[3] = c[0], t[4] = c[2], t[5] = c[3];
    }
    sm->nverts = p->f.dual.ncells;
    sm->ntris = 2 * nq;
    sm->verts = p->f.verts;
    return SDC_OK;
}

sdc_status sdc_sdr_mesh_backward(sdc_sdr_mesh *sm, const sdc_grid *g, sdc_nn_model *mesher,
                                 const float *dverts, float *dvalues, int threads)
{
    if (!sm || !sm->priv || !g || !mesher || !mesher->grads || !dvalues ||
        (sm->nverts && (!dverts || !((sdc__sdr_priv *)sm->priv)->ws.train)))
        return SDC_ERR_INVALID;
    sdc__sdr_priv *p = sm->priv;
    size_t nn = g->nx * g->ny * g->nz, n = sm->nverts;
    memset(dvalues, 0, nn * sizeof *dvalues);
    if (n == 0) return SDC_OK;
    if (threads < 1) threads = 1;
    if (dverts != p->f.grad) memcpy(p->f.grad, dverts, n * 3 * sizeof *p->f.grad);
    if (mesher->cfg.head == SDC_NN_HEAD_RESIDUAL)
        sdc_sdc_residual_backward(p->f.offsets, p->f.grad, mesher->cfg.head_scale, n, p->f.grad);
    memset(mesher->grads, 0, mesher->nparams * sizeof *mesher->grads);
    return sdc_nn_backward(mesher, &p->f.plan, &p->ws, g, p->f.scale, p->f.grad, dvalues, threads);
}

sdc_status sdc_sdr_points_loss(const sdc_sdr_mesh *sm, const double *q, const double *fq,
                               size_t n, int threads, double *loss, double *dfq, double *dverts)
{
    if (!sm || !q || !fq || !loss || n == 0 || sm->ntris == 0) return SDC_ERR_INVALID;
    if (threads < 1) threads = 1;
    double *v = malloc(sm->nverts * 3 * sizeof *v);
    double *res = malloc(n * 5 * sizeof *res); /* per point: r = |f| - d, d, c - q (3) */
    uint32_t *tri = malloc(n * sizeof *tri);
    double *bary = malloc(n * 3 * sizeof *bary);
    if (!v || !res || !tri || !bary) {
        free(v);
        free(res);
        free(tri);
        free(bary);
        return SDC_ERR_NOMEM;
    }
    for (size_t i = 0; i < 3 * sm->nverts; i++) v[i] = (double)sm->verts[i];
    sdc_bvh bvh;
    sdc_status st = sdc_bvh_build(&bvh, v, sm->nverts, sm->tris, sm->ntris, NULL, NULL);
    int bad = 0;
    if (!st) {
#pragma omp parallel for num_threads(threads) schedule(dynamic, 64) reduction(| : bad)
        for (size_t i = 0; i < n; i++) {
            sdc_bvh_hit h;
            if (!isfinite(fq[i]) || !isfinite(q[3 * i]) || !isfinite(q[3 * i + 1]) ||
                !isfinite(q[3 * i + 2]) || !sdc_bvh_nearest(&bvh, q + 3 * i, INFINITY,
                                                           SDC_BVH_NO_HINT, &h)) {
                bad = 1;
                continue;
            }
            double d = sqrt(h.closest.dist2);
            res[5 * i] = fabs(fq[i]) - d;
            res[5 * i + 1] = d;
            for (int a = 0; a < 3; a++) {
                res[5 * i + 2 + a] = h.closest.point[a] - q[3 * i + a];
                bary[3 * i + a] = h.closest.bary[a];
            }
            tri[i] = (uint32_t)h.tri;
        }
        if (bad) st = SDC_ERR_NUMERIC;
    }
    if (!st) {
        double sum = 0, w = 1.0 / (double)n;
        for (size_t i = 0; i < n; i++) {
            double r = res[5 * i], d = res[5 * i + 1];
            sum += r * r;
            if (dfq) dfq[i] = fq[i] > 0 ? 2.0 * r * w : (fq[i] < 0 ? -2.0 * r * w : 0.0);
            if (dverts && d > 0) {
                /* dd/dv_k = b_k (c - q) / d for the nearest triangle's vertices */
                const uint32_t *t = sm->tris + 3 * (size_t)tri[i];
                double coef = -2.0 * r * w / d;
                for (int k = 0; k < 3; k++)
                    for (int a = 0; a < 3; a++)
                        dverts[3 * (size_t)t[k] + a] += coef * bary[3 * i + k] * res[5 * i + 2 + a];
            }
        }
        *loss = sum * w;
    }
    sdc_bvh_free(&bvh);
    free(v);
    free(res);
    free(tri);
    free(bary);
    return st;
}
