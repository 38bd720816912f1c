/* Mesh file front ends: format dispatch, content sniffing, path readers and atomic writers.
 * The helpers the format files share are in text_scan.c and mesh_io.c (mesh/mesh_io.h). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

/* ---- sniffing, dispatch ---------------------------------------------------------------- */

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
