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
            double g[3], gn = 0;
            for (int a = 0; a < 3; a++) {
                /* the actual float step of the two points */
                double xp = (double)q[3 * (6 * s + 2 * (size_t)a) + (size_t)a];
                double xm = (double)q[3 * (6 * s + 2 * (size_t)a + 1) + (size_t)a];
                double dx = xp - xm;
                g[a] = dx > 0 ? ((double)f[6 * s + 2 * (size_t)a] -
                                 (double)f[6 * s + 2 * (size_t)a + 1]) / dx
                              : 0.0;
                gn += g[a] * g[a];
            }
            gn = sqrt(gn);
            double r = gn - 1.0;
            sum += r * r;
            /* d r^2 / d f(p +- h e_a) = +- 2 r (g_a / |g|) / dx, times scale / K */
            for (int a = 0; a < 3; a++) {
                double xp = (double)q[3 * (6 * s + 2 * (size_t)a) + (size_t)a];
                double xm = (double)q[3 * (6 * s + 2 * (size_t)a + 1) + (size_t)a];
                double dx = xp - xm;
                double w = (gn > 0 && dx > 0) ? 2.0 * r * (g[a] / gn) / dx * (double)scale /
                                                    (double)K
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

/* L_SDR of shape j's grid at o->reg_res cells per axis. */
sdc_status sdc__din_reg_mesh(sdc_din_trainer *t, uint32_t j, float scale, double *term)
{
    const sdc_din_train_options *o = &t->o;
    const int L = o->cfg.latent, threads = o->threads > 0 ? o->threads : 1;
    const float *code = L > 0 ? t->m.codes + (size_t)j * (size_t)L : NULL;
    sdc_sdf_domain dom;
    sdc_status st = sdc_sdf_domain_ndc(&dom, (size_t)o->reg_res);
    if (st) return st;
    sdc_grid g;
    if ((st = sdc_din_predict_grid(&t->m, code, &dom, threads, &g))) return st;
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
    if (st) goto done;
    *term = tr.loss;
    /* the nodes with a gradient, in node order, through the decoder in micro-batches */
    size_t M = t->ws->cap, n = 0;
    for (size_t i = 0; i < nn; i++) {
        if (dv[i] == 0.0f) continue;
        size_t ix = i / (g.ny * g.nz), iy = (i / g.nz) % g.ny, iz = i % g.nz;
        float *x = t->rpts + 3 * n;
        x[0] = (float)(g.origin[0] + g.spacing[0] * (double)ix);
        x[1] = (float)(g.origin[1] + g.spacing[1] * (double)iy);
        x[2] = (float)(g.origin[2] + g.spacing[2] * (double)iz);
        t->rdout[n] = dv[i] * scale;
        t->rshp[n] = j;
        if (++n == M) {
            st = sdc_din_forward(&t->m, t->ws, t->m.codes, t->rshp, t->rpts, n, t->rpred,
                                 threads);
            if (!st)
                st = sdc_din_backward(&t->m, t->ws, t->rdout, t->gp, L > 0 ? t->gc : NULL, NULL,
                                      n, threads);
            if (st) goto done;
            n = 0;
        }
    }
    if (n) {
        st = sdc_din_forward(&t->m, t->ws, t->m.codes, t->rshp, t->rpts, n, t->rpred, threads);
        if (!st)
            st = sdc_din_backward(&t->m, t->ws, t->rdout, t->gp, L > 0 ? t->gc : NULL, NULL, n,
                                  threads);
    }
done:
    free(dv);
    sdc_grid_free(&g);
    return st;
}
