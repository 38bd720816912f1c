/* Mesh file front ends (format dispatch, content sniffing, path readers and atomic writers),
 * the writers' validation, and the text scanner / output buffer shared by the format files
 * (declared in mesh/mesh_io.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

/* ---- text scanner ---------------------------------------------------------------------- */

void sdc__text_init(sdc__text *t, const void *data, size_t size, char comment, int continuation)
{
    t->begin = t->p = data;
    t->end = t->begin + size;
    t->line = 1;
    t->comment = comment;
    t->continuation = continuation;
}

static int is_blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

void sdc__text_skip_blank(sdc__text *t)
{
    const char *p = t->p, *e = t->end;
    for (;;) {
        while (p < e && is_blank(*p)) p++;
        if (p == e) break;
        if (*p == t->comment && t->comment) {
            while (p < e && *p != '\n') p++;
            break;
        }
        if (*p == '\\' && t->continuation) {
            const char *q = p + 1;
            while (q < e && *q == '\r') q++;
            if (q < e && *q == '\n') {
                p = q + 1;
                t->line++;
                continue;
            }
        }
        break;
    }
    t->p = p;
}

int sdc__text_skip_space(sdc__text *t)
{
    for (;;) {
        sdc__text_skip_blank(t);
        if (t->p == t->end) return 0;
        if (*t->p != '\n') return 1;
        t->p++;
        t->line++;
    }
}

void sdc__text_next_line(sdc__text *t)
{
    const char *q = memchr(t->p, '\n', (size_t)(t->end - t->p));
    if (!q) {
        t->p = t->end;
        return;
    }
    t->p = q + 1;
    t->line++;
}

void sdc__text_skip_rest(sdc__text *t)
{
    const char *tok;
    while (sdc__text_token(t, &tok)) {
    }
}

size_t sdc__text_token(sdc__text *t, const char **tok)
{
    sdc__text_skip_blank(t);
    const char *p = t->p, *e = t->end;
    *tok = p;
    while (p < e && *p != '\n' && !is_blank(*p) && !(t->comment && *p == t->comment)) p++;
    t->p = p;
    return (size_t)(p - *tok);
}

int sdc__text_is(const char *tok, size_t len, const char *kw)
{
    size_t n = strlen(kw);
    if (n != len) return 0;
    for (size_t i = 0; i < n; i++) {
        char a = tok[i], b = kw[i];
        if (a >= 'A' && a <= 'Z') a = (char)(a - 'A' + 'a');
        if (b >= 'A' && b <= 'Z') b = (char)(b - 'A' + 'a');
        if (a != b) return 0;
    }
    return 1;
}

sdc_status sdc__text_fail(const sdc__text *t, sdc_diag *diag, sdc_status st, const char *fmt, ...)
{
    if (diag) {
        char msg[200];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        sdc__fail(diag, st, t->line, (long long)(t->p - t->begin), "line %ld: %s", t->line, msg);
    }
    return st;
}

/* Copies a token into a NUL-terminated buffer for strtof/strtoll, showing a short excerpt of
 * it in error messages. */
static void show_token(char *out, size_t cap, const char *tok, size_t len)
{
    size_t n = len < cap - 4 ? len : cap - 4;
    size_t j = 0;
    for (size_t i = 0; i < n; i++) out[j++] = (tok[i] >= 32 && tok[i] < 127) ? tok[i] : '?';
    if (n < len) {
        out[j++] = '.';
        out[j++] = '.';
        out[j++] = '.';
    }
    out[j] = 0;
}

sdc_status sdc__parse_float(const sdc__text *t, const char *tok, size_t len, const char *what,
                            float *out, sdc_diag *diag)
{
    char buf[128], shown[40];
    if (len == 0) return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "missing %s", what);
    if (len >= sizeof buf) {
        show_token(shown, sizeof shown, tok, len);
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "malformed %s '%s'", what, shown);
    }
    memcpy(buf, tok, len);
    buf[len] = 0;
    char *endp;
    /* strtof rounds the decimal once, directly to float. */
    float v = strtof(buf, &endp);
    if (endp != buf + len || buf[0] == ' ') {
        show_token(shown, sizeof shown, tok, len);
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "malformed %s '%s'", what, shown);
    }
    if (!isfinite(v)) {
        show_token(shown, sizeof shown, tok, len);
        return sdc__text_fail(t, diag, SDC_ERR_NUMERIC, "%s '%s' is not a finite float", what,
                              shown);
    }
    *out = v;
    return SDC_OK;
}

sdc_status sdc__parse_int(const sdc__text *t, const char *tok, size_t len, const char *what,
                          long long *out, sdc_diag *diag)
{
    char shown[40];
    size_t i = 0;
    int neg = 0;
    if (len == 0) return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "missing %s", what);
    if (tok[0] == '+' || tok[0] == '-') {
        neg = tok[0] == '-';
        i = 1;
    }
    if (i == len) goto bad;
    /* Values beyond 2^62 are errors: no index or count we accept is that large. */
    unsigned long long v = 0;
    for (; i < len; i++) {
        if (tok[i] < '0' || tok[i] > '9') goto bad;
        if (v > ((1ull << 62) - 9) / 10) {
            show_token(shown, sizeof shown, tok, len);
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "%s '%s' is out of range", what, shown);
        }
        v = v * 10 + (unsigned)(tok[i] - '0');
    }
    *out = neg ? -(long long)v : (long long)v;
    return SDC_OK;
bad:
    show_token(shown, sizeof shown, tok, len);
    return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "malformed %s '%s'", what, shown);
}

sdc_status sdc__text_float(sdc__text *t, const char *what, float *out, sdc_diag *diag)
{
    const char *tok;
    size_t len = sdc__text_token(t, &tok);
    return sdc__parse_float(t, tok, len, what, out, diag);
}

sdc_status sdc__text_int(sdc__text *t, const char *what, long long *out, sdc_diag *diag)
{
    const char *tok;
    size_t len = sdc__text_token(t, &tok);
    return sdc__parse_int(t, tok, len, what, out, diag);
}

/* ---- mesh building ------------------------------------------------------------------- */

sdc_status sdc__mesh_read_begin(sdc_mesh *out, const void *data, size_t size, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no mesh given");
    memset(out, 0, sizeof *out);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no data given");
    return SDC_OK;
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

sdc_status sdc__mesh_write_begin(const sdc_mesh *m, const sdc_sink *sink)
{
    if (!sink || !sink->write) return SDC_ERR_INVALID;
    return sdc_mesh_validate(m, NULL);
}

sdc__out *sdc__out_new(sdc_sink *sink)
{
    sdc__out *o = malloc(sizeof *o);
    if (o) sdc__out_init(o, sink);
    return o;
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

sdc_status sdc__out_finish(sdc__out *o)
{
    out_flush(o);
    return o->st;
}

/* ---- validation, sniffing, dispatch ---------------------------------------------------- */

sdc_status sdc_mesh_validate(const sdc_mesh *m, sdc_diag *diag)
{
    if (!m) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no mesh given");
    if (m->nv > UINT32_MAX)
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1, "mesh has %zu vertices, more than 2^32-1",
                         m->nv);
    if ((m->nv && !m->verts) || (m->nt && !m->tris))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "mesh has counts but no storage");
    for (size_t i = 0; i < 3 * m->nv; i++)
        if (!isfinite(m->verts[i]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "vertex %zu has a non-finite coordinate",
                             i / 3);
    for (size_t i = 0; i < 3 * m->nt; i++)
        if (m->tris[i] >= m->nv)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "triangle %zu uses vertex %lu, but the mesh has %zu vertices", i / 3,
                             (unsigned long)m->tris[i], m->nv);
    return SDC_OK;
}

static int starts_with_ci(const unsigned char *p, size_t n, const char *kw)
{
    size_t k = strlen(kw);
    if (n < k) return 0;
    return sdc__text_is((const char *)p, k, kw);
}

sdc_mesh_format sdc_mesh_format_from_content(const void *data, size_t size)
{
    const unsigned char *p = data;
    if (!p) return SDC_MESH_FORMAT_UNKNOWN;
    if (size >= 4 && memcmp(p, "ply", 3) == 0 && (p[3] == '\n' || p[3] == '\r'))
        return SDC_MESH_FORMAT_PLY;
    if (size >= 84) {
        uint32_t n = sdc__le32(p + 80);
        if ((unsigned long long)n * 50 + 84 == size) return SDC_MESH_FORMAT_STL;
    }
    /* Text formats: look at the first token that is not a comment. */
    sdc__text t;
    sdc__text_init(&t, data, size, '#', 0);
    if (!sdc__text_skip_space(&t)) return SDC_MESH_FORMAT_UNKNOWN;
    const char *tok;
    size_t len = sdc__text_token(&t, &tok);
    if (sdc__text_is(tok, len, "solid")) return SDC_MESH_FORMAT_STL;
    size_t i = 0;
    if (i + 2 <= len && (tok[0] == 'S' && tok[1] == 'T')) i += 2;
    if (i < len && tok[i] == 'C') i++;
    if (i < len && tok[i] == 'N') i++;
    if (len >= i + 3 && memcmp(tok + i, "OFF", 3) == 0) return SDC_MESH_FORMAT_OFF;
    static const char *obj_records[] = { "v", "vt", "vn", "vp", "f", "o", "g", "s", "l", "p",
                                         "usemtl", "mtllib" };
    for (size_t k = 0; k < sizeof obj_records / sizeof *obj_records; k++)
        if (len == strlen(obj_records[k]) && memcmp(tok, obj_records[k], len) == 0)
            return SDC_MESH_FORMAT_OBJ;
    /* A file that is only comments: OBJ and OFF both use '#'; an empty OBJ is valid. */
    if (starts_with_ci(p, size, "#")) return SDC_MESH_FORMAT_OBJ;
    return SDC_MESH_FORMAT_UNKNOWN;
}

sdc_status sdc_mesh_read_mem(sdc_mesh *m, sdc_mesh_format fmt, const void *data, size_t size,
                             sdc_diag *diag)
{
    sdc_status st = sdc__mesh_read_begin(m, data, size, diag);
    if (st) return st;
    if (fmt == SDC_MESH_FORMAT_UNKNOWN) fmt = sdc_mesh_format_from_content(data, size);
    switch (fmt) {
    case SDC_MESH_FORMAT_OBJ: return sdc_mesh_read_obj_mem(m, data, size, diag);
    case SDC_MESH_FORMAT_PLY: return sdc_mesh_read_ply_mem(m, data, size, diag);
    case SDC_MESH_FORMAT_STL: return sdc_mesh_read_stl_mem(m, data, size, diag);
    case SDC_MESH_FORMAT_OFF: return sdc_mesh_read_off_mem(m, data, size, diag);
    case SDC_MESH_FORMAT_UNKNOWN: break;
    }
    return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0,
                     "not a mesh file sdc recognises (OBJ, PLY, STL or OFF)");
}

/* Prefixes diag->msg with "path: ". */
static void prefix_path(sdc_diag *diag, const char *path)
{
    if (!diag) return;
    char msg[sizeof diag->msg];
    memcpy(msg, diag->msg, sizeof msg);
    msg[sizeof msg - 1] = 0;
    snprintf(diag->msg, sizeof diag->msg, "%s: ", path);
    size_t used = strlen(diag->msg), n = strlen(msg);
    if (n > sizeof diag->msg - 1 - used) n = sizeof diag->msg - 1 - used; /* truncate */
    memcpy(diag->msg + used, msg, n);
    diag->msg[used + n] = 0;
}

sdc_status sdc_mesh_read(sdc_mesh *m, const char *path, sdc_diag *diag)
{
    if (!m) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no mesh given");
    memset(m, 0, sizeof *m);
    unsigned char *data;
    size_t size;
    sdc_status st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st; /* sdc_read_file's messages already name the path */
    sdc_mesh_format fmt = sdc_mesh_format_from_path(path);
    if (fmt == SDC_MESH_FORMAT_UNKNOWN) fmt = sdc_mesh_format_from_content(data, size);
    if (fmt == SDC_MESH_FORMAT_UNKNOWN)
        st = sdc__fail(diag, SDC_ERR_FORMAT, 0, 0,
                       "unknown extension and content: not an OBJ, PLY, STL or OFF file");
    else
        st = sdc_mesh_read_mem(m, fmt, data, size, diag);
    free(data);
    if (st) prefix_path(diag, path);
    return st;
}

sdc_status sdc_mesh_write_sink(const sdc_mesh *m, sdc_mesh_format fmt, sdc_sink *sink)
{
    switch (fmt) {
    case SDC_MESH_FORMAT_OBJ: return sdc_mesh_write_obj_sink(m, sink);
    case SDC_MESH_FORMAT_PLY: return sdc_mesh_write_ply_sink(m, sink);
    case SDC_MESH_FORMAT_STL: return sdc_mesh_write_stl_sink(m, sink);
    case SDC_MESH_FORMAT_OFF: return sdc_mesh_write_off_sink(m, sink);
    case SDC_MESH_FORMAT_UNKNOWN: break;
    }
    return SDC_ERR_INVALID;
}

typedef struct write_ctx {
    const sdc_mesh *m;
    sdc_mesh_format fmt;
} write_ctx;

static sdc_status emit_mesh(sdc_sink *sink, const void *ctx)
{
    const write_ctx *w = ctx;
    return sdc_mesh_write_sink(w->m, w->fmt, sink);
}

sdc_status sdc_mesh_write(const sdc_mesh *m, const char *path, sdc_diag *diag)
{
    if (!path || !*path) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output path given");
    sdc_mesh_format fmt = sdc_mesh_format_from_path(path);
    if (fmt == SDC_MESH_FORMAT_UNKNOWN)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "%s: unknown mesh extension (supported: .obj .ply .stl .off)", path);
    /* Validate before the temporary file exists, so a bad mesh leaves no trace. */
    sdc_status st = sdc_mesh_validate(m, diag);
    if (st == SDC_OK && fmt == SDC_MESH_FORMAT_PLY && m->nv > (size_t)INT32_MAX + 1)
        st = sdc__fail(diag, SDC_ERR_RANGE, 0, -1,
                       "PLY output stores int32 indices: %zu vertices is too many", m->nv);
    if (st == SDC_OK && fmt == SDC_MESH_FORMAT_STL && m->nt > UINT32_MAX)
        st = sdc__fail(diag, SDC_ERR_RANGE, 0, -1, "binary STL holds at most 2^32-1 triangles");
    if (st) {
        prefix_path(diag, path);
        return st;
    }
    write_ctx w = { m, fmt };
    return sdc_write_atomic(path, emit_mesh, &w, diag);
}
