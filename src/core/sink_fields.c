/* Little-endian fields to a sink, the CRC sink, the float-array reader (core/sink_fields.h). */
#include <math.h>
#include <string.h>
#include "core/sink_fields.h"
#include "core/checksum.h"
#include "core/endian.h"

sdc_status sdc__crc_sink_write(void *ctx, const void *data, size_t n)
{
    sdc__crc_sink *c = ctx;
    c->crc = sdc__crc32(c->crc, data, n);
    return c->inner->write(c->inner->ctx, data, n);
}

sdc_status sdc__sink_put_u32(sdc_sink *s, uint32_t v)
{
    unsigned char b[4];
    sdc__put_le32(b, v);
    return s->write(s->ctx, b, 4);
}

sdc_status sdc__sink_put_u64(sdc_sink *s, uint64_t v)
{
    unsigned char b[8];
    sdc__put_le64(b, v);
    return s->write(s->ctx, b, 8);
}

sdc_status sdc__sink_put_f64(sdc_sink *s, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    return sdc__sink_put_u64(s, u);
}

sdc_status sdc__sink_put_floats(sdc_sink *s, const float *x, size_t n)
{
    unsigned char buf[4096];
    size_t used = 0;
    for (size_t i = 0; i < n; i++) {
        sdc__put_le32(buf + used, sdc__bits_f32(x[i]));
        used += 4;
        if (used == sizeof buf) {
            sdc_status st = s->write(s->ctx, buf, used);
            if (st) return st;
            used = 0;
        }
    }
    return used ? s->write(s->ctx, buf, used) : SDC_OK;
}

double sdc__le_f64(const unsigned char *p)
{
    uint64_t u = sdc__le64(p);
    double d;
    memcpy(&d, &u, 8);
    return d;
}

int sdc__get_floats(float *x, const unsigned char *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        float f = sdc__f32_bits(sdc__le32(p + 4 * i));
        if (!isfinite(f)) return 0;
        if (x) x[i] = f;
    }
    return 1;
}
