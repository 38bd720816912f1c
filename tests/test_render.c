/* Tests of the renderer (sdc/render.h): coverage of one triangle, the z-buffer, face tints and
 * flags, no cracks on a closed mesh, the wireframe, determinism across thread counts, argument
 * errors, text and grid layout, and the PNG encoder (chunks, CRCs, and a small decoder of the
 * fixed-Huffman zlib stream, filters and palette, compared with the pixels). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "sdc/sdc.h"
#include "support/check.h"
#include "support/fixtures.h"

static char g_dir[256];

/* ---- helpers ---------------------------------------------------------------------------- */

static void push_tri(sdc_mesh *m, double ax, double ay, double az, double bx, double by,
                     double bz, double cx, double cy, double cz)
{
    uint32_t b = (uint32_t)m->nv;
    CHECK(sdc_mesh_push_vertex(m, (float)ax, (float)ay, (float)az) == SDC_OK);
    CHECK(sdc_mesh_push_vertex(m, (float)bx, (float)by, (float)bz) == SDC_OK);
    CHECK(sdc_mesh_push_vertex(m, (float)cx, (float)cy, (float)cz) == SDC_OK);
    CHECK(sdc_mesh_push_triangle(m, b, b + 1, b + 2) == SDC_OK);
}

/* Front view (camera on +z, looking down -z, y up) of the box [-1,1]^2 x [-1,1] filling a
 * w x w frame: world (x, y) is pixel ((x + 1) w / 2, (1 - y) w / 2). */
static void front_view(sdc_render_options *o, int w)
{
    sdc_render_options_init(o);
    o->width = o->height = w;
    o->ss = 1;
    o->azimuth = o->elevation = 0;
    o->margin = 0;
    o->fit_bounds = 1;
    for (int a = 0; a < 3; a++) {
        o->lo[a] = -1;
        o->hi[a] = 1;
    }
}

static const unsigned char *pixel(const unsigned char *rgb, int w, int x, int y)
{
    return rgb + ((size_t)y * (size_t)w + (size_t)x) * 3;
}

static int is_colour(const unsigned char *p, const unsigned char c[3])
{
    return p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
}

static sdc_mesh icosphere_mesh(int level)
{
    double *v, ctr[3] = { 0.1, -0.2, 0.3 };
    uint32_t *t;
    size_t nv, nt;
    fixture_icosphere(level, 0.8, ctr, &v, &nv, &t, &nt);
    sdc_mesh m = { 0 };
    for (size_t i = 0; i < nv; i++)
        sdc_mesh_push_vertex(&m, (float)v[3 * i], (float)v[3 * i + 1], (float)v[3 * i + 2]);
    for (size_t i = 0; i < nt; i++)
        sdc_mesh_push_triangle(&m, t[3 * i], t[3 * i + 1], t[3 * i + 2]);
    free(v);
    free(t);
    return m;
}

/* ---- rasterisation ---------------------------------------------------------------------- */

static void test_single_triangle(void)
{
    enum { W = 16 };
    sdc_render_options o;
    front_view(&o, W);
    sdc_mesh m = { 0 };
    /* the lower-left half of the frame, counter-clockwise seen from +z */
    push_tri(&m, -1, -1, 0, 1, -1, 0, -1, 1, 0);
    unsigned char rgb[W * W * 3];
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_OK);
    /* Pixel (i, j) has its centre at x + y = (i - j) / 8: covered when i < j, free when i > j;
     * the centres on the diagonal lie exactly on the edge and go one way for all of them. */
    int wrong = 0, diag_covered = 0;
    unsigned char fg[3] = { 0, 0, 0 };
    int have_fg = 0;
    for (int j = 0; j < W; j++)
        for (int i = 0; i < W; i++) {
            const unsigned char *p = pixel(rgb, W, i, j);
            int bg = is_colour(p, o.background);
            if (i < j && bg) wrong++;
            if (i > j && !bg) wrong++;
            if (i == j) diag_covered += !bg;
            if (!bg && !have_fg) memcpy(fg, p, 3), have_fg = 1;
            if (!bg && !is_colour(p, fg)) wrong++; /* flat shading: one colour */
        }
    CHECKF(wrong == 0, "%d pixels wrong", wrong);
    CHECK(diag_covered == 0 || diag_covered == W);
    /* facing the headlight: the front colour nearly at full intensity, grey not blue */
    CHECK(have_fg && abs(fg[0] - o.front[0]) <= 3 && abs(fg[2] - o.front[2]) <= 3);

    /* the same triangle clockwise: a back face, tinted blue */
    m.tris[1] = 2;
    m.tris[2] = 1;
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_OK);
    const unsigned char *p = pixel(rgb, W, 1, 12);
    CHECK(!is_colour(p, o.background) && p[2] > p[0] + 60);

    /* supersampling: edge pixels get intermediate values, interiors stay the same */
    m.tris[1] = 1;
    m.tris[2] = 2;
    o.ss = 4;
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_OK);
    p = pixel(rgb, W, 5, 5); /* on the diagonal: about half covered */
    CHECK(p[0] < 250 && p[0] > fg[0]);
    CHECK(is_colour(pixel(rgb, W, 1, 12), fg));
    sdc_mesh_free(&m);
}

/* Shared edges through sample centres (the tie rule at work): a 15 x 15 grid of unit-pixel
 * squares with vertices on pixel centres, random diagonals and random orientations, leaves no
 * interior pixel uncovered. */
static void test_shared_edges(void)
{
    enum { W = 16 };
    sdc_render_options o;
    front_view(&o, W);
    sdc_mesh m = { 0 };
    uint64_t seed = 42;
    for (int j = 0; j < W - 1; j++)
        for (int i = 0; i < W - 1; i++) {
            double x0 = (i + 0.5) / 8 - 1, x1 = (i + 1.5) / 8 - 1;
            double y0 = 1 - (j + 0.5) / 8, y1 = 1 - (j + 1.5) / 8;
            double q[4][2] = { { x0, y0 }, { x1, y0 }, { x1, y1 }, { x0, y1 } };
            int d = (int)(fixture_splitmix64(&seed) & 1);
            int t[2][3] = { { 0 + d, 1 + d, 2 + d }, { 0 + d, 2 + d, (3 + d) % 4 } };
            for (int k = 0; k < 2; k++) {
                int a = t[k][0] % 4, b = t[k][1] % 4, c = t[k][2] % 4;
                if (fixture_splitmix64(&seed) & 1) {
                    int s = b;
                    b = c;
                    c = s;
                }
                push_tri(&m, q[a][0], q[a][1], 0, q[b][0], q[b][1], 0, q[c][0], q[c][1], 0);
            }
        }
    unsigned char rgb[W * W * 3];
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_OK);
    int holes = 0;
    for (int j = 1; j < W - 1; j++)
        for (int i = 1; i < W - 1; i++) holes += is_colour(pixel(rgb, W, i, j), o.background);
    CHECKF(holes == 0, "%d interior pixels uncovered", holes);
    sdc_mesh_free(&m);
}

static void test_zbuffer_and_flags(void)
{
    enum { W = 32 };
    sdc_render_options o;
    front_view(&o, W);
    unsigned char rgb[W * W * 3];
    for (int order = 0; order < 2; order++) {
        sdc_mesh m = { 0 };
        /* a large triangle at z = 0 and a smaller one nearer the camera (z = 0.5) */
        double zn = 0.5, zf = 0;
        for (int k = 0; k < 2; k++) {
            double z = (k == order) ? zn : zf, s = (k == order) ? 0.5 : 0.9;
            push_tri(&m, -s, -s, z, s, -s, z, 0, s, z);
        }
        uint8_t flags[2];
        flags[order] = 3;     /* near: flag 3 (green) */
        flags[1 - order] = 1; /* far: flag 1 (red) */
        CHECK(sdc_render_mesh(&m, flags, &o, 1, rgb) == SDC_OK);
        const unsigned char *c = pixel(rgb, W, W / 2, W / 2);
        CHECKF(c[1] > c[0] + 60, "order %d: centre %d %d %d", order, c[0], c[1], c[2]);
        /* near the far triangle's corner, outside the near one: red */
        c = pixel(rgb, W, 3, W - 4);
        CHECKF(c[0] > c[1] + 100 && c[0] > c[2] + 100, "order %d: corner %d %d %d", order, c[0],
               c[1], c[2]);
        sdc_mesh_free(&m);
    }
    /* equal depths: the lower index wins */
    sdc_mesh m = { 0 };
    push_tri(&m, -0.9, -0.9, 0, 0.9, -0.9, 0, 0, 0.9, 0);
    push_tri(&m, -0.9, -0.9, 0, 0.9, -0.9, 0, 0, 0.9, 0);
    uint8_t flags[2] = { 1, 3 };
    CHECK(sdc_render_mesh(&m, flags, &o, 1, rgb) == SDC_OK);
    const unsigned char *c = pixel(rgb, W, W / 2, W / 2);
    CHECK(c[0] > c[1] + 100);
    sdc_mesh_free(&m);
}

/* A closed convex mesh: every row of the image is covered without a gap between its first and
 * last covered pixel, and no face seen from inside shows. */
static void check_no_cracks(const sdc_mesh *m, sdc_render_options *o)
{
    static const unsigned char magenta[3] = { 255, 0, 255 };
    memcpy(o->background, magenta, 3);
    unsigned char *rgb = malloc((size_t)o->width * o->height * 3);
    CHECK(sdc_render_mesh(m, NULL, o, 2, rgb) == SDC_OK);
    int gaps = 0, backs = 0, rows = 0;
    for (int y = 0; y < o->height; y++) {
        int first = -1, last = -1;
        for (int x = 0; x < o->width; x++) {
            const unsigned char *p = pixel(rgb, o->width, x, y);
            if (is_colour(p, magenta)) continue;
            if (first < 0) first = x;
            last = x;
            if (p[2] > p[0] + 40) backs++;
        }
        if (first < 0) continue;
        rows++;
        for (int x = first; x <= last; x++) gaps += is_colour(pixel(rgb, o->width, x, y), magenta);
    }
    CHECKF(gaps == 0 && backs == 0 && rows > o->height / 2, "%d gap pixels, %d back, %d rows",
           gaps, backs, rows);
    free(rgb);
}

static void test_no_cracks(void)
{
    sdc_mesh m = icosphere_mesh(4); /* 5120 triangles */
    sdc_render_options o;
    sdc_render_options_init(&o);
    o.width = 301;
    o.height = 257;
    o.ss = 1;
    for (int v = 0; v < 4; v++) {
        o.azimuth = 17 + 71 * v;
        o.elevation = -40 + 29 * v;
        o.up = v % 3;
        o.perspective = v & 1;
        check_no_cracks(&m, &o);
    }
    sdc_mesh_free(&m);
}

static void test_wire(void)
{
    sdc_mesh m = icosphere_mesh(1);
    sdc_render_options o;
    sdc_render_options_init(&o);
    o.width = o.height = 128;
    o.ss = 1;
    unsigned char *a = malloc(128 * 128 * 3), *b = malloc(128 * 128 * 3);
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, a) == SDC_OK);
    o.wire = 1;
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, b) == SDC_OK);
    int dark_a = 0, dark_b = 0;
    for (int i = 0; i < 128 * 128; i++) {
        dark_a += is_colour(a + 3 * i, o.wire_rgb);
        dark_b += is_colour(b + 3 * i, o.wire_rgb);
    }
    CHECKF(dark_a == 0 && dark_b > 500, "wire-coloured pixels: %d without wire, %d with", dark_a,
           dark_b);
    o.wire_width = 0;
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, b) == SDC_ERR_INVALID);
    free(a);
    free(b);
    sdc_mesh_free(&m);
}

static void test_threads(void)
{
    sdc_mesh m = icosphere_mesh(3);
    uint8_t *flags = malloc(m.nt);
    for (size_t t = 0; t < m.nt; t++) flags[t] = (uint8_t)(t % 7 == 0);
    /* flip some faces so that back faces show too */
    for (size_t t = 0; t < m.nt; t += 11) {
        uint32_t x = m.tris[3 * t + 1];
        m.tris[3 * t + 1] = m.tris[3 * t + 2];
        m.tris[3 * t + 2] = x;
    }
    sdc_render_options o;
    sdc_render_options_init(&o);
    o.width = 203;
    o.height = 517; /* many bands */
    o.ss = 3;
    o.wire = 1;
    for (int persp = 0; persp < 2; persp++) {
        o.perspective = persp;
        size_t n = (size_t)o.width * o.height * 3;
        unsigned char *ref = malloc(n), *img = malloc(n);
        CHECK(sdc_render_mesh(&m, flags, &o, 1, ref) == SDC_OK);
        for (int th = 2; th <= 5; th += 3) {
            memset(img, 0x5a, n);
            CHECK(sdc_render_mesh(&m, flags, &o, th, img) == SDC_OK);
            CHECKF(memcmp(ref, img, n) == 0, "%d threads differ (perspective %d)", th, persp);
        }
        free(ref);
        free(img);
    }
    free(flags);
    sdc_mesh_free(&m);
}

static void test_errors(void)
{
    sdc_render_options o;
    sdc_render_options_init(&o);
    o.width = o.height = 8;
    unsigned char rgb[8 * 8 * 3];
    sdc_mesh m = { 0 };
    /* empty: no box to fit, unless one is given (then background) */
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_ERR_INVALID);
    o.fit_bounds = 1;
    o.hi[0] = o.hi[1] = o.hi[2] = 1;
    memset(rgb, 0, sizeof rgb);
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_OK);
    CHECK(is_colour(pixel(rgb, 8, 3, 5), o.background));
    o.lo[0] = 2; /* lo > hi */
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_ERR_INVALID);
    o.fit_bounds = 0;
    push_tri(&m, 0, 0, 0, 1, 0, 0, 0, 1, 0);
    CHECK(sdc_render_mesh(NULL, NULL, &o, 1, rgb) == SDC_ERR_INVALID);
    CHECK(sdc_render_mesh(&m, NULL, NULL, 1, rgb) == SDC_ERR_INVALID);
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, NULL) == SDC_ERR_INVALID);
    sdc_render_options b = o;
    b.width = 0;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_ERR_INVALID);
    b = o;
    b.height = SDC_RENDER_MAX_SIDE + 1;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_ERR_INVALID);
    b = o;
    b.ss = SDC_RENDER_MAX_SS + 1;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_ERR_INVALID);
    b = o;
    b.up = 3;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_ERR_INVALID);
    b = o;
    b.perspective = 1;
    b.fov = 0;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_ERR_INVALID);
    b = o;
    b.margin = 0.5;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_ERR_INVALID);
    b = o;
    b.azimuth = NAN;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_ERR_INVALID);
    m.tris[2] = 7; /* index >= nv */
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_ERR_INVALID);
    m.tris[2] = 2;
    m.verts[4] = NAN;
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_ERR_NUMERIC);
    m.verts[4] = 0;
    /* a degenerate (flat) box and a single point still render */
    CHECK(sdc_render_mesh(&m, NULL, &o, 4, rgb) == SDC_OK);
    b = o;
    b.fit_bounds = 1;
    memset(b.lo, 0, sizeof b.lo);
    memset(b.hi, 0, sizeof b.hi);
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_OK);
    /* a vertex far outside the frame: its triangle is not drawn, no failure */
    b.hi[0] = b.hi[1] = b.hi[2] = 1e-9f;
    CHECK(sdc_render_mesh(&m, NULL, &b, 1, rgb) == SDC_OK);
    sdc_mesh_free(&m);
}

/* ---- text and grid ---------------------------------------------------------------------- */

static void test_text_grid(void)
{
    CHECK(sdc_render_text_width("ab\ncde", 1) == 3 * SDC_RENDER_GLYPH_W);
    CHECK(sdc_render_text_height("ab\ncde", 2) == 2 * 2 * SDC_RENDER_GLYPH_H);
    CHECK(sdc_render_text_height("ab\n", 1) == SDC_RENDER_GLYPH_H);
    CHECK(sdc_render_text_height("", 1) == 0 && sdc_render_text_width(NULL, 1) == 0);
    unsigned char img[20 * 12 * 3];
    static const unsigned char black[3] = { 0, 0, 0 }, white[3] = { 255, 255, 255 };
    memset(img, 255, sizeof img);
    sdc_render_text(img, 20, 12, 1, 0, 1, "|", black); /* a vertical bar in column 1 + 2 */
    int ink = 0;
    for (int y = 0; y < 12; y++)
        for (int x = 0; x < 20; x++) ink += is_colour(pixel(img, 20, x, y), black);
    CHECK(ink == 7 && is_colour(pixel(img, 20, 3, 4), black));
    sdc_render_text(img, 20, 12, -100, -100, 3, "W\x01\xff", black); /* clipped, no crash */
    /* a 3-tile grid in 2 columns */
    unsigned char t0[4 * 3 * 3], t1[4 * 3 * 3], t2[4 * 3 * 3];
    memset(t0, 10, sizeof t0);
    memset(t1, 20, sizeof t1);
    memset(t2, 30, sizeof t2);
    const unsigned char *tiles[3] = { t0, t1, t2 };
    const char *labels[3] = { "a", NULL, "b\nc" };
    int ow, oh;
    CHECK(sdc_render_grid_size(3, 2, 4, 3, labels, 1, &ow, &oh) == SDC_OK);
    CHECK(ow == 2 * (4 + 4) + 4 && oh == 2 * (3 + 2 * SDC_RENDER_GLYPH_H + 4) + 4);
    unsigned char *out = malloc((size_t)ow * oh * 3);
    CHECK(sdc_render_grid(tiles, labels, 3, 2, 4, 3, 1, white, black, out) == SDC_OK);
    CHECK(pixel(out, ow, 4, 4)[0] == 10 && pixel(out, ow, 12, 6)[0] == 20);
    CHECK(pixel(out, ow, 4, 4 + 3 + 2 * SDC_RENDER_GLYPH_H + 4)[0] == 30);
    CHECK(is_colour(pixel(out, ow, 0, 0), white));
    free(out);
    CHECK(sdc_render_grid_size(0, 1, 4, 3, NULL, 1, &ow, &oh) == SDC_ERR_INVALID);
    CHECK(sdc_render_grid_size(3, 0, 8000, 8000, NULL, 1, &ow, &oh) == SDC_ERR_RANGE);
    CHECK(sdc_render_grid_size(3, 1, 8000, 3000, NULL, 1, &ow, &oh) == SDC_OK && ow == 8008);
}

/* ---- PNG -------------------------------------------------------------------------------- */

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static uint32_t crc32_bitwise(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

/* Decoder of zlib streams made of fixed-Huffman deflate blocks (what our encoder writes). */
typedef struct bitrd {
    const unsigned char *p;
    size_t n, pos;
    int bit;
} bitrd;
static int rd_bit(bitrd *b)
{
    if (b->pos >= b->n) return -1;
    int v = (b->p[b->pos] >> b->bit) & 1;
    if (++b->bit == 8) b->bit = 0, b->pos++;
    return v;
}
static long rd_bits(bitrd *b, int n) /* LSB first */
{
    long v = 0;
    for (int i = 0; i < n; i++) {
        int x = rd_bit(b);
        if (x < 0) return -1;
        v |= (long)x << i;
    }
    return v;
}
static int rd_litlen(bitrd *b)
{
    int code = 0;
    for (int len = 1; len <= 9; len++) {
        int x = rd_bit(b);
        if (x < 0) return -1;
        code = code << 1 | x;
        if (len == 7 && code <= 0x17) return 256 + code;
        if (len == 8 && code >= 0x30 && code <= 0xBF) return code - 0x30;
        if (len == 8 && code >= 0xC0 && code <= 0xC7) return 280 + code - 0xC0;
        if (len == 9 && code >= 0x190) return 144 + code - 0x190;
    }
    return -1;
}
/* Inflates z (a whole zlib stream) into out (cap bytes); returns the size or -1. Checks the
 * header and the Adler-32. */
static long inflate_fixed(const unsigned char *z, size_t zn, unsigned char *out, size_t cap)
{
    static const int lbase[29] = { 3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27,
                                   31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258 };
    static const int lext[29] = { 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                  2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0 };
    if (zn < 6 || (z[0] & 15) != 8 || ((z[0] << 8) | z[1]) % 31 != 0) return -1;
    bitrd b = { z, zn - 4, 2, 0 };
    size_t o = 0;
    int final = 0;
    while (!final) {
        final = (int)rd_bits(&b, 1);
        if (rd_bits(&b, 2) != 1) return -1; /* fixed codes only */
        for (;;) {
            int s = rd_litlen(&b);
            if (s < 0 || s > 285) return -1;
            if (s < 256) {
                if (o >= cap) return -1;
                out[o++] = (unsigned char)s;
                continue;
            }
            if (s == 256) break;
            long len = lbase[s - 257] + rd_bits(&b, lext[s - 257]);
            int dc = 0;
            for (int i = 0; i < 5; i++) dc = dc << 1 | rd_bit(&b);
            if (dc > 29) return -1;
            long dist = 1, extra = 0;
            for (int c = 0; c < dc; c++) { /* distance bases: 1 2 3 4 5 7 9 13 ... */
                int eb = c < 4 ? 0 : c / 2 - 1;
                dist += 1L << eb;
            }
            if (dc >= 4) extra = rd_bits(&b, dc / 2 - 1);
            dist += extra;
            if ((size_t)dist > o || o + (size_t)len > cap) return -1;
            for (long i = 0; i < len; i++, o++) out[o] = out[o - (size_t)dist];
        }
    }
    if (b.bit) b.pos++;
    if (b.pos != zn - 4) return -1;
    uint32_t a = 1, c = 0;
    for (size_t i = 0; i < o; i++) a = (a + out[i]) % 65521, c = (c + a) % 65521;
    return ((c << 16) | a) == be32(z + zn - 4) ? (long)o : -1;
}

static int paeth_ref(int a, int b, int c)
{
    int p = a + b - c, pa = abs(p - a), pb = abs(p - b), pc = abs(p - c);
    return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

/* Decodes our PNG (chunks and CRCs, IHDR, PLTE, IDAT, IEND) and compares it with rgb.
 * Returns the colour type, or -1. */
static int decode_check(const unsigned char *png, size_t n, const unsigned char *rgb, int w,
                        int h)
{
    if (n < 8 || memcmp(png, "\x89PNG\r\n\x1a\n", 8) != 0) return -1;
    size_t o = 8, zn = 0;
    unsigned char pal[768], *z = malloc(n);
    int ctype = -1, ok = 1, seen_end = 0;
    while (ok && o + 12 <= n) {
        uint32_t len = be32(png + o);
        const unsigned char *type = png + o + 4;
        if (o + 12 + len > n || crc32_bitwise(type, len + 4) != be32(png + o + 8 + len)) {
            ok = 0;
            break;
        }
        if (!memcmp(type, "IHDR", 4)) {
            ok = len == 13 && be32(type + 4) == (uint32_t)w && be32(type + 8) == (uint32_t)h &&
                 type[12] == 8 && type[14] == 0 && type[15] == 0 && type[16] == 0;
            ctype = type[13];
        } else if (!memcmp(type, "PLTE", 4)) {
            memcpy(pal, type + 4, len);
        } else if (!memcmp(type, "IDAT", 4)) {
            memcpy(z + zn, type + 4, len);
            zn += len;
        } else if (!memcmp(type, "IEND", 4)) {
            seen_end = 1;
        }
        o += 12 + len;
    }
    ok = ok && seen_end && o == n && (ctype == 2 || ctype == 3);
    size_t bpp = ctype == 3 ? 1 : 3, row = (size_t)w * bpp + 1;
    unsigned char *raw = malloc(row * (size_t)h + 1);
    if (ok) ok = inflate_fixed(z, zn, raw, row * (size_t)h) == (long)(row * (size_t)h);
    for (int y = 0; ok && y < h; y++) {
        unsigned char *cur = raw + (size_t)y * row + 1;
        const unsigned char *prev = y ? cur - row : NULL;
        int ft = cur[-1];
        if (ft > 4 || ft == 3 || (ctype == 3 && ft != 0)) ok = 0;
        for (size_t i = 0; ok && i < row - 1; i++) {
            int a = i >= bpp ? cur[i - bpp] : 0, b = prev ? prev[i] : 0;
            int c = prev && i >= bpp ? prev[i - bpp] : 0;
            int pred = ft == 1 ? a : ft == 2 ? b : ft == 4 ? paeth_ref(a, b, c) : 0;
            cur[i] = (unsigned char)(cur[i] + pred);
        }
        for (int x = 0; ok && x < w; x++) {
            const unsigned char *d = ctype == 3 ? pal + 3 * cur[x] : cur + 3 * x;
            if (memcmp(d, rgb + ((size_t)y * w + x) * 3, 3)) ok = 0;
        }
    }
    free(raw);
    free(z);
    return ok ? ctype : -1;
}

static int encode_check(const unsigned char *rgb, int w, int h)
{
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    int ct = sdc_render_png_write_sink(rgb, w, h, &s) == SDC_OK
                 ? decode_check(mb.data, mb.size, rgb, w, h)
                 : -1;
    sdc_membuf_free(&mb);
    return ct;
}

static void test_png(void)
{
    /* a render (truecolour, filtered), a few colours (palette), noise, 1 x 1 */
    sdc_mesh m = icosphere_mesh(2);
    sdc_render_options o;
    sdc_render_options_init(&o);
    o.width = 173;
    o.height = 131;
    o.wire = 1;
    unsigned char *rgb = malloc((size_t)o.width * o.height * 3);
    CHECK(sdc_render_mesh(&m, NULL, &o, 2, rgb) == SDC_OK);
    CHECK(encode_check(rgb, o.width, o.height) == 2);
    uint64_t seed = 7;
    for (int i = 0; i < o.width * o.height * 3; i++)
        rgb[i] = (unsigned char)(fixture_splitmix64(&seed) >> 56);
    CHECK(encode_check(rgb, o.width, o.height) == 2);
    for (int i = 0; i < o.width * o.height * 3; i++) rgb[i] = (unsigned char)((i / 3 % 5) * 50);
    CHECK(encode_check(rgb, o.width, o.height) == 3);
    CHECK(encode_check(rgb, 1, 1) == 3);
    /* a flat render compresses well */
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    o.wire = 0;
    CHECK(sdc_render_mesh(&m, NULL, &o, 2, rgb) == SDC_OK);
    CHECK(sdc_render_png_write_sink(rgb, o.width, o.height, &s) == SDC_OK);
    CHECKF(mb.size < (size_t)o.width * o.height, "%zu bytes", mb.size);
    sdc_membuf_free(&mb);
    CHECK(sdc_render_png_write_sink(rgb, 0, 5, &s) == SDC_ERR_INVALID);
    CHECK(sdc_render_png_write_sink(NULL, 5, 5, &s) == SDC_ERR_INVALID);
    /* the file front end: atomic, and a clear error for a bad path */
    char p[512];
    snprintf(p, sizeof p, "%s/r.png", g_dir);
    sdc_diag d = { { 0 }, 0, -1 };
    CHECK(sdc_render_png_write(p, rgb, o.width, o.height, &d) == SDC_OK);
    unsigned char *data = NULL;
    size_t n = 0;
    CHECK(sdc_read_file(p, 1 << 24, &data, &n, NULL) == SDC_OK);
    CHECK(data && decode_check(data, n, rgb, o.width, o.height) == 2);
    free(data);
    snprintf(p, sizeof p, "%s/no/such/dir/r.png", g_dir);
    CHECK(sdc_render_png_write(p, rgb, o.width, o.height, &d) == SDC_ERR_IO && d.msg[0]);
    /* the training plots' encoder still decodes (palette) */
    mb = (sdc_membuf){ 0 };
    s = sdc_membuf_sink(&mb);
    for (int i = 0; i < 40 * 30 * 3; i++) rgb[i] = (unsigned char)((i / 3 % 7) * 30);
    CHECK(sdc_train_png_write_sink(rgb, 40, 30, &s) == SDC_OK);
    CHECK(decode_check(mb.data, mb.size, rgb, 40, 30) == 3);
    sdc_membuf_free(&mb);
    free(rgb);
    sdc_mesh_free(&m);
}

int main(void)
{
    if (fixture_temp_dir(g_dir, sizeof g_dir, "render")) return 1;
    RUN(test_single_triangle);
    RUN(test_shared_edges);
    RUN(test_zbuffer_and_flags);
    RUN(test_no_cracks);
    RUN(test_wire);
    RUN(test_threads);
    RUN(test_errors);
    RUN(test_text_grid);
    RUN(test_png);
    char p[600];
    snprintf(p, sizeof p, "%s/r.png", g_dir);
    remove(p);
    rmdir(g_dir);
    return check_report();
}
