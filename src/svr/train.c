/* Single-view reconstruction, stage 1 (sdc/svr.h): the encoder trained on L_SDF through a frozen
 * decoder, and its checkpoint.
 *
 * Legend: V views, B the batch, P points per view, L the code length, S the image side; view
 * v's shape is shape[v] (an index into the samples). The batches: svr_internal.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"
#include "sdc/din.h"
#include "sdc/enc.h"
#include "core/adam.h"
#include "core/checksum.h"
#include "core/diag.h"
#include "core/endian.h"
#include "core/rng.h"
#include "core/sink_fields.h"
#include "svr/svr_internal.h"

struct sdc_svr_trainer {
    sdc_svr_train_options o;
    sdc_encoder *enc;
    const sdc_din_model *dec;
    const sdc_svr_views *views;
    const sdc_din_samples *samples;
    uint32_t *shape;         /* [V] */
    long long step;
    float *m, *v;            /* Adam moments [nparams] */
    /* per-step buffers */
    float *img, *codes, *dcodes, *pts, *target, *pred, *dpred;
    uint32_t *slot;          /* [B P]: the code row of each point */
    uint32_t *perm;          /* [V]: the sequence's permutation */
    sdc__svr_seq seq;
    sdc_din_ws *ws;
    sdc_enc_tape tape;
};

void sdc_svr_train_options_default(sdc_svr_train_options *o)
{
    if (!o) return;
    o->batch = 8;
    o->points = 1024;
    o->lr = 1e-4f;
    o->delta = 0.1f;
    o->eps = 0.0f;
    o->seed = 1;
    o->threads = 1;
}

static int options_ok(const sdc_svr_train_options *o)
{
    return o && o->batch >= 1 && o->batch <= 4096 && o->points >= 1 && o->points <= 65536 &&
           (size_t)o->batch * (size_t)o->points <= ((size_t)1 << 24) && isfinite(o->lr) &&
           o->lr > 0 && isfinite(o->delta) && isfinite(o->eps) && o->eps >= 0 && o->eps < 1;
}

/* the options a checkpoint must share (threads excluded: results do not depend on them) */
static uint32_t options_crc(const sdc_svr_train_options *o)
{
    unsigned char b[32];
    sdc__put_le32(b, (uint32_t)o->batch);
    sdc__put_le32(b + 4, (uint32_t)o->points);
    memcpy(b + 8, &o->lr, 4);
    memcpy(b + 12, &o->delta, 4);
    memcpy(b + 16, &o->eps, 4);
    sdc__put_le64(b + 20, o->seed);
    return sdc__crc32(0, b, 28);
}

void sdc_svr_trainer_free(sdc_svr_trainer *t)
{
    if (!t) return;
    free(t->shape);
    free(t->m);
    free(t->v);
    free(t->img);
    free(t->codes);
    free(t->dcodes);
    free(t->pts);
    free(t->target);
    free(t->pred);
    free(t->dpred);
    free(t->slot);
    free(t->perm);
    sdc_din_ws_free(t->ws);
    sdc_enc_tape_free(&t->tape);
    free(t);
}

sdc_status sdc_svr_trainer_create(sdc_svr_trainer **out, const sdc_svr_train_options *o,
                                  sdc_encoder *enc, const sdc_din_model *dec,
                                  const sdc_svr_views *views, const sdc_din_samples *samples,
                                  const char *const *ids, size_t nshapes, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer given");
    *out = NULL;
    if (!options_ok(o))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "training options out of range");
    if (!enc || !enc->params || !enc->grads || !dec || !dec->params || !views || !views->count ||
        !samples || !ids || !nshapes)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "an encoder, a decoder, views and "
                         "samples are all needed");
    if (enc->cfg.in_channels != 1 || enc->cfg.code != dec->cfg.latent)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the encoder must take greyscale images "
                         "(1 channel, has %d) and give the decoder's code length (%d, gives %d)",
                         enc->cfg.in_channels, dec->cfg.latent, enc->cfg.code);
    if (sdc_enc_input_check(&enc->cfg, views->size, views->size))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "views of %d pixels are too small for "
                         "this encoder", views->size);
    for (size_t k = 0; k < nshapes; k++)
        if (!ids[k] || !samples[k].n || !samples[k].pts || !samples[k].sdf)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "shape %zu has no samples", k);
    sdc_svr_trainer *t = calloc(1, sizeof *t);
    if (!t) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    t->o = *o;
    t->enc = enc;
    t->dec = dec;
    t->views = views;
    t->samples = samples;
    size_t V = views->count, B = (size_t)o->batch, BP = B * (size_t)o->points;
    size_t L = (size_t)dec->cfg.latent, px = (size_t)views->size * (size_t)views->size;
    t->shape = malloc(V * sizeof *t->shape);
    t->perm = malloc(V * sizeof *t->perm);
    t->m = calloc(enc->nparams, sizeof *t->m);
    t->v = calloc(enc->nparams, sizeof *t->v);
    t->img = malloc(B * px * sizeof *t->img);
    t->codes = malloc(B * L * sizeof *t->codes);
    t->dcodes = malloc(B * L * sizeof *t->dcodes);
    t->pts = malloc(BP * 3 * sizeof *t->pts);
    t->target = malloc(BP * sizeof *t->target);
    t->pred = malloc(BP * sizeof *t->pred);
    t->dpred = malloc(BP * sizeof *t->dpred);
    t->slot = malloc(BP * sizeof *t->slot);
    if (!t->shape || !t->perm || !t->m || !t->v || !t->img || !t->codes || !t->dcodes ||
        !t->pts || !t->target || !t->pred || !t->dpred || !t->slot ||
        sdc_din_ws_create(&t->ws, dec, BP, 1)) {
        sdc_svr_trainer_free(t);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for the training buffers");
    }
    size_t bad = 0;
    if (sdc__svr_match_shapes(views, ids, nshapes, t->shape, &bad)) {
        sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "view %zu is of shape '%s', which has no "
                  "samples", bad, views->id[bad]);
        sdc_svr_trainer_free(t);
        return SDC_ERR_INVALID;
    }
    t->seq = (sdc__svr_seq){ views, samples, t->shape, o->seed, t->perm, -1 };
    *out = t;
    return SDC_OK;
}

long long sdc_svr_trainer_steps(const sdc_svr_trainer *t) { return t ? t->step : 0; }

sdc_status sdc_svr_trainer_step(sdc_svr_trainer *t, double *loss)
{
    if (!t) return SDC_ERR_INVALID;
    const int B = t->o.batch, P = t->o.points, S = t->views->size, nt = t->o.threads;
    const size_t L = (size_t)t->dec->cfg.latent;
    sdc__svr_batch(&t->seq, t->step, B, P, t->img, t->pts, t->target, t->slot);
    size_t n = (size_t)B * (size_t)P;
    sdc_status st = sdc_encoder_forward(t->enc, t->img, B, S, S, &t->tape, t->codes, nt);
    if (!st) st = sdc_din_forward(t->dec, t->ws, t->codes, t->slot, t->pts, n, t->pred, nt);
    if (st) return st;
    double l = sdc_din_sdf_loss_forward(t->pred, t->target, n, t->o.delta, t->o.eps);
    if (!isfinite(l)) return SDC_ERR_NUMERIC;
    memset(t->dpred, 0, n * sizeof *t->dpred);
    sdc_din_sdf_loss_backward(t->dpred, t->pred, t->target, n, t->o.delta, t->o.eps, 1.0f);
    memset(t->dcodes, 0, (size_t)B * L * sizeof *t->dcodes);
    st = sdc_din_backward(t->dec, t->ws, t->dpred, NULL, t->dcodes, NULL, n, nt);
    if (!st) st = sdc_encoder_backward(t->enc, &t->tape, t->dcodes, nt);
    if (st) return st;
    t->step++;
    sdc__adam_update(t->enc->params, t->enc->grads, t->m, t->v, t->enc->nparams, t->step,
                     t->o.lr, 0.9f, 0.999f, 1e-8f, 0.0f);
    memset(t->enc->grads, 0, t->enc->nparams * sizeof *t->enc->grads);
    if (loss) *loss = l;
    return SDC_OK;
}

/* ---- checkpoint ------------------------------------------------------------------------- */

#define CK_MAGIC "SDCSVRCK"
#define CK_VERSION 1u
#define CK_HEAD 48 /* magic 8, version 4, flags 4, step 8, options crc 4, views 4, shapes 8,
                    * nparams 8 */

sdc_status sdc_svr_trainer_save_sink(const sdc_svr_trainer *t, sdc_sink *sink)
{
    if (!t || !sink) return SDC_ERR_INVALID;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink k = { sdc__crc_sink_write, &cs };
    sdc_status st = k.write(k.ctx, CK_MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&k, CK_VERSION);
    if (!st) st = sdc__sink_put_u32(&k, 0);
    if (!st) st = sdc__sink_put_u64(&k, (uint64_t)t->step);
    if (!st) st = sdc__sink_put_u32(&k, options_crc(&t->o));
    if (!st) st = sdc__sink_put_u32(&k, (uint32_t)t->views->count);
    if (!st) st = sdc__sink_put_u64(&k, (uint64_t)t->enc->cfg.width << 32 | (uint64_t)t->enc->cfg.code);
    if (!st) st = sdc__sink_put_u64(&k, (uint64_t)t->enc->nparams);
    if (!st) st = sdc__sink_put_floats(&k, t->enc->params, t->enc->nparams);
    if (!st) st = sdc__sink_put_floats(&k, t->m, t->enc->nparams);
    if (!st) st = sdc__sink_put_floats(&k, t->v, t->enc->nparams);
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit_ck(sdc_sink *sink, const void *ctx)
{
    return sdc_svr_trainer_save_sink(ctx, sink);
}

sdc_status sdc_svr_trainer_save(const sdc_svr_trainer *t, const char *path, sdc_diag *diag)
{
    if (!t) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer to save");
    return sdc_write_atomic(path, emit_ck, t, diag);
}

sdc_status sdc_svr_trainer_resume_mem(sdc_svr_trainer *t, const void *data, size_t size,
                                      sdc_diag *diag)
{
    if (!t || (!data && size)) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer or data");
    const unsigned char *p = data;
    size_t np = t->enc->nparams, bytes = 0;
    if (size < CK_HEAD + 4 || memcmp(p, CK_MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc SVR checkpoint (bad magic or size)");
    if (sdc__le32(p + 8) != CK_VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "SVR checkpoint version %u (expected %u)",
                         (unsigned)sdc__le32(p + 8), CK_VERSION);
    if (sdc__le32(p + 12)) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown checkpoint flags");
    uint64_t step = sdc__le64(p + 16);
    if (step > ((uint64_t)1 << 48))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "step count %llu out of range",
                         (unsigned long long)step);
    if (sdc__le32(p + 24) != options_crc(&t->o) || sdc__le32(p + 28) != (uint32_t)t->views->count ||
        sdc__le64(p + 32) != ((uint64_t)t->enc->cfg.width << 32 | (uint64_t)t->enc->cfg.code) ||
        sdc__le64(p + 40) != (uint64_t)np)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, 24, "the checkpoint is of another run (options, "
                         "views or encoder differ)");
    if (!sdc__mul_ok(np, 12, &bytes) || !sdc__add_ok(bytes, CK_HEAD + 4, &bytes) || bytes != size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 40, "the checkpoint has %zu bytes, its header "
                         "needs %zu", size, bytes);
    if (sdc__crc32(0, p, size - 4) != sdc__le32(p + size - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(size - 4), "checksum mismatch");
    for (int a = 0; a < 3; a++)
        if (!sdc__get_floats(NULL, p + CK_HEAD + (size_t)a * 4 * np, np))
            return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)(CK_HEAD + (size_t)a * 4 * np),
                             "a non-finite value in the checkpoint");
    sdc__get_floats(t->enc->params, p + CK_HEAD, np);
    sdc__get_floats(t->m, p + CK_HEAD + 4 * np, np);
    sdc__get_floats(t->v, p + CK_HEAD + 8 * np, np);
    memset(t->enc->grads, 0, np * sizeof *t->enc->grads);
    t->step = (long long)step;
    return SDC_OK;
}

sdc_status sdc_svr_trainer_resume(sdc_svr_trainer *t, const char *path, sdc_diag *diag)
{
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_svr_trainer_resume_mem(t, data, size, diag);
    free(data);
    return st;
}
