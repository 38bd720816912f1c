/* DIN file formats (docs/din.md): the model file and the per-shape sample cache, plus the
 * little-endian field helpers the checkpoint (checkpoint.c) shares. Every format is versioned,
 * little-endian, serialised field by field, CRC-32 protected (over every byte before the CRC),
 * validated before allocation, and written atomically (sdc_write_atomic). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "core/checksum.h"
#include "core/diag.h"
#include "din/din_internal.h"

#define MODEL_MAGIC "SDCDINMD"
#define SAMPLES_MAGIC "SDCDINSP"
#define VERSION 1u

/* ---- the config's fields ---------------------------------------------------------------- */

sdc_status sdc__din_put_config(sdc_sink *s, const sdc_din_config *c)
{
    const int v[6] = { c->latent, c->width, c->depth, c->skip, c->weight_norm, c->tanh_out };
    sdc_status st = SDC_OK;
    for (int k = 0; k < 6 && !st; k++) st = sdc__sink_put_u32(s, (uint32_t)v[k]);
    return st;
}

sdc_status sdc__din_get_config(sdc_din_config *c, const unsigned char *p)
{
    uint32_t v[6];
    for (int k = 0; k < 6; k++) {
        v[k] = sdc__le32(p + 4 * k);
        if (v[k] > 1u << 20) return SDC_ERR_FORMAT;
    }
    c->latent = (int)v[0];
    c->width = (int)v[1];
    c->depth = (int)v[2];
    c->skip = (int)v[3];
    c->weight_norm = (int)v[4];
    c->tanh_out = (int)v[5];
    return sdc_din_config_check(c) ? SDC_ERR_FORMAT : SDC_OK;
}

/* ---- model file --------------------------------------------------------------------------- */

/* magic 8, version 4, flags 4, config 24, nparams 8, nshapes 8 */
#define MODEL_HEAD 56

sdc_status sdc_din_model_write_sink(const sdc_din_model *m, sdc_sink *sink)
{
    if (!m || !m->params || !sink || sdc_din_config_check(&m->cfg)) return SDC_ERR_INVALID;
    size_t nc = m->nshapes * (size_t)m->cfg.latent;
    if (nc && !m->codes) return SDC_ERR_INVALID;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink s = { sdc__crc_sink_write, &cs };
    sdc_status st = s.write(s.ctx, MODEL_MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&s, VERSION);
    if (!st) st = sdc__sink_put_u32(&s, 0);
    if (!st) st = sdc__din_put_config(&s, &m->cfg);
    if (!st) st = sdc__sink_put_u64(&s, (uint64_t)m->nparams);
    if (!st) st = sdc__sink_put_u64(&s, (uint64_t)m->nshapes);
    if (!st) st = sdc__sink_put_floats(&s, m->params, m->nparams);
    if (!st && nc) st = sdc__sink_put_floats(&s, m->codes, nc);
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit_model(sdc_sink *sink, const void *ctx)
{
    return sdc_din_model_write_sink(ctx, sink);
}

sdc_status sdc_din_model_write(const sdc_din_model *m, const char *path, sdc_diag *diag)
{
    if (!m || !m->params) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no model to write");
    return sdc_write_atomic(path, emit_model, m, diag);
}

sdc_status sdc_din_model_read_mem(sdc_din_model *m, const void *data, size_t size,
                                  sdc_diag *diag)
{
    if (!m) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no model given");
    memset(m, 0, sizeof *m);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no data given");
    const unsigned char *p = data;
    if (size < MODEL_HEAD + 4 || memcmp(p, MODEL_MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc DIN model (bad magic or size)");
    uint32_t ver = sdc__le32(p + 8), flags = sdc__le32(p + 12);
    if (ver != VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "DIN model version %u (expected %u)",
                         (unsigned)ver, VERSION);
    if (flags != 0) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown model flags %u", (unsigned)flags);
    sdc_din_config cfg;
    if (sdc__din_get_config(&cfg, p + 16))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "the model's architecture is out of range");
    uint64_t np = sdc__le64(p + 40), ns = sdc__le64(p + 48);
    size_t want = sdc_din_param_count(&cfg);
    if (np != want)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 40, "parameter count %llu does not match the "
                         "architecture (%zu)", (unsigned long long)np, want);
    if (ns > SDC_DIN_MAX_SHAPES)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 48, "too many shapes (%llu)", (unsigned long long)ns);
    size_t nc = (size_t)ns * (size_t)cfg.latent, tot = 0, bytes = 0;
    if (!sdc__add_ok(want, nc, &tot) || !sdc__mul_ok(tot, 4, &bytes) ||
        !sdc__add_ok(bytes, MODEL_HEAD + 4, &bytes) || bytes != size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, -1, "the model file has %zu bytes, its header "
                         "says %zu", size, bytes);
    uint32_t crc = sdc__crc32(0, p, size - 4);
    if (crc != sdc__le32(p + size - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(size - 4), "checksum mismatch");
    sdc_status st = sdc_din_init(m, &cfg, (size_t)ns);
    if (st) return sdc__fail(diag, st, 0, -1, "cannot allocate the model: %s", sdc_status_str(st));
    if (!sdc__get_floats(m->params, p + MODEL_HEAD, want) ||
        (nc && !sdc__get_floats(m->codes, p + MODEL_HEAD + 4 * want, nc))) {
        sdc_din_free(m);
        return sdc__fail(diag, SDC_ERR_NUMERIC, 0, -1, "a parameter or code is not finite");
    }
    return SDC_OK;
}

sdc_status sdc_din_model_read(sdc_din_model *m, const char *path, sdc_diag *diag)
{
    if (m) memset(m, 0, sizeof *m);
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_din_model_read_mem(m, data, size, diag);
    free(data);
    return st;
}

/* ---- sample cache --------------------------------------------------------------------------- */

/* magic 8, version 4, flags 4, n 8, nneg 8, scale 8, translate 24 */
#define SAMPLES_HEAD 64

void sdc_din_samples_free(sdc_din_samples *s)
{
    if (!s) return;
    free(s->pts);
    free(s->sdf);
    memset(s, 0, sizeof *s);
}

sdc_status sdc_din_samples_write_sink(const sdc_din_samples *s, sdc_sink *sink)
{
    if (!s || !sink || s->nneg > s->n || (s->n && (!s->pts || !s->sdf))) return SDC_ERR_INVALID;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink k = { sdc__crc_sink_write, &cs };
    sdc_status st = k.write(k.ctx, SAMPLES_MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&k, VERSION);
    if (!st) st = sdc__sink_put_u32(&k, 0);
    if (!st) st = sdc__sink_put_u64(&k, (uint64_t)s->n);
    if (!st) st = sdc__sink_put_u64(&k, (uint64_t)s->nneg);
    if (!st) st = sdc__sink_put_f64(&k, s->xf.scale);
    for (int a = 0; a < 3 && !st; a++) st = sdc__sink_put_f64(&k, s->xf.translate[a]);
    for (size_t q = 0; q < s->n && !st; q++) {
        float r[4] = { s->pts[3 * q], s->pts[3 * q + 1], s->pts[3 * q + 2], s->sdf[q] };
        st = sdc__sink_put_floats(&k, r, 4);
    }
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit_samples(sdc_sink *sink, const void *ctx)
{
    return sdc_din_samples_write_sink(ctx, sink);
}

sdc_status sdc_din_samples_write(const sdc_din_samples *s, const char *path, sdc_diag *diag)
{
    if (!s) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no samples to write");
    return sdc_write_atomic(path, emit_samples, s, diag);
}

sdc_status sdc_din_samples_read_mem(sdc_din_samples *out, const void *data, size_t size,
                                    sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no samples given");
    memset(out, 0, sizeof *out);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no data given");
    const unsigned char *p = data;
    if (size < SAMPLES_HEAD + 4 || memcmp(p, SAMPLES_MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc DIN sample file (bad magic or size)");
    uint32_t ver = sdc__le32(p + 8), flags = sdc__le32(p + 12);
    if (ver != VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "DIN sample file version %u (expected %u)",
                         (unsigned)ver, VERSION);
    if (flags != 0) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown sample flags %u", (unsigned)flags);
    uint64_t n = sdc__le64(p + 16), nneg = sdc__le64(p + 24);
    size_t bytes;
    if (n > ((uint64_t)1 << 32) || nneg > n || !sdc__mul_ok((size_t)n, 16, &bytes) ||
        !sdc__add_ok(bytes, SAMPLES_HEAD + 4, &bytes) || bytes != size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "the sample file has %zu bytes, its header "
                         "does not match", size);
    uint32_t crc = sdc__crc32(0, p, size - 4);
    if (crc != sdc__le32(p + size - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(size - 4), "checksum mismatch");
    sdc_sdf_transform xf;
    xf.scale = sdc__le_f64(p + 32);
    for (int a = 0; a < 3; a++) xf.translate[a] = sdc__le_f64(p + 40 + 8 * a);
    if (!isfinite(xf.scale) || !(xf.scale > 0) || !isfinite(xf.translate[0]) ||
        !isfinite(xf.translate[1]) || !isfinite(xf.translate[2]))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 32, "the transform is not finite with a positive scale");
    /* everything is checked before the allocation but the values, checked while copying */
    size_t N = (size_t)n;
    out->pts = malloc((N ? N : 1) * 3 * sizeof(float));
    out->sdf = malloc((N ? N : 1) * sizeof(float));
    if (!out->pts || !out->sdf) {
        sdc_din_samples_free(out);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for %zu samples", N);
    }
    for (size_t q = 0; q < N; q++) {
        float r[4];
        const unsigned char *rec = p + SAMPLES_HEAD + 16 * q;
        if (!sdc__get_floats(r, rec, 4)) {
            sdc_din_samples_free(out);
            return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)(SAMPLES_HEAD + 16 * q),
                             "sample %zu is not finite", q);
        }
        if ((q < nneg) != (r[3] < 0)) {
            sdc_din_samples_free(out);
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(SAMPLES_HEAD + 16 * q),
                             "sample %zu is on the wrong side of the inside/outside split", q);
        }
        memcpy(out->pts + 3 * q, r, 3 * sizeof(float));
        out->sdf[q] = r[3];
    }
    out->n = N;
    out->nneg = (size_t)nneg;
    out->xf = xf;
    return SDC_OK;
}

sdc_status sdc_din_samples_read(sdc_din_samples *out, const char *path, sdc_diag *diag)
{
    if (out) memset(out, 0, sizeof *out);
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_din_samples_read_mem(out, data, size, diag);
    free(data);
    return st;
}
