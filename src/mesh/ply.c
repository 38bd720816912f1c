/* Stanford PLY: ascii, binary_little_endian and binary_big_endian, version 1.0.
 *
 * Reader: the header declares elements (name, count) with scalar properties ("property TYPE
 * NAME") and list properties ("property list COUNT_TYPE ITEM_TYPE NAME"); TYPE is one of
 * char uchar short ushort int uint float double or the aliases int8 uint8 int16 uint16 int32
 * uint32 float32 float64. The element "vertex" must have scalar x, y, z (any type, any order,
 * other properties skipped); the element "face" must have an integer list "vertex_indices" (or
 * "vertex_index"), each polygon fan-triangulated. Every other element (edge, material,
 * tristrips, ...) is skipped, in ascii and binary alike. Before allocating, the declared counts
 * are checked against the bytes that follow the header (a row needs at least its scalars and
 * list counts; a face at least 3 indices).
 *
 * Writer: binary_little_endian; "element vertex" with float x y z; "element face" with
 * "property list uchar int vertex_indices". */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

typedef enum ptype { T_NONE = 0, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 } ptype;
static const unsigned char type_size[] = { 0, 1, 1, 2, 2, 4, 4, 4, 8 };

enum { MAX_ELEMENTS = 64, MAX_PROPS = 128, NAME_CAP = 64 };
enum { ROLE_NONE = 0, ROLE_X, ROLE_Y, ROLE_Z, ROLE_INDICES };
enum { FMT_ASCII, FMT_LE, FMT_BE };

typedef struct prop {
    ptype type;       /* scalar type, or the list item type */
    ptype count_type; /* list count type; T_NONE for a scalar */
    int role;
    char name[NAME_CAP];
} prop;

typedef struct element {
    char name[NAME_CAP];
    size_t count;
    int nprops;
    int first_prop; /* index into props[] */
} element;

typedef struct header {
    int format;
    int nelem, nprops;
    element elem[MAX_ELEMENTS];
    prop props[MAX_PROPS];
    int vertex_elem, face_elem; /* -1 if absent */
} header;

static int tok_eq(const char *tok, size_t len, const char *s)
{
    return strlen(s) == len && memcmp(tok, s, len) == 0;
}

static ptype parse_type(const char *tok, size_t len)
{
    static const struct { const char *name; ptype t; } names[] = {
        { "char", T_I8 },    { "int8", T_I8 },     { "uchar", T_U8 },   { "uint8", T_U8 },
        { "short", T_I16 },  { "int16", T_I16 },   { "ushort", T_U16 }, { "uint16", T_U16 },
        { "int", T_I32 },    { "int32", T_I32 },   { "uint", T_U32 },   { "uint32", T_U32 },
        { "float", T_F32 },  { "float32", T_F32 }, { "double", T_F64 }, { "float64", T_F64 },
    };
    for (size_t i = 0; i < sizeof names / sizeof *names; i++)
        if (tok_eq(tok, len, names[i].name)) return names[i].t;
    return T_NONE;
}

static int is_int_type(ptype t) { return t >= T_I8 && t <= T_U32; }

static void copy_name(char *dst, const char *tok, size_t len)
{
    /* Names longer than the buffer are kept truncated and marked with a 0x01 byte, so they
     * never equal "x", "vertex", ... */
    if (len >= NAME_CAP) {
        memcpy(dst, tok, NAME_CAP - 2);
        dst[NAME_CAP - 2] = 1;
        dst[NAME_CAP - 1] = 0;
        return;
    }
    memcpy(dst, tok, len);
    dst[len] = 0;
}

/* Parses the header; on success t->p is at the first byte of the body. */
/* The rest of a "format" line: ascii or binary of either order, version 1.0. */
static sdc_status header_format(sdc__text *t, header *h, sdc_diag *diag)
{
    const char *tok;
    size_t len;
    len = sdc__text_token(t, &tok);
    if (tok_eq(tok, len, "ascii")) h->format = FMT_ASCII;
    else if (tok_eq(tok, len, "binary_little_endian")) h->format = FMT_LE;
    else if (tok_eq(tok, len, "binary_big_endian")) h->format = FMT_BE;
    else
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                              "unknown PLY format (ascii, binary_little_endian or "
                              "binary_big_endian expected)");
    len = sdc__text_token(t, &tok);
    if (!tok_eq(tok, len, "1.0") && !tok_eq(tok, len, "1"))
        return sdc__text_fail(t, diag, SDC_ERR_UNSUPPORTED,
                              "PLY version other than 1.0");
    return SDC_OK;
}

/* The rest of an "element NAME COUNT" line (vertex and face are the ones meshes need). */
static sdc_status header_element(sdc__text *t, header *h, sdc_diag *diag)
{
    const char *tok;
    size_t len;
    if (h->nelem == MAX_ELEMENTS)
        return sdc__text_fail(t, diag, SDC_ERR_UNSUPPORTED, "more than %d elements",
                              MAX_ELEMENTS);
    element *e = &h->elem[h->nelem];
    len = sdc__text_token(t, &tok);
    if (len == 0) return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "element without a name");
    copy_name(e->name, tok, len);
    long long count;
    sdc_status st = sdc__text_int(t, "element count", &count, diag);
    if (st) return st;
    if (count < 0)
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "negative element count");
    e->count = (size_t)count;
    e->nprops = 0;
    e->first_prop = h->nprops;
    if (strcmp(e->name, "vertex") == 0) {
        if (h->vertex_elem >= 0)
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "second vertex element");
        if (e->count > UINT32_MAX)
            return sdc__text_fail(t, diag, SDC_ERR_RANGE, "more than 2^32-1 vertices");
        h->vertex_elem = h->nelem;
    } else if (strcmp(e->name, "face") == 0) {
        if (h->face_elem >= 0)
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "second face element");
        h->face_elem = h->nelem;
    }
    h->nelem++;
    return SDC_OK;
}

/* The rest of a "property [list COUNT_TYPE] TYPE NAME" line, with the roles meshes need: the
 * vertex coordinates x, y, z and the face index list. */
static sdc_status header_property(sdc__text *t, header *h, sdc_diag *diag)
{
    const char *tok;
    size_t len;
    if (h->nelem == 0)
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "property before any element");
    if (h->nprops == MAX_PROPS)
        return sdc__text_fail(t, diag, SDC_ERR_UNSUPPORTED, "more than %d properties",
                              MAX_PROPS);
    int ei = h->nelem - 1;
    prop *p = &h->props[h->nprops];
    memset(p, 0, sizeof *p);
    len = sdc__text_token(t, &tok);
    if (tok_eq(tok, len, "list")) {
        len = sdc__text_token(t, &tok);
        p->count_type = parse_type(tok, len);
        if (!is_int_type(p->count_type))
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                  "list count type must be an integer type");
        len = sdc__text_token(t, &tok);
    }
    p->type = parse_type(tok, len);
    if (p->type == T_NONE)
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "unknown property type");
    len = sdc__text_token(t, &tok);
    if (len == 0) return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "property without a name");
    copy_name(p->name, tok, len);
    int is_list = p->count_type != T_NONE;
    if (ei == h->vertex_elem) {
        int role = strcmp(p->name, "x") == 0   ? ROLE_X
                   : strcmp(p->name, "y") == 0 ? ROLE_Y
                   : strcmp(p->name, "z") == 0 ? ROLE_Z
                                               : ROLE_NONE;
        if (role && is_list)
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                  "vertex coordinate %s is a list", p->name);
        for (int k = 0; role && k < h->elem[ei].nprops; k++)
            if (h->props[h->elem[ei].first_prop + k].role == role)
                return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                      "vertex property %s declared twice", p->name);
        p->role = role;
    } else if (ei == h->face_elem && is_list &&
               (strcmp(p->name, "vertex_indices") == 0 ||
                strcmp(p->name, "vertex_index") == 0)) {
        int have = 0;
        for (int k = 0; k < h->elem[ei].nprops; k++)
            have |= h->props[h->elem[ei].first_prop + k].role == ROLE_INDICES;
        if (!have) { /* a second one is skipped */
            if (!is_int_type(p->type))
                return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                      "face indices must have an integer type");
            p->role = ROLE_INDICES;
        }
    }
    h->nprops++;
    h->elem[ei].nprops++;
    return SDC_OK;
}

/* After end_header: a vertex element with vertices has x, y and z; a face element with faces
 * has an index list. */
static sdc_status header_roles(sdc__text *t, const header *h, sdc_diag *diag)
{
    if (h->vertex_elem >= 0 && h->elem[h->vertex_elem].count > 0) {
        int have[4] = { 0 };
        const element *e = &h->elem[h->vertex_elem];
        for (int k = 0; k < e->nprops; k++) have[h->props[e->first_prop + k].role & 3] = 1;
        if (!have[ROLE_X] || !have[ROLE_Y] || !have[ROLE_Z])
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "vertex element lacks x, y or z");
    }
    if (h->face_elem >= 0 && h->elem[h->face_elem].count > 0) {
        const element *e = &h->elem[h->face_elem];
        int have = 0;
        for (int k = 0; k < e->nprops; k++) have |= h->props[e->first_prop + k].role == ROLE_INDICES;
        if (!have)
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                  "face element has no vertex_indices list");
    }
    return SDC_OK;
}

static sdc_status parse_header(sdc__text *t, header *h, sdc_diag *diag)
{
    const char *tok;
    size_t len;
    h->nelem = h->nprops = 0;
    h->vertex_elem = h->face_elem = -1;
    len = sdc__text_token(t, &tok);
    if (!tok_eq(tok, len, "ply") || sdc__text_token(t, &tok) != 0 || t->p == t->end)
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "not a PLY file (no \"ply\" line)");
    sdc__text_next_line(t);
    int have_format = 0;
    for (;;) {
        if (t->p == t->end)
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "header has no end_header line");
        len = sdc__text_token(t, &tok);
        if (len == 0 || tok_eq(tok, len, "comment") || tok_eq(tok, len, "obj_info")) {
            sdc__text_next_line(t);
            continue;
        }
        sdc_status st = SDC_OK;
        if (tok_eq(tok, len, "format")) {
            if (have_format)
                return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "second format line in header");
            st = header_format(t, h, diag);
            have_format = 1;
        } else if (!have_format) {
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "format line missing after \"ply\"");
        } else if (tok_eq(tok, len, "element")) {
            st = header_element(t, h, diag);
        } else if (tok_eq(tok, len, "property")) {
            st = header_property(t, h, diag);
        } else if (tok_eq(tok, len, "end_header")) {
            if (sdc__text_token(t, &tok) != 0)
                return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "text after end_header");
            if (t->p < t->end) { /* at the '\n' */
                t->p++;
                t->line++;
            }
            break;
        } else {
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "unknown header keyword");
        }
        if (st) return st;
        if (sdc__text_token(t, &tok) != 0)
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "unexpected text at end of line");
        sdc__text_next_line(t);
    }
    return header_roles(t, h, diag);
}

/* Minimum size of one row: in bytes for binary, in tokens for ascii. */
static size_t min_row(const header *h, const element *e, int ascii)
{
    size_t n = 0;
    for (int k = 0; k < e->nprops; k++) {
        const prop *p = &h->props[e->first_prop + k];
        size_t unit = ascii ? 1 : type_size[p->type];
        if (p->count_type == T_NONE) n += unit;
        else n += (ascii ? 1 : type_size[p->count_type]) + (p->role == ROLE_INDICES ? 3 * unit : 0);
    }
    return n;
}

static uint64_t load(const unsigned char *p, int n, int be)
{
    uint64_t v = 0;
    if (be)
        for (int i = 0; i < n; i++) v = v << 8 | p[i];
    else
        for (int i = n - 1; i >= 0; i--) v = v << 8 | p[i];
    return v;
}

static int64_t as_int(uint64_t b, ptype t)
{
    switch (t) {
    case T_I8: return (int64_t)(b & 0xff) - ((b & 0x80) ? 0x100 : 0);
    case T_U8: return (int64_t)(b & 0xff);
    case T_I16: return (int64_t)(b & 0xffff) - ((b & 0x8000) ? 0x10000 : 0);
    case T_U16: return (int64_t)(b & 0xffff);
    case T_I32: return (int64_t)(b & 0xffffffff) - ((b & 0x80000000u) ? 0x100000000ll : 0);
    case T_U32: return (int64_t)(b & 0xffffffff);
    default: return 0;
    }
}

static double as_double(uint64_t b, ptype t)
{
    if (t == T_F32) return sdc__f32_bits((uint32_t)b);
    if (t == T_F64) {
        union { uint64_t u; double d; } c;
        c.u = b;
        return c.d;
    }
    return (double)as_int(b, t);
}

/* Stores a coordinate, refusing values that are not finite floats. */
static int to_float(double d, float *out)
{
    if (!(fabs(d) <= FLT_MAX)) return 0; /* also NaN */
    *out = (float)d;
    return 1;
}

typedef struct body {
    const unsigned char *base, *p, *end;
    uint32_t *poly;
    size_t poly_cap;
} body;

#define BFAIL(st_, ...) \
    sdc__fail(diag, st_, 0, (long long)(b->p - b->base), __VA_ARGS__)

static sdc_status read_binary(const header *h, body *b, sdc_mesh *m, sdc_diag *diag)
{
    int be = h->format == FMT_BE;
    size_t nv = h->vertex_elem >= 0 ? h->elem[h->vertex_elem].count : 0;
    for (int ei = 0; ei < h->nelem; ei++) {
        const element *e = &h->elem[ei];
        const prop *props = &h->props[e->first_prop];
        if (e->nprops == 0) continue; /* rows of nothing: no bytes to skip */
        for (size_t r = 0; r < e->count; r++) {
            float xyz[3] = { 0, 0, 0 };
            for (int k = 0; k < e->nprops; k++) {
                const prop *p = &props[k];
                size_t sz = type_size[p->type];
                if (p->count_type == T_NONE) {
                    if ((size_t)(b->end - b->p) < sz)
                        return BFAIL(SDC_ERR_FORMAT, "truncated: %s %zu of %zu ends early",
                                     e->name, r, e->count);
                    if (p->role) {
                        double d = as_double(load(b->p, (int)sz, be), p->type);
                        if (!to_float(d, &xyz[p->role - ROLE_X]))
                            return BFAIL(SDC_ERR_NUMERIC,
                                         "vertex %zu has a non-finite or out-of-range %s", r,
                                         p->name);
                    }
                    b->p += sz;
                    continue;
                }
                size_t csz = type_size[p->count_type];
                if ((size_t)(b->end - b->p) < csz)
                    return BFAIL(SDC_ERR_FORMAT, "truncated: %s %zu of %zu ends early", e->name,
                                 r, e->count);
                int64_t n = as_int(load(b->p, (int)csz, be), p->count_type);
                if (n < 0) return BFAIL(SDC_ERR_FORMAT, "negative list length in %s %zu", e->name, r);
                b->p += csz;
                size_t bytes;
                if (!sdc__mul_ok((size_t)n, sz, &bytes) || bytes > (size_t)(b->end - b->p))
                    return BFAIL(SDC_ERR_FORMAT, "truncated: list of %lld in %s %zu",
                                 (long long)n, e->name, r);
                if (p->role != ROLE_INDICES) {
                    b->p += bytes;
                    continue;
                }
                if (n < 3)
                    return BFAIL(SDC_ERR_FORMAT, "face %zu has %lld vertices (at least 3 needed)",
                                 r, (long long)n);
                if (!sdc__poly_reserve(&b->poly, &b->poly_cap, (size_t)n))
                    return BFAIL(SDC_ERR_NOMEM, "out of memory");
                for (int64_t i = 0; i < n; i++) {
                    int64_t v = as_int(load(b->p, (int)sz, be), p->type);
                    if (v < 0 || (uint64_t)v >= nv)
                        return BFAIL(SDC_ERR_FORMAT,
                                     "face %zu uses vertex %lld, out of range (%zu vertices)", r,
                                     (long long)v, nv);
                    b->poly[i] = (uint32_t)v;
                    b->p += sz;
                }
                if (sdc__mesh_push_fan(m, b->poly, (size_t)n))
                    return BFAIL(SDC_ERR_NOMEM, "out of memory");
            }
            if (ei == h->vertex_elem) memcpy(m->verts + 3 * r, xyz, sizeof xyz);
        }
    }
    return SDC_OK;
}

static sdc_status ascii_token(sdc__text *t, const char **tok, size_t *len, const element *e,
                              size_t r, sdc_diag *diag)
{
    if (!sdc__text_skip_space(t))
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "truncated: %s %zu of %zu ends early",
                              e->name, r, e->count);
    *len = sdc__text_token(t, tok);
    return SDC_OK;
}

static sdc_status read_ascii(const header *h, sdc__text *t, body *b, sdc_mesh *m, sdc_diag *diag)
{
    size_t nv = h->vertex_elem >= 0 ? h->elem[h->vertex_elem].count : 0;
    const char *tok;
    size_t len = 0; /* set by ascii_token; initialised for gcc's -Wmaybe-uninitialized */
    sdc_status st;
    for (int ei = 0; ei < h->nelem; ei++) {
        const element *e = &h->elem[ei];
        const prop *props = &h->props[e->first_prop];
        if (e->nprops == 0) continue; /* rows of nothing: no bytes to skip */
        for (size_t r = 0; r < e->count; r++) {
            float xyz[3] = { 0, 0, 0 };
            for (int k = 0; k < e->nprops; k++) {
                const prop *p = &props[k];
                if ((st = ascii_token(t, &tok, &len, e, r, diag))) return st;
                if (p->count_type == T_NONE) {
                    if (p->role) {
                        st = sdc__parse_float(t, tok, len, "vertex coordinate",
                                              &xyz[p->role - ROLE_X], diag);
                        if (st) return st;
                    }
                    continue;
                }
                long long n;
                if ((st = sdc__parse_int(t, tok, len, "list length", &n, diag))) return st;
                if (n < 0) return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "negative list length");
                /* Each item takes at least two bytes (itself and a separator). */
                if ((unsigned long long)n > (size_t)(t->end - t->p) / 2 + 1)
                    return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                          "truncated: list of %lld items", n);
                if (p->role == ROLE_INDICES) {
                    if (n < 3)
                        return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                              "face with %lld vertices (at least 3 needed)", n);
                    if (!sdc__poly_reserve(&b->poly, &b->poly_cap, (size_t)n))
                        return sdc__text_fail(t, diag, SDC_ERR_NOMEM, "out of memory");
                }
                for (long long i = 0; i < n; i++) {
                    if ((st = ascii_token(t, &tok, &len, e, r, diag))) return st;
                    if (p->role != ROLE_INDICES) continue;
                    long long v;
                    if ((st = sdc__parse_int(t, tok, len, "face vertex index", &v, diag)))
                        return st;
                    if (v < 0 || (unsigned long long)v >= nv)
                        return sdc__text_fail(t, diag, SDC_ERR_FORMAT,
                                              "face vertex index %lld is out of range (%zu "
                                              "vertices)", v, nv);
                    b->poly[i] = (uint32_t)v;
                }
                if (p->role == ROLE_INDICES && sdc__mesh_push_fan(m, b->poly, (size_t)n))
                    return sdc__text_fail(t, diag, SDC_ERR_NOMEM, "out of memory");
            }
            if (ei == h->vertex_elem) memcpy(m->verts + 3 * r, xyz, sizeof xyz);
        }
    }
    return SDC_OK;
}

sdc_status sdc_mesh_read_ply_mem(sdc_mesh *out, const void *data, size_t size, sdc_diag *diag)
{
    sdc_status st = sdc__mesh_read_begin(out, data, size, diag);
    if (st) return st;
    header *h = malloc(sizeof *h);
    if (!h) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    sdc_mesh m = { 0 };
    body b = { data, NULL, (const unsigned char *)data + size, NULL, 0 };
    sdc__text t;
    sdc__text_init(&t, data, size, 0, 0);
    st = parse_header(&t, h, diag);
    if (st) goto done;
    b.p = (const unsigned char *)t.p;

    /* Declared sizes against the bytes that follow, before allocating. */
    int ascii = h->format == FMT_ASCII;
    size_t left = (size_t)(b.end - b.p), need = 0;
    for (int ei = 0; ei < h->nelem; ei++) {
        size_t row = min_row(h, &h->elem[ei], ascii), bytes;
        if (!sdc__mul_ok(row, h->elem[ei].count, &bytes) || !sdc__add_ok(need, bytes, &need)) {
            need = SIZE_MAX;
            break;
        }
    }
    /* ascii: each token is at least one byte plus a separator (but the last). */
    if (ascii && need != SIZE_MAX) need = need > left / 2 + 1 ? SIZE_MAX : 0;
    if (need > left) {
        st = sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(b.p - b.base),
                       "header declares more data than the %zu bytes after it can hold", left);
        goto done;
    }
    size_t nv = h->vertex_elem >= 0 ? h->elem[h->vertex_elem].count : 0;
    size_t nf = h->face_elem >= 0 ? h->elem[h->face_elem].count : 0;
    if (sdc_mesh_reserve(&m, nv, nf)) {
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    m.nv = nv;
    st = ascii ? read_ascii(h, &t, &b, &m, diag) : read_binary(h, &b, &m, diag);
done:
    free(h);
    free(b.poly);
    return sdc__mesh_read_end(st, &m, out);
}

sdc_status sdc_mesh_write_ply_sink(const sdc_mesh *m, sdc_sink *sink)
{
    sdc_status st;
    /* int32 indices: at most 2^31 vertices */
    sdc__out *o = sdc__mesh_write_open(m, sink, (size_t)INT32_MAX + 1, SIZE_MAX, &st);
    if (!o) return st;
    sdc__out_str(o, "ply\nformat binary_little_endian 1.0\ncomment written by sdc\nelement vertex ");
    sdc__out_uint(o, m->nv);
    sdc__out_str(o, "\nproperty float x\nproperty float y\nproperty float z\nelement face ");
    sdc__out_uint(o, m->nt);
    sdc__out_str(o, "\nproperty list uchar int vertex_indices\nend_header\n");
    for (size_t i = 0; i < m->nv && o->st == SDC_OK; i++)
        for (int a = 0; a < 3; a++) sdc__out_f32le(o, m->verts[3 * i + a]);
    for (size_t i = 0; i < m->nt && o->st == SDC_OK; i++) {
        unsigned char rec[13];
        rec[0] = 3;
        for (int a = 0; a < 3; a++) {
            uint32_t v = m->tris[3 * i + a];
            for (int k = 0; k < 4; k++) rec[1 + 4 * a + k] = (unsigned char)(v >> (8 * k));
        }
        sdc__out_bytes(o, rec, sizeof rec);
    }
    return sdc__out_close(o);
}
