/* Geomview OFF (ascii).
 *
 * Reader: an optional header keyword [ST][C][N]OFF (4OFF, nOFF and "OFF BINARY" are
 * unsupported), then "nv nf [ne]" (on the keyword's line or a later one), nv vertex records
 * "x y z [colour or normal columns...]" and nf face records "n i1 .. in [colour...]" with
 * 0-based indices; polygons are fan-triangulated. '#' starts a comment anywhere. Extra columns
 * after the values a record needs are ignored up to the end of its line. The declared counts are
 * checked against the bytes left before anything is allocated. */
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

/* Next integer anywhere ahead (crossing newlines and comments). */
static sdc_status next_int(sdc__text *t, const char *what, long long *v, sdc_diag *diag)
{
    if (!sdc__text_skip_space(t))
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "unexpected end of file: missing %s", what);
    return sdc__text_int(t, what, v, diag);
}

static sdc_status next_float(sdc__text *t, const char *what, float *v, sdc_diag *diag)
{
    if (!sdc__text_skip_space(t))
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "unexpected end of file: missing %s", what);
    return sdc__text_float(t, what, v, diag);
}

sdc_status sdc_mesh_read_off_mem(sdc_mesh *out, const void *data, size_t size, sdc_diag *diag)
{
    sdc_status st = sdc__mesh_read_begin(out, data, size, diag);
    if (st) return st;
    sdc_mesh m = { 0 };
    uint32_t *poly = NULL;
    size_t poly_cap = 0;
    sdc__text t;
    sdc__text_init(&t, data, size, '#', 0);

    if (!sdc__text_skip_space(&t))
        return sdc__text_fail(&t, diag, SDC_ERR_FORMAT, "empty file: missing OFF header");
    const char *tok;
    const char *save = t.p;
    size_t len = sdc__text_token(&t, &tok);
    int keyword = len >= 3 && memcmp(tok + len - 3, "OFF", 3) == 0;
    if (keyword || (len > 0 && !(tok[0] >= '0' && tok[0] <= '9') && tok[0] != '-')) {
        /* [ST][C][N][4][n]OFF */
        size_t i = 0;
        if (i + 2 <= len && tok[0] == 'S' && tok[1] == 'T') i += 2;
        if (i < len && tok[i] == 'C') i++;
        if (i < len && tok[i] == 'N') i++;
        if (i < len && (tok[i] == '4' || tok[i] == 'n'))
            return sdc__text_fail(&t, diag, SDC_ERR_UNSUPPORTED,
                                  "4-D and n-D OFF files are not supported");
        if (!(len == i + 3 && memcmp(tok + i, "OFF", 3) == 0))
            return sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                  "missing OFF header (expected OFF, COFF, NOFF, ...)");
        const char *kw;
        size_t kwlen = sdc__text_token(&t, &kw);
        if (sdc__text_is(kw, kwlen, "BINARY"))
            return sdc__text_fail(&t, diag, SDC_ERR_UNSUPPORTED, "binary OFF is not supported");
        t.p = kw; /* a count on the header line */
    } else {
        t.p = save; /* no keyword: counts first (the keyword is optional) */
    }

    long long nv, nf;
    if ((st = next_int(&t, "vertex count", &nv, diag))) return st;
    if ((st = next_int(&t, "face count", &nf, diag))) return st;
    if (sdc__text_token(&t, &tok) && !(tok[0] >= '0' && tok[0] <= '9'))
        return sdc__text_fail(&t, diag, SDC_ERR_FORMAT, "malformed edge count");
    sdc__text_skip_rest(&t);
    if (nv < 0 || nf < 0)
        return sdc__text_fail(&t, diag, SDC_ERR_FORMAT, "negative vertex or face count");
    if ((unsigned long long)nv > UINT32_MAX)
        return sdc__text_fail(&t, diag, SDC_ERR_RANGE, "%lld vertices: more than 2^32-1", nv);
    /* Every value is a token of at least one byte followed or preceded by a separator: a vertex
     * takes >= 6 bytes, a face (count + 3 indices) >= 8, the last one one less. */
    size_t left = (size_t)(t.end - t.p), need_v, need_f, need;
    if (!sdc__mul_ok((size_t)nv, 6, &need_v) || (unsigned long long)nf > SIZE_MAX / 8 ||
        !sdc__mul_ok((size_t)nf, 8, &need_f) || !sdc__add_ok(need_v, need_f, &need) ||
        need > left + 1)
        return sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                              "header declares %lld vertices and %lld faces, more than the %zu "
                              "bytes left can hold", nv, nf, left);
    if (sdc_mesh_reserve(&m, (size_t)nv, (size_t)nf)) goto nomem;

    for (long long i = 0; i < nv; i++) {
        float xyz[3];
        for (int a = 0; a < 3; a++)
            if ((st = next_float(&t, "vertex coordinate", &xyz[a], diag))) goto done;
        sdc__text_skip_rest(&t); /* colours, normals, texture coordinates */
        sdc_mesh_push_vertex(&m, xyz[0], xyz[1], xyz[2]); /* reserved */
    }
    for (long long f = 0; f < nf; f++) {
        long long n;
        if ((st = next_int(&t, "face vertex count", &n, diag))) goto done;
        if (n < 3) {
            st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                "face with %lld vertices (at least 3 needed)", n);
            goto done;
        }
        if ((unsigned long long)n > (size_t)(t.end - t.p) / 2 + 1) {
            st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                "face with %lld vertices: more than the file holds", n);
            goto done;
        }
        if (!sdc__poly_reserve(&poly, &poly_cap, (size_t)n)) goto nomem;
        for (long long k = 0; k < n; k++) {
            long long v;
            if ((st = next_int(&t, "face vertex index", &v, diag))) goto done;
            if (v < 0 || v >= nv) {
                st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                    "face vertex index %lld is out of range (%lld vertices)", v,
                                    nv);
                goto done;
            }
            poly[k] = (uint32_t)v;
        }
        sdc__text_skip_rest(&t); /* face colour */
        if (sdc__mesh_push_fan(&m, poly, (size_t)n)) goto nomem;
    }
    goto done; /* st: SDC_OK */
nomem:
    st = sdc__text_fail(&t, diag, SDC_ERR_NOMEM, "out of memory");
done:
    free(poly);
    return sdc__mesh_read_end(st, &m, out);
}

sdc_status sdc_mesh_write_off_sink(const sdc_mesh *m, sdc_sink *sink)
{
    sdc_status st;
    sdc__out *o = sdc__mesh_write_open(m, sink, SIZE_MAX, SIZE_MAX, &st);
    if (!o) return st;
    sdc__out_str(o, "OFF\n");
    sdc__out_uint(o, m->nv);
    sdc__out_u8(o, ' ');
    sdc__out_uint(o, m->nt);
    sdc__out_str(o, " 0\n");
    sdc__out_text_records(o, m, "", "3 ", 0);
    return sdc__out_close(o);
}
