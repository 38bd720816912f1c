/* Wavefront OBJ: the geometry subset (v and f records).
 *
 * Reader: "v x y z [w|r g b]" (extra columns ignored); "f a b c ..." with each entry "i",
 * "i/t", "i//n" or "i/t/n"; indices are 1-based, negative ones relative to the vertices read so
 * far (-1 is the last). Polygons are fan-triangulated (a, b, c), (a, c, d), ... Every other
 * record (vt vn vp g o s usemtl mtllib l p, unknown ones) is ignored; '#' starts a comment; a
 * '\' before the newline continues the line; CRLF is accepted. A positive index may refer to a
 * vertex defined later in the file: indices are checked against the final vertex count, and
 * the error names the line with the largest offending index. Binary content (a NUL or another
 * control byte) and a file of blanks only are SDC_ERR_FORMAT; a file of comments only is a
 * valid empty mesh. */
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

/* OBJ is text: a C0 control byte other than tab, LF, VT, FF, CR (a NUL above all) or DEL means
 * binary data, which would otherwise read as unknown records, i.e. as an empty mesh. A file with
 * nothing but blanks holds no record and no comment: not an OBJ file either (the writer puts a
 * comment even in an empty mesh's file). Bytes >= 0x80 (UTF-8 in names and comments) pass. */
static sdc_status obj_check_text(const unsigned char *p, size_t size, sdc_diag *diag)
{
    long line = 1;
    int any = 0;
    for (size_t i = 0; i < size; i++) {
        unsigned char c = p[i];
        if (c == '\n') {
            line++;
        } else if ((c < 0x20 && c != '\t' && c != '\v' && c != '\f' && c != '\r') || c == 0x7f) {
            return sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)i,
                             "line %ld: byte 0x%02x at offset %zu: binary content, not a text "
                             "OBJ file", line, (unsigned)c, i);
        } else if (c != ' ' && c != '\t' && c != '\v' && c != '\f' && c != '\r') {
            any = 1;
        }
    }
    if (!any)
        return sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)size,
                         "line %ld: empty file: no OBJ records or comments", line);
    return SDC_OK;
}

sdc_status sdc_mesh_read_obj_mem(sdc_mesh *out, const void *data, size_t size, sdc_diag *diag)
{
    sdc_status st = sdc__mesh_read_begin(out, data, size, diag);
    if (st) return st;
    if ((st = obj_check_text(data, size, diag))) return st;
    sdc_mesh m = { 0 };
    sdc__text t;
    sdc__text_init(&t, data, size, '#', 1);
    uint32_t *poly = NULL;
    size_t poly_cap = 0;
    unsigned long long max_index = 0; /* largest positive (1-based) index seen */
    long max_line = 0;
    long long max_offset = -1;

    while (sdc__text_skip_space(&t)) {
        const char *tok;
        size_t len = sdc__text_token(&t, &tok);
        if (len == 1 && tok[0] == 'v') {
            float xyz[3];
            for (int a = 0; a < 3; a++) {
                st = sdc__text_float(&t, "vertex coordinate", &xyz[a], diag);
                if (st) goto done;
            }
            if (m.nv >= UINT32_MAX) {
                st = sdc__text_fail(&t, diag, SDC_ERR_RANGE, "more than 2^32-1 vertices");
                goto done;
            }
            st = sdc_mesh_push_vertex(&m, xyz[0], xyz[1], xyz[2]);
            if (st) goto nomem;
        } else if (len == 1 && tok[0] == 'f') {
            size_t n = 0;
            const char *e;
            size_t elen;
            while ((elen = sdc__text_token(&t, &e)) != 0) {
                size_t ilen = 0;
                while (ilen < elen && e[ilen] != '/') ilen++;
                long long i;
                st = sdc__parse_int(&t, e, ilen, "face vertex index", &i, diag);
                if (st) goto done;
                uint32_t v;
                if (i == 0) {
                    st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                        "face vertex index 0 is invalid (OBJ indices start at 1)");
                    goto done;
                } else if (i < 0) {
                    if ((unsigned long long)-i > m.nv) {
                        st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                            "relative face index %lld refers before the first "
                                            "vertex (%zu vertices so far)", i, m.nv);
                        goto done;
                    }
                    v = (uint32_t)(m.nv - (size_t)-i);
                } else {
                    if ((unsigned long long)i > UINT32_MAX) {
                        st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                            "face vertex index %lld is out of range", i);
                        goto done;
                    }
                    if ((unsigned long long)i > max_index) {
                        max_index = (unsigned long long)i;
                        max_line = t.line;
                        max_offset = (long long)(e - t.begin);
                    }
                    v = (uint32_t)(i - 1);
                }
                if (n == poly_cap &&
                    !sdc__poly_reserve(&poly, &poly_cap, poly_cap ? 2 * poly_cap : 16))
                    goto nomem;
                poly[n++] = v;
            }
            if (n < 3) {
                st = sdc__text_fail(&t, diag, SDC_ERR_FORMAT,
                                    "face with %zu vertices (at least 3 needed)", n);
                goto done;
            }
            if (sdc__mesh_push_fan(&m, poly, n)) goto nomem;
        }
        sdc__text_skip_rest(&t);
    }
    if (max_index > m.nv)
        st = sdc__fail(diag, SDC_ERR_FORMAT, max_line, max_offset,
                       "line %ld: face vertex index %llu is out of range (%zu vertices)", max_line,
                       max_index, m.nv);
    goto done; /* st: SDC_OK unless the index check failed */
nomem:
    st = sdc__text_fail(&t, diag, SDC_ERR_NOMEM, "out of memory");
done:
    free(poly);
    return sdc__mesh_read_end(st, &m, out);
}

sdc_status sdc_mesh_write_obj_sink(const sdc_mesh *m, sdc_sink *sink)
{
    sdc_status st;
    sdc__out *o = sdc__mesh_write_open(m, sink, SIZE_MAX, SIZE_MAX, &st);
    if (!o) return st;
    sdc__out_str(o, "# written by sdc: ");
    sdc__out_uint(o, m->nv);
    sdc__out_str(o, " vertices, ");
    sdc__out_uint(o, m->nt);
    sdc__out_str(o, " triangles\n");
    sdc__out_text_records(o, m, "v ", "f ", 1);
    return sdc__out_close(o);
}
