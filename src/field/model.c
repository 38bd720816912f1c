/* The neural field's model: configuration, parameters, the batch forward/backward (a straight
 * list of op calls, and the same list reversed), evaluation at points and on grid nodes, and
 * the grid comparison that measures a fit.
 *
 * Legend: nl = depth + 1 linear layers, layer i maps dims[i] -> dims[i+1]; evaluation runs
 * blocks of BLK points. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/field.h"
#include "core/diag.h"
#include "field/field_internal.h"
#include "core/rng.h"
#include <omp.h>

#define BLK 256

void sdc_field_config_default(sdc_field_config *cfg)
{
    if (!cfg) return;
    cfg->bands = 6;
    cfg->width = 64;
    cfg->depth = 3;
}

sdc_status sdc_field_config_check(const sdc_field_config *cfg)
{
    if (!cfg || cfg->bands < 0 || cfg->bands > SDC_FIELD_MAX_BANDS || cfg->width < 1 ||
        cfg->width > SDC_FIELD_MAX_WIDTH || cfg->depth < 1 || cfg->depth > SDC_FIELD_MAX_DEPTH)
        return SDC_ERR_INVALID;
    return SDC_OK;
}

size_t sdc_field_param_count(const sdc_field_config *cfg)
{
    if (sdc_field_config_check(cfg)) return 0;
    size_t E = (size_t)sdc_field_encoding_dim(cfg->bands), W = (size_t)cfg->width;
    return (E * W + W) + (size_t)(cfg->depth - 1) * (W * W + W) + (W + 1);
}

sdc_status sdc_field_init(sdc_field *f, const sdc_field_config *cfg)
{
    if (!f) return SDC_ERR_INVALID;
    memset(f, 0, sizeof *f);
    if (sdc_field_config_check(cfg)) return SDC_ERR_INVALID;
    f->cfg = *cfg;
    f->nlayers = cfg->depth + 1;
    f->dims[0] = sdc_field_encoding_dim(cfg->bands);
    for (int i = 1; i <= cfg->depth; i++) f->dims[i] = cfg->width;
    f->dims[f->nlayers] = 1;
    size_t off = 0;
    for (int i = 0; i < f->nlayers; i++) {
        f->w_off[i] = off;
        off += (size_t)f->dims[i] * (size_t)f->dims[i + 1];
        f->b_off[i] = off;
        off += (size_t)f->dims[i + 1];
    }
    f->nparams = off;
    f->params = calloc(off, sizeof *f->params);
    if (!f->params) {
        memset(f, 0, sizeof *f);
        return SDC_ERR_NOMEM;
    }
    return SDC_OK;
}

void sdc_field_free(sdc_field *f)
{
    if (!f) return;
    free(f->params);
    memset(f, 0, sizeof *f);
}

void sdc_field_init_params(sdc_field *f, uint64_t seed)
{
    if (!f || !f->params) return;
    sdc__pcg32 r;
    sdc__pcg32_seed(&r, seed, 0x6669656c64ull); /* "field" */
    for (int i = 0; i < f->nlayers; i++) {
        float bound = 1.0f / sqrtf((float)f->dims[i]);
        size_t nw = (size_t)f->dims[i] * (size_t)f->dims[i + 1], nb = (size_t)f->dims[i + 1];
        float *p = f->params + f->w_off[i];
        /* weight then bias: contiguous in the flat block */
        for (size_t k = 0; k < nw + nb; k++) {
            float u = (float)(sdc__pcg32_next(&r) >> 8) * (1.0f / 16777216.0f); /* [0, 1) */
            p[k] = (2.0f * u - 1.0f) * bound;
        }
    }
}

/* ---- workspace, forward, backward --------------------------------------------------------- */

static int max_dim(const sdc_field *f)
{
    int m = 1;
    for (int i = 0; i <= f->nlayers; i++)
        if (f->dims[i] > m) m = f->dims[i];
    return m;
}

sdc_status sdc__field_ws_init(sdc__field_ws *ws, const sdc_field *f, size_t cap, int train)
{
    memset(ws, 0, sizeof *ws);
    if (!f || !f->params || cap == 0) return SDC_ERR_INVALID;
    ws->cap = cap;
    ws->train = train;
    size_t md = (size_t)max_dim(f), tot;
    if (!sdc__mul_ok(cap, md, &tot) || tot > ((size_t)1 << 40)) return SDC_ERR_RANGE;
    ws->enc = malloc(cap * (size_t)f->dims[0] * sizeof(float));
    int ok = ws->enc != NULL;
    for (int i = 0; i < f->nlayers && ok; i++) {
        ws->act[i] = malloc(cap * (size_t)f->dims[i + 1] * sizeof(float));
        ok = ws->act[i] != NULL;
    }
    if (ok && train) {
        size_t sc = 0;
        for (int i = 0; i < f->nlayers; i++) {
            size_t t = sdc_field_linear_scratch(cap, f->dims[i], f->dims[i + 1]);
            if (t > sc) sc = t;
        }
        ws->g[0] = malloc(tot * sizeof(float));
        ws->g[1] = malloc(tot * sizeof(float));
        ws->scratch = malloc(sc * sizeof(float));
        ok = ws->g[0] && ws->g[1] && ws->scratch;
    }
    if (!ok) {
        sdc__field_ws_free(ws);
        return SDC_ERR_NOMEM;
    }
    return SDC_OK;
}

void sdc__field_ws_free(sdc__field_ws *ws)
{
    if (!ws) return;
    free(ws->enc);
    for (int i = 0; i < SDC_FIELD_MAX_DEPTH + 1; i++) free(ws->act[i]);
    free(ws->g[0]);
    free(ws->g[1]);
    free(ws->scratch);
    memset(ws, 0, sizeof *ws);
}

void sdc__field_forward(const sdc_field *f, sdc__field_ws *ws, size_t n, int threads)
{
    const float *x = ws->enc;
    for (int i = 0; i < f->nlayers; i++) {
        float *y = ws->act[i];
        sdc_field_linear_forward(y, x, f->params + f->w_off[i], f->params + f->b_off[i], n,
                                 f->dims[i], f->dims[i + 1], threads);
        if (i < f->nlayers - 1) sdc_field_relu_forward(y, y, n * (size_t)f->dims[i + 1], threads);
        x = y;
    }
}

void sdc__field_backward(const sdc_field *f, sdc__field_ws *ws, const float *dpred,
                         float *grads, size_t n, int threads)
{
    int cur = 0;
    memcpy(ws->g[cur], dpred, n * sizeof(float));
    for (int i = f->nlayers - 1; i >= 0; i--) {
        float *dy = ws->g[cur];
        size_t OC = (size_t)f->dims[i + 1];
        /* hidden layers: the ReLU of the forward, undone in place on the gradient */
        if (i < f->nlayers - 1) sdc_field_relu_backward(dy, dy, ws->act[i], n * OC, threads);
        const float *in = i > 0 ? ws->act[i - 1] : ws->enc;
        float *din = NULL;
        if (i > 0) {
            din = ws->g[1 - cur];
            memset(din, 0, n * (size_t)f->dims[i] * sizeof(float));
        }
        sdc_field_linear_backward(din, grads + f->w_off[i], grads + f->b_off[i], dy, in,
                                  f->params + f->w_off[i], ws->scratch, n, f->dims[i],
                                  f->dims[i + 1], threads);
        cur = 1 - cur;
    }
}

/* ---- evaluation ----------------------------------------------------------------------------- */

/* Evaluation runs fixed blocks of BLK points, one thread per block with its own workspace,
 * the ops single-threaded inside (one parallel region in all, not one per op): which thread
 * takes a block changes nothing in its result. pos_of(ctx, q, xyz) gives point q. */
typedef void (*pos_fn)(const void *ctx, size_t q, float xyz[3]);

static sdc_status eval_points(const sdc_field *f, pos_fn pos_of, const void *ctx, size_t n,
                              float *out, int threads)
{
    int nt = threads > 0 ? threads : 1;
    size_t nblk = (n + BLK - 1) / BLK;
    if ((size_t)nt > nblk) nt = (int)nblk;
    sdc__field_ws *ws = calloc((size_t)nt, sizeof *ws);
    float *pos = malloc((size_t)nt * BLK * 3 * sizeof *pos);
    sdc_status st = (ws && pos) ? SDC_OK : SDC_ERR_NOMEM;
    for (int t = 0; t < nt && !st; t++) st = sdc__field_ws_init(&ws[t], f, BLK, 0);
    if (!st) {
#pragma omp parallel num_threads(nt)
        {
            int t = omp_get_thread_num();
            float *p = pos + (size_t)t * BLK * 3;
#pragma omp for schedule(dynamic, 4)
            for (long long b = 0; b < (long long)nblk; b++) {
                size_t q0 = (size_t)b * BLK, m = n - q0 < BLK ? n - q0 : BLK;
                for (size_t q = 0; q < m; q++) pos_of(ctx, q0 + q, p + 3 * q);
                sdc_field_encode_forward(ws[t].enc, p, m, f->cfg.bands, 1);
                sdc__field_forward(f, &ws[t], m, 1);
                memcpy(out + q0, ws[t].act[f->nlayers - 1], m * sizeof(float));
            }
        }
    }
    if (ws)
        for (int t = 0; t < nt; t++) sdc__field_ws_free(&ws[t]);
    free(ws);
    free(pos);
    return st;
}

static void pos_array(const void *ctx, size_t q, float xyz[3])
{
    const double *p = ctx;
    for (int a = 0; a < 3; a++) xyz[a] = (float)p[3 * q + a];
}

/* the node position as sdc_sdf_from_mesh computes it, then rounded to float */
static void pos_node(const void *ctx, size_t x, float xyz[3])
{
    const sdc_grid *g = ctx;
    size_t i = x / (g->ny * g->nz), j = (x / g->nz) % g->ny, k = x % g->nz;
    xyz[0] = (float)(g->origin[0] + g->spacing[0] * (double)i);
    xyz[1] = (float)(g->origin[1] + g->spacing[1] * (double)j);
    xyz[2] = (float)(g->origin[2] + g->spacing[2] * (double)k);
}

sdc_status sdc_field_eval(const sdc_field *f, const double *p, size_t n, float *out, int threads)
{
    if (!f || !f->params || (n > 0 && (!p || !out))) return SDC_ERR_INVALID;
    if (n == 0) return SDC_OK;
    return eval_points(f, pos_array, p, n, out, threads);
}

sdc_status sdc_field_sample(const sdc_field *f, const sdc_sdf_domain *dom, int threads,
                            sdc_grid *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!f || !f->params || !dom) return SDC_ERR_INVALID;
    /* the domain checked, the grid allocated with its geometry (sdc/sdf.h) */
    sdc_status st = sdc_sdf_domain_grid(dom, out, NULL);
    if (st) return st;
    const size_t tot = dom->nodes[0] * dom->nodes[1] * dom->nodes[2];
    st = eval_points(f, pos_node, out, tot, out->values, threads);
    for (size_t x = 0; x < tot && !st; x++)
        if (!isfinite(out->values[x])) st = SDC_ERR_NUMERIC;
    if (st) sdc_grid_free(out);
    return st;
}

sdc_status sdc_field_compare(const sdc_grid *pred, const sdc_grid *exact, double band,
                             sdc_field_error *err)
{
    if (!pred || !exact || !err || !pred->values || !exact->values || pred->nx != exact->nx ||
        pred->ny != exact->ny || pred->nz != exact->nz || !(band > 0))
        return SDC_ERR_INVALID;
    memset(err, 0, sizeof *err);
    double h = (pred->spacing[0] + pred->spacing[1] + pred->spacing[2]) / 3.0;
    if (!(h > 0)) return SDC_ERR_INVALID;
    size_t n = pred->nx * pred->ny * pred->nz, cnt = 0, flips = 0;
    double s1 = 0, s2 = 0, mx = 0;
    for (size_t x = 0; x < n; x++) {
        double e = exact->values[x], p = pred->values[x];
        if ((p < 0) != (e < 0)) flips++;
        if (fabs(e) <= band * h) {
            double d = fabs(p - e) / h;
            s1 += d;
            s2 += d * d;
            if (d > mx) mx = d;
            cnt++;
        }
    }
    err->nodes = cnt;
    err->mean_abs = cnt ? s1 / (double)cnt : 0;
    err->rms = cnt ? sqrt(s2 / (double)cnt) : 0;
    err->max_abs = mx;
    err->sign_flips = flips;
    return SDC_OK;
}
