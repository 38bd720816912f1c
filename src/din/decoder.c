/* The DIN decoder (sdc/din.h): configuration, parameter layout, seeded initialisation, the
 * weight-normalisation and tanh ops, and the batch forward/backward (a straight list of op
 * calls, and the same list reversed).
 *
 * Legend: n points, L latent size, X = L + 3 input values [z, p], W width, nl = depth + 1
 * linear layers, layer i maps C_i = in_dim[i] -> OC_i = out_dim[i]; the skip layer's input
 * is [h (W), x0 (X)]. The linear and ReLU ops are the neural field's (sdc/field.h), which run
 * the gathered GEMM with each output element summed in one fixed order by one thread. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "sdc/field.h"
#include "core/diag.h"
#include "core/rng.h"
#include "din/din_internal.h"

void sdc_din_config_default(sdc_din_config *cfg)
{
    if (!cfg) return;
    cfg->latent = 64;
    cfg->width = 256;
    cfg->depth = 5;
    cfg->skip = 3;
    cfg->weight_norm = 1;
    cfg->tanh_out = 1;
}

sdc_status sdc_din_config_check(const sdc_din_config *c)
{
    if (!c || c->latent < 0 || c->latent > SDC_DIN_MAX_LATENT || c->width < 1 ||
        c->width > SDC_DIN_MAX_WIDTH || c->depth < 2 || c->depth > SDC_DIN_MAX_DEPTH ||
        c->skip < 0 || c->skip > c->depth || (c->weight_norm != 0 && c->weight_norm != 1) ||
        (c->tanh_out != 0 && c->tanh_out != 1))
        return SDC_ERR_INVALID;
    return SDC_OK;
}

/* The layout: dims and offsets of every layer; returns the parameter count. */
static size_t layout(const sdc_din_config *c, int *in, int *out, size_t *w_off, size_t *g_off,
                     size_t *b_off)
{
    int X = c->latent + 3, nl = c->depth + 1;
    size_t off = 0;
    for (int i = 0; i < nl; i++) {
        in[i] = (i == 0 ? X : c->width) + (c->skip > 0 && i == c->skip ? X : 0);
        out[i] = i == nl - 1 ? 1 : c->width;
        w_off[i] = off;
        off += (size_t)in[i] * (size_t)out[i];
        g_off[i] = off;
        if (c->weight_norm) off += (size_t)out[i];
        b_off[i] = off;
        off += (size_t)out[i];
    }
    return off;
}

size_t sdc_din_param_count(const sdc_din_config *cfg)
{
    if (sdc_din_config_check(cfg)) return 0;
    int in[SDC_DIN_MAX_DEPTH + 1], out[SDC_DIN_MAX_DEPTH + 1];
    size_t w[SDC_DIN_MAX_DEPTH + 1], g[SDC_DIN_MAX_DEPTH + 1], b[SDC_DIN_MAX_DEPTH + 1];
    return layout(cfg, in, out, w, g, b);
}

sdc_status sdc_din_init(sdc_din_model *m, const sdc_din_config *cfg, size_t nshapes)
{
    if (!m) return SDC_ERR_INVALID;
    memset(m, 0, sizeof *m);
    if (sdc_din_config_check(cfg) || nshapes > SDC_DIN_MAX_SHAPES) return SDC_ERR_INVALID;
    m->cfg = *cfg;
    m->nlayers = cfg->depth + 1;
    m->nparams = layout(cfg, m->in_dim, m->out_dim, m->w_off, m->g_off, m->b_off);
    m->nshapes = nshapes;
    size_t nc = nshapes * (size_t)cfg->latent;
    m->params = calloc(m->nparams, sizeof *m->params);
    if (nc) m->codes = calloc(nc, sizeof *m->codes);
    if (!m->params || (nc && !m->codes)) {
        sdc_din_free(m);
        return SDC_ERR_NOMEM;
    }
    return SDC_OK;
}

void sdc_din_free(sdc_din_model *m)
{
    if (!m) return;
    free(m->params);
    free(m->codes);
    memset(m, 0, sizeof *m);
}

double sdc__din_unit(sdc__pcg32 *r)
{
    uint64_t hi = sdc__pcg32_next(r), lo = sdc__pcg32_next(r);
    return (double)((hi << 21) ^ (lo >> 11)) * (1.0 / 9007199254740992.0);
}

double sdc__din_normal(sdc__pcg32 *r)
{
    double u1 = 1.0 - sdc__din_unit(r), u2 = sdc__din_unit(r); /* u1 in (0, 1] */
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586476925286766559 * u2);
}

void sdc_din_init_params(sdc_din_model *m, uint64_t seed, double code_std)
{
    if (!m || !m->params) return;
    sdc__pcg32 r;
    sdc__pcg32_seed(&r, seed, 0x64696e6e6574ull); /* "dinnet" */
    for (int i = 0; i < m->nlayers; i++) {
        int C = m->in_dim[i], OC = m->out_dim[i];
        /* the output layer at 1/100 of the scale: f starts near 0, inside the clamp (an
         * output beyond +-delta gets no gradient at all: the clamp is flat there) */
        float bound = (i == m->nlayers - 1 ? 0.01f : 1.0f) / sqrtf((float)C);
        float *w = m->params + m->w_off[i], *b = m->params + m->b_off[i];
        for (size_t k = 0; k < (size_t)C * (size_t)OC; k++) {
            float u = (float)(sdc__pcg32_next(&r) >> 8) * (1.0f / 16777216.0f);
            w[k] = (2.0f * u - 1.0f) * bound;
        }
        for (int o = 0; o < OC; o++) {
            float u = (float)(sdc__pcg32_next(&r) >> 8) * (1.0f / 16777216.0f);
            b[o] = i == m->nlayers - 1 ? 0.0f : (2.0f * u - 1.0f) * bound;
        }
        if (m->cfg.weight_norm) {
            float *g = m->params + m->g_off[i];
            for (int o = 0; o < OC; o++) {
                double s = 0;
                for (int c = 0; c < C; c++) {
                    double v = w[(size_t)c * (size_t)OC + (size_t)o];
                    s += v * v;
                }
                g[o] = (float)sqrt(s);
            }
        }
    }
    int L = m->cfg.latent;
    if (m->codes && L > 0) {
        double sd = code_std > 0 ? code_std : 1.0 / sqrt((double)L);
        sdc__pcg32 rc;
        sdc__pcg32_seed(&rc, seed, 0x64696e636f6465ull); /* "dincode" */
        for (size_t k = 0; k < m->nshapes * (size_t)L; k++)
            m->codes[k] = (float)(sd * sdc__din_normal(&rc));
    }
}

/* ---- weight normalisation and tanh ------------------------------------------------------ */

void sdc_din_wnorm_forward(float *w, const float *v, const float *g, int C, int OC)
{
    size_t OCz = (size_t)OC;
    for (size_t o = 0; o < OCz; o++) {
        double s = 0;
        for (size_t c = 0; c < (size_t)C; c++) s += (double)v[c * OCz + o] * v[c * OCz + o];
        double k = s > 0 ? g[o] / sqrt(s) : 0.0;
        for (size_t c = 0; c < (size_t)C; c++) w[c * OCz + o] = (float)(k * v[c * OCz + o]);
    }
}

void sdc_din_wnorm_backward(float *dv, float *dg, const float *dw, const float *v,
                            const float *g, int C, int OC)
{
    size_t OCz = (size_t)OC;
    for (size_t o = 0; o < OCz; o++) {
        double s = 0, d = 0;
        for (size_t c = 0; c < (size_t)C; c++) {
            double x = v[c * OCz + o];
            s += x * x;
            d += (double)dw[c * OCz + o] * x;
        }
        if (!(s > 0)) continue;
        double nv = sqrt(s), dgo = d / nv; /* dw . u */
        if (dg) dg[o] += (float)dgo;
        if (dv) {
            double k = g[o] / nv;
            for (size_t c = 0; c < (size_t)C; c++) {
                double u = v[c * OCz + o] / nv;
                dv[c * OCz + o] += (float)(k * (dw[c * OCz + o] - dgo * u));
            }
        }
    }
}

void sdc_din_tanh_forward(float *out, const float *in, size_t m, int threads)
{
    int nt = threads > 0 ? threads : 1;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long i = 0; i < (long long)m; i++) out[i] = tanhf(in[i]);
}

void sdc_din_tanh_backward(float *dx, const float *dy, const float *y, size_t m, int threads)
{
    int nt = threads > 0 ? threads : 1;
    if (dx == dy) {
#pragma omp parallel for num_threads(nt) schedule(static)
        for (long long i = 0; i < (long long)m; i++) dx[i] = dy[i] * (1.0f - y[i] * y[i]);
    } else {
#pragma omp parallel for num_threads(nt) schedule(static)
        for (long long i = 0; i < (long long)m; i++) dx[i] += dy[i] * (1.0f - y[i] * y[i]);
    }
}

/* ---- workspace ---------------------------------------------------------------------------- */

void sdc_din_ws_free(sdc_din_ws *ws)
{
    if (!ws) return;
    free(ws->x0);
    free(ws->cat);
    for (int i = 0; i < SDC_DIN_MAX_DEPTH + 1; i++) free(ws->act[i]);
    free(ws->weff);
    free(ws->g[0]);
    free(ws->g[1]);
    free(ws->dx0);
    free(ws->dw);
    free(ws->scratch);
    free(ws);
}

sdc_status sdc_din_ws_create(sdc_din_ws **out, const sdc_din_model *m, size_t cap, int train)
{
    if (!out) return SDC_ERR_INVALID;
    *out = NULL;
    if (!m || !m->params || cap == 0 || sdc_din_config_check(&m->cfg)) return SDC_ERR_INVALID;
    size_t md = 1, mw = 1, sc = 0, X = (size_t)m->cfg.latent + 3, tot;
    for (int i = 0; i < m->nlayers; i++) {
        size_t C = (size_t)m->in_dim[i], OC = (size_t)m->out_dim[i];
        if (C > md) md = C;
        if (OC > md) md = OC;
        if (C * OC > mw) mw = C * OC;
        size_t t = sdc_field_linear_scratch(cap, (int)C, (int)OC);
        if (t > sc) sc = t;
    }
    if (!sdc__mul_ok(cap, md, &tot) || tot > ((size_t)1 << 36)) return SDC_ERR_RANGE;
    sdc_din_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return SDC_ERR_NOMEM;
    ws->cap = cap;
    ws->train = train;
    ws->cfg = m->cfg;
    ws->nparams = m->nparams;
    int ok = (ws->x0 = malloc(cap * X * sizeof(float))) != NULL;
    if (ok && m->cfg.skip > 0)
        ok = (ws->cat = malloc(cap * (size_t)m->in_dim[m->cfg.skip] * sizeof(float))) != NULL;
    for (int i = 0; i < m->nlayers && ok; i++)
        ok = (ws->act[i] = malloc(cap * (size_t)m->out_dim[i] * sizeof(float))) != NULL;
    if (ok && m->cfg.weight_norm) ok = (ws->weff = calloc(m->nparams, sizeof(float))) != NULL;
    if (ok && train) {
        ws->g[0] = malloc(tot * sizeof(float));
        ws->g[1] = malloc(tot * sizeof(float));
        ws->dx0 = malloc(cap * X * sizeof(float));
        ws->dw = malloc(mw * sizeof(float));
        ws->scratch = malloc(sc * sizeof(float));
        ok = ws->g[0] && ws->g[1] && ws->dx0 && ws->dw && ws->scratch;
    }
    if (!ok) {
        sdc_din_ws_free(ws);
        return SDC_ERR_NOMEM;
    }
    *out = ws;
    return SDC_OK;
}

static int same_cfg(const sdc_din_config *a, const sdc_din_config *b)
{
    return a->latent == b->latent && a->width == b->width && a->depth == b->depth &&
           a->skip == b->skip && a->weight_norm == b->weight_norm && a->tanh_out == b->tanh_out;
}

/* ---- forward / backward ------------------------------------------------------------------ */

static const float *layer_weight(const sdc_din_model *m, const sdc_din_ws *ws, int i)
{
    return (m->cfg.weight_norm ? ws->weff : m->params) + m->w_off[i];
}

sdc_status sdc_din_forward(const sdc_din_model *m, sdc_din_ws *ws, const float *codes,
                           const uint32_t *shape, const float *pts, size_t n, float *out,
                           int threads)
{
    if (!m || !m->params || !ws || n > ws->cap || !same_cfg(&m->cfg, &ws->cfg) ||
        ws->nparams != m->nparams || (n > 0 && (!pts || !out)) ||
        (n > 0 && m->cfg.latent > 0 && (!codes || !shape)))
        return SDC_ERR_INVALID;
    const int L = m->cfg.latent, W = m->cfg.width, skip = m->cfg.skip, nl = m->nlayers;
    const size_t X = (size_t)L + 3;
    ws->have_fwd = 0;
    if (m->cfg.weight_norm)
        for (int i = 0; i < nl; i++)
            sdc_din_wnorm_forward(ws->weff + m->w_off[i], m->params + m->w_off[i],
                                  m->params + m->g_off[i], m->in_dim[i], m->out_dim[i]);
    /* x0 = [z_shape(s), p_s] */
    for (size_t s = 0; s < n; s++) {
        float *x = ws->x0 + s * X;
        if (L > 0) memcpy(x, codes + (size_t)shape[s] * (size_t)L, (size_t)L * sizeof(float));
        memcpy(x + L, pts + 3 * s, 3 * sizeof(float));
    }
    const float *x = ws->x0;
    for (int i = 0; i < nl; i++) {
        if (skip > 0 && i == skip) {
            /* the input re-enters: [h_{i-1}, x0] */
            size_t C = (size_t)m->in_dim[i];
            for (size_t s = 0; s < n; s++) {
                memcpy(ws->cat + s * C, x + s * (size_t)W, (size_t)W * sizeof(float));
                memcpy(ws->cat + s * C + W, ws->x0 + s * X, X * sizeof(float));
            }
            x = ws->cat;
        }
        float *y = ws->act[i];
        size_t OC = (size_t)m->out_dim[i];
        sdc_field_linear_forward(y, x, layer_weight(m, ws, i), m->params + m->b_off[i], n,
                                 m->in_dim[i], m->out_dim[i], threads);
        if (i < nl - 1) sdc_field_relu_forward(y, y, n * OC, threads);
        else if (m->cfg.tanh_out) sdc_din_tanh_forward(y, y, n * OC, threads);
        x = y;
    }
    memcpy(out, ws->act[nl - 1], n * sizeof(float));
    ws->shape = shape;
    ws->n = n;
    ws->have_fwd = 1;
    return SDC_OK;
}

sdc_status sdc_din_backward(const sdc_din_model *m, sdc_din_ws *ws, const float *dout,
                            float *dparams, float *dcodes, float *dpts, size_t n, int threads)
{
    if (!m || !m->params || !ws || !ws->train || !ws->have_fwd || n != ws->n ||
        !same_cfg(&m->cfg, &ws->cfg) || (n > 0 && !dout))
        return SDC_ERR_INVALID;
    if (n == 0) return SDC_OK;
    const int L = m->cfg.latent, W = m->cfg.width, skip = m->cfg.skip, nl = m->nlayers;
    const size_t X = (size_t)L + 3;
    const int want_x0 = (dcodes && L > 0) || dpts;
    if (want_x0) memset(ws->dx0, 0, n * X * sizeof(float));
    int cur = 0;
    memcpy(ws->g[cur], dout, n * sizeof(float));
    for (int i = nl - 1; i >= 0; i--) {
        float *dy = ws->g[cur];
        size_t C = (size_t)m->in_dim[i], OC = (size_t)m->out_dim[i];
        /* undo the activation of the forward, in place on the gradient */
        if (i < nl - 1) sdc_field_relu_backward(dy, dy, ws->act[i], n * OC, threads);
        else if (m->cfg.tanh_out) sdc_din_tanh_backward(dy, dy, ws->act[i], n * OC, threads);
        const float *in = (skip > 0 && i == skip) ? ws->cat : i > 0 ? ws->act[i - 1] : ws->x0;
        float *din = NULL;
        if (i > 0 || want_x0) {
            din = ws->g[1 - cur];
            memset(din, 0, n * C * sizeof(float));
        }
        float *dw = NULL, *db = NULL;
        if (dparams) {
            db = dparams + m->b_off[i];
            if (m->cfg.weight_norm) {
                dw = ws->dw;
                memset(dw, 0, C * OC * sizeof(float));
            } else {
                dw = dparams + m->w_off[i];
            }
        }
        sdc_field_linear_backward(din, dw, db, dy, in, layer_weight(m, ws, i), ws->scratch, n,
                                  (int)C, (int)OC, threads);
        if (dparams && m->cfg.weight_norm)
            sdc_din_wnorm_backward(dparams + m->w_off[i], dparams + m->g_off[i], dw,
                                   m->params + m->w_off[i], m->params + m->g_off[i], (int)C,
                                   (int)OC);
        if (skip > 0 && i == skip && din) {
            /* split [dh, dx0]: dx0 accumulates, dh is packed to [n][W] for layer i - 1 */
            if (want_x0)
                for (size_t s = 0; s < n; s++) {
                    const float *gx = din + s * C + W;
                    float *d = ws->dx0 + s * X;
                    for (size_t k = 0; k < X; k++) d[k] += gx[k];
                }
            for (size_t s = 1; s < n; s++)
                memmove(din + s * (size_t)W, din + s * C, (size_t)W * sizeof(float));
        } else if (i == 0 && din) {
            for (size_t k = 0; k < n * X; k++) ws->dx0[k] += din[k];
        }
        cur = 1 - cur;
    }
    /* in point order: the code rows of a shape are summed s = 0.. */
    if (dcodes && L > 0)
        for (size_t s = 0; s < n; s++) {
            float *dz = dcodes + (size_t)ws->shape[s] * (size_t)L;
            const float *g = ws->dx0 + s * X;
            for (int k = 0; k < L; k++) dz[k] += g[k];
        }
    if (dpts)
        for (size_t s = 0; s < n; s++)
            for (int a = 0; a < 3; a++) dpts[3 * s + a] += ws->dx0[s * X + (size_t)L + a];
    return SDC_OK;
}
