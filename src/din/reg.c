/* The regularisers of a DIN run (sdc/din.h, sdc_din_reg): IGR's Eikonal term by central
 * differences and the mesh regulariser L_SDR through a frozen SDC/NDC mesher (sdc/sdr.h). Both
 * accumulate scale * d(term)/d(parameters, codes) into the trainer's gradient blocks and return
 * the unweighted term; the decoder passes run in the trainer's workspace, micro-batch by
 * micro-batch in a fixed order, so the step stays independent of the thread count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "sdc/nn.h"
#include "sdc/sdr.h"
#include "sdc/sdf.h"
#include "sdc/geom.h"
#include "sdc/metrics.h"
#include "din/din_internal.h"

/* mean over the K points p_s = pts[s * stride] of (|g_s| - 1)^2, g_s[a] = (f(p_s + h e_a) - f(p_s - h e_a)) / 2h */
sdc_status sdc__din_reg_eikonal(sdc_din_trainer *t, uint32_t j, const float *pts, size_t K,
                                size_t stride, float scale, double *term)
{
    const sdc_din_train_options *o = &t->o;
    const int L = o->cfg.latent, threads = o->threads > 0 ? o->threads : 1;
    const double h = o->reg_fd;
    size_t chunk = t->ws->cap / 6;
    if (chunk == 0) return SDC_ERR_INVALID;
    float *q = t->rpts, *f = t->rpred, *df = t->rdout;
    uint32_t *shp = t->rshp;
    double sum = 0;
    for (size_t s0 = 0; s0 < K; s0 += chunk) {
        size_t c = K - s0 < chunk ? K - s0 : chunk, n = 6 * c;
        for (size_t s = 0; s < c; s++)
            for (int e = 0; e < 6; e++) {
                float *x = q + 3 * (6 * s + (size_t)e);
                memcpy(x, pts + 3 * stride * (s0 + s), 3 * sizeof(float));
                x[e / 2] = (float)((double)x[e / 2] + ((e & 1) ? -h : h));
                shp[6 * s + (size_t)e] = j;
            }
        sdc_status st = sdc_din_forward(&t->m, t->ws, t->m.codes, shp, q, n, f, threads);
        if (st) return st;
        for (size_t s = 0; s < c; s++) {
            /* the float step actually taken on each axis, the gradient and r = |g| - 1 */
            double g[3], dx[3], gn = 0;
            for (int a = 0; a < 3; a++) {
                size_t ip = 6 * s + 2 * (size_t)a, im = ip + 1;
                dx[a] = (double)q[3 * ip + (size_t)a] - (double)q[3 * im + (size_t)a];
                g[a] = dx[a] > 0 ? ((double)f[ip] - (double)f[im]) / dx[a] : 0.0;
                gn += g[a] * g[a];
            }
            gn = sqrt(gn);
            double r = gn - 1.0;
            sum += r * r;
            /* d r^2 / d f(p +- h e_a) = +- 2 r (g_a / |g|) / dx_a, times scale / K */
            for (int a = 0; a < 3; a++) {
                double w = (gn > 0 && dx[a] > 0)
                               ? 2.0 * r * (g[a] / gn) / dx[a] * (double)scale / (double)K
                               : 0.0;
                df[6 * s + 2 * (size_t)a] = (float)w;
                df[6 * s + 2 * (size_t)a + 1] = (float)-w;
            }
        }
        st = sdc_din_backward(&t->m, t->ws, df, t->gp, L > 0 ? t->gc : NULL, NULL, n, threads);
        if (st) return st;
    }
    *term = K ? sum / (double)K : 0.0;
    return SDC_OK;
}

/* The decoder's backward at every node of g where dv (already weighted) is not zero, in node
 * order, in micro-batches: accumulates into t->gp / t->gc for shape j. */
static sdc_status nodes_backward(sdc_din_trainer *t, uint32_t j, const sdc_grid *g,
                                 const float *dv, float scale)
{
    const int L = t->o.cfg.latent, threads = t->o.threads > 0 ? t->o.threads : 1;
    size_t nn = g->nx * g->ny * g->nz, M = t->ws->cap, n = 0;
    sdc_status st = SDC_OK;
    for (size_t i = 0; i <= nn && !st; i++) {
        if (i < nn && dv[i] != 0.0f) {
            size_t ix = i / (g->ny * g->nz), iy = (i / g->nz) % g->ny, iz = i % g->nz;
            float *x = t->rpts + 3 * n;
            x[0] = (float)(g->origin[0] + g->spacing[0] * (double)ix);
            x[1] = (float)(g->origin[1] + g->spacing[1] * (double)iy);
            x[2] = (float)(g->origin[2] + g->spacing[2] * (double)iz);
            t->rdout[n] = dv[i] * scale;
            t->rshp[n] = j;
            n++;
        }
        if (n == M || (i == nn && n > 0)) {
            st = sdc_din_forward(&t->m, t->ws, t->m.codes, t->rshp, t->rpts, n, t->rpred, threads);
            if (!st)
                st = sdc_din_backward(&t->m, t->ws, t->rdout, t->gp, L > 0 ? t->gc : NULL, NULL,
                                      n, threads);
            n = 0;
        }
    }
    return st;
}

/* Shape j's grid at o->reg_res cells per axis (*g initialised). */
static sdc_status shape_grid(sdc_din_trainer *t, uint32_t j, sdc_grid *g)
{
    const sdc_din_train_options *o = &t->o;
    const int L = o->cfg.latent, threads = o->threads > 0 ? o->threads : 1;
    const float *code = L > 0 ? t->m.codes + (size_t)j * (size_t)L : NULL;
    sdc_sdf_domain dom;
    sdc_status st = sdc_sdf_domain_ndc(&dom, (size_t)o->reg_res);
    if (st) return st;
    return sdc_din_predict_grid(&t->m, code, &dom, threads, g);
}

/* L_SDR of shape j's grid at o->reg_res cells per axis, at its near-surface nodes. */
sdc_status sdc__din_reg_mesh(sdc_din_trainer *t, uint32_t j, float scale, double *term)
{
    const sdc_din_train_options *o = &t->o;
    const int threads = o->threads > 0 ? o->threads : 1;
    if (o->reg_sampling != SDC_DIN_SDR_GRID) return sdc__din_reg_mesh_points(t, j, scale, term);
    sdc_grid g;
    sdc_status st = shape_grid(t, j, &g);
    if (st) return st;
    size_t nn = g.nx * g.ny * g.nz;
    float *dv = malloc(nn * sizeof *dv);
    if (!dv) {
        sdc_grid_free(&g);
        return SDC_ERR_NOMEM;
    }
    sdc_sdr_options so;
    sdc_sdr_options_default(&so);
    so.band = o->reg_band;
    so.threads = threads;
    sdc_sdr_terms tr;
    st = sdc_sdr_eval(&g, o->reg_mesher, &so, &tr, dv, NULL);
    if (!st) {
        *term = tr.loss;
        st = nodes_backward(t, j, &g, dv, scale);
    }
    free(dv);
    sdc_grid_free(&g);
    return st;
}

/* The point-sampled variants: o->reg_points points drawn by area on the extracted mesh
 * ("surface"), or also moved along their triangle's normal by N(0, (reg_sigma cells)^2)
 * ("near"); the term at each is (|f(p)| - d(p, M))^2 in cells, f by the decoder at p. The draw
 * is seeded by the run's seed, the step and the shape, so a resumed run repeats it. Surface
 * points stay on the mesh (p = sum_k b_k v_k: the gradient moves the mesh through p, and d = 0);
 * near points are held fixed in space (the gradient moves the mesh through d(p, M)). */
sdc_status sdc__din_reg_mesh_points(sdc_din_trainer *t, uint32_t j, float scale, double *term)
{
    const sdc_din_train_options *o = &t->o;
    const int threads = o->threads > 0 ? o->threads : 1;
    const int surface = o->reg_sampling == SDC_DIN_SDR_SURFACE;
    *term = 0;
    sdc_grid g;
    sdc_status st = shape_grid(t, j, &g);
    if (st) return st;
    sdc_sdr_mesh sm;
    st = sdc_sdr_mesh_build(&sm, &g, o->reg_mesher, threads, NULL);
    size_t n = (size_t)o->reg_points;
    double *pw = NULL, *nrm = NULL, *bary = NULL;
    uint32_t *tri = NULL;
    if (st || sm.ntris == 0) goto done;
    const double h = g.spacing[0];
    pw = malloc(n * 3 * sizeof *pw);
    nrm = malloc(n * 3 * sizeof *nrm);
    bary = malloc(n * 3 * sizeof *bary);
    tri = malloc(n * sizeof *tri);
    if (!pw || !nrm || !bary || !tri) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    /* the draw, in world coordinates (cell coordinates mapped by h and the origin) */
    sdc_mesh view = { sm.nverts, sm.ntris, sm.verts, sm.tris, 0, 0 };
    uint64_t stream = ((uint64_t)t->step << 24) ^ (uint64_t)j;
    st = sdc_surface_sample(&view, n, o->seed, stream, h, g.origin, threads, pw, nrm, tri);
    if (st) goto done;
    sdc__pcg32 r;
    sdc__pcg32_seed(&r, o->seed ^ 0x5D12ull, stream);
    for (size_t i = 0; i < n; i++) {
        if (surface) { /* barycentrics of the drawn point in its triangle (cell units) */
            const uint32_t *tv = sm.tris + 3 * (size_t)tri[i];
            double pc[3], v[3][3];
            for (int a = 0; a < 3; a++) {
                pc[a] = (pw[3 * i + a] - g.origin[a]) / h;
                for (int k = 0; k < 3; k++) v[k][a] = (double)sm.verts[3 * (size_t)tv[k] + a];
            }
            sdc_tri_closest cl;
            sdc_tri_closest_point(pc, v[0], v[1], v[2], &cl);
            memcpy(bary + 3 * i, cl.bary, sizeof cl.bary);
            continue;
        }
        double off = (double)o->reg_sigma * h * sdc__din_normal(&r);
        for (int a = 0; a < 3; a++) pw[3 * i + a] += off * nrm[3 * i + a];
    }
    st = surface ? sdc__din_reg_points_at(t, j, &g, &sm, tri, bary, NULL, n, scale, term)
                 : sdc__din_reg_points_at(t, j, &g, &sm, NULL, NULL, pw, n, scale, term);
done:
    free(pw);
    free(nrm);
    free(bary);
    free(tri);
    sdc_sdr_mesh_free(&sm);
    sdc_grid_free(&g);
    return st;
}

/* The terms at given points of shape j's mesh sm (of grid g): surface points (tri, bary: p =
 * sum_k b_k v_k of the current vertices) or fixed world points pw; accumulates the weighted
 * gradient into t->gp / t->gc. */
sdc_status sdc__din_reg_points_at(sdc_din_trainer *t, uint32_t j, const sdc_grid *g,
                                  sdc_sdr_mesh *sm, const uint32_t *tri, const double *bary,
                                  const double *pw_fixed, size_t n, float scale, double *term)
{
    const sdc_din_train_options *o = &t->o;
    const int L = o->cfg.latent, threads = o->threads > 0 ? o->threads : 1;
    const int surface = pw_fixed == NULL;
    const size_t nn = g->nx * g->ny * g->nz, M = t->ws->cap;
    const double h = g->spacing[0];
    sdc_status st = SDC_OK;
    double *pw = malloc(n * 3 * sizeof *pw), *qc = malloc(n * 3 * sizeof *qc);
    double *fq = malloc(n * sizeof *fq), *dfq = malloc(n * sizeof *dfq);
    double *dvd = calloc(sm->nverts * 3, sizeof *dvd);
    float *dvf = malloc(sm->nverts * 3 * sizeof *dvf), *dv = malloc(nn * sizeof *dv);
    float *dp = malloc(M * 3 * sizeof *dp);
    if (!pw || !qc || !fq || !dfq || !dvd || !dvf || !dv || !dp) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        for (int a = 0; a < 3; a++) {
            double c = 0;
            if (surface) {
                const uint32_t *tv = sm->tris + 3 * (size_t)tri[i];
                for (int k = 0; k < 3; k++) c += bary[3 * i + k] * (double)sm->verts[3 * (size_t)tv[k] + a];
                qc[3 * i + a] = c;
                pw[3 * i + a] = g->origin[a] + h * c;
            } else {
                pw[3 * i + a] = pw_fixed[3 * i + a];
                qc[3 * i + a] = (pw[3 * i + a] - g->origin[a]) / h;
            }
        }
    }
    /* pass 1: f at the points */
    for (size_t s0 = 0; s0 < n && !st; s0 += M) {
        size_t c = n - s0 < M ? n - s0 : M;
        for (size_t i = 0; i < c; i++) {
            for (int a = 0; a < 3; a++) t->rpts[3 * i + a] = (float)pw[3 * (s0 + i) + a];
            t->rshp[i] = j;
        }
        st = sdc_din_forward(&t->m, t->ws, t->m.codes, t->rshp, t->rpts, c, t->rpred, threads);
        for (size_t i = 0; i < c && !st; i++) fq[s0 + i] = (double)t->rpred[i] / h;
    }
    if (st) goto done;
    /* the terms: fixed points move the mesh through their nearest triangles; on the surface
     * d = 0 and the mesh moves through p itself (below) */
    st = sdc_sdr_points_loss(sm, qc, fq, n, threads, term, dfq, surface ? NULL : dvd);
    if (st) goto done;
    if (!surface)
        for (size_t i = 0; i < sm->nverts * 3; i++) dvd[i] *= (double)scale;
    /* pass 2: the decoder's backward at the points (dL/df = dL/dfq / h), with the point
     * gradient on the surface: dL/dv_k += b_k h dL/dp_world */
    for (size_t s0 = 0; s0 < n && !st; s0 += M) {
        size_t c = n - s0 < M ? n - s0 : M;
        for (size_t i = 0; i < c; i++) {
            for (int a = 0; a < 3; a++) t->rpts[3 * i + a] = (float)pw[3 * (s0 + i) + a];
            t->rshp[i] = j;
            t->rdout[i] = (float)(dfq[s0 + i] / h * (double)scale);
        }
        st = sdc_din_forward(&t->m, t->ws, t->m.codes, t->rshp, t->rpts, c, t->rpred, threads);
        if (!st && surface) memset(dp, 0, c * 3 * sizeof *dp);
        if (!st)
            st = sdc_din_backward(&t->m, t->ws, t->rdout, t->gp, L > 0 ? t->gc : NULL,
                                  surface ? dp : NULL, c, threads);
        for (size_t i = 0; i < c && !st && surface; i++) {
            const uint32_t *tv = sm->tris + 3 * (size_t)tri[s0 + i];
            for (int k = 0; k < 3; k++)
                for (int a = 0; a < 3; a++)
                    dvd[3 * (size_t)tv[k] + a] += bary[3 * (s0 + i) + k] * h * (double)dp[3 * i + a];
        }
    }
    if (st) goto done;
    /* the mesh's gradient back to the grid values, then into the decoder at the nodes (already
     * weighted) */
    for (size_t i = 0; i < sm->nverts * 3; i++) dvf[i] = (float)dvd[i];
    st = sdc_sdr_mesh_backward(sm, g, o->reg_mesher, dvf, dv, threads);
    if (!st) st = nodes_backward(t, j, g, dv, 1.0f);
done:
    free(pw);
    free(qc);
    free(fq);
    free(dfq);
    free(dvd);
    free(dvf);
    free(dv);
    free(dp);
    return st;
}
