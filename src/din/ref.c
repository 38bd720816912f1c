/* Naive double-precision references of the DIN ops and of the whole decoder: the plain loops of
 * the maths in sdc/din.h, point by point, for the tests (fast float op == reference; finite
 * differences of the reference == its backward). Legend as src/din/decoder.c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "din/din_internal.h"

void sdc__din_ref_wnorm_forward(double *w, const double *v, const double *g, int C, int OC)
{
    for (int o = 0; o < OC; o++) {
        double s = 0;
        for (int c = 0; c < C; c++) s += v[c * OC + o] * v[c * OC + o];
        double nv = sqrt(s);
        for (int c = 0; c < C; c++) w[c * OC + o] = nv > 0 ? g[o] * v[c * OC + o] / nv : 0.0;
    }
}

void sdc__din_ref_wnorm_backward(double *dv, double *dg, const double *dw, const double *v,
                                 const double *g, int C, int OC)
{
    /* w = g v / |v|: dw/dg = v / |v|; dw_c/dv_k = g (delta_ck / |v| - v_c v_k / |v|^3) */
    for (int o = 0; o < OC; o++) {
        double s = 0;
        for (int c = 0; c < C; c++) s += v[c * OC + o] * v[c * OC + o];
        if (!(s > 0)) continue;
        double nv = sqrt(s);
        for (int c = 0; c < C; c++) {
            if (dg) dg[o] += dw[c * OC + o] * v[c * OC + o] / nv;
            if (dv)
                for (int k = 0; k < C; k++) {
                    double J = g[o] * ((c == k ? 1.0 : 0.0) / nv -
                                       v[c * OC + o] * v[k * OC + o] / (nv * nv * nv));
                    dv[k * OC + o] += dw[c * OC + o] * J;
                }
        }
    }
}

static double clampd(double v, double d)
{
    if (!(d > 0)) return v;
    return fmin(fmax(v, -d), d);
}

static double sgn(double v) { return v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0; }

double sdc__din_ref_sdf_loss_forward(const double *pred, const double *target, size_t n,
                                     double delta, double eps)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) {
        double w = 1.0 + eps * sgn(target[i]) * sgn(target[i] - pred[i]);
        s += w * fabs(clampd(pred[i], delta) - clampd(target[i], delta));
    }
    return n ? s / (double)n : 0.0;
}

void sdc__din_ref_sdf_loss_backward(double *dpred, const double *pred, const double *target,
                                    size_t n, double delta, double eps, double scale)
{
    for (size_t i = 0; i < n; i++) {
        double w = 1.0 + eps * sgn(target[i]) * sgn(target[i] - pred[i]);
        double dc = (delta > 0 && !(fabs(pred[i]) < delta)) ? 0.0 : 1.0;
        double r = clampd(pred[i], delta) - clampd(target[i], delta);
        dpred[i] += scale * w * sgn(r) * dc / (double)n;
    }
}

double sdc__din_ref_prior_forward(const double *codes, size_t k, int L, double lambda)
{
    double s = 0;
    for (size_t j = 0; j < k; j++)
        for (int a = 0; a < L; a++) s += codes[j * (size_t)L + a] * codes[j * (size_t)L + a];
    return k ? lambda * s / (double)k : 0.0;
}

void sdc__din_ref_prior_backward(double *dcodes, const double *codes, size_t k, int L,
                                 double lambda, double scale)
{
    for (size_t j = 0; j < k; j++)
        for (int a = 0; a < L; a++)
            dcodes[j * (size_t)L + a] += scale * 2.0 * lambda * codes[j * (size_t)L + a] / (double)k;
}

/* The effective weights of every layer, in m's flat layout (only the weight parts are used). */
static double *effective(const sdc_din_model *m, const double *params)
{
    double *w = malloc(m->nparams * sizeof *w);
    if (!w) return NULL;
    memcpy(w, params, m->nparams * sizeof *w);
    if (m->cfg.weight_norm)
        for (int i = 0; i < m->nlayers; i++)
            sdc__din_ref_wnorm_forward(w + m->w_off[i], params + m->w_off[i],
                                       params + m->g_off[i], m->in_dim[i], m->out_dim[i]);
    return w;
}

/* One point's forward: h[i] [OC_i] post-activation outputs, inp[i] [C_i] the inputs. */
static void point_forward(const sdc_din_model *m, const double *weff, const double *params,
                          const double *x0, double **inp, double **h)
{
    const int W = m->cfg.width, X = m->cfg.latent + 3;
    for (int i = 0; i < m->nlayers; i++) {
        int C = m->in_dim[i], OC = m->out_dim[i];
        if (i == 0) memcpy(inp[0], x0, (size_t)X * sizeof(double));
        else memcpy(inp[i], h[i - 1], (size_t)W * sizeof(double));
        if (m->cfg.skip > 0 && i == m->cfg.skip)
            memcpy(inp[i] + W, x0, (size_t)X * sizeof(double));
        const double *w = weff + m->w_off[i], *b = params + m->b_off[i];
        for (int o = 0; o < OC; o++) {
            double t = b[o];
            for (int c = 0; c < C; c++) t += inp[i][c] * w[c * OC + o];
            if (i < m->nlayers - 1) t = t > 0 ? t : 0.0;
            else if (m->cfg.tanh_out) t = tanh(t);
            h[i][o] = t;
        }
    }
}

typedef struct ref_buf {
    double *inp[SDC_DIN_MAX_DEPTH + 1], *h[SDC_DIN_MAX_DEPTH + 1];
    double *x0, *dh, *dn;
} ref_buf;

static void buf_free(ref_buf *b, int nl)
{
    for (int i = 0; i < nl; i++) {
        free(b->inp[i]);
        free(b->h[i]);
    }
    free(b->x0);
    free(b->dh);
    free(b->dn);
}

static int buf_init(ref_buf *b, const sdc_din_model *m)
{
    memset(b, 0, sizeof *b);
    int ok = 1, md = 1;
    for (int i = 0; i < m->nlayers; i++) {
        b->inp[i] = malloc((size_t)m->in_dim[i] * sizeof(double));
        b->h[i] = malloc((size_t)m->out_dim[i] * sizeof(double));
        ok = ok && b->inp[i] && b->h[i];
        if (m->in_dim[i] > md) md = m->in_dim[i];
        if (m->out_dim[i] > md) md = m->out_dim[i];
    }
    b->x0 = malloc(((size_t)m->cfg.latent + 3) * sizeof(double));
    b->dh = malloc((size_t)md * sizeof(double));
    b->dn = malloc((size_t)md * sizeof(double));
    ok = ok && b->x0 && b->dh && b->dn;
    if (!ok) buf_free(b, m->nlayers);
    return ok;
}

static void point_input(const sdc_din_model *m, const double *codes, const uint32_t *shape,
                        const double *pts, size_t s, double *x0)
{
    int L = m->cfg.latent;
    for (int k = 0; k < L; k++) x0[k] = codes[(size_t)shape[s] * (size_t)L + k];
    for (int a = 0; a < 3; a++) x0[L + a] = pts[3 * s + a];
}

sdc_status sdc__din_ref_forward(double *out, const sdc_din_model *m, const double *params,
                                const double *codes, const uint32_t *shape, const double *pts,
                                size_t n)
{
    ref_buf b;
    double *weff = effective(m, params);
    if (!weff || !buf_init(&b, m)) {
        free(weff);
        return SDC_ERR_NOMEM;
    }
    for (size_t s = 0; s < n; s++) {
        point_input(m, codes, shape, pts, s, b.x0);
        point_forward(m, weff, params, b.x0, b.inp, b.h);
        out[s] = b.h[m->nlayers - 1][0];
    }
    buf_free(&b, m->nlayers);
    free(weff);
    return SDC_OK;
}

sdc_status sdc__din_ref_backward(const sdc_din_model *m, const double *params,
                                 const double *codes, const uint32_t *shape, const double *pts,
                                 size_t n, const double *dout, double *dparams, double *dcodes,
                                 double *dpts)
{
    ref_buf b;
    double *weff = effective(m, params);
    double *dweff = calloc(m->nparams, sizeof *dweff);
    if (!weff || !dweff || !buf_init(&b, m)) {
        free(weff);
        free(dweff);
        return SDC_ERR_NOMEM;
    }
    const int L = m->cfg.latent, W = m->cfg.width, X = L + 3, nl = m->nlayers;
    double *dx0 = malloc((size_t)X * sizeof *dx0);
    if (!dx0) {
        buf_free(&b, nl);
        free(weff);
        free(dweff);
        return SDC_ERR_NOMEM;
    }
    for (size_t s = 0; s < n; s++) {
        point_input(m, codes, shape, pts, s, b.x0);
        point_forward(m, weff, params, b.x0, b.inp, b.h);
        for (int k = 0; k < X; k++) dx0[k] = 0;
        b.dh[0] = dout[s]; /* dL/d(output of the last layer, after its activation) */
        for (int i = nl - 1; i >= 0; i--) {
            int C = m->in_dim[i], OC = m->out_dim[i];
            const double *w = weff + m->w_off[i];
            for (int c = 0; c < C; c++) b.dn[c] = 0;
            for (int o = 0; o < OC; o++) {
                double y = b.h[i][o], g = b.dh[o];
                if (i < nl - 1) g = y > 0 ? g : 0.0;       /* ReLU */
                else if (m->cfg.tanh_out) g *= 1.0 - y * y; /* tanh */
                if (dparams) dparams[m->b_off[i] + (size_t)o] += g;
                for (int c = 0; c < C; c++) {
                    dweff[m->w_off[i] + (size_t)c * (size_t)OC + (size_t)o] += b.inp[i][c] * g;
                    b.dn[c] += w[c * OC + o] * g;
                }
            }
            if (m->cfg.skip > 0 && i == m->cfg.skip)
                for (int k = 0; k < X; k++) dx0[k] += b.dn[W + k];
            if (i == 0)
                for (int k = 0; k < X; k++) dx0[k] += b.dn[k];
            else
                for (int k = 0; k < W; k++) b.dh[k] = b.dn[k];
        }
        if (dcodes)
            for (int k = 0; k < L; k++) dcodes[(size_t)shape[s] * (size_t)L + k] += dx0[k];
        if (dpts)
            for (int a = 0; a < 3; a++) dpts[3 * s + a] += dx0[L + a];
    }
    if (dparams)
        for (int i = 0; i < nl; i++) {
            size_t nw = (size_t)m->in_dim[i] * (size_t)m->out_dim[i];
            if (m->cfg.weight_norm)
                sdc__din_ref_wnorm_backward(dparams + m->w_off[i], dparams + m->g_off[i],
                                            dweff + m->w_off[i], params + m->w_off[i],
                                            params + m->g_off[i], m->in_dim[i], m->out_dim[i]);
            else
                for (size_t k = 0; k < nw; k++) dparams[m->w_off[i] + k] += dweff[m->w_off[i] + k];
        }
    free(dx0);
    buf_free(&b, nl);
    free(weff);
    free(dweff);
    return SDC_OK;
}
