/* Mesh file formats: the shared corpus against its MANIFEST, round trips through every writer,
 * hand-written odd inputs, error diagnostics, truncation and corruption sweeps, topology. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "sdc/sdc.h"
#include "support/check.h"

static const sdc_mesh_format all_formats[4] = { SDC_MESH_FORMAT_OBJ, SDC_MESH_FORMAT_PLY,
                                                SDC_MESH_FORMAT_STL, SDC_MESH_FORMAT_OFF };
static const char *format_name[5] = { "unknown", "obj", "ply", "stl", "off" };

/* Reads from an exact-size heap copy, so ASan flags any read past the end. */
static sdc_status read_exact(sdc_mesh *m, sdc_mesh_format fmt, const void *data, size_t n,
                             sdc_diag *d)
{
    void *copy = malloc(n ? n : 1);
    if (n) memcpy(copy, data, n);
    sdc_status st = sdc_mesh_read_mem(m, fmt, copy, n, d);
    free(copy);
    return st;
}

static sdc_status read_text(sdc_mesh *m, sdc_mesh_format fmt, const char *s, sdc_diag *d)
{
    return read_exact(m, fmt, s, strlen(s), d);
}

static int valid_mesh(const sdc_mesh *m)
{
    for (size_t i = 0; i < 3 * m->nt; i++)
        if (m->tris[i] >= m->nv) return 0;
    for (size_t i = 0; i < 3 * m->nv; i++)
        if (!isfinite(m->verts[i])) return 0;
    return 1;
}

static int same_mesh(const sdc_mesh *a, const sdc_mesh *b)
{
    if (a->nv != b->nv || a->nt != b->nt) return 0;
    if (a->nv && memcmp(a->verts, b->verts, a->nv * 3 * sizeof(float)) != 0) return 0;
    if (a->nt && memcmp(a->tris, b->tris, a->nt * 3 * sizeof(uint32_t)) != 0) return 0;
    return 1;
}

/* Same triangles corner by corner, by position (bitwise), whatever the vertex numbering. */
static int same_geometry(const sdc_mesh *a, const sdc_mesh *b)
{
    if (a->nt != b->nt) return 0;
    for (size_t i = 0; i < 3 * a->nt; i++)
        if (memcmp(a->verts + 3 * (size_t)a->tris[i], b->verts + 3 * (size_t)b->tris[i],
                   3 * sizeof(float)) != 0)
            return 0;
    return 1;
}

static sdc_status write_mem(const sdc_mesh *m, sdc_mesh_format fmt, sdc_membuf *buf)
{
    memset(buf, 0, sizeof *buf);
    sdc_sink s = sdc_membuf_sink(buf);
    return sdc_mesh_write_sink(m, fmt, &s);
}

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 16);
}

/* ---- the shared corpus ----------------------------------------------------------------- */

static int split_tabs(char *line, char **cols, int max)
{
    int n = 0;
    char *p = line;
    while (n < max) {
        cols[n++] = p;
        char *t = strchr(p, '\t');
        if (!t) break;
        *t = 0;
        p = t + 1;
    }
    return n;
}

static void test_shared_corpus(void)
{
    const char *mp = check_shared_path("data/meshes/MANIFEST.tsv");
    CHECKF(mp != NULL, "shared mesh data not found");
    if (!mp) return;
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", mp);
    *strrchr(dir, '/') = 0;
    FILE *f = fopen(mp, "r");
    CHECK(f != NULL);
    if (!f) return;
    char line[8192];
    char *cols[64];
    int c_file = -1, c_tris = -1, c_wt = -1, c_verts = -1, c_comp = -1, c_euler = -1;
    int rows = 0;
    if (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        int n = split_tabs(line, cols, 64);
        for (int i = 0; i < n; i++) {
            if (!strcmp(cols[i], "file")) c_file = i;
            if (!strcmp(cols[i], "triangles")) c_tris = i;
            if (!strcmp(cols[i], "watertight")) c_wt = i;
            if (!strcmp(cols[i], "vertices")) c_verts = i;
            if (!strcmp(cols[i], "components")) c_comp = i;
            if (!strcmp(cols[i], "euler_char")) c_euler = i;
        }
    }
    CHECK(c_file >= 0 && c_tris >= 0 && c_wt >= 0 && c_verts >= 0 && c_comp >= 0 && c_euler >= 0);
    while (c_file >= 0 && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        if (!line[0]) continue;
        int n = split_tabs(line, cols, 64);
        if (n <= c_file || n <= c_tris || n <= c_wt || n <= c_verts || n <= c_comp || n <= c_euler) {
            CHECKF(0, "short MANIFEST row: %s", line);
            continue;
        }
        rows++;
        char path[8192];
        snprintf(path, sizeof path, "%s/%s", dir, cols[c_file]);
        sdc_mesh m;
        sdc_diag d = { { 0 }, 0, 0 };
        sdc_status st = sdc_mesh_read(&m, path, &d);
        CHECKF(st == SDC_OK, "%s: %s", cols[c_file], d.msg);
        if (st) continue;
        size_t want_t = strtoull(cols[c_tris], NULL, 10), want_v = strtoull(cols[c_verts], NULL, 10);
        size_t want_c = strtoull(cols[c_comp], NULL, 10);
        long long want_e = strtoll(cols[c_euler], NULL, 10);
        sdc_mesh_topology top;
        CHECK(sdc_mesh_topology_compute(&m, &top) == SDC_OK);
        CHECKF(m.nt == want_t, "%s: %zu triangles, MANIFEST %zu", cols[c_file], m.nt, want_t);
        CHECKF(m.nv == want_v, "%s: %zu vertices, MANIFEST %zu", cols[c_file], m.nv, want_v);
        CHECKF(top.components == want_c, "%s: %zu components, MANIFEST %zu", cols[c_file],
               top.components, want_c);
        CHECKF(top.euler == want_e, "%s: euler %lld, MANIFEST %lld", cols[c_file], top.euler,
               want_e);
        int watertight = top.boundary_edges == 0 && top.nonmanifold_edges == 0;
        CHECKF(watertight == (strcmp(cols[c_wt], "yes") == 0),
               "%s: boundary %zu nonmanifold %zu, MANIFEST watertight=%s", cols[c_file],
               top.boundary_edges, top.nonmanifold_edges, cols[c_wt]);
        CHECK(valid_mesh(&m));
        /* The same bytes through the _mem reader, from an exact-size copy, format sniffed. */
        unsigned char *data;
        size_t size;
        CHECK(sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, &d) == SDC_OK);
        sdc_mesh m2;
        CHECK(sdc_mesh_format_from_content(data, size) == sdc_mesh_format_from_path(path));
        CHECK(read_exact(&m2, SDC_MESH_FORMAT_UNKNOWN, data, size, &d) == SDC_OK);
        CHECK(same_mesh(&m, &m2));
        free(data);
        sdc_mesh_free(&m2);
        /* Every writer round-trips the corpus mesh. */
        for (int k = 0; k < 4; k++) {
            sdc_membuf buf;
            CHECK(write_mem(&m, all_formats[k], &buf) == SDC_OK);
            CHECK(read_exact(&m2, all_formats[k], buf.data, buf.size, &d) == SDC_OK);
            if (all_formats[k] == SDC_MESH_FORMAT_STL)
                CHECKF(same_geometry(&m, &m2), "%s via stl", cols[c_file]);
            else
                CHECKF(same_mesh(&m, &m2), "%s via %s", cols[c_file], format_name[all_formats[k]]);
            sdc_mesh_free(&m2);
            sdc_membuf_free(&buf);
        }
        sdc_mesh_free(&m);
    }
    fclose(f);
    CHECKF(rows >= 20, "only %d MANIFEST rows", rows);
}

/* ---- round trips ----------------------------------------------------------------------- */

/* A random mesh whose vertices are all distinct, all referenced, and first referenced in
 * order (so STL's welding reproduces it exactly), with awkward float values. */
static void random_mesh(sdc_mesh *m, size_t nv, size_t nt)
{
    memset(m, 0, sizeof *m);
    for (size_t i = 0; i < nv; i++) {
        float v[3];
        for (int a = 0; a < 3; a++) {
            uint32_t bits;
            float f;
            do {
                bits = rnd() ^ (rnd() << 16);
                f = 0;
                memcpy(&f, &bits, 4);
            } while (!isfinite(f));
            switch (rnd() % 4) {
            case 0: f = (float)(rnd() % 2001) / 1000.0f - 1.0f; break; /* "short" decimals */
            case 1: f = (float)((double)rnd() / 4294967296.0); break;
            default: break; /* any finite bit pattern: subnormals, 1e38, ... */
            }
            v[a] = f;
        }
        v[0] = (float)i; /* distinct positions */
        sdc_mesh_push_vertex(m, v[0], v[1], v[2]);
    }
    size_t next = 0;
    for (size_t t = 0; t < nt; t++) {
        uint32_t f[3];
        for (int k = 0; k < 3; k++) f[k] = next < nv ? (uint32_t)next++ : rnd() % (uint32_t)nv;
        sdc_mesh_push_triangle(m, f[0], f[1], f[2]);
    }
}

static void test_round_trips(void)
{
    sdc_mesh m;
    random_mesh(&m, 300, 400);
    m.verts[4] = -0.0f; /* the sign of zero survives text too */
    for (int k = 0; k < 4; k++) {
        sdc_membuf buf;
        sdc_mesh r;
        sdc_diag d = { { 0 }, 0, 0 };
        CHECK(write_mem(&m, all_formats[k], &buf) == SDC_OK);
        CHECK(sdc_mesh_format_from_content(buf.data, buf.size) == all_formats[k]);
        CHECKF(read_exact(&r, all_formats[k], buf.data, buf.size, &d) == SDC_OK, "%s: %s",
               format_name[all_formats[k]], d.msg);
        CHECKF(same_mesh(&m, &r), "%s", format_name[all_formats[k]]);
        sdc_mesh_free(&r);
        sdc_membuf_free(&buf);
    }
    /* Files by path: atomic write, extension picks the format, read back. */
    char dir[] = "/tmp/sdc-meshio-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    for (int k = 0; k < 4; k++) {
        char path[256];
        snprintf(path, sizeof path, "%s/m.%s", dir, format_name[all_formats[k]]);
        sdc_diag d = { { 0 }, 0, 0 };
        CHECK(sdc_mesh_write(&m, path, &d) == SDC_OK);
        sdc_mesh r;
        CHECK(sdc_mesh_read(&r, path, &d) == SDC_OK);
        CHECK(same_mesh(&m, &r));
        sdc_mesh_free(&r);
        /* A file without extension: format from content. */
        char bare[300];
        snprintf(bare, sizeof bare, "%s/bare", dir);
        CHECK(rename(path, bare) == 0);
        CHECK(sdc_mesh_read(&r, bare, &d) == SDC_OK);
        CHECK(same_mesh(&m, &r));
        sdc_mesh_free(&r);
        unlink(bare);
    }
    char bad[300];
    snprintf(bad, sizeof bad, "%s/m.xyz", dir);
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_mesh_write(&m, bad, &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, ".obj") && strstr(d.msg, ".ply") && strstr(d.msg, ".stl") &&
          strstr(d.msg, ".off"));
    CHECK(access(bad, F_OK) != 0);
    /* Writers refuse invalid meshes before writing a byte (or creating the file). */
    for (int bug = 0; bug < 2; bug++) {
        sdc_mesh b;
        random_mesh(&b, 10, 10);
        if (bug == 0) b.tris[5] = 10;
        else b.verts[7] = NAN;
        for (int k = 0; k < 4; k++) {
            sdc_membuf buf;
            CHECK(write_mem(&b, all_formats[k], &buf) == SDC_ERR_INVALID);
            CHECK(buf.size == 0);
            sdc_membuf_free(&buf);
            char path[256];
            snprintf(path, sizeof path, "%s/bad.%s", dir, format_name[all_formats[k]]);
            CHECK(sdc_mesh_write(&b, path, &d) == SDC_ERR_INVALID);
            CHECK(strstr(d.msg, path) != NULL);
            CHECK(access(path, F_OK) != 0);
        }
        CHECK(sdc_mesh_validate(&b, &d) == SDC_ERR_INVALID);
        sdc_mesh_free(&b);
    }
    CHECK(rmdir(dir) == 0);
    /* An empty mesh round-trips too. */
    sdc_mesh e = { 0 };
    for (int k = 0; k < 4; k++) {
        sdc_membuf buf;
        sdc_mesh r;
        CHECK(write_mem(&e, all_formats[k], &buf) == SDC_OK);
        CHECK(read_exact(&r, all_formats[k], buf.data, buf.size, &d) == SDC_OK);
        CHECK(r.nv == 0 && r.nt == 0);
        sdc_mesh_free(&r);
        sdc_membuf_free(&buf);
    }
    sdc_mesh_free(&m);
}

/* ---- hand-written odd inputs ----------------------------------------------------------- */

static const float quad_tet_verts[] = { 1, 2, 0.5f, 3, 4, 0, 5, 6, 1, 7, 8, 2 };

static void check_mesh(const sdc_mesh *m, size_t nv, const float *v, size_t nt, const uint32_t *t,
                       const char *what)
{
    CHECKF(m->nv == nv && m->nt == nt, "%s: %zu/%zu vertices, %zu/%zu triangles", what, m->nv,
           nv, m->nt, nt);
    if (m->nv != nv || m->nt != nt) return;
    if (v) CHECKF(memcmp(m->verts, v, nv * 3 * sizeof(float)) == 0, "%s: vertices", what);
    if (t) CHECKF(memcmp(m->tris, t, nt * 3 * sizeof(uint32_t)) == 0, "%s: triangles", what);
}

static const char ply_ascii_odd[] =
    "ply\r\n"
    "format ascii 1.0\n"
    "comment properties in an odd order, an edge element, a face property before the list\n"
    "element vertex 4\n"
    "property float nx\n"
    "property double z\n"
    "property uchar red\n"
    "property float x\n"
    "property int y\n"
    "element edge 2\n"
    "property int vertex1\n"
    "property int vertex2\n"
    "element face 2\n"
    "property uchar intensity\n"
    "property list uchar int vertex_indices\n"
    "property list int float texcoord\n"
    "end_header\n"
    "0 0.5 255 1 2\n"
    "1 0 0 3 4\n"
    "0 1 7 5 6\n"
    "0 2 1 7 8\n"
    "0 1\n"
    "2 3\n"
    "9 3 0 1 2 0\n"
    "9 4 0 1 2 3 2 0.5 0.5\n";

static void test_ply_ascii_odd(void)
{
    sdc_mesh m;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECKF(read_text(&m, SDC_MESH_FORMAT_PLY, ply_ascii_odd, &d) == SDC_OK, "%s", d.msg);
    const uint32_t t[] = { 0, 1, 2, 0, 1, 2, 0, 2, 3 };
    check_mesh(&m, 4, quad_tet_verts, 3, t, "ascii ply");
    sdc_mesh_free(&m);
    /* Faces before vertices, vertex_index spelling. */
    const char *s = "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar uint vertex_index\n"
                    "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                    "end_header\n3 2 1 0\n0 0 0\n1 0 0\n0 1 0\n";
    CHECKF(read_text(&m, SDC_MESH_FORMAT_PLY, s, &d) == SDC_OK, "%s", d.msg);
    const uint32_t t2[] = { 2, 1, 0 };
    check_mesh(&m, 3, NULL, 1, t2, "faces first");
    sdc_mesh_free(&m);
    /* Point cloud: no faces. */
    s = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n1 2 3\n";
    CHECK(read_text(&m, SDC_MESH_FORMAT_PLY, s, &d) == SDC_OK && m.nv == 1 && m.nt == 0);
    sdc_mesh_free(&m);
    /* Errors. */
    const char *bad[] = {
        "ply\nformat ascii 2.0\nend_header\n",
        "ply\nformat xml 1.0\nend_header\n",
        "ply\nelement vertex 1\nformat ascii 1.0\nend_header\n",
        "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\n",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n0 0 0\n0 0 0\n3 0 1 3\n",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list float int vertex_indices\nend_header\n",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n1 nan 3\n",
        "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n1 2 3\n",
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        sdc_status st = read_text(&m, SDC_MESH_FORMAT_PLY, bad[i], &d);
        CHECKF(st != SDC_OK, "bad ply %zu accepted", i);
        CHECK(m.nv == 0 && m.verts == NULL);
    }
}

enum { P_I8, P_U8, P_I16, P_U16, P_I32, P_U32, P_F32, P_F64 };
static const char *ptype_name[] = { "char", "uchar", "short", "ushort", "int", "uint", "float", "double" };
static const char *ptype_alias[] = { "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64" };
static const int ptype_size[] = { 1, 1, 2, 2, 4, 4, 4, 8 };

static void put(sdc_membuf *b, int type, double v, int be)
{
    unsigned char raw[8];
    uint64_t bits = 0;
    switch (type) {
    case P_F32: { float f = (float)v; uint32_t u; memcpy(&u, &f, 4); bits = u; break; }
    case P_F64: memcpy(&bits, &v, 8); break;
    default: bits = (uint64_t)(int64_t)v; break;
    }
    int n = ptype_size[type];
    for (int i = 0; i < n; i++) raw[be ? n - 1 - i : i] = (unsigned char)(bits >> (8 * i));
    sdc_sink s = sdc_membuf_sink(b);
    s.write(s.ctx, raw, (size_t)n);
}

static void puts_buf(sdc_membuf *b, const char *s)
{
    sdc_sink k = sdc_membuf_sink(b);
    k.write(k.ctx, s, strlen(s));
}

/* A binary PLY: 4 vertices (extra properties around x y z of type ct), a "material" element in
 * between, a face element with a quad and a triangle, list types lt/it. */
static void make_binary_ply(sdc_membuf *b, int be, int ct, int lt, int it, int alias)
{
    const char **names = alias ? ptype_alias : ptype_name;
    char h[2048];
    snprintf(h, sizeof h,
             "ply\nformat %s 1.0\ncomment odd binary\nelement vertex 4\nproperty %s z\n"
             "property uchar red\nproperty %s y\nproperty list uchar short junk\nproperty %s x\n"
             "element material 2\nproperty double shininess\nproperty list int uchar name\n"
             "element face 2\nproperty %s flags\nproperty list %s %s vertex_indices\nend_header\n",
             be ? "binary_big_endian" : "binary_little_endian", names[ct], names[ct], names[ct],
             names[it], names[lt], names[it]);
    memset(b, 0, sizeof *b);
    puts_buf(b, h);
    for (int i = 0; i < 4; i++) {
        const float *v = quad_tet_verts + 3 * i;
        put(b, ct, v[2], be);
        put(b, P_U8, 200, be);
        put(b, ct, v[1], be);
        put(b, P_U8, 2, be);
        put(b, P_I16, -1, be);
        put(b, P_I16, 7, be);
        put(b, ct, v[0], be);
    }
    for (int i = 0; i < 2; i++) {
        put(b, P_F64, 0.5, be);
        put(b, P_I32, 3, be);
        for (int k = 0; k < 3; k++) put(b, P_U8, 'a' + k, be);
    }
    put(b, it, 1, be);
    put(b, lt, 4, be);
    for (int k = 0; k < 4; k++) put(b, it, k, be);
    put(b, it, 0, be);
    put(b, lt, 3, be);
    put(b, it, 3, be);
    put(b, it, 2, be);
    put(b, it, 1, be);
}

static void test_ply_binary_odd(void)
{
    const uint32_t t[] = { 0, 1, 2, 0, 2, 3, 3, 2, 1 };
    const int combos[][5] = {
        /* be, coord type, list count type, index type, alias names */
        { 0, P_F32, P_U8, P_I32, 0 },  { 1, P_F64, P_U16, P_U32, 0 }, { 1, P_F32, P_U8, P_U8, 1 },
        { 0, P_F64, P_I8, P_U16, 1 },  { 1, P_I16, P_I16, P_I16, 0 }, { 0, P_I32, P_U32, P_I8, 0 },
        { 0, P_U8, P_I32, P_U32, 1 },  { 1, P_F32, P_U8, P_I32, 1 },
    };
    for (size_t c = 0; c < sizeof combos / sizeof *combos; c++) {
        const int *k = combos[c];
        sdc_membuf b;
        make_binary_ply(&b, k[0], k[1], k[2], k[3], k[4]);
        sdc_mesh m;
        sdc_diag d = { { 0 }, 0, 0 };
        CHECKF(read_exact(&m, SDC_MESH_FORMAT_UNKNOWN, b.data, b.size, &d) == SDC_OK,
               "combo %zu: %s", c, d.msg);
        char what[32];
        snprintf(what, sizeof what, "binary ply combo %zu", c);
        /* Integer coordinate types cannot hold 0.5: compare against the truncated values. */
        float v[12];
        for (int i = 0; i < 12; i++)
            v[i] = (k[1] == P_F32 || k[1] == P_F64) ? quad_tet_verts[i] : (float)(int)quad_tet_verts[i];
        check_mesh(&m, 4, v, 3, t, what);
        sdc_mesh_free(&m);
        /* Every truncation fails cleanly (the file has no slack at its end). */
        for (size_t n = 0; n < b.size; n++) {
            sdc_status st = read_exact(&m, SDC_MESH_FORMAT_PLY, b.data, n, &d);
            CHECKF(st != SDC_OK || valid_mesh(&m), "combo %zu truncated to %zu", c, n);
            sdc_mesh_free(&m);
        }
        sdc_membuf_free(&b);
    }
    /* A declared count that cannot fit the remaining bytes fails before allocating. */
    const char *h = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
                    "property double x\nproperty double y\nproperty double z\nend_header\n";
    sdc_mesh m;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(read_text(&m, SDC_MESH_FORMAT_PLY, h, &d) == SDC_ERR_FORMAT);
    h = "ply\nformat binary_big_endian 1.0\nelement face 3000000000000000000\n"
        "property list uchar int vertex_indices\nend_header\n";
    CHECK(read_text(&m, SDC_MESH_FORMAT_PLY, h, &d) == SDC_ERR_FORMAT);
    h = "ply\nformat binary_little_endian 1.0\nelement vertex 5000000000\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n";
    CHECK(read_text(&m, SDC_MESH_FORMAT_PLY, h, &d) == SDC_ERR_RANGE);
    /* An element without properties but a huge count takes no bytes: no loop over it. */
    h = "ply\nformat binary_little_endian 1.0\nelement nothing 4000000000000000000\nend_header\n";
    CHECK(read_text(&m, SDC_MESH_FORMAT_PLY, h, &d) == SDC_OK && m.nv == 0);
    sdc_mesh_free(&m);
}

static const char obj_odd[] =
    "# comment\n"
    "mtllib x.mtl\n"
    "o thing\n"
    "v 0 0 0\n"
    "v 1 0 0\n"
    "v 1 1 0 1.0\n"
    "v 0 1 0 # colourless\n"
    "vt 0 0\n"
    "vn 0 0 1\n"
    "vp 0.5\n"
    "g grp\n"
    "usemtl m\n"
    "s off\n"
    "f 1/1/1 2/1/1 3/1/1 4/1/1\n"
    "f -4//1 -3//1 -2//1\r\n"
    "v 0 0 1\r\n"
    "f 1/1 2/1 3/1 4/1 5/1\n"
    "l 1 2\n"
    "p 1\n"
    "curv 0 1 2\n"
    "f 1 2 \\\n"
    "  5\n"
    "\n"
    "f 1 2 -1";

static void test_obj_odd(void)
{
    sdc_mesh m;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECKF(read_text(&m, SDC_MESH_FORMAT_OBJ, obj_odd, &d) == SDC_OK, "%s", d.msg);
    const float v[] = { 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1 };
    const uint32_t t[] = { 0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 1, 4, 0, 1, 4 };
    check_mesh(&m, 5, v, 8, t, "obj");
    sdc_mesh_free(&m);
    /* Faces may come before the vertices they use. */
    CHECK(read_text(&m, SDC_MESH_FORMAT_OBJ, "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", &d) == SDC_OK);
    CHECK(m.nt == 1 && m.nv == 3);
    sdc_mesh_free(&m);
    /* Errors carry the line. */
    struct { const char *s; sdc_status st; long line; } bad[] = {
        { "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", SDC_ERR_FORMAT, 4 },
        { "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\nf 1 2 3\n", SDC_ERR_FORMAT, 5 },
        { "v 0 0 0\nv 1 0 0\nf 1 2 -3\n", SDC_ERR_FORMAT, 3 },
        { "v 0 0 0\nv 1 0 nan\n", SDC_ERR_NUMERIC, 2 },
        { "v 0 0 0\nv 1 0 1e39\n", SDC_ERR_NUMERIC, 2 },
        { "# x\nv 0 0 0x\n", SDC_ERR_FORMAT, 2 },
        { "v 0 0\n", SDC_ERR_FORMAT, 1 },
        { "v 0 0 0\nv 0 0 0\nf 1 2\n", SDC_ERR_FORMAT, 3 },
        { "v 0 0 0\nf 1 1 a\n", SDC_ERR_FORMAT, 2 },
        { "v 0 0 0\nf 1 1 /1\n", SDC_ERR_FORMAT, 2 },
        { "v 0 0 0\nf 1 1 99999999999999999999999\n", SDC_ERR_FORMAT, 2 },
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        d.line = -1;
        sdc_status st = read_text(&m, SDC_MESH_FORMAT_OBJ, bad[i].s, &d);
        CHECKF(st == bad[i].st && d.line == bad[i].line, "bad obj %zu: status %d line %ld: %s", i,
               (int)st, d.line, d.msg);
        char want[32];
        snprintf(want, sizeof want, "line %ld", bad[i].line);
        CHECKF(strstr(d.msg, want) != NULL, "bad obj %zu: '%s'", i, d.msg);
        CHECK(m.nv == 0 && m.verts == NULL);
    }
    /* Binary or empty content is a format error, as in every other reader, not an empty mesh
     * read from unknown records (issue 16). A file of comments only is a valid empty OBJ: it
     * is what the writer makes of an empty mesh. */
    static const struct { const char *s; size_t n; long line; long long offset; const char *sub; }
    notext[] = {
        { "", 0, 1, 0, "empty" },
        { " \r\n\t\n", 5, 3, 5, "empty" },
        { "v 0 0 0\n\0\0\0\0", 12, 2, 8, "0x00" },
        { "\x7f" "ELF\x02\x01\x01", 7, 1, 0, "0x7f" },
        { "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n\x1b[0m\n", 37, 5, 32, "0x1b" },
        { "# comment\n\x01", 11, 2, 10, "binary" },
    };
    for (size_t i = 0; i < sizeof notext / sizeof *notext; i++) {
        d.line = -1;
        sdc_status st = read_exact(&m, SDC_MESH_FORMAT_OBJ, notext[i].s, notext[i].n, &d);
        CHECKF(st == SDC_ERR_FORMAT && d.line == notext[i].line && d.offset == notext[i].offset &&
                   strstr(d.msg, notext[i].sub) && strncmp(d.msg, "line ", 5) == 0,
               "not text %zu: status %d line %ld offset %lld: %s", i, (int)st, d.line, d.offset,
               d.msg);
        CHECK(m.nv == 0 && m.nt == 0 && m.verts == NULL);
    }
    CHECK(read_text(&m, SDC_MESH_FORMAT_OBJ, "# nothing here\n", &d) == SDC_OK && m.nv == 0);
    sdc_mesh_free(&m);
    /* UTF-8 in comments and names is text. */
    CHECK(read_text(&m, SDC_MESH_FORMAT_OBJ, "# caf\xc3\xa9\ng \xc3\xa9t\xc3\xa9\nv 0 0 0\n", &d) ==
          SDC_OK && m.nv == 1);
    sdc_mesh_free(&m);
    /* The path front end names the file and the line. */
    char path[] = "/tmp/sdc-bad-XXXXXX";
    int fd = mkstemp(path);
    CHECK(fd >= 0);
    CHECK(write(fd, bad[1].s, strlen(bad[1].s)) == (ssize_t)strlen(bad[1].s));
    close(fd);
    char named[64];
    snprintf(named, sizeof named, "%s.obj", path);
    CHECK(rename(path, named) == 0);
    CHECK(sdc_mesh_read(&m, named, &d) == SDC_ERR_FORMAT);
    CHECKF(strncmp(d.msg, named, strlen(named)) == 0 && strstr(d.msg, ": line 5: "), "'%s'", d.msg);
    unlink(named);
}

static void test_stl_odd(void)
{
    /* Binary STL whose header starts with "solid". */
    sdc_mesh m;
    random_mesh(&m, 50, 60);
    sdc_membuf b;
    CHECK(write_mem(&m, SDC_MESH_FORMAT_STL, &b) == SDC_OK);
    CHECK(b.size == 84 + 50 * 60);
    memcpy(b.data, "solid binary-in-disguise", 24);
    sdc_mesh r;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_mesh_format_from_content(b.data, b.size) == SDC_MESH_FORMAT_STL);
    CHECKF(read_exact(&r, SDC_MESH_FORMAT_STL, b.data, b.size, &d) == SDC_OK, "%s", d.msg);
    CHECK(same_mesh(&m, &r));
    sdc_mesh_free(&r);
    /* Truncated, it is still recognised as binary (NUL bytes) and fails. */
    CHECK(read_exact(&r, SDC_MESH_FORMAT_STL, b.data, b.size - 7, &d) == SDC_ERR_FORMAT);
    /* Normals written are unit length and outward for counter-clockwise triangles. */
    sdc_mesh tri = { 0 };
    sdc_mesh_push_vertex(&tri, 0, 0, 0);
    sdc_mesh_push_vertex(&tri, 2, 0, 0);
    sdc_mesh_push_vertex(&tri, 0, 2, 0);
    sdc_mesh_push_triangle(&tri, 0, 1, 2);
    sdc_mesh_push_triangle(&tri, 0, 0, 1); /* degenerate: zero normal */
    sdc_membuf_free(&b);
    CHECK(write_mem(&tri, SDC_MESH_FORMAT_STL, &b) == SDC_OK);
    float n[3];
    memcpy(n, b.data + 84, 12);
    CHECK(n[0] == 0 && n[1] == 0 && n[2] == 1);
    memcpy(n, b.data + 134, 12);
    CHECK(n[0] == 0 && n[1] == 0 && n[2] == 0);
    CHECK(strncmp((const char *)b.data, "solid", 5) != 0);
    sdc_mesh_free(&tri);
    sdc_membuf_free(&b);
    sdc_mesh_free(&m);
    /* Ascii: two facets sharing an edge weld to 4 vertices; upper case; -0 == +0; a quad
     * facet; two solids. */
    const char *s = "solid one\n"
                    "  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n"
                    "      vertex 1 1 0\n    endloop\n  endfacet\n"
                    "  FACET NORMAL 0 0 1\n    OUTER LOOP\n      VERTEX -0 0 0\n      VERTEX 1 1 0\n"
                    "      VERTEX 0 1 0\n    ENDLOOP\n  ENDFACET\n"
                    "endsolid one\r\n"
                    "solid\nfacet normal nan 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                    "vertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid";
    CHECKF(read_text(&r, SDC_MESH_FORMAT_UNKNOWN, s, &d) == SDC_OK, "%s", d.msg);
    const float v[] = { 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0 };
    const uint32_t t[] = { 0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 3 };
    check_mesh(&r, 4, v, 4, t, "ascii stl");
    sdc_mesh_free(&r);
    const char *bad[] = {
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\n"
        "endsolid\n",
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 inf 0\n"
        "endloop\nendfacet\nendsolid\n",
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 0 0\n"
        "endloop\nendfacet\n",
        "solid x\nfacet 0 0 1\n",
        "",
        "solid",
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++)
        CHECKF(read_text(&r, SDC_MESH_FORMAT_STL, bad[i], &d) != SDC_OK, "bad stl %zu", i);
}

static void test_off_odd(void)
{
    const char *s = "# leading comment\n"
                    "COFF\n"
                    "# counts follow\n"
                    "4 2 0\n"
                    "1 2 0.5 255 0 0 255\n"
                    "3 4 0 255 0 0 255 # trailing\n"
                    "5 6 1 0 255 0 255\n"
                    "\n"
                    "7 8 2 0 0 255 255\n"
                    "4 0 1 2 3 255 255 255\n"
                    "3 3 2 1\n";
    sdc_mesh m;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECKF(read_text(&m, SDC_MESH_FORMAT_UNKNOWN, s, &d) == SDC_OK, "%s", d.msg);
    const uint32_t t[] = { 0, 1, 2, 0, 2, 3, 3, 2, 1 };
    check_mesh(&m, 4, quad_tet_verts, 3, t, "coff");
    sdc_mesh_free(&m);
    s = "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2";
    CHECK(read_text(&m, SDC_MESH_FORMAT_OFF, s, &d) == SDC_OK && m.nv == 3 && m.nt == 1);
    sdc_mesh_free(&m);
    s = "NOFF\n3 1\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n";
    CHECK(read_text(&m, SDC_MESH_FORMAT_OFF, s, &d) == SDC_OK && m.nv == 3 && m.nt == 1);
    sdc_mesh_free(&m);
    struct { const char *s; sdc_status st; } bad[] = {
        { "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", SDC_ERR_FORMAT },
        { "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", SDC_ERR_FORMAT },
        { "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 inf\n3 0 1 2\n", SDC_ERR_NUMERIC },
        { "OFF\n1000000 1 0\n0 0 0\n", SDC_ERR_FORMAT },
        { "OFF\n-1 1 0\n", SDC_ERR_FORMAT },
        { "4OFF\n1 0 0\n0 0 0 0\n", SDC_ERR_UNSUPPORTED },
        { "OFF BINARY\n", SDC_ERR_UNSUPPORTED },
        { "OFX\n3 1 0\n", SDC_ERR_FORMAT },
        { "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", SDC_ERR_FORMAT },
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        sdc_status st = read_text(&m, SDC_MESH_FORMAT_OFF, bad[i].s, &d);
        CHECKF(st == bad[i].st && d.line > 0, "bad off %zu: %d %s", i, (int)st, d.msg);
    }
}

/* ---- truncation and corruption sweeps -------------------------------------------------- */

static void sweep(const unsigned char *data, size_t size, sdc_mesh_format fmt, const char *what,
                  int corruptions)
{
    sdc_mesh m;
    sdc_diag d;
    for (size_t n = 0; n <= size; n++) {
        sdc_status st = read_exact(&m, fmt, data, n, &d);
        CHECKF(st != SDC_OK || valid_mesh(&m), "%s truncated to %zu", what, n);
        if (st) CHECK(m.nv == 0 && m.nt == 0 && m.verts == NULL && m.tris == NULL);
        sdc_mesh_free(&m);
        /* Also with the format left to sniffing. */
        st = read_exact(&m, SDC_MESH_FORMAT_UNKNOWN, data, n, &d);
        CHECK(st != SDC_OK || valid_mesh(&m));
        sdc_mesh_free(&m);
    }
    unsigned char *copy = malloc(size);
    for (int c = 0; c < corruptions; c++) {
        memcpy(copy, data, size);
        int flips = 1 + (int)(rnd() % 4);
        for (int k = 0; k < flips; k++) {
            size_t at = rnd() % size;
            switch (rnd() % 4) {
            case 0: copy[at] = (unsigned char)rnd(); break;
            case 1: copy[at] ^= (unsigned char)(1u << (rnd() % 8)); break;
            case 2: copy[at] = "0123456789-.e \n/#"[rnd() % 17]; break;
            default: copy[at] = 0xff; break;
            }
        }
        size_t n = rnd() % 8 == 0 ? rnd() % (size + 1) : size;
        sdc_status st = read_exact(&m, fmt, copy, n, &d);
        CHECKF(st != SDC_OK || valid_mesh(&m), "%s corruption %d", what, c);
        sdc_mesh_free(&m);
    }
    free(copy);
}

static void test_truncation_and_corruption(void)
{
    sdc_mesh m;
    random_mesh(&m, 12, 16);
    for (int k = 0; k < 4; k++) {
        sdc_membuf b;
        CHECK(write_mem(&m, all_formats[k], &b) == SDC_OK);
        sweep(b.data, b.size, all_formats[k], format_name[all_formats[k]], 1500);
        sdc_membuf_free(&b);
    }
    sdc_mesh_free(&m);
    sweep((const unsigned char *)ply_ascii_odd, strlen(ply_ascii_odd), SDC_MESH_FORMAT_PLY,
          "ascii ply", 1000);
    sweep((const unsigned char *)obj_odd, strlen(obj_odd), SDC_MESH_FORMAT_OBJ, "odd obj", 1000);
    const char *stl = "solid one\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                      "vertex 1 1 0\nendloop\nendfacet\nendsolid one\n";
    sweep((const unsigned char *)stl, strlen(stl), SDC_MESH_FORMAT_STL, "ascii stl", 1000);
    const char *off = "COFF\n# c\n3 1 0\n0 0 0 1 1 1\n1 0 0\n0 1 0\n3 0 1 2 9 9 9\n";
    sweep((const unsigned char *)off, strlen(off), SDC_MESH_FORMAT_OFF, "coff", 1000);
    sdc_membuf b;
    make_binary_ply(&b, 1, P_F64, P_U16, P_U32, 0);
    sweep(b.data, b.size, SDC_MESH_FORMAT_PLY, "big-endian ply", 1500);
    sdc_membuf_free(&b);
}

/* ---- topology -------------------------------------------------------------------------- */

static void cube(sdc_mesh *m, int faces)
{
    memset(m, 0, sizeof *m);
    for (int i = 0; i < 8; i++) sdc_mesh_push_vertex(m, (float)(i & 1), (float)(i >> 1 & 1), (float)(i >> 2));
    /* Two counter-clockwise (outward) triangles per face. */
    static const uint32_t q[6][4] = { { 0, 2, 3, 1 }, { 4, 5, 7, 6 }, { 0, 1, 5, 4 },
                                      { 2, 6, 7, 3 }, { 0, 4, 6, 2 }, { 1, 3, 7, 5 } };
    for (int f = 0; f < faces; f++) {
        sdc_mesh_push_triangle(m, q[f][0], q[f][1], q[f][2]);
        sdc_mesh_push_triangle(m, q[f][0], q[f][2], q[f][3]);
    }
}

static void test_topology(void)
{
    sdc_mesh m;
    sdc_mesh_topology t;
    cube(&m, 6);
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
    CHECK(t.edges == 18 && t.boundary_edges == 0 && t.nonmanifold_edges == 0 &&
          t.misoriented_edges == 0 && t.components == 1 && t.euler == 2 &&
          t.referenced_vertices == 8 && t.degenerate_triangles == 0);
    /* Flip one triangle: its 3 edges are now traversed twice in the same direction. */
    uint32_t tmp = m.tris[1];
    m.tris[1] = m.tris[2];
    m.tris[2] = tmp;
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
    CHECK(t.misoriented_edges == 3 && t.boundary_edges == 0 && t.euler == 2);
    sdc_mesh_free(&m);
    /* Missing face: a square hole, 4 boundary edges, a disc (euler 1). */
    cube(&m, 5);
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
    CHECK(t.boundary_edges == 4 && t.nonmanifold_edges == 0 && t.misoriented_edges == 0 &&
          t.euler == 1 && t.components == 1);
    /* A fin on the closed cube: an extra triangle on edge (0,1) makes it non-manifold. */
    sdc_mesh_free(&m);
    cube(&m, 6);
    sdc_mesh_push_vertex(&m, 0.5f, -1, -1);
    sdc_mesh_push_triangle(&m, 0, 1, 8);
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
    CHECK(t.nonmanifold_edges == 1 && t.boundary_edges == 2 && t.components == 1);
    /* A separate degenerate triangle and an unreferenced vertex. */
    sdc_mesh_push_vertex(&m, 9, 9, 9);
    sdc_mesh_push_vertex(&m, 8, 8, 8);
    sdc_mesh_push_vertex(&m, 7, 7, 7);
    sdc_mesh_push_triangle(&m, 9, 9, 10);
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
    CHECK(t.degenerate_triangles == 1 && t.components == 2 && t.referenced_vertices == 11);
    m.tris[0] = 99;
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_ERR_INVALID);
    sdc_mesh_free(&m);
    sdc_mesh e = { 0 };
    CHECK(sdc_mesh_topology_compute(&e, &t) == SDC_OK && t.edges == 0 && t.components == 0);
}

static void test_format_helpers(void)
{
    CHECK(sdc_mesh_format_from_path("a/b.OBJ") == SDC_MESH_FORMAT_OBJ);
    CHECK(sdc_mesh_format_from_path("x.ply") == SDC_MESH_FORMAT_PLY);
    CHECK(sdc_mesh_format_from_path("x.Stl") == SDC_MESH_FORMAT_STL);
    CHECK(sdc_mesh_format_from_path("x.off") == SDC_MESH_FORMAT_OFF);
    CHECK(sdc_mesh_format_from_path("x.obj/y") == SDC_MESH_FORMAT_UNKNOWN);
    CHECK(sdc_mesh_format_from_path("x") == SDC_MESH_FORMAT_UNKNOWN);
    CHECK(sdc_mesh_format_from_content("ply\nformat", 10) == SDC_MESH_FORMAT_PLY);
    CHECK(sdc_mesh_format_from_content("  solid x\n", 10) == SDC_MESH_FORMAT_STL);
    CHECK(sdc_mesh_format_from_content("# c\nOFF\n", 8) == SDC_MESH_FORMAT_OFF);
    CHECK(sdc_mesh_format_from_content("# c\nv 1 2 3\n", 12) == SDC_MESH_FORMAT_OBJ);
    CHECK(sdc_mesh_format_from_content("hello", 5) == SDC_MESH_FORMAT_UNKNOWN);
    CHECK(sdc_mesh_format_from_content("", 0) == SDC_MESH_FORMAT_UNKNOWN);
    sdc_mesh m;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_mesh_read_mem(&m, SDC_MESH_FORMAT_UNKNOWN, "hello", 5, &d) == SDC_ERR_FORMAT);
    CHECK(sdc_mesh_read(&m, "/nonexistent/x.obj", &d) == SDC_ERR_IO);
    CHECK(strstr(d.msg, "/nonexistent/x.obj") != NULL);
}

int main(void)
{
    RUN(test_format_helpers);
    RUN(test_shared_corpus);
    RUN(test_round_trips);
    RUN(test_ply_ascii_odd);
    RUN(test_ply_binary_odd);
    RUN(test_obj_odd);
    RUN(test_stl_odd);
    RUN(test_off_odd);
    RUN(test_truncation_and_corruption);
    RUN(test_topology);
    return check_report();
}
