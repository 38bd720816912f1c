/* Single-view reconstruction's input views (sdc/svr.h): the seeded viewpoints, the greyscale
 * rendering and the .sdcv file. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"
#include "sdc/render.h"
#include "core/checksum.h"
#include "core/diag.h"
#include "core/endian.h"
#include "core/rng.h"
#include "core/sink_fields.h"

#define MAGIC "SDCVIEWS"
#define VERSION 1u
#define HEAD 24 /* magic 8, version 4, flags 4, count 4, size 4 */

static uint64_t fnv1a64(const char *s)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (; *s; s++) h = (h ^ (unsigned char)*s) * 0x100000001b3ull;
    return h;
}

void sdc_svr_viewpoint(const char *id, uint64_t seed, int k, float *az, float *el)
{
    uint64_t base = sdc__splitmix64(seed ^ sdc__splitmix64(fnv1a64(id ? id : "")));
    uint64_t r1 = sdc__splitmix64(base + 2 * (uint64_t)k), r2 = sdc__splitmix64(base + 2 * (uint64_t)k + 1);
    double u1 = (double)(r1 >> 11) * 0x1.0p-53, u2 = (double)(r2 >> 11) * 0x1.0p-53;
    if (az) *az = (float)(360.0 * u1);
    if (el) *el = (float)(10.0 + 30.0 * u2);
}

sdc_status sdc_svr_render(const sdc_mesh *m, float az, float el, int size, int threads,
                          uint8_t *grey)
{
    if (!m || !grey || size < 8 || size > SDC_SVR_MAX_SIDE || !isfinite(az) || !isfinite(el))
        return SDC_ERR_INVALID;
    sdc_render_options o;
    sdc_render_options_default(&o);
    o.width = o.height = size;
    o.ss = 3;
    o.azimuth = az;
    o.elevation = el;
    o.up = 1;
    o.perspective = 1;
    o.fov = SDC_SVR_FOV;
    o.margin = 0.0;
    o.fit_bounds = 1;
    for (int a = 0; a < 3; a++) o.lo[a] = -SDC_SVR_FIT, o.hi[a] = SDC_SVR_FIT;
    size_t n = (size_t)size * (size_t)size;
    uint8_t *rgb = malloc(3 * n);
    if (!rgb) return SDC_ERR_NOMEM;
    sdc_status st = sdc_render_mesh(m, NULL, &o, threads, rgb);
    if (!st) sdc_svr_luma(rgb, n, grey);
    free(rgb);
    return st;
}

void sdc_svr_views_free(sdc_svr_views *v)
{
    if (!v) return;
    free(v->id);
    free(v->az);
    free(v->el);
    free(v->pixels);
    memset(v, 0, sizeof *v);
}

sdc_status sdc_svr_views_alloc(sdc_svr_views *v, size_t count, int size)
{
    if (!v) return SDC_ERR_INVALID;
    memset(v, 0, sizeof *v);
    if (count > SDC_SVR_MAX_VIEWS || size < 8 || size > SDC_SVR_MAX_SIDE) return SDC_ERR_INVALID;
    size_t c = count ? count : 1, px;
    if (!sdc__mul_ok(c, (size_t)size * (size_t)size, &px)) return SDC_ERR_RANGE;
    v->id = calloc(c, sizeof *v->id);
    v->az = calloc(c, sizeof *v->az);
    v->el = calloc(c, sizeof *v->el);
    v->pixels = calloc(px, 1);
    if (!v->id || !v->az || !v->el || !v->pixels) {
        sdc_svr_views_free(v);
        return SDC_ERR_NOMEM;
    }
    v->count = count;
    v->size = size;
    return SDC_OK;
}

/* a printable id without tab or newline, 1..SDC_SVR_MAX_ID bytes */
static int id_ok(const char *s, size_t n)
{
    if (n < 1 || n > SDC_SVR_MAX_ID) return 0;
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)s[i] < 0x20 || (unsigned char)s[i] > 0x7e) return 0;
    return 1;
}

sdc_status sdc_svr_views_write_sink(const sdc_svr_views *v, sdc_sink *sink)
{
    if (!v || !sink || v->count > SDC_SVR_MAX_VIEWS || v->size < 8 || v->size > SDC_SVR_MAX_SIDE ||
        (v->count && (!v->id || !v->az || !v->el || !v->pixels)))
        return SDC_ERR_INVALID;
    size_t px = (size_t)v->size * (size_t)v->size;
    for (size_t i = 0; i < v->count; i++)
        if (!id_ok(v->id[i], strnlen(v->id[i], SDC_SVR_MAX_ID + 1)) || !isfinite(v->az[i]) ||
            !isfinite(v->el[i]))
            return SDC_ERR_INVALID;
    sdc__crc_sink cs = { sink, 0 };
    sdc_sink k = { sdc__crc_sink_write, &cs };
    sdc_status st = k.write(k.ctx, MAGIC, 8);
    if (!st) st = sdc__sink_put_u32(&k, VERSION);
    if (!st) st = sdc__sink_put_u32(&k, 0);
    if (!st) st = sdc__sink_put_u32(&k, (uint32_t)v->count);
    if (!st) st = sdc__sink_put_u32(&k, (uint32_t)v->size);
    for (size_t i = 0; i < v->count && !st; i++) {
        size_t n = strlen(v->id[i]);
        float a[2] = { v->az[i], v->el[i] };
        st = sdc__sink_put_u32(&k, (uint32_t)n);
        if (!st) st = k.write(k.ctx, v->id[i], n);
        if (!st) st = sdc__sink_put_floats(&k, a, 2);
        if (!st) st = k.write(k.ctx, v->pixels + i * px, px);
    }
    if (!st) st = sdc__sink_put_u32(sink, cs.crc);
    return st;
}

static sdc_status emit(sdc_sink *sink, const void *ctx)
{
    return sdc_svr_views_write_sink(ctx, sink);
}

sdc_status sdc_svr_views_write(const sdc_svr_views *v, const char *path, sdc_diag *diag)
{
    if (!v) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no views to write");
    return sdc_write_atomic(path, emit, v, diag);
}

sdc_status sdc_svr_views_read_mem(sdc_svr_views *out, const void *data, size_t size,
                                  sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no views given");
    memset(out, 0, sizeof *out);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no data given");
    const unsigned char *p = data;
    if (size < HEAD + 4 || memcmp(p, MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc views file (bad magic or size)");
    uint32_t ver = sdc__le32(p + 8), flags = sdc__le32(p + 12);
    if (ver != VERSION)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "views file version %u (expected %u)",
                         (unsigned)ver, VERSION);
    if (flags) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 12, "unknown views flags %u", (unsigned)flags);
    uint32_t count = sdc__le32(p + 16), side = sdc__le32(p + 20);
    if (count > SDC_SVR_MAX_VIEWS || side < 8 || side > SDC_SVR_MAX_SIDE)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 16, "%u views of %u pixels: out of range "
                         "(at most %u views, sides 8..%d)", (unsigned)count, (unsigned)side,
                         SDC_SVR_MAX_VIEWS, SDC_SVR_MAX_SIDE);
    size_t px = (size_t)side * side, off = HEAD;
    /* pass 1: every record's length and id against the file's size, before any allocation */
    for (uint32_t i = 0; i < count; i++) {
        if (size - 4 - off < 4)
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off, "truncated at view %u", (unsigned)i);
        uint32_t n = sdc__le32(p + off);
        if (n < 1 || n > SDC_SVR_MAX_ID)
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off, "view %u: id of %u bytes "
                             "(1..%d)", (unsigned)i, (unsigned)n, SDC_SVR_MAX_ID);
        if (size - 4 - off - 4 < (size_t)n + 8 + px)
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off, "truncated at view %u", (unsigned)i);
        if (!id_ok((const char *)p + off + 4, n))
            return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(off + 4), "view %u: the id is "
                             "not printable ASCII", (unsigned)i);
        if (!sdc__get_floats(NULL, p + off + 4 + n, 2))
            return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)(off + 4 + n), "view %u: "
                             "viewpoint not finite", (unsigned)i);
        off += 4 + (size_t)n + 8 + px;
    }
    if (off + 4 != size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)off, "%zu bytes after the last view "
                         "(expected the 4-byte checksum)", size - off);
    if (sdc__crc32(0, p, size - 4) != sdc__le32(p + size - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(size - 4), "checksum mismatch");
    sdc_status st = sdc_svr_views_alloc(out, count, (int)side);
    if (st) return sdc__fail(diag, st, 0, -1, "out of memory for %u views", (unsigned)count);
    off = HEAD;
    for (size_t i = 0; i < count; i++) {
        uint32_t n = sdc__le32(p + off);
        memcpy(out->id[i], p + off + 4, n);
        out->id[i][n] = 0;
        float a[2];
        sdc__get_floats(a, p + off + 4 + n, 2);
        out->az[i] = a[0], out->el[i] = a[1];
        memcpy(out->pixels + i * px, p + off + 4 + n + 8, px);
        off += 4 + (size_t)n + 8 + px;
    }
    return SDC_OK;
}

sdc_status sdc_svr_views_read(sdc_svr_views *out, const char *path, sdc_diag *diag)
{
    if (out) memset(out, 0, sizeof *out);
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st;
    st = sdc_svr_views_read_mem(out, data, size, diag);
    free(data);
    return st;
}
