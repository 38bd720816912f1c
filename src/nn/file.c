/* Model files (docs/model-format.md): versioned, little-endian, serialised field by field,
 * validated before any allocation, CRC-32 protected, written atomically. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/nn.h"
#include "nn/nn_internal.h"
#include "core/diag.h"
#include "core/endian.h"
#include "core/sink_fields.h"

#define MAGIC "SDCNNMOD"
#define VERSION 1u
#define FLAG_OPT 1u

sdc_status sdc_nn_model_write_sink(const sdc_nn_model *m, int with_optimizer, sdc_sink *sink)
{
    if (!m || !m->params || !sink || sdc_nn_config_check(&m->cfg)) return SDC_ERR_INVALID;
    int opt = with_optimizer && m->m && m->v;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink s = { sdc__crc_sink_write, &cs };
    const sdc_nn_config *c = &m->cfg;
    sdc_status st = s.write(s.ctx, MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&s, VERSION);
    if (!st) st = sdc__sink_put_u32(&s, opt ? FLAG_OPT : 0);
    if (!st) st = sdc__sink_put_u32(&s, (uint32_t)c->nlayers);
    if (!st) st = sdc__sink_put_u32(&s, (uint32_t)c->channels[0]);
    for (int i = 0; i < c->nlayers && !st; i++) {
        st = sdc__sink_put_u32(&s, (uint32_t)c->kernel[i]);
        if (!st) st = sdc__sink_put_u32(&s, (uint32_t)c->channels[i + 1]);
    }
    if (!st) st = sdc__sink_put_u32(&s, (uint32_t)c->head);
    if (!st) st = sdc__sink_put_u32(&s, sdc__bits_f32(c->head_scale));
    if (!st) st = sdc__sink_put_u32(&s, sdc__bits_f32(c->leaky_slope));
    if (!st) st = sdc__sink_put_u32(&s, sdc__bits_f32(c->input_clip));
    if (!st) st = sdc__sink_put_u32(&s, sdc__bits_f32(c->pad_value));
    if (!st) st = sdc__sink_put_u64(&s, (uint64_t)m->nparams);
    if (!st) st = sdc__sink_put_floats(&s, m->params, m->nparams);
    if (opt) {
        if (!st) st = sdc__sink_put_u64(&s, (uint64_t)m->step);
        if (!st) st = sdc__sink_put_floats(&s, m->m, m->nparams);
        if (!st) st = sdc__sink_put_floats(&s, m->v, m->nparams);
    }
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit_model(sdc_sink *sink, const void *ctx)
{
    const void *const *a = ctx;
    return sdc_nn_model_write_sink(a[0], *(const int *)a[1], sink);
}

sdc_status sdc_nn_model_write(const sdc_nn_model *m, int with_optimizer, const char *path,
                              sdc_diag *diag)
{
    if (!m || !m->params) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no model to write");
    const void *ctx[2] = { m, &with_optimizer };
    return sdc_write_atomic(path, emit_model, ctx, diag);
}

sdc_status sdc_nn_model_read_mem(sdc_nn_model *m, const void *data, size_t size,
                                 sdc_diag *diag)
{
    if (!m) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no model given");
    memset(m, 0, sizeof *m);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no data given");
    const unsigned char *p = data;
    if (size < 24)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "model file truncated: %zu bytes, the header needs at least 24", size);
    if (memcmp(p, MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc model file (bad magic)");
    uint32_t version = sdc__le32(p + 8), flags = sdc__le32(p + 12), L = sdc__le32(p + 16);
    if (version != VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8,
                         "model file version %u is not supported (this is version %u)",
                         version, VERSION);
    if (flags & ~FLAG_OPT)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown flags 0x%x in model file", flags);
    if (L < 1 || L > SDC_NN_MAX_LAYERS)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "model has %u layers (allowed 1..%d)", L,
                         SDC_NN_MAX_LAYERS);
    size_t hdr = 24 + 8 * (size_t)L + 20 + 8;
    if (size < hdr)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "model file truncated: %zu bytes, the header needs %zu", size, hdr);
    sdc_nn_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.nlayers = (int)L;
    uint32_t c0 = sdc__le32(p + 20);
    if (c0 != 1)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 20, "model input has %u channels (must be 1)", c0);
    cfg.channels[0] = 1;
    size_t off = 24;
    for (uint32_t i = 0; i < L; i++, off += 8) {
        uint32_t k = sdc__le32(p + off), oc = sdc__le32(p + off + 4);
        if (k != 1 && k != 3)
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off,
                             "layer %u has kernel size %u (must be 1 or 3)", i, k);
        if (oc < 1 || oc > SDC_NN_MAX_CHANNELS)
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off + 4,
                             "layer %u has %u output channels (allowed 1..%d)", i, oc,
                             SDC_NN_MAX_CHANNELS);
        cfg.kernel[i] = (int)k;
        cfg.channels[i + 1] = (int)oc;
    }
    uint32_t head = sdc__le32(p + off);
    cfg.head = head == 2 ? SDC_NN_HEAD_RESIDUAL : head == 1 ? SDC_NN_HEAD_SIGMOID : SDC_NN_HEAD_LINEAR;
    cfg.head_scale = sdc__f32_bits(sdc__le32(p + off + 4));
    cfg.leaky_slope = sdc__f32_bits(sdc__le32(p + off + 8));
    cfg.input_clip = sdc__f32_bits(sdc__le32(p + off + 12));
    cfg.pad_value = sdc__f32_bits(sdc__le32(p + off + 16));
    if (head > 2)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off, "unknown head type %u", head);
    if (sdc_nn_config_check(&cfg))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off + 4,
                         "invalid hyper-parameters (head scale, leaky slope, clip or padding)");
    off += 20;
    size_t want = sdc_nn_config_param_count(&cfg);
    uint64_t np = sdc__le64(p + off);
    if (np != (uint64_t)want)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off,
                         "model declares %llu parameters, its layers need %zu",
                         (unsigned long long)np, want);
    off += 8;
    /* want <= 16 * 27 * 1024 * 1024 + ...: these products cannot overflow size_t. */
    int opt = (flags & FLAG_OPT) != 0;
    size_t total = off + 4 * want + (opt ? 8 + 8 * want : 0) + 4;
    if (size < total)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "model file truncated: %zu bytes, expected %zu", size, total);
    if (size > total)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)total,
                         "model file has %zu trailing bytes after the checksum", size - total);
    uint32_t crc = sdc__crc32(0, p, total - 4), stored = sdc__le32(p + total - 4);
    if (crc != stored)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(total - 4),
                         "model file checksum mismatch (stored 0x%08x, computed 0x%08x): the "
                         "file is corrupt", stored, crc);
    sdc_status st = sdc_nn_model_init(m, &cfg);
    if (st) return sdc__fail(diag, st, 0, -1, "cannot allocate the model");
    if (!sdc__get_floats(m->params, p + off, want)) {
        sdc_nn_model_free(m);
        return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)off, "model has non-finite weights");
    }
    off += 4 * want;
    if (opt) {
        uint64_t step = sdc__le64(p + off);
        if (step > (uint64_t)1 << 62) {
            sdc_nn_model_free(m);
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off, "bad optimiser step count");
        }
        off += 8;
        st = sdc_nn_model_alloc_train(m);
        if (st) {
            sdc_nn_model_free(m);
            return sdc__fail(diag, st, 0, -1, "cannot allocate the optimiser state");
        }
        m->step = (long long)step;
        if (!sdc__get_floats(m->m, p + off, want) || !sdc__get_floats(m->v, p + off + 4 * want, want)) {
            sdc_nn_model_free(m);
            return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)off,
                             "model has non-finite optimiser state");
        }
        for (size_t i = 0; i < want; i++)
            if (m->v[i] < 0.0f) {
                sdc_nn_model_free(m);
                return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)(off + 4 * want),
                                 "model has a negative second moment");
            }
    }
    return SDC_OK;
}

sdc_status sdc_nn_model_read(sdc_nn_model *m, const char *path, sdc_diag *diag)
{
    if (m) memset(m, 0, sizeof *m);
    unsigned char *data;
    size_t size;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_nn_model_read_mem(m, data, size, diag);
    free(data);
    return st;
}
