/* STL, ascii and binary.
 *
 * Binary: an 80-byte header, a little-endian uint32 triangle count n, then n 50-byte records
 * (normal, 3 vertices as float32 xyz, a uint16 attribute). Ascii: "solid NAME", then facets
 * "facet normal nx ny nz / outer loop / vertex x y z (3 or more) / endloop / endfacet",
 * "endsolid [NAME]"; several solids may follow each other; keywords are case-insensitive.
 * The two are told apart by content: a file whose size is exactly 84 + 50 n is binary even if
 * its header starts with "solid" (many exporters write that), as is one whose first bytes hold
 * a NUL or other binary bytes. Normals in the file are ignored.
 *
 * STL stores every triangle's corners separately: the reader welds them by exact position
 * (src/mesh/weld.c: bitwise, except that -0 and +0 are the same position), numbering vertices
 * in order of first occurrence. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

static sdc_status read_binary(sdc_mesh *m, const unsigned char *d, size_t size, sdc_diag *diag)
{
    if (size < 84)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "truncated binary STL: %zu bytes, the header alone is 84", size);
    uint64_t n = sdc__le32(d + 80);
    if (84 + 50 * n > size)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "truncated binary STL: %llu triangles need %llu bytes, the file has %zu",
                         (unsigned long long)n, (unsigned long long)(84 + 50 * n), size);
    /* Trailing bytes after the last record are ignored (some exporters pad). A closed
     * mesh has about n/2 vertices. */
    sdc__welder w;
    if (!sdc__welder_init(&w, (size_t)n / 2) || sdc_mesh_reserve(m, (size_t)n / 2 + 16, (size_t)n)) {
        free(w.table);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    }
    for (size_t t = 0; t < n; t++) {
        const unsigned char *r = d + 84 + 50 * t + 12;
        uint32_t *tri = m->tris + 3 * t;
        for (int c = 0; c < 3; c++) {
            float p[3];
            for (int k = 0; k < 3; k++) {
                p[k] = sdc__f32_bits(sdc__le32(r + 12 * c + 4 * k));
                if (!isfinite(p[k])) {
                    free(w.table);
                    return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)(r + 12 * c + 4 * k - d),
                                     "triangle %zu has a non-finite vertex coordinate", t);
                }
            }
            if (!sdc__welder_add(&w, m, p, &tri[c])) {
                free(w.table);
                return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
            }
        }
    }
    m->nt = (size_t)n;
    free(w.table);
    return SDC_OK;
}

typedef struct fbuf {
    float *p;
    size_t n, cap; /* floats */
} fbuf;

static int fbuf_push(fbuf *b, const float *v, size_t n)
{
    if (n > b->cap - b->n) {
        size_t cap = b->cap ? b->cap : 1024;
        while (cap - b->n < n) {
            if (cap > SIZE_MAX / 2 / sizeof(float)) return 0;
            cap *= 2;
        }
        float *q = realloc(b->p, cap * sizeof *q);
        if (!q) return 0;
        b->p = q;
        b->cap = cap;
    }
    memcpy(b->p + b->n, v, n * sizeof *v);
    b->n += n;
    return 1;
}

static size_t next_tok(sdc__text *t, const char **tok)
{
    if (!sdc__text_skip_space(t)) {
        *tok = t->p;
        return 0;
    }
    return sdc__text_token(t, tok);
}

static sdc_status expect(sdc__text *t, const char *kw, sdc_diag *diag)
{
    const char *tok;
    size_t len = next_tok(t, &tok);
    if (!sdc__text_is(tok, len, kw))
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, len ? "expected '%s'" :
                              "unexpected end of file: expected '%s'", kw);
    return SDC_OK;
}

static sdc_status read_ascii(sdc_mesh *m, const void *data, size_t size, sdc_diag *diag)
{
    sdc__text t;
    sdc__text_init(&t, data, size, 0, 0);
    fbuf poly = { NULL, 0, 0 };
    uint32_t *ids = NULL;
    size_t ids_cap = 0;
    sdc__welder w;
    sdc_status st = SDC_OK;
    if (!sdc__welder_init(&w, size / 200)) /* an ascii facet takes about 250 bytes */
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    const char *tok;
    size_t len;
    int solids = 0;
    while ((len = next_tok(&t, &tok)) != 0) {
        if (!sdc__text_is(tok, len, "solid")) {
            st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                solids ? "expected 'solid' or the end of the file"
                                       : "not an STL file (no 'solid' line, wrong size for binary)");
            goto done;
        }
        solids++;
        sdc__text_next_line(&t); /* the solid's name */
        for (;;) {
            len = next_tok(&t, &tok);
            if (sdc__text_is(tok, len, "endsolid")) {
                sdc__text_next_line(&t);
                break;
            }
            if (!sdc__text_is(tok, len, "facet")) {
                st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                    len ? "expected 'facet' or 'endsolid'"
                                        : "unexpected end of file: expected 'endsolid'");
                goto done;
            }
            if ((st = expect(&t, "normal", diag))) goto done;
            for (int k = 0; k < 3; k++) /* the normal is recomputed by users; not validated */
                if (!next_tok(&t, &tok)) {
                    st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT, "unexpected end of file in normal");
                    goto done;
                }
            if ((st = expect(&t, "outer", diag)) || (st = expect(&t, "loop", diag))) goto done;
            poly.n = 0;
            for (;;) {
                len = next_tok(&t, &tok);
                if (sdc__text_is(tok, len, "endloop")) break;
                if (!sdc__text_is(tok, len, "vertex")) {
                    st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                        len ? "expected 'vertex' or 'endloop'"
                                            : "unexpected end of file: expected 'endloop'");
                    goto done;
                }
                float v[3];
                for (int k = 0; k < 3; k++) {
                    len = next_tok(&t, &tok);
                    if ((st = sdc__parse_float(&t, tok, len, "vertex coordinate", &v[k], diag)))
                        goto done;
                }
                if (!fbuf_push(&poly, v, 3)) goto nomem;
            }
            if ((st = expect(&t, "endfacet", diag))) goto done;
            size_t nc = poly.n / 3;
            if (nc < 3) {
                st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                    "facet with %zu vertices (at least 3 needed)", nc);
                goto done;
            }
            if (!sdc__poly_reserve(&ids, &ids_cap, nc)) goto nomem;
            for (size_t k = 0; k < nc; k++)
                if (!sdc__welder_add(&w, m, poly.p + 3 * k, &ids[k])) goto nomem;
            if (sdc__mesh_push_fan(m, ids, nc)) goto nomem;
        }
    }
    if (!solids) {
        st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT, "empty STL file");
        goto done;
    }
    goto done;
nomem:
    st = sdc__text_fail(&t, diag, SDC_ERR_NOMEM, "out of memory");
done:
    free(w.table);
    free(ids);
    free(poly.p);
    return st;
}

/* Text if it starts with "solid" and has no NUL or other control bytes (besides whitespace)
 * in its first 512 bytes after the 80-byte header region. */
static int looks_ascii(const unsigned char *d, size_t size)
{
    size_t i = 0;
    while (i < size && (d[i] == ' ' || d[i] == '\t' || d[i] == '\r' || d[i] == '\n')) i++;
    if (size - i < 5 || !sdc__text_is((const char *)d + i, 5, "solid")) return 0;
    size_t end = size < 592 ? size : 592;
    for (size_t k = i; k < end; k++)
        if (d[k] < 32 && d[k] != '\n' && d[k] != '\r' && d[k] != '\t' && d[k] != '\f' &&
            d[k] != '\v')
            return 0;
    return 1;
}

sdc_status sdc_mesh_read_stl_mem(sdc_mesh *out, const void *data, size_t size, sdc_diag *diag)
{
    sdc_status st = sdc__mesh_read_begin(out, data, size, diag);
    if (st) return st;
    const unsigned char *d = data;
    sdc_mesh m = { 0 };
    int binary;
    if (size >= 84 && 84 + 50 * (uint64_t)sdc__le32(d + 80) == size) binary = 1;
    else binary = !looks_ascii(d, size);
    st = binary ? read_binary(&m, d, size, diag) : read_ascii(&m, data, size, diag);
    return sdc__mesh_read_end(st, &m, out);
}

sdc_status sdc_mesh_write_stl_sink(const sdc_mesh *m, sdc_sink *sink)
{
    sdc_status st;
    /* a uint32 triangle count */
    sdc__out *o = sdc__mesh_write_open(m, sink, SIZE_MAX, UINT32_MAX, &st);
    if (!o) return st;
    /* The header must not start with "solid", or some readers take the file for ascii. */
    unsigned char header[80];
    memset(header, ' ', sizeof header);
    memcpy(header, "binary STL written by sdc", 25);
    sdc__out_bytes(o, header, sizeof header);
    sdc__out_u32le(o, (uint32_t)m->nt);
    for (size_t t = 0; t < m->nt && o->st == SDC_OK; t++) {
        const uint32_t *f = m->tris + 3 * t;
        const float *a = m->verts + 3 * (size_t)f[0], *b = m->verts + 3 * (size_t)f[1],
                    *c = m->verts + 3 * (size_t)f[2];
        /* Unit normal n = (b - a) x (c - a) / |...|, in double; zero when degenerate. */
        double u[3], v[3], n[3];
        for (int k = 0; k < 3; k++) {
            u[k] = (double)b[k] - a[k];
            v[k] = (double)c[k] - a[k];
        }
        n[0] = u[1] * v[2] - u[2] * v[1];
        n[1] = u[2] * v[0] - u[0] * v[2];
        n[2] = u[0] * v[1] - u[1] * v[0];
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        float nf[3] = { 0, 0, 0 };
        if (len > 0 && isfinite(len))
            for (int k = 0; k < 3; k++) nf[k] = (float)(n[k] / len);
        unsigned char rec[50];
        const float *src[4] = { nf, a, b, c };
        for (int q = 0; q < 4; q++)
            for (int k = 0; k < 3; k++) {
                uint32_t bits = sdc__bits_f32(src[q][k]);
                unsigned char *r = rec + 12 * q + 4 * k;
                r[0] = (unsigned char)bits;
                r[1] = (unsigned char)(bits >> 8);
                r[2] = (unsigned char)(bits >> 16);
                r[3] = (unsigned char)(bits >> 24);
            }
        rec[48] = rec[49] = 0;
        sdc__out_bytes(o, rec, sizeof rec);
    }
    return sdc__out_close(o);
}
