/* sdc_mesh lifetime, growth, bounds and validation. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include "sdc/mesh.h"
#include "core/diag.h"

void sdc_mesh_free(sdc_mesh *m)
{
    if (!m) return;
    free(m->verts);
    free(m->tris);
    memset(m, 0, sizeof *m);
}

static sdc_status grow(void **p, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap) return SDC_OK;
    size_t c = *cap ? *cap : 64;
    while (c < need) c = c > (size_t)-1 / 2 ? need : c * 2;
    size_t bytes;
    if (!sdc__mul_ok(c, elem, &bytes)) return SDC_ERR_NOMEM;
    void *q = realloc(*p, bytes);
    if (!q) return SDC_ERR_NOMEM;
    *p = q;
    *cap = c;
    return SDC_OK;
}

sdc_status sdc_mesh_reserve(sdc_mesh *m, size_t nv, size_t nt)
{
    if (!m) return SDC_ERR_INVALID;
    void *v = m->verts, *t = m->tris;
    sdc_status st = grow(&v, &m->cap_v, nv, 3 * sizeof(float));
    m->verts = v;
    if (st) return st;
    st = grow(&t, &m->cap_t, nt, 3 * sizeof(uint32_t));
    m->tris = t;
    return st;
}

sdc_status sdc_mesh_push_vertex(sdc_mesh *m, float x, float y, float z)
{
    if (m->nv == m->cap_v) {
        sdc_status st = sdc_mesh_reserve(m, m->nv + 1, m->nt);
        if (st) return st;
    }
    float *p = m->verts + 3 * m->nv++;
    p[0] = x;
    p[1] = y;
    p[2] = z;
    return SDC_OK;
}

sdc_status sdc_mesh_push_triangle(sdc_mesh *m, uint32_t a, uint32_t b, uint32_t c)
{
    if (m->nt == m->cap_t) {
        sdc_status st = sdc_mesh_reserve(m, m->nv, m->nt + 1);
        if (st) return st;
    }
    uint32_t *p = m->tris + 3 * m->nt++;
    p[0] = a;
    p[1] = b;
    p[2] = c;
    return SDC_OK;
}

sdc_status sdc_mesh_bounds(const sdc_mesh *m, double lo[3], double hi[3])
{
    if (!m || m->nv == 0) return SDC_ERR_INVALID;
    for (int a = 0; a < 3; a++) lo[a] = hi[a] = m->verts[a];
    for (size_t i = 1; i < m->nv; i++)
        for (int a = 0; a < 3; a++) {
            double v = m->verts[3 * i + a];
            if (v < lo[a]) lo[a] = v;
            if (v > hi[a]) hi[a] = v;
        }
    return SDC_OK;
}

sdc_mesh_format sdc_mesh_format_from_path(const char *path)
{
    if (!path) return SDC_MESH_FORMAT_UNKNOWN;
    const char *dot = strrchr(path, '.');
    const char *slash = strrchr(path, '/');
    if (!dot || (slash && dot < slash)) return SDC_MESH_FORMAT_UNKNOWN;
    if (strcasecmp(dot, ".obj") == 0) return SDC_MESH_FORMAT_OBJ;
    if (strcasecmp(dot, ".ply") == 0) return SDC_MESH_FORMAT_PLY;
    if (strcasecmp(dot, ".stl") == 0) return SDC_MESH_FORMAT_STL;
    if (strcasecmp(dot, ".off") == 0) return SDC_MESH_FORMAT_OFF;
    return SDC_MESH_FORMAT_UNKNOWN;
}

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
