/* The model: configuration, flat parameter/gradient/Adam blocks, initialisation, Adam, and the
 * network's forward pass (a straight list of op calls) and backward pass (the same, reversed). */
/* madvise(MADV_HUGEPAGE) is a Linux extension, not in POSIX.1-2008 */
#define _DEFAULT_SOURCE 1
#include <math.h>
#include <stdlib.h>
#include <string.h>
#if defined(__linux__)
#include <sys/mman.h>
#endif
#include "sdc/nn.h"
#include "nn/nn_internal.h"
#include "core/adam.h"
#include "core/diag.h"

void sdc_nn_config_ndc(sdc_nn_config *cfg, int width, sdc_nn_head head)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->nlayers = 6;
    static const int k[6] = { 3, 3, 3, 1, 1, 1 };
    cfg->channels[0] = 1;
    for (int i = 0; i < 6; i++) {
        cfg->kernel[i] = k[i];
        cfg->channels[i + 1] = i == 5 ? 3 : width;
    }
    cfg->leaky_slope = 0.01f;
    cfg->head = head;
    cfg->head_scale = 10.0f;
    cfg->input_clip = 2.0f;
    cfg->pad_value = 10.0f;
}

sdc_status sdc_nn_config_check(const sdc_nn_config *cfg)
{
    if (!cfg || cfg->nlayers < 1 || cfg->nlayers > SDC_NN_MAX_LAYERS) return SDC_ERR_INVALID;
    if (cfg->channels[0] != 1) return SDC_ERR_INVALID;
    for (int i = 0; i < cfg->nlayers; i++) {
        if (cfg->kernel[i] != 1 && cfg->kernel[i] != 3) return SDC_ERR_INVALID;
        if (cfg->channels[i + 1] < 1 || cfg->channels[i + 1] > SDC_NN_MAX_CHANNELS)
            return SDC_ERR_INVALID;
    }
    if (cfg->head != SDC_NN_HEAD_LINEAR && cfg->head != SDC_NN_HEAD_SIGMOID &&
        cfg->head != SDC_NN_HEAD_RESIDUAL)
        return SDC_ERR_INVALID;
    if (!(isfinite(cfg->leaky_slope) && cfg->leaky_slope > 0.0f && cfg->leaky_slope <= 1.0f))
        return SDC_ERR_INVALID;
    if (!(isfinite(cfg->head_scale) && cfg->head_scale > 0.0f)) return SDC_ERR_INVALID;
    if (!(isfinite(cfg->input_clip) && cfg->input_clip > 0.0f)) return SDC_ERR_INVALID;
    if (!isfinite(cfg->pad_value)) return SDC_ERR_INVALID;
    return SDC_OK;
}

int sdc_nn_config_conv3_count(const sdc_nn_config *cfg)
{
    int k = 0;
    for (int i = 0; i < cfg->nlayers && i < SDC_NN_MAX_LAYERS; i++) k += cfg->kernel[i] == 3;
    return k;
}

static size_t layout(const sdc_nn_config *cfg, size_t *w_off, size_t *b_off)
{
    /* Channels <= 1024 and 16 layers: no overflow possible. */
    size_t off = 0;
    for (int i = 0; i < cfg->nlayers; i++) {
        size_t kk = cfg->kernel[i] == 3 ? 27 : 1;
        if (w_off) w_off[i] = off;
        off += kk * (size_t)cfg->channels[i] * (size_t)cfg->channels[i + 1];
        if (b_off) b_off[i] = off;
        off += (size_t)cfg->channels[i + 1];
    }
    return off;
}

size_t sdc_nn_config_param_count(const sdc_nn_config *cfg)
{
    if (sdc_nn_config_check(cfg)) return 0;
    return layout(cfg, NULL, NULL);
}

void sdc_nn_model_free(sdc_nn_model *m)
{
    if (!m) return;
    free(m->params);
    free(m->grads);
    free(m->m);
    free(m->v);
    memset(m, 0, sizeof *m);
}

sdc_status sdc_nn_model_init(sdc_nn_model *m, const sdc_nn_config *cfg)
{
    if (!m) return SDC_ERR_INVALID;
    memset(m, 0, sizeof *m);
    sdc_status st = sdc_nn_config_check(cfg);
    if (st) return st;
    m->cfg = *cfg;
    m->nparams = layout(cfg, m->w_off, m->b_off);
    m->params = calloc(m->nparams, sizeof(float));
    if (!m->params) { sdc_nn_model_free(m); return SDC_ERR_NOMEM; }
    return SDC_OK;
}

sdc_status sdc_nn_model_alloc_train(sdc_nn_model *m)
{
    if (!m || !m->params) return SDC_ERR_INVALID;
    if (!m->grads) m->grads = calloc(m->nparams, sizeof(float));
    if (!m->m) m->m = calloc(m->nparams, sizeof(float));
    if (!m->v) m->v = calloc(m->nparams, sizeof(float));
    if (!m->grads || !m->m || !m->v) return SDC_ERR_NOMEM;
    return SDC_OK;
}

void sdc_nn_model_zero_grad(sdc_nn_model *m)
{
    if (m && m->grads) memset(m->grads, 0, m->nparams * sizeof(float));
}

void sdc_nn_model_init_params(sdc_nn_model *m, uint64_t seed)
{
    /* PyTorch's Conv3d.reset_parameters: kaiming_uniform_(a = sqrt(5)) gives the bound
     * gain*sqrt(3/fan_in) with gain = sqrt(2/(1+5)), i.e. 1/sqrt(fan_in); the bias uses the
     * same bound. u = (r >> 8) * 2^-24 in [0,1), value = bound * (2u - 1). */
    sdc__pcg32 rng;
    sdc__pcg32_seed(&rng, seed, 0x5dc);
    for (int i = 0; i < m->cfg.nlayers; i++) {
        size_t kk = m->cfg.kernel[i] == 3 ? 27 : 1;
        size_t fan_in = kk * (size_t)m->cfg.channels[i];
        float bound = (float)(1.0 / sqrt((double)fan_in));
        for (size_t p = m->w_off[i]; p < m->b_off[i] + (size_t)m->cfg.channels[i + 1]; p++) {
            float u = (float)(sdc__pcg32_next(&rng) >> 8) * (1.0f / 16777216.0f);
            m->params[p] = bound * (2.0f * u - 1.0f);
        }
    }
}

void sdc_nn_adam_default(sdc_nn_adam *opt)
{
    opt->beta1 = 0.9f;
    opt->beta2 = 0.999f;
    opt->eps = 1e-8f;
    opt->weight_decay = 0.0f;
}

sdc_status sdc_nn_adam_step(sdc_nn_model *m, const sdc_nn_adam *opt, float lr)
{
    if (!m || !opt || !m->grads || !m->m || !m->v) return SDC_ERR_INVALID;
    /* torch.optim.Adam: g += wd*p; m = b1 m + (1-b1) g; v = b2 v + (1-b2) g^2;
     * p -= lr/(1-b1^t) * m / (sqrt(v)/sqrt(1-b2^t) + eps), t = step + 1. */
    long long t = m->step + 1;
    sdc__adam_update(m->params, m->grads, m->m, m->v, m->nparams, t, lr, opt->beta1, opt->beta2,
                     opt->eps, opt->weight_decay);
    m->step = t;
    return SDC_OK;
}

float sdc_nn_lr_step(float base, long epoch, long every, float factor)
{
    if (every <= 0 || epoch < 0) return base;
    return (float)((double)base * pow((double)factor, (double)(epoch / every)));
}

double sdc_nn_lr_cosine(double base, double lr_min, long long step, long long steps)
{
    if (steps <= 0) return base;
    if (step <= 0) return base;
    if (step >= steps) return lr_min;
    return lr_min + (base - lr_min) * 0.5 * (1.0 + cos(M_PI * (double)step / (double)steps));
}

float sdc_nn_grid_scale(const sdc_grid *g)
{
    double a = g->spacing[0], b = g->spacing[1], c = g->spacing[2];
    double mx = fmax(a, fmax(b, c)), mn = fmin(a, fmin(b, c));
    if (mx - mn <= 1e-6 * mx) return (float)(1.0 / a);
    return (float)(3.0 / (a + b + c));
}

/* ---- workspace ------------------------------------------------------------------------- */

/* Level of layer i's output: the number of 3^3 layers up to and including i. */
static int out_level(const sdc_nn_config *cfg, int i)
{
    int l = 0;
    for (int j = 0; j <= i; j++) l += cfg->kernel[j] == 3;
    return l;
}

static int ws_sizes(const sdc_nn_model *m, const sdc_nn_plan *plan, int train, size_t *act,
                    size_t *bufcap, size_t *total)
{
    const sdc_nn_config *cfg = &m->cfg;
    size_t big = plan->n[0], sum = 0, t;
    for (int i = 0; i < cfg->nlayers; i++) {
        if (!sdc__mul_ok(plan->n[out_level(cfg, i)], (size_t)cfg->channels[i + 1], &t))
            return 0;
        act[i] = t;
        if (t > big) big = t;
        if (!sdc__add_ok(sum, t, &sum)) return 0;
    }
    *bufcap = big;
    /* x, 2 buffers, and in training every activation and dx */
    size_t floats = plan->n[0];
    if (!sdc__add_ok(floats, big, &floats) || !sdc__add_ok(floats, big, &floats)) return 0;
    if (train && (!sdc__add_ok(floats, sum, &floats) || !sdc__add_ok(floats, plan->n[0], &floats)))
        return 0;
    if (!sdc__mul_ok(floats, sizeof(float), total)) return 0;
    return 1;
}

size_t sdc_nn_ws_bytes(const sdc_nn_model *m, const sdc_nn_plan *plan, int train)
{
    size_t act[SDC_NN_MAX_LAYERS], cap, total;
    if (!ws_sizes(m, plan, train, act, &cap, &total)) return 0;
    return total;
}

/* Workspace buffers of 4 MiB and more are 2 MiB aligned and marked for transparent huge
 * pages where the kernel offers them (Linux, THP "madvise" mode): a fresh 14 MiB activation
 * buffer then costs 7 page faults instead of 3,500 on its first touch, which on a virtual
 * machine is a large part of a one-shot forward. Elsewhere, or if the advice is refused, plain
 * pages. free() releases either. */
static void *ws_alloc(size_t floats)
{
    size_t bytes = (floats ? floats : 1) * sizeof(float);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    enum { HUGE_PAGE = 2 << 20 };
    if (bytes >= 2 * (size_t)HUGE_PAGE) {
        void *p = NULL;
        if (posix_memalign(&p, HUGE_PAGE, bytes) != 0) return NULL;
        (void)madvise(p, bytes, MADV_HUGEPAGE);
        return p;
    }
#endif
    return malloc(bytes);
}

void sdc_nn_ws_free(sdc_nn_ws *ws)
{
    if (!ws) return;
    free(ws->x);
    free(ws->dx);
    free(ws->buf[0]);
    free(ws->buf[1]);
    if (ws->train)
        for (int i = 0; i < SDC_NN_MAX_LAYERS; i++) free(ws->act[i]);
    memset(ws, 0, sizeof *ws);
}

sdc_status sdc_nn_ws_init(sdc_nn_ws *ws, const sdc_nn_model *m, const sdc_nn_plan *plan,
                          int train)
{
    if (!ws) return SDC_ERR_INVALID;
    memset(ws, 0, sizeof *ws);
    if (!m || !plan || plan->nlevels != sdc_nn_config_conv3_count(&m->cfg) + 1)
        return SDC_ERR_INVALID;
    size_t act[SDC_NN_MAX_LAYERS], cap, total;
    if (!ws_sizes(m, plan, train, act, &cap, &total)) return SDC_ERR_RANGE;
    ws->train = train ? 1 : 0;
    ws->x = ws_alloc(plan->n[0]);
    ws->buf[0] = ws_alloc(cap);
    ws->buf[1] = ws_alloc(cap);
    if (!ws->x || !ws->buf[0] || !ws->buf[1]) goto fail;
    ws->xcap = plan->n[0];
    ws->bufcap = cap;
    for (int i = 0; i < m->cfg.nlayers; i++) {
        ws->cap[i] = act[i];
        if (train) {
            ws->act[i] = ws_alloc(act[i]);
            if (!ws->act[i]) goto fail;
        }
    }
    if (train) {
        ws->dx = ws_alloc(plan->n[0]);
        if (!ws->dx) goto fail;
    }
    return SDC_OK;
fail:
    sdc_nn_ws_free(ws);
    return SDC_ERR_NOMEM;
}

sdc_status sdc_nn_ws_reserve(sdc_nn_ws *ws, const sdc_nn_model *m, const sdc_nn_plan *plan)
{
    if (!ws || !m || !plan) return SDC_ERR_INVALID;
    if (!ws->x) return sdc_nn_ws_init(ws, m, plan, 0);
    if (ws->train || plan->nlevels != sdc_nn_config_conv3_count(&m->cfg) + 1)
        return SDC_ERR_INVALID;
    size_t act[SDC_NN_MAX_LAYERS], cap, total;
    if (!ws_sizes(m, plan, 0, act, &cap, &total)) {
        sdc_nn_ws_free(ws);
        return SDC_ERR_RANGE;
    }
    if (plan->n[0] > ws->xcap) {
        free(ws->x);
        ws->x = ws_alloc(plan->n[0]);
        ws->xcap = ws->x ? plan->n[0] : 0;
    }
    for (int b = 0; b < 2 && cap > ws->bufcap; b++) {
        free(ws->buf[b]);
        ws->buf[b] = ws_alloc(cap);
    }
    if (cap > ws->bufcap) ws->bufcap = cap;
    if (!ws->x || !ws->buf[0] || !ws->buf[1]) {
        sdc_nn_ws_free(ws);
        return SDC_ERR_NOMEM;
    }
    for (int i = 0; i < m->cfg.nlayers; i++) ws->cap[i] = act[i];
    return SDC_OK;
}

/* ---- forward / backward ---------------------------------------------------------------- */

static sdc_status check_run(const sdc_nn_model *m, const sdc_nn_plan *plan,
                            const sdc_nn_ws *ws, const sdc_grid *g)
{
    if (!m || !m->params || !plan || !ws || !ws->x || !g || !g->values) return SDC_ERR_INVALID;
    if (plan->nlevels != sdc_nn_config_conv3_count(&m->cfg) + 1) return SDC_ERR_INVALID;
    if (plan->nx != g->nx || plan->ny != g->ny || plan->nz != g->nz) return SDC_ERR_INVALID;
    /* training: the plan's own workspace; inference: buffers at least the plan's sizes */
    if (!ws->train && plan->n[0] > ws->xcap) return SDC_ERR_INVALID;
    for (int i = 0; i < m->cfg.nlayers; i++) {
        size_t need = plan->n[out_level(&m->cfg, i)] * (size_t)m->cfg.channels[i + 1];
        if (ws->train ? ws->cap[i] != need : need > ws->bufcap) return SDC_ERR_INVALID;
    }
    return SDC_OK;
}

sdc_status sdc_nn_forward(const sdc_nn_model *m, const sdc_nn_plan *plan, sdc_nn_ws *ws,
                          const sdc_grid *g, float scale, float *out, int threads)
{
    sdc_status st = check_run(m, plan, ws, g);
    if (st) return st;
    if (!isfinite(scale) || !(scale > 0.0f)) return SDC_ERR_INVALID;
    const sdc_nn_config *cfg = &m->cfg;
    const float *p = m->params;
    int L = cfg->nlayers;
    sdc_nn_input_forward(ws->x, g, plan, scale, cfg->input_clip, cfg->pad_value, threads);
    const float *in = ws->x;
    for (int i = 0; i < L;) {
        int lev = out_level(cfg, i);
        size_t n = plan->n[lev];
        /* Layers i..j-1: one 3^3 layer, or a run of 1^3 layers fused per site block. */
        int j = i + 1;
        if (cfg->kernel[i] == 1)
            while (j < L && cfg->kernel[j] == 1) j++;
        sdc__epi e[SDC_NN_MAX_LAYERS];
        float *outs[SDC_NN_MAX_LAYERS];
        const float *w[SDC_NN_MAX_LAYERS];
        for (int k = i; k < j; k++) {
            /* conv + bias + activation in one pass (the GEMM epilogue; the same bits as the
             * separate ops, tests/test_nn.c) */
            sdc__epi ek = { p + m->b_off[k], SDC__ACT_NONE, 0.0f };
            if (k < L - 1) { ek.act = SDC__ACT_LEAKY; ek.slope = cfg->leaky_slope; }
            else if (cfg->head == SDC_NN_HEAD_SIGMOID) { ek.act = SDC__ACT_SIGMOID; ek.slope = cfg->head_scale; }
            e[k - i] = ek;
            w[k - i] = p + m->w_off[k];
            outs[k - i] = ws->train ? ws->act[k] : NULL;
        }
        /* inference ping-pong: the buffer that is not the input */
        float *o = ws->train ? ws->act[j - 1] : (in == ws->buf[0] ? ws->buf[1] : ws->buf[0]);
        if (j == L && out && !ws->train) o = out;
        outs[j - i - 1] = o;
        if (cfg->kernel[i] == 3)
            sdc__conv3_forward_fused(o, in, w[0], &e[0], plan, lev, cfg->channels[i],
                                     cfg->channels[i + 1], threads);
        else if (j - i == 1)
            sdc__conv1_forward_fused(o, in, w[0], &e[0], n, cfg->channels[i],
                                     cfg->channels[i + 1], threads);
        else {
            st = sdc__conv1_chain_forward(outs, in, w, e, cfg->channels + i, j - i, n, threads);
            if (st) return st;
        }
        in = o;
        i = j;
    }
    if (out && ws->train)
        memcpy(out, ws->act[L - 1], ws->cap[L - 1] * sizeof(float));
    return SDC_OK;
}

sdc_status sdc_nn_backward(sdc_nn_model *m, const sdc_nn_plan *plan, sdc_nn_ws *ws,
                           const sdc_grid *g, float scale, const float *dout, float *dvalues,
                           int threads)
{
    sdc_status st = check_run(m, plan, ws, g);
    if (st) return st;
    if (!ws->train || !m->grads || !dout) return SDC_ERR_INVALID;
    const sdc_nn_config *cfg = &m->cfg;
    int L = cfg->nlayers;
    for (int l = 0; l + 1 < plan->nlevels; l++)
        if (!plan->inv[l]) return SDC_ERR_INVALID;
    /* d = gradient w.r.t. the last layer's pre-head output. */
    float *d = ws->buf[(L - 1) & 1];
    size_t mlast = ws->cap[L - 1];
    if (cfg->head == SDC_NN_HEAD_SIGMOID) {
        memset(d, 0, mlast * sizeof(float));
        sdc_nn_sigmoid_backward(d, dout, ws->act[L - 1], mlast, cfg->head_scale, threads);
    } else {
        memcpy(d, dout, mlast * sizeof(float));
    }
    for (int i = L - 1; i >= 0; i--) {
        int lev = out_level(cfg, i), C = cfg->channels[i], OC = cfg->channels[i + 1];
        size_t n = plan->n[lev];
        /* d is the gradient w.r.t. layer i's conv+bias output. */
        const float *in = i > 0 ? ws->act[i - 1] : ws->x;
        float *din = NULL;
        if (i > 0 || dvalues) {
            din = i > 0 ? ws->buf[(i - 1) & 1] : ws->dx;
            size_t nin = i > 0 ? ws->cap[i - 1] : plan->n[0];
            memset(din, 0, nin * sizeof(float));
        }
        sdc_nn_bias_backward(m->grads + m->b_off[i], d, n, OC, threads);
        if (cfg->kernel[i] == 3)
            st = sdc_nn_conv3_backward(din, m->grads + m->w_off[i], d, in, m->params + m->w_off[i],
                                       plan, lev, C, OC, threads);
        else
            st = sdc_nn_conv1_backward(din, m->grads + m->w_off[i], d, in, m->params + m->w_off[i],
                                       n, C, OC, threads);
        if (st) return st;
        if (i > 0) {
            /* through layer i-1's LeakyReLU, in place */
            sdc_nn_leaky_backward(din, din, ws->act[i - 1], ws->cap[i - 1], cfg->leaky_slope,
                                  threads);
            d = din;
        }
    }
    if (dvalues)
        sdc_nn_input_backward(dvalues, ws->dx, g, plan, scale, cfg->input_clip, threads);
    return SDC_OK;
}

const char *sdc_nn_kernel_name(void)
{
#ifdef SDC_USE_OPENBLAS
    return "openblas";
#else
    return sdc__gemm_have_avx512() ? "avx512f (64 columns) + avx2+fma"
           : sdc__gemm_have_avx2() ? "avx2+fma" : "scalar";
#endif
}
