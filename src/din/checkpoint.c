/* Training checkpoints of the DIN ("SDCDINCK" version 1, docs/din.md): the model, the Adam
 * moments of the decoder and of the codes, the epoch and step counters, the seed and a CRC of
 * the training options, CRC-32.
 * Resuming restores exactly the state an epoch starts from (train.c draws everything from
 * streams named by the seed, the epoch and the batch), so a resumed run is bitwise the
 * uninterrupted one. The reader checks everything before it changes the trainer. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "sdc/nn.h"
#include "core/checksum.h"
#include "core/diag.h"
#include "din/din_internal.h"

#define MAGIC "SDCDINCK"
#define VERSION 1u
/* magic 8, version 4, flags 4, config 24, seed 8, options 4, epoch 4, step 8, nparams 8,
 * nshapes 8 */
#define HEAD 80

static sdc_status null_write(void *ctx, const void *data, size_t n)
{
    (void)ctx;
    (void)data;
    (void)n;
    return SDC_OK;
}

/* A CRC-32 of every training option the run's numbers depend on (all but the thread count),
 * serialised field by field: a checkpoint resumes only the run it was saved from. */
static uint32_t options_crc(const sdc_din_train_options *o, uint32_t epoch)
{
    /* the CRC of the bytes, kept by the CRC sink in front of a sink that stores nothing (so
     * no allocation can fail here) */
    sdc_sink null = { null_write, NULL };
    sdc__crc_sink cs = { &null, 0 };
    sdc_sink s = { sdc__crc_sink_write, &cs };
    sdc__din_put_config(&s, &o->cfg);
    const int32_t iv[6] = { o->epochs, o->shapes_per_batch, o->points_per_shape, o->micro_batch,
                            o->lr_halve_every, o->nstages };
    for (int k = 0; k < 6; k++) sdc__sink_put_u32(&s, (uint32_t)iv[k]);
    const float fv[3] = { o->lr_net, o->lr_code, o->code_reg };
    sdc__sink_put_floats(&s, fv, 3);
    sdc__sink_put_f64(&s, o->code_std);
    for (int k = 0; k < o->nstages && k < SDC_DIN_MAX_STAGES; k++) {
        const float sv[2] = { o->stage[k].delta, o->stage[k].eps };
        sdc__sink_put_u32(&s, (uint32_t)o->stage[k].epoch);
        sdc__sink_put_floats(&s, sv, 2);
    }
    sdc__sink_put_u64(&s, o->seed);
    /* The regulariser's options (and the mesher's parameters) only once it has acted: a
     * checkpoint saved before epoch reg_from is the state of the plain run, so one base run
     * can be continued with each regulariser and give the bytes of an uninterrupted run. */
    if (o->reg != SDC_DIN_REG_NONE && epoch > (uint32_t)o->reg_from) {
        const int32_t rv[5] = { o->reg, o->reg_from, o->reg_shapes, o->reg_res, o->reg_points };
        for (int k = 0; k < 5; k++) sdc__sink_put_u32(&s, (uint32_t)rv[k]);
        const float rf[2] = { o->reg_weight, o->reg_fd };
        sdc__sink_put_floats(&s, rf, 2);
        sdc__sink_put_f64(&s, o->reg_band);
        if (o->reg == SDC_DIN_REG_MESH && o->reg_sampling != SDC_DIN_SDR_GRID) {
            sdc__sink_put_u32(&s, (uint32_t)o->reg_sampling);
            sdc__sink_put_floats(&s, &o->reg_sigma, 1);
        }
        if (o->reg == SDC_DIN_REG_MESH && o->reg_mesher && o->reg_mesher->params)
            sdc__sink_put_floats(&s, o->reg_mesher->params, o->reg_mesher->nparams);
    }
    return cs.crc;
}

sdc_status sdc_din_trainer_save_sink(const sdc_din_trainer *t, sdc_sink *sink)
{
    if (!t || !sink) return SDC_ERR_INVALID;
    const sdc_din_model *m = &t->m;
    size_t NC = m->nshapes * (size_t)m->cfg.latent;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink s = { sdc__crc_sink_write, &cs };
    sdc_status st = s.write(s.ctx, MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&s, VERSION);
    if (!st) st = sdc__sink_put_u32(&s, 0);
    if (!st) st = sdc__din_put_config(&s, &m->cfg);
    if (!st) st = sdc__sink_put_u64(&s, t->o.seed);
    if (!st) st = sdc__sink_put_u32(&s, options_crc(&t->o, (uint32_t)t->epoch));
    if (!st) st = sdc__sink_put_u32(&s, (uint32_t)t->epoch);
    if (!st) st = sdc__sink_put_u64(&s, (uint64_t)t->step);
    if (!st) st = sdc__sink_put_u64(&s, (uint64_t)m->nparams);
    if (!st) st = sdc__sink_put_u64(&s, (uint64_t)m->nshapes);
    if (!st) st = sdc__sink_put_floats(&s, m->params, m->nparams);
    if (!st) st = sdc__sink_put_floats(&s, t->mp, m->nparams);
    if (!st) st = sdc__sink_put_floats(&s, t->vp, m->nparams);
    if (NC) {
        if (!st) st = sdc__sink_put_floats(&s, m->codes, NC);
        if (!st) st = sdc__sink_put_floats(&s, t->mc, NC);
        if (!st) st = sdc__sink_put_floats(&s, t->vc, NC);
    }
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit(sdc_sink *sink, const void *ctx) { return sdc_din_trainer_save_sink(ctx, sink); }

sdc_status sdc_din_trainer_save(const sdc_din_trainer *t, const char *path, sdc_diag *diag)
{
    if (!t) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no training run to save");
    return sdc_write_atomic(path, emit, t, diag);
}

static int same_cfg(const sdc_din_config *a, const sdc_din_config *b)
{
    return a->latent == b->latent && a->width == b->width && a->depth == b->depth &&
           a->skip == b->skip && a->weight_norm == b->weight_norm && a->tanh_out == b->tanh_out;
}

sdc_status sdc_din_trainer_resume_mem(sdc_din_trainer *t, const void *data, size_t size,
                                      sdc_diag *diag)
{
    if (!t || (!data && size)) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer or data given");
    const unsigned char *p = data;
    if (size < HEAD + 4 || memcmp(p, MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc DIN checkpoint (bad magic or size)");
    uint32_t ver = sdc__le32(p + 8), flags = sdc__le32(p + 12);
    if (ver != VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "DIN checkpoint version %u (expected %u)",
                         (unsigned)ver, VERSION);
    if (flags != 0) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown checkpoint flags %u", (unsigned)flags);
    sdc_din_config cfg;
    if (sdc__din_get_config(&cfg, p + 16))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "the checkpoint's architecture is out of range");
    uint64_t seed = sdc__le64(p + 40);
    uint32_t ocrc = sdc__le32(p + 48), epoch = sdc__le32(p + 52);
    uint64_t step = sdc__le64(p + 56), np = sdc__le64(p + 64),
             ns = sdc__le64(p + 72);
    const sdc_din_model *m = &t->m;
    size_t NC = m->nshapes * (size_t)m->cfg.latent, P = m->nparams, bytes = 0;
    if (np != P || ns != m->nshapes || np != sdc_din_param_count(&cfg))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 64, "the checkpoint's sizes do not match the run "
                         "(%llu parameters, %llu shapes; the run has %zu, %zu)",
                         (unsigned long long)np, (unsigned long long)ns, P, m->nshapes);
    if (!sdc__mul_ok(P + NC, 12, &bytes) || !sdc__add_ok(bytes, HEAD + 4, &bytes) || bytes != size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, -1, "the checkpoint has %zu bytes, its header says %zu",
                         size, bytes);
    if (sdc__crc32(0, p, size - 4) != sdc__le32(p + size - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(size - 4), "checksum mismatch");
    if (!same_cfg(&cfg, &m->cfg) || seed != t->o.seed)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, 16,
                         "the checkpoint was made with another architecture or seed");
    if (epoch <= (uint32_t)t->o.epochs && ocrc != options_crc(&t->o, epoch))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, 48,
                         "the checkpoint was made with other training options (epochs, batch, "
                         "rates, curriculum, or a regulariser that had already acted)");
    if (epoch > (uint32_t)t->o.epochs || step > ((uint64_t)1 << 62))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, 52, "the checkpoint is at epoch %u, past the run's %d",
                         (unsigned)epoch, t->o.epochs);
    const unsigned char *q = p + HEAD;
    if (!sdc__get_floats(NULL, q, 3 * (P + NC)))
        return sdc__fail(diag, SDC_ERR_NUMERIC, 0, HEAD, "a value of the checkpoint is not finite");
    /* every check passed: now the state changes */
    sdc__get_floats(t->m.params, q, P);
    sdc__get_floats(t->mp, q + 4 * P, P);
    sdc__get_floats(t->vp, q + 8 * P, P);
    if (NC) {
        q += 12 * P;
        sdc__get_floats(t->m.codes, q, NC);
        sdc__get_floats(t->mc, q + 4 * NC, NC);
        sdc__get_floats(t->vc, q + 8 * NC, NC);
    }
    t->epoch = (int)epoch;
    t->step = (long long)step;
    return SDC_OK;
}

sdc_status sdc_din_trainer_resume(sdc_din_trainer *t, const char *path, sdc_diag *diag)
{
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_din_trainer_resume_mem(t, data, size, diag);
    free(data);
    return st;
}
