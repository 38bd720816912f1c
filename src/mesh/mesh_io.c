/* The helpers the mesh format files share (mesh/mesh_io.h): the readers' front-end checks and
 * polygon fans, and the writers' buffered output. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

/* ---- mesh building ------------------------------------------------------------------- */

sdc_status sdc__mesh_read_begin(sdc_mesh *out, const void *data, size_t size, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no mesh given");
    memset(out, 0, sizeof *out);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no data given");
    return SDC_OK;
}

sdc_status sdc__mesh_read_end(sdc_status st, sdc_mesh *m, sdc_mesh *out)
{
    if (st) sdc_mesh_free(m);
    else *out = *m;
    return st;
}

int sdc__poly_reserve(uint32_t **poly, size_t *cap, size_t n)
{
    if (n <= *cap) return 1;
    uint32_t *q = realloc(*poly, n * sizeof *q);
    if (!q) return 0;
    *poly = q;
    *cap = n;
    return 1;
}

sdc_status sdc__mesh_push_fan(sdc_mesh *m, const uint32_t *poly, size_t n)
{
    for (size_t k = 1; k + 1 < n; k++) {
        sdc_status st = sdc_mesh_push_triangle(m, poly[0], poly[k], poly[k + 1]);
        if (st) return st;
    }
    return SDC_OK;
}

/* ---- output buffer --------------------------------------------------------------------- */

void sdc__out_init(sdc__out *o, sdc_sink *sink)
{
    o->sink = sink;
    o->st = SDC_OK;
    o->n = 0;
}

sdc__out *sdc__mesh_write_open(const sdc_mesh *m, sdc_sink *sink, size_t max_nv, size_t max_nt,
                               sdc_status *st)
{
    *st = !sink || !sink->write ? SDC_ERR_INVALID : sdc_mesh_validate(m, NULL);
    if (*st) return NULL;
    if (m->nv > max_nv || m->nt > max_nt) {
        *st = SDC_ERR_RANGE;
        return NULL;
    }
    sdc__out *o = malloc(sizeof *o);
    if (!o) {
        *st = SDC_ERR_NOMEM;
        return NULL;
    }
    sdc__out_init(o, sink);
    return o;
}

sdc_status sdc__out_close(sdc__out *o)
{
    sdc_status st = sdc__out_finish(o);
    free(o);
    return st;
}

static void out_flush(sdc__out *o)
{
    if (o->st == SDC_OK && o->n) o->st = o->sink->write(o->sink->ctx, o->buf, o->n);
    o->n = 0;
}

void sdc__out_bytes(sdc__out *o, const void *p, size_t n)
{
    if (o->st) return;
    if (n > sizeof o->buf - o->n) {
        out_flush(o);
        if (n > sizeof o->buf) {
            if (o->st == SDC_OK) o->st = o->sink->write(o->sink->ctx, p, n);
            return;
        }
    }
    memcpy(o->buf + o->n, p, n);
    o->n += n;
}

void sdc__out_str(sdc__out *o, const char *s) { sdc__out_bytes(o, s, strlen(s)); }

void sdc__out_u8(sdc__out *o, unsigned v)
{
    unsigned char b = (unsigned char)v;
    sdc__out_bytes(o, &b, 1);
}

void sdc__out_u16le(sdc__out *o, unsigned v)
{
    unsigned char b[2] = { (unsigned char)v, (unsigned char)(v >> 8) };
    sdc__out_bytes(o, b, 2);
}

void sdc__out_u32le(sdc__out *o, uint32_t v)
{
    unsigned char b[4];
    sdc__put_le32(b, v);
    sdc__out_bytes(o, b, 4);
}

void sdc__out_f32le(sdc__out *o, float v) { sdc__out_u32le(o, sdc__bits_f32(v)); }

void sdc__out_float(sdc__out *o, float v)
{
    char buf[48];
    int n = 0;
    /* -0 and +0 compare equal: print the sign bit explicitly. */
    if (v == 0) {
        sdc__out_str(o, signbit(v) ? "-0" : "0");
        return;
    }
    for (int digits = 7; digits <= 9; digits++) {
        n = snprintf(buf, sizeof buf, "%.*g", digits, (double)v);
        if (digits == 9 || strtof(buf, NULL) == v) break;
    }
    sdc__out_bytes(o, buf, (size_t)n);
}

void sdc__out_uint(sdc__out *o, unsigned long long v)
{
    char buf[24];
    int i = (int)sizeof buf;
    do {
        buf[--i] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    sdc__out_bytes(o, buf + i, sizeof buf - (size_t)i);
}

void sdc__out_float3(sdc__out *o, const float *p)
{
    sdc__out_float(o, p[0]);
    sdc__out_u8(o, ' ');
    sdc__out_float(o, p[1]);
    sdc__out_u8(o, ' ');
    sdc__out_float(o, p[2]);
    sdc__out_u8(o, '\n');
}

void sdc__out_uint3(sdc__out *o, unsigned long long a, unsigned long long b, unsigned long long c)
{
    sdc__out_uint(o, a);
    sdc__out_u8(o, ' ');
    sdc__out_uint(o, b);
    sdc__out_u8(o, ' ');
    sdc__out_uint(o, c);
    sdc__out_u8(o, '\n');
}

void sdc__out_text_records(sdc__out *o, const sdc_mesh *m, const char *vprefix,
                           const char *fprefix, unsigned base)
{
    for (size_t i = 0; i < m->nv && o->st == SDC_OK; i++) {
        sdc__out_str(o, vprefix);
        sdc__out_float3(o, m->verts + 3 * i);
    }
    for (size_t i = 0; i < m->nt && o->st == SDC_OK; i++) {
        const uint32_t *f = m->tris + 3 * i;
        sdc__out_str(o, fprefix);
        sdc__out_uint3(o, (unsigned long long)f[0] + base, (unsigned long long)f[1] + base,
                       (unsigned long long)f[2] + base);
    }
}

sdc_status sdc__out_finish(sdc__out *o)
{
    out_flush(o);
    return o->st;
}
