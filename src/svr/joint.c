/* Single-view reconstruction, stage 3 (sdc/svr.h): encoder, decoder and SDC network fine-tuned
 * together on L_SVR = L_SDF + alpha_sdr L_SDR + alpha_d L_D, and the checkpoint.
 *
 * Legend: B the batch, P points per view, R the meshed views of a step (the batch's first R),
 * L the code length, N the nodes of a predicted grid. Gradient flow of one step:
 *   L_SDF -> decoder (params, z_b) -> encoder;
 *   L_SDR(f_b) -> dL/df at the grid's nodes (sdc_sdr_eval: direct and through the frozen SDC
 *     mesh) -> the decoder at those nodes (params, z_b) -> encoder;
 *   L_D(f_b) -> the SDC network's parameters (sdc_sdr_eval at L_D's nodes; f_b fixed).
 * Every reduction runs in a fixed order (the decoder's micro-batches in node order), so the
 * step does not depend on the thread count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"
#include "sdc/din.h"
#include "sdc/enc.h"
#include "sdc/nn.h"
#include "sdc/sdf.h"
#include "sdc/sdr.h"
#include "core/adam.h"
#include "core/checksum.h"
#include "core/diag.h"
#include "core/endian.h"
#include "core/sink_fields.h"
#include "svr/svr_internal.h"

#define NODE_BATCH 4096 /* decoder points per pass over a grid's nodes */

struct sdc_svr_joint {
    sdc_svr_joint_options o;
    sdc_encoder *enc;
    sdc_din_model *dec;
    sdc_nn_model *sdc;
    const sdc_svr_views *views;
    long long step;
    uint32_t *shape, *perm;
    sdc__svr_seq seq;
    float *menc, *venc, *mdec, *vdec;   /* Adam moments (the SDC network's: sdc->m, sdc->v) */
    float *gdec, *gsdc;                 /* gradients of the decoder and the SDC network */
    /* per-step buffers */
    float *img, *codes, *dcodes, *pts, *target, *pred, *dpred;
    uint32_t *slot;
    float *dv, *scratch;                /* [N]: dL_SDR / d values; L_D's unused one */
    float *npts, *nout, *ndout;         /* [NODE_BATCH]: a pass over the nodes */
    uint32_t *nslot;
    sdc_din_ws *ws, *nws;
    sdc_enc_tape tape;
    size_t nodes;
};

void sdc_svr_joint_options_default(sdc_svr_joint_options *o)
{
    if (!o) return;
    o->batch = 8;
    o->points = 1024;
    o->reg_views = 1;
    o->res = 32;
    o->lr_enc = o->lr_dec = o->lr_sdc = 1e-5f;
    o->delta = 0.1f;
    o->eps = 0.0f;
    o->alpha_sdr = 1e-3f;
    o->alpha_d = 1e-3f;
    o->band = 1.5;
    o->seed = 1;
    o->threads = 1;
}

static int options_ok(const sdc_svr_joint_options *o)
{
    return o && o->batch >= 1 && o->batch <= 4096 && o->points >= 1 && o->points <= 65536 &&
           (size_t)o->batch * (size_t)o->points <= ((size_t)1 << 24) && o->reg_views >= 0 &&
           o->reg_views <= o->batch && o->res >= 4 && o->res <= 128 && isfinite(o->lr_enc) &&
           o->lr_enc >= 0 && isfinite(o->lr_dec) && o->lr_dec >= 0 && isfinite(o->lr_sdc) &&
           o->lr_sdc >= 0 && isfinite(o->delta) && isfinite(o->eps) && o->eps >= 0 &&
           o->eps < 1 && isfinite(o->alpha_sdr) && o->alpha_sdr >= 0 && isfinite(o->alpha_d) &&
           o->alpha_d >= 0 && isfinite(o->band) && o->band > 0 && o->band <= 16;
}

/* the options a checkpoint must share (threads excluded) */
static uint32_t options_crc(const sdc_svr_joint_options *o)
{
    unsigned char b[64];
    sdc__put_le32(b, (uint32_t)o->batch);
    sdc__put_le32(b + 4, (uint32_t)o->points);
    sdc__put_le32(b + 8, (uint32_t)o->reg_views);
    sdc__put_le32(b + 12, (uint32_t)o->res);
    memcpy(b + 16, &o->lr_enc, 4);
    memcpy(b + 20, &o->lr_dec, 4);
    memcpy(b + 24, &o->lr_sdc, 4);
    memcpy(b + 28, &o->delta, 4);
    memcpy(b + 32, &o->eps, 4);
    memcpy(b + 36, &o->alpha_sdr, 4);
    memcpy(b + 40, &o->alpha_d, 4);
    memcpy(b + 44, &o->band, 8);
    sdc__put_le64(b + 52, o->seed);
    return sdc__crc32(0, b, 60);
}

void sdc_svr_joint_free(sdc_svr_joint *t)
{
    if (!t) return;
    free(t->shape);
    free(t->perm);
    free(t->menc);
    free(t->venc);
    free(t->mdec);
    free(t->vdec);
    free(t->gdec);
    free(t->gsdc);
    free(t->img);
    free(t->codes);
    free(t->dcodes);
    free(t->pts);
    free(t->target);
    free(t->pred);
    free(t->dpred);
    free(t->slot);
    free(t->dv);
    free(t->scratch);
    free(t->npts);
    free(t->nout);
    free(t->ndout);
    free(t->nslot);
    sdc_din_ws_free(t->ws);
    sdc_din_ws_free(t->nws);
    sdc_enc_tape_free(&t->tape);
    free(t);
}

static int buffers_ok(const sdc_svr_joint *t)
{
    return t->shape && t->perm && t->menc && t->venc && t->mdec && t->vdec && t->gdec &&
           t->gsdc && t->img && t->codes && t->dcodes && t->pts && t->target && t->pred &&
           t->dpred && t->slot && t->dv && t->scratch && t->npts && t->nout && t->ndout &&
           t->nslot;
}

sdc_status sdc_svr_joint_create(sdc_svr_joint **out, const sdc_svr_joint_options *o,
                                sdc_encoder *enc, sdc_din_model *dec, sdc_nn_model *sdc,
                                const sdc_svr_views *views, const sdc_din_samples *samples,
                                const char *const *ids, size_t nshapes, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer given");
    *out = NULL;
    if (!options_ok(o))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "joint training options out of range");
    if (!enc || !enc->params || !enc->grads || !dec || !dec->params || !sdc || !sdc->params ||
        !views || !views->count || !samples || !ids || !nshapes)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "an encoder, a decoder, an SDC network, "
                         "views and samples are all needed");
    if (enc->cfg.in_channels != 1 || enc->cfg.code != dec->cfg.latent)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the encoder must take greyscale images "
                         "(1 channel, has %d) and give the decoder's code length (%d, gives %d)",
                         enc->cfg.in_channels, dec->cfg.latent, enc->cfg.code);
    if (sdc->cfg.head == SDC_NN_HEAD_LINEAR)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the mesher must be an SDC model (a "
                         "sigmoid or residual head), not NDC's");
    if (sdc_enc_input_check(&enc->cfg, views->size, views->size))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "views of %d pixels are too small for "
                         "this encoder", views->size);
    for (size_t k = 0; k < nshapes; k++)
        if (!ids[k] || !samples[k].n || !samples[k].pts || !samples[k].sdf)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "shape %zu has no samples", k);
    if (sdc_nn_model_alloc_train(sdc))
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for the SDC network's "
                         "training buffers");
    sdc_svr_joint *t = calloc(1, sizeof *t);
    if (!t) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    t->o = *o;
    t->enc = enc;
    t->dec = dec;
    t->sdc = sdc;
    t->views = views;
    size_t V = views->count, B = (size_t)o->batch, BP = B * (size_t)o->points;
    size_t L = (size_t)dec->cfg.latent, px = (size_t)views->size * (size_t)views->size;
    size_t n1 = (size_t)o->res + 1;
    t->nodes = n1 * n1 * n1;
    t->shape = malloc(V * sizeof *t->shape);
    t->perm = malloc(V * sizeof *t->perm);
    t->menc = calloc(enc->nparams, sizeof *t->menc);
    t->venc = calloc(enc->nparams, sizeof *t->venc);
    t->mdec = calloc(dec->nparams, sizeof *t->mdec);
    t->vdec = calloc(dec->nparams, sizeof *t->vdec);
    t->gdec = calloc(dec->nparams, sizeof *t->gdec);
    t->gsdc = calloc(sdc->nparams, sizeof *t->gsdc);
    t->img = malloc(B * px * sizeof *t->img);
    t->codes = malloc(B * L * sizeof *t->codes);
    t->dcodes = malloc(B * L * sizeof *t->dcodes);
    t->pts = malloc(BP * 3 * sizeof *t->pts);
    t->target = malloc(BP * sizeof *t->target);
    t->pred = malloc(BP * sizeof *t->pred);
    t->dpred = malloc(BP * sizeof *t->dpred);
    t->slot = malloc(BP * sizeof *t->slot);
    t->dv = malloc(t->nodes * sizeof *t->dv);
    t->scratch = malloc(t->nodes * sizeof *t->scratch);
    t->npts = malloc(NODE_BATCH * 3 * sizeof *t->npts);
    t->nout = malloc(NODE_BATCH * sizeof *t->nout);
    t->ndout = malloc(NODE_BATCH * sizeof *t->ndout);
    t->nslot = calloc(NODE_BATCH, sizeof *t->nslot);
    if (!buffers_ok(t) || sdc_din_ws_create(&t->ws, dec, BP, 1) ||
        sdc_din_ws_create(&t->nws, dec, NODE_BATCH, 1)) {
        sdc_svr_joint_free(t);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for the training buffers");
    }
    size_t bad = 0;
    if (sdc__svr_match_shapes(views, ids, nshapes, t->shape, &bad)) {
        sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "view %zu is of shape '%s', which has no "
                  "samples", bad, views->id[bad]);
        sdc_svr_joint_free(t);
        return SDC_ERR_INVALID;
    }
    t->seq = (sdc__svr_seq){ views, samples, t->shape, o->seed, t->perm, -1 };
    /* a new optimisation: the SDC network's moments start at zero (with the step count) */
    memset(sdc->m, 0, sdc->nparams * sizeof *sdc->m);
    memset(sdc->v, 0, sdc->nparams * sizeof *sdc->v);
    *out = t;
    return SDC_OK;
}

long long sdc_svr_joint_steps(const sdc_svr_joint *t) { return t ? t->step : 0; }

/* The decoder's backward at every node of g whose dv is not zero, in node order and passes of
 * NODE_BATCH, with view b's code: gdec and dcodes row b accumulate scale * dv-weighted
 * gradients. */
static sdc_status nodes_backward(sdc_svr_joint *t, const sdc_grid *g, int b, float scale)
{
    const int nt = t->o.threads;
    const size_t L = (size_t)t->dec->cfg.latent;
    const float *code = t->codes + (size_t)b * L;
    float *dcode = t->dcodes + (size_t)b * L;
    size_t n = 0;
    sdc_status st = SDC_OK;
    for (size_t i = 0; i <= t->nodes && !st; i++) {
        if (i < t->nodes && t->dv[i] != 0.0f) {
            size_t ix = i / (g->ny * g->nz), iy = (i / g->nz) % g->ny, iz = i % g->nz;
            float *x = t->npts + 3 * n;
            x[0] = (float)(g->origin[0] + g->spacing[0] * (double)ix);
            x[1] = (float)(g->origin[1] + g->spacing[1] * (double)iy);
            x[2] = (float)(g->origin[2] + g->spacing[2] * (double)iz);
            t->ndout[n++] = t->dv[i] * scale;
        }
        if (n == NODE_BATCH || (i == t->nodes && n > 0)) {
            /* every point takes code row 0 of `code` (nslot is all zero) */
            st = sdc_din_forward(t->dec, t->nws, code, t->nslot, t->npts, n, t->nout, nt);
            if (!st)
                st = sdc_din_backward(t->dec, t->nws, t->ndout, t->gdec, dcode, NULL, n, nt);
            n = 0;
        }
    }
    return st;
}

/* L_SDR and L_D of view b's predicted grid, from one SDC mesh of it: gdec, dcodes[b] and gsdc
 * accumulate w_sdr times L_SDR's gradient and w_d times L_D's. */
static sdc_status mesh_terms(sdc_svr_joint *t, int b, float w_sdr, float w_d, double *sdr,
                             double *d, size_t *verts)
{
    const int nt = t->o.threads;
    const size_t L = (size_t)t->dec->cfg.latent;
    sdc_sdf_domain dom;
    sdc_status st = sdc_sdf_domain_ndc(&dom, (size_t)t->o.res);
    if (st) return st;
    sdc_grid g;
    st = sdc_din_predict_grid(t->dec, L ? t->codes + (size_t)b * L : NULL, &dom, nt, &g);
    if (st) return st;
    sdc_sdr_mesh sm;
    st = sdc_sdr_mesh_build(&sm, &g, t->sdc, nt, NULL);
    float *gv = NULL;
    if (st || sm.nverts == 0) goto done; /* no surface: both terms 0 */
    gv = malloc(sm.nverts * 3 * sizeof *gv);
    if (!gv) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    sdc_sdr_options so;
    sdc_sdr_options_default(&so);
    so.band = t->o.band;
    so.threads = nt;
    sdc_sdr_terms tr;
    /* L_SDR at the mesh's near-surface nodes: the values' gradient, direct (dv) and through the
     * frozen network (scratch), then into the decoder */
    so.nodes = SDC_SDR_NODES_MESH;
    st = sdc_sdr_eval_verts(&g, sm.verts, sm.nverts, &so, &tr, gv, t->dv, NULL);
    if (!st) st = sdc_sdr_mesh_backward(&sm, &g, t->sdc, gv, t->scratch, nt);
    if (st) goto done;
    for (size_t i = 0; i < t->nodes; i++) t->dv[i] = (float)((double)t->dv[i] + t->scratch[i]);
    *sdr = tr.loss;
    *verts = sm.nverts;
    if ((st = nodes_backward(t, &g, b, w_sdr))) goto done;
    /* L_D at |f| < band: the SDC network's parameter gradient (the backward leaves it in
     * sdc->grads; its value gradient is not used: f is held fixed) */
    so.nodes = SDC_SDR_NODES_VALUE;
    st = sdc_sdr_eval_verts(&g, sm.verts, sm.nverts, &so, &tr, gv, NULL, NULL);
    if (!st) st = sdc_sdr_mesh_backward(&sm, &g, t->sdc, gv, t->scratch, nt);
    if (st) goto done;
    *d = tr.loss;
    for (size_t k = 0; k < t->sdc->nparams; k++)
        t->gsdc[k] = (float)((double)t->gsdc[k] + (double)w_d * t->sdc->grads[k]);
done:
    free(gv);
    sdc_sdr_mesh_free(&sm);
    sdc_grid_free(&g);
    return st;
}

/* Step `step`'s losses, with the gradients accumulated into enc->grads, t->gdec and t->gsdc
 * (zeroed first). */
static sdc_status forward_backward(sdc_svr_joint *t, long long step, sdc_svr_joint_terms *out)
{
    const int B = t->o.batch, P = t->o.points, S = t->views->size, nt = t->o.threads;
    const int R = t->o.reg_views;
    const size_t L = (size_t)t->dec->cfg.latent;
    memset(out, 0, sizeof *out);
    memset(t->enc->grads, 0, t->enc->nparams * sizeof *t->enc->grads);
    memset(t->gdec, 0, t->dec->nparams * sizeof *t->gdec);
    memset(t->gsdc, 0, t->sdc->nparams * sizeof *t->gsdc);
    sdc__svr_batch(&t->seq, step, B, P, t->img, t->pts, t->target, t->slot);
    size_t n = (size_t)B * (size_t)P;
    sdc_status st = sdc_encoder_forward(t->enc, t->img, B, S, S, &t->tape, t->codes, nt);
    if (!st) st = sdc_din_forward(t->dec, t->ws, t->codes, t->slot, t->pts, n, t->pred, nt);
    if (st) return st;
    double l = sdc_din_sdf_loss_forward(t->pred, t->target, n, t->o.delta, t->o.eps);
    if (!isfinite(l)) return SDC_ERR_NUMERIC;
    memset(t->dpred, 0, n * sizeof *t->dpred);
    sdc_din_sdf_loss_backward(t->dpred, t->pred, t->target, n, t->o.delta, t->o.eps, 1.0f);
    memset(t->dcodes, 0, (size_t)B * L * sizeof *t->dcodes);
    st = sdc_din_backward(t->dec, t->ws, t->dpred, t->gdec, t->dcodes, NULL, n, nt);
    if (st) return st;
    out->sdf = l;
    for (int b = 0; b < R && !st; b++) {
        double sdr = 0, d = 0;
        size_t verts = 0;
        st = mesh_terms(t, b, t->o.alpha_sdr / (float)R, t->o.alpha_d / (float)R, &sdr, &d,
                        &verts);
        out->sdr += sdr / R;
        out->d += d / R;
        out->verts += verts;
    }
    if (!st) st = sdc_encoder_backward(t->enc, &t->tape, t->dcodes, nt);
    if (st) return st;
    out->total = out->sdf + (double)t->o.alpha_sdr * out->sdr + (double)t->o.alpha_d * out->d;
    return isfinite(out->total) ? SDC_OK : SDC_ERR_NUMERIC;
}

sdc_status sdc_svr_joint_eval(sdc_svr_joint *t, long long step, sdc_svr_joint_terms *terms,
                              float *genc, float *gdec, float *gsdc)
{
    if (!t || step < 0) return SDC_ERR_INVALID;
    sdc_svr_joint_terms tr;
    sdc_status st = forward_backward(t, step, &tr);
    if (st) return st;
    if (terms) *terms = tr;
    if (genc) memcpy(genc, t->enc->grads, t->enc->nparams * sizeof *genc);
    if (gdec) memcpy(gdec, t->gdec, t->dec->nparams * sizeof *gdec);
    if (gsdc) memcpy(gsdc, t->gsdc, t->sdc->nparams * sizeof *gsdc);
    memset(t->enc->grads, 0, t->enc->nparams * sizeof *t->enc->grads);
    return SDC_OK;
}

sdc_status sdc_svr_joint_step(sdc_svr_joint *t, sdc_svr_joint_terms *terms)
{
    if (!t) return SDC_ERR_INVALID;
    sdc_svr_joint_terms tr;
    sdc_status st = forward_backward(t, t->step, &tr);
    if (st) return st;
    t->step++;
    const sdc_svr_joint_options *o = &t->o;
    sdc__adam_update(t->enc->params, t->enc->grads, t->menc, t->venc, t->enc->nparams, t->step,
                     o->lr_enc, 0.9f, 0.999f, 1e-8f, 0.0f);
    sdc__adam_update(t->dec->params, t->gdec, t->mdec, t->vdec, t->dec->nparams, t->step,
                     o->lr_dec, 0.9f, 0.999f, 1e-8f, 0.0f);
    sdc__adam_update(t->sdc->params, t->gsdc, t->sdc->m, t->sdc->v, t->sdc->nparams, t->step,
                     o->lr_sdc, 0.9f, 0.999f, 1e-8f, 0.0f);
    memset(t->enc->grads, 0, t->enc->nparams * sizeof *t->enc->grads);
    if (terms) *terms = tr;
    return SDC_OK;
}

/* ---- checkpoint ------------------------------------------------------------------------- */

#define CK_MAGIC "SDCSVRJT"
#define CK_VERSION 1u
#define CK_HEAD 56 /* magic 8, version 4, flags 4, step 8, options crc 4, views 4, encoder
                    * (width, code) 8, parameter counts of the three networks 3 x 4 + 4 */

static uint64_t enc_tag(const sdc_encoder *e)
{
    return (uint64_t)e->cfg.width << 32 | (uint64_t)e->cfg.code;
}

sdc_status sdc_svr_joint_save_sink(const sdc_svr_joint *t, sdc_sink *sink)
{
    if (!t || !sink) return SDC_ERR_INVALID;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink k = { sdc__crc_sink_write, &cs };
    const size_t ne = t->enc->nparams, nd = t->dec->nparams, ns = t->sdc->nparams;
    sdc_status st = k.write(k.ctx, CK_MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&k, CK_VERSION);
    if (!st) st = sdc__sink_put_u32(&k, 0);
    if (!st) st = sdc__sink_put_u64(&k, (uint64_t)t->step);
    if (!st) st = sdc__sink_put_u32(&k, options_crc(&t->o));
    if (!st) st = sdc__sink_put_u32(&k, (uint32_t)t->views->count);
    if (!st) st = sdc__sink_put_u64(&k, enc_tag(t->enc));
    if (!st) st = sdc__sink_put_u32(&k, (uint32_t)ne);
    if (!st) st = sdc__sink_put_u32(&k, (uint32_t)nd);
    if (!st) st = sdc__sink_put_u32(&k, (uint32_t)ns);
    if (!st) st = sdc__sink_put_u32(&k, 0);
    if (!st) st = sdc__sink_put_floats(&k, t->enc->params, ne);
    if (!st) st = sdc__sink_put_floats(&k, t->menc, ne);
    if (!st) st = sdc__sink_put_floats(&k, t->venc, ne);
    if (!st) st = sdc__sink_put_floats(&k, t->dec->params, nd);
    if (!st) st = sdc__sink_put_floats(&k, t->mdec, nd);
    if (!st) st = sdc__sink_put_floats(&k, t->vdec, nd);
    if (!st) st = sdc__sink_put_floats(&k, t->sdc->params, ns);
    if (!st) st = sdc__sink_put_floats(&k, t->sdc->m, ns);
    if (!st) st = sdc__sink_put_floats(&k, t->sdc->v, ns);
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit_ck(sdc_sink *sink, const void *ctx)
{
    return sdc_svr_joint_save_sink(ctx, sink);
}

sdc_status sdc_svr_joint_save(const sdc_svr_joint *t, const char *path, sdc_diag *diag)
{
    if (!t) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer to save");
    return sdc_write_atomic(path, emit_ck, t, diag);
}

sdc_status sdc_svr_joint_resume_mem(sdc_svr_joint *t, const void *data, size_t size,
                                    sdc_diag *diag)
{
    if (!t || (!data && size))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer or data");
    const unsigned char *p = data;
    const size_t ne = t->enc->nparams, nd = t->dec->nparams, ns = t->sdc->nparams;
    if (size < CK_HEAD + 4 || memcmp(p, CK_MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc joint SVR checkpoint (bad "
                         "magic or size)");
    if (sdc__le32(p + 8) != CK_VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "joint checkpoint version %u "
                         "(expected %u)", (unsigned)sdc__le32(p + 8), CK_VERSION);
    if (sdc__le32(p + 12)) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown checkpoint flags");
    uint64_t step = sdc__le64(p + 16);
    if (step > ((uint64_t)1 << 48))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "step count %llu out of range",
                         (unsigned long long)step);
    if (sdc__le32(p + 24) != options_crc(&t->o) ||
        sdc__le32(p + 28) != (uint32_t)t->views->count || sdc__le64(p + 32) != enc_tag(t->enc) ||
        sdc__le32(p + 40) != (uint32_t)ne || sdc__le32(p + 44) != (uint32_t)nd ||
        sdc__le32(p + 48) != (uint32_t)ns || sdc__le32(p + 52) != 0)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, 24, "the checkpoint is of another run "
                         "(options, views or networks differ)");
    size_t total = 0;
    if (!sdc__add_ok(ne, nd, &total) || !sdc__add_ok(total, ns, &total) ||
        !sdc__mul_ok(total, 12, &total) || !sdc__add_ok(total, CK_HEAD + 4, &total) ||
        total != size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 40, "the checkpoint has %zu bytes, its header "
                         "needs %zu", size, total);
    if (sdc__crc32(0, p, size - 4) != sdc__le32(p + size - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(size - 4), "checksum mismatch");
    const size_t count = (size - CK_HEAD - 4) / 4;
    if (!sdc__get_floats(NULL, p + CK_HEAD, count))
        return sdc__fail(diag, SDC_ERR_NUMERIC, 0, CK_HEAD, "a non-finite value in the checkpoint");
    float *dst[9] = { t->enc->params, t->menc, t->venc, t->dec->params, t->mdec, t->vdec,
                      t->sdc->params, t->sdc->m, t->sdc->v };
    const size_t len[9] = { ne, ne, ne, nd, nd, nd, ns, ns, ns };
    const unsigned char *q = p + CK_HEAD;
    for (int k = 0; k < 9; k++) {
        sdc__get_floats(dst[k], q, len[k]);
        q += 4 * len[k];
    }
    memset(t->enc->grads, 0, ne * sizeof *t->enc->grads);
    t->step = (long long)step;
    return SDC_OK;
}

sdc_status sdc_svr_joint_resume(sdc_svr_joint *t, const char *path, sdc_diag *diag)
{
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_svr_joint_resume_mem(t, data, size, diag);
    free(data);
    return st;
}
