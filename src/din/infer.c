/* DIN inference (sdc/din.h): recovering the code of an unseen shape with the decoder frozen
 * (auto-decoding, CSDF's eq. 4), and sampling f(z, .) on a grid for the meshers.
 *
 * Legend: L latent size, K points per step, M points per forward pass. As in training, each
 * step's points come from a PCG32 stream named by the seed and the step, the passes run one
 * after another and the ops' sums are fixed-order, so results do not depend on the thread
 * count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "core/adam.h"
#include "core/diag.h"
#include "din/din_internal.h"

#define PASS 4096 /* points per forward pass */

void sdc_din_infer_options_default(sdc_din_infer_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->iters = 800;
    o->points = 4096;
    o->lr = 5e-3f;
    o->delta = 0.05f;
    o->code_reg = 1e-4f;
    o->init_std = 0.01;
    o->seed = 1;
    o->threads = 1;
}

sdc_status sdc_din_infer_code(const sdc_din_model *m, const sdc_din_samples *s,
                              const sdc_din_infer_options *o, float *code, double *loss_out)
{
    if (!m || !m->params || !s || !o || !code || s->n == 0 || !s->pts || !s->sdf ||
        m->cfg.latent < 1 || o->iters < 1 || o->points < 1 || !(o->lr > 0) ||
        !isfinite(o->lr) || !isfinite(o->delta) || !(o->code_reg >= 0) || !(o->init_std >= 0))
        return SDC_ERR_INVALID;
    const int L = m->cfg.latent, threads = o->threads > 0 ? o->threads : 1;
    const size_t K = (size_t)o->points, M = K < PASS ? K : PASS;
    sdc_din_ws *ws = NULL;
    float *pts = malloc(K * 3 * sizeof *pts), *tgt = malloc(K * sizeof *tgt);
    float *pred = malloc(M * sizeof *pred), *dp = malloc(M * sizeof *dp);
    float *gz = malloc((size_t)L * sizeof *gz), *am = calloc((size_t)L, sizeof *am),
          *av = calloc((size_t)L, sizeof *av);
    uint32_t *zero = calloc(M, sizeof *zero);
    sdc_status st = (pts && tgt && pred && dp && gz && am && av && zero)
                        ? sdc_din_ws_create(&ws, m, M, 1)
                        : SDC_ERR_NOMEM;
    if (st) goto done;
    sdc__pcg32 r;
    sdc__pcg32_seed(&r, o->seed, 0x64696e696e66ull); /* "dininf" */
    for (int k = 0; k < L; k++) code[k] = (float)(o->init_std * sdc__din_normal(&r));
    double last = 0;
    for (int it = 0; it < o->iters; it++) {
        sdc__pcg32 rb;
        sdc__pcg32_seed(&rb, o->seed, 0x200000000ull + (uint64_t)it);
        sdc__din_draw_balanced(s, K, &rb, pts, tgt);
        memset(gz, 0, (size_t)L * sizeof *gz);
        double loss = 0;
        for (size_t s0 = 0; s0 < K; s0 += M) {
            size_t mb = K - s0 < M ? K - s0 : M;
            st = sdc_din_forward(m, ws, code, zero, pts + 3 * s0, mb, pred, threads);
            if (st) goto done;
            loss += sdc_din_sdf_loss_forward(pred, tgt + s0, mb, o->delta, 0.0f) * (double)mb /
                    (double)K;
            memset(dp, 0, mb * sizeof *dp);
            sdc_din_sdf_loss_backward(dp, pred, tgt + s0, mb, o->delta, 0.0f,
                                      (float)((double)mb / (double)K));
            st = sdc_din_backward(m, ws, dp, NULL, gz, NULL, mb, threads);
            if (st) goto done;
        }
        sdc_din_prior_backward(gz, code, 1, L, o->code_reg, 1.0f);
        if (!isfinite(loss)) {
            st = SDC_ERR_NUMERIC;
            goto done;
        }
        last = loss;
        float lr = it < o->iters / 2 ? o->lr : o->lr * 0.1f;
        sdc__adam_update(code, gz, am, av, (size_t)L, it + 1, lr, 0.9f, 0.999f, 1e-8f, 0.0f);
    }
    if (loss_out) *loss_out = last;
done:
    sdc_din_ws_free(ws);
    free(pts);
    free(tgt);
    free(pred);
    free(dp);
    free(gz);
    free(am);
    free(av);
    free(zero);
    return st;
}

sdc_status sdc_din_eval(const sdc_din_model *m, const float *code, const float *pts, size_t n,
                        float *out, int threads)
{
    if (!m || !m->params || (m->cfg.latent > 0 && !code) || (n > 0 && (!pts || !out)))
        return SDC_ERR_INVALID;
    if (n == 0) return SDC_OK;
    size_t cap = n < PASS ? n : PASS;
    sdc_din_ws *ws = NULL;
    uint32_t *zero = calloc(cap, sizeof *zero);
    sdc_status st = zero ? sdc_din_ws_create(&ws, m, cap, 0) : SDC_ERR_NOMEM;
    for (size_t s0 = 0; s0 < n && !st; s0 += cap) {
        size_t k = n - s0 < cap ? n - s0 : cap;
        st = sdc_din_forward(m, ws, code, zero, pts + 3 * s0, k, out + s0, threads);
    }
    sdc_din_ws_free(ws);
    free(zero);
    return st;
}

sdc_status sdc_din_predict_grid(const sdc_din_model *m, const float *code,
                                const sdc_sdf_domain *dom, int threads, sdc_grid *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!m || !m->params || !dom || (m->cfg.latent > 0 && !code)) return SDC_ERR_INVALID;
    /* the domain checked, the grid allocated with its geometry (sdc/sdf.h) */
    sdc_status st = sdc_sdf_domain_grid(dom, out, NULL);
    if (st) return st;
    const size_t tot = dom->nodes[0] * dom->nodes[1] * dom->nodes[2];
    sdc_din_ws *ws = NULL;
    float *pts = malloc(PASS * 3 * sizeof *pts);
    uint32_t *zero = calloc(PASS, sizeof *zero);
    st = (pts && zero) ? sdc_din_ws_create(&ws, m, PASS, 0) : SDC_ERR_NOMEM;
    const sdc_grid *g = out;
    for (size_t x0 = 0; x0 < tot && !st; x0 += PASS) {
        size_t n = tot - x0 < PASS ? tot - x0 : PASS;
        for (size_t q = 0; q < n; q++) {
            size_t x = x0 + q, i = x / (g->ny * g->nz), j = (x / g->nz) % g->ny, k = x % g->nz;
            pts[3 * q] = (float)(g->origin[0] + g->spacing[0] * (double)i);
            pts[3 * q + 1] = (float)(g->origin[1] + g->spacing[1] * (double)j);
            pts[3 * q + 2] = (float)(g->origin[2] + g->spacing[2] * (double)k);
        }
        st = sdc_din_forward(m, ws, code, zero, pts, n, out->values + x0, threads);
    }
    for (size_t x = 0; x < tot && !st; x++)
        if (!isfinite(out->values[x])) st = SDC_ERR_NUMERIC;
    sdc_din_ws_free(ws);
    free(pts);
    free(zero);
    if (st) sdc_grid_free(out);
    return st;
}
