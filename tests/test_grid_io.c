/* Grid files: .npy (v1/v2/v3, both endiannesses, float32/64, C/Fortran order), both .sdf
 * variants, the path API and atomic writes, error messages, truncation and corruption sweeps,
 * and sdc_grid_stats.
 *
 * Also a small tool mode for tests/cli/npy_interop.sh (which checks against numpy):
 *   test_grid_io --write-npy PATH NX NY NZ   writes the grid known_value(i,j,k) as .npy
 *   test_grid_io --dump PATH                 reads any grid file, prints dims and values */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <omp.h>
#include "sdc/sdc.h"
#include "support/check.h"

/* Exact in float32 for the small grids used here. */
static double known_value(size_t i, size_t j, size_t k)
{
    return (double)i * 100.0 + (double)j * 10.0 + (double)k + 0.25 - 50.0;
}

static int zeroed(const sdc_grid *g)
{
    return g->values == NULL && g->nx == 0 && g->ny == 0 && g->nz == 0;
}

static int has(const sdc_diag *d, const char *sub)
{
    return strstr(d->msg, sub) != NULL;
}

/* ---- byte builders ----------------------------------------------------------------------- */

static void put_f32(unsigned char *q, float f, int big)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    for (int b = 0; b < 4; b++) q[big ? 3 - b : b] = (unsigned char)(u >> (8 * b));
}

static void put_f64(unsigned char *q, double d, int big)
{
    uint64_t u;
    memcpy(&u, &d, 8);
    for (int b = 0; b < 8; b++) q[big ? 7 - b : b] = (unsigned char)(u >> (8 * b));
}

static void append(sdc_membuf *m, const void *p, size_t n)
{
    sdc_sink s = sdc_membuf_sink(m);
    CHECK(s.write(s.ctx, p, n) == SDC_OK);
}

/* Items of known_value for an (nx,ny,nz) array, in C or Fortran order. */
static unsigned char *make_items(size_t nx, size_t ny, size_t nz, int item, int big, int fortran,
                                 size_t *len)
{
    size_t n = nx * ny * nz;
    unsigned char *buf = malloc(n * (size_t)item);
    for (size_t i = 0; i < nx; i++)
        for (size_t j = 0; j < ny; j++)
            for (size_t k = 0; k < nz; k++) {
                size_t s = fortran ? i + nx * (j + ny * k) : (i * ny + j) * nz + k;
                if (item == 4) put_f32(buf + 4 * s, (float)known_value(i, j, k), big);
                else put_f64(buf + 8 * s, known_value(i, j, k), big);
            }
    *len = n * (size_t)item;
    return buf;
}

/* A .npy with the given version and literal header dict; pad: spaces + '\n' to 64 bytes. */
static void build_npy(sdc_membuf *m, int major, int minor, const char *dict, int pad,
                      const void *data, size_t n)
{
    size_t pre = major == 1 ? 10 : 12, hlen = strlen(dict);
    size_t padn = pad ? 64 - (pre + hlen) % 64 : 0; /* spaces plus the '\n', 1..64 */
    size_t total = hlen + padn;
    unsigned char p[12] = { 0x93, 'N', 'U', 'M', 'P', 'Y', (unsigned char)major,
                            (unsigned char)minor };
    p[8] = (unsigned char)(total & 0xff);
    p[9] = (unsigned char)(total >> 8 & 0xff);
    p[10] = (unsigned char)(total >> 16 & 0xff);
    p[11] = (unsigned char)(total >> 24 & 0xff);
    append(m, p, pre);
    append(m, dict, hlen);
    for (size_t t = 0; t + 1 < padn; t++) append(m, " ", 1);
    if (padn) append(m, "\n", 1);
    if (n) append(m, data, n);
}

static int check_known(const sdc_grid *g, size_t nx, size_t ny, size_t nz)
{
    if (g->nx != nx || g->ny != ny || g->nz != nz || !g->values) return 0;
    for (size_t i = 0; i < nx; i++)
        for (size_t j = 0; j < ny; j++)
            for (size_t k = 0; k < nz; k++)
                if (g->values[sdc_grid_index(g, i, j, k)] != (float)known_value(i, j, k)) return 0;
    return 1;
}

static void fill_known(sdc_grid *g)
{
    for (size_t i = 0; i < g->nx; i++)
        for (size_t j = 0; j < g->ny; j++)
            for (size_t k = 0; k < g->nz; k++)
                g->values[sdc_grid_index(g, i, j, k)] = (float)known_value(i, j, k);
}

static uint64_t rng_next(uint64_t *s)
{
    uint64_t x = *s;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return *s = x;
}

/* ---- .npy -------------------------------------------------------------------------------- */

static void test_npy_roundtrip(void)
{
    sdc_grid g, r;
    CHECK(sdc_grid_init(&g, 3, 4, 5) == SDC_OK);
    uint64_t s = 42;
    for (size_t t = 0; t < 60; t++)
        g.values[t] = (float)((double)(rng_next(&s) % 2000001) / 1000.0 - 1000.0) * 1e-3f;
    g.values[7] = -0.0f;
    g.values[8] = 1e-40f; /* subnormal */
    g.values[9] = 3.0e38f;
    sdc_membuf m = { 0 };
    sdc_sink sink = sdc_membuf_sink(&m);
    CHECK(sdc_grid_write_npy_sink(&g, &sink) == SDC_OK);
    /* Preamble and header as numpy writes them. */
    CHECK(m.size > 10 && memcmp(m.data, "\x93NUMPY\x01\x00", 8) == 0);
    size_t hlen = (size_t)(m.data[8] | m.data[9] << 8);
    CHECK((10 + hlen) % 64 == 0);
    CHECK(m.size == 10 + hlen + 60 * 4);
    CHECK(m.data[10 + hlen - 1] == '\n');
    const char *want = "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4, 5), }";
    CHECK(memcmp(m.data + 10, want, strlen(want)) == 0);
    for (size_t t = 10 + strlen(want); t < 10 + hlen - 1; t++) CHECK(m.data[t] == ' ');
    CHECK(hlen == 118); /* 21-1 growth spaces, then padding: numpy 1.24's bytes */
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_grid_read_npy_mem(&r, m.data, m.size, &d) == SDC_OK);
    CHECK(r.nx == 3 && r.ny == 4 && r.nz == 5 && r.has_geometry == 0);
    CHECK(memcmp(r.values, g.values, 60 * sizeof(float)) == 0);
    CHECK(r.origin[0] == -0.5 && r.spacing[1] == 1.0 / 3.0 && r.spacing[2] == 0.25);
    sdc_grid_free(&r);
    /* The dispatching reader too. */
    CHECK(sdc_grid_read_mem(&r, m.data, m.size, &d) == SDC_OK);
    CHECK(memcmp(r.values, g.values, 60 * sizeof(float)) == 0);
    sdc_grid_free(&r);
    sdc_membuf_free(&m);
    sdc_grid_free(&g);
}

/* Every version x item size x endianness x order, against known values. */
static void test_npy_variants(void)
{
    static const char *const descr[2][2] = { { "<f4", ">f4" }, { "<f8", ">f8" } };
    for (int major = 1; major <= 3; major++)
        for (int f8 = 0; f8 < 2; f8++)
            for (int big = 0; big < 2; big++)
                for (int fo = 0; fo < 2; fo++) {
                    char dict[128];
                    snprintf(dict, sizeof dict,
                             "{'descr': '%s', 'fortran_order': %s, 'shape': (2, 3, 4), }",
                             descr[f8][big], fo ? "True" : "False");
                    size_t n;
                    unsigned char *items = make_items(2, 3, 4, f8 ? 8 : 4, big, fo, &n);
                    sdc_membuf m = { 0 };
                    build_npy(&m, major, 0, dict, 1, items, n);
                    sdc_grid g;
                    sdc_diag d = { { 0 }, 0, 0 };
                    sdc_status st = sdc_grid_read_npy_mem(&g, m.data, m.size, &d);
                    CHECKF(st == SDC_OK, "v%d %s fortran=%d: %s", major, descr[f8][big], fo, d.msg);
                    CHECKF(check_known(&g, 2, 3, 4), "v%d %s fortran=%d", major, descr[f8][big], fo);
                    sdc_grid_free(&g);
                    sdc_membuf_free(&m);
                    free(items);
                }
}

/* Fortran order, checked against literal positions: file item s of a (2,3,4) F-order array
 * is node (s % 2, s / 2 % 3, s / 6). */
static void test_npy_fortran_explicit(void)
{
    unsigned char items[24 * 4];
    for (int s = 0; s < 24; s++) put_f32(items + 4 * s, (float)s, 0);
    sdc_membuf m = { 0 };
    build_npy(&m, 1, 0, "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3, 4), }", 1,
              items, sizeof items);
    sdc_grid g;
    CHECK(sdc_grid_read_npy_mem(&g, m.data, m.size, NULL) == SDC_OK);
    CHECK(g.values[sdc_grid_index(&g, 1, 0, 0)] == 1.0f);
    CHECK(g.values[sdc_grid_index(&g, 0, 1, 0)] == 2.0f);
    CHECK(g.values[sdc_grid_index(&g, 0, 0, 1)] == 6.0f);
    CHECK(g.values[sdc_grid_index(&g, 1, 2, 3)] == 23.0f);
    CHECK(g.values[1] == 6.0f); /* C index 1 is node (0,0,1) */
    sdc_grid_free(&g);
    sdc_membuf_free(&m);
}

static void test_npy_header_formatting(void)
{
    static const char *const dicts[] = {
        "{'shape': (2, 3, 4), 'fortran_order': False, 'descr': '<f4'}",
        "{'fortran_order': False, 'shape': (2, 3, 4,), 'descr': '<f4', }",
        "{ 'descr' : '<f4' ,\n 'fortran_order' : False ,\t'shape' : ( 2 , 3 , 4 , ) , }",
        "{\"descr\": \"<f4\", \"fortran_order\": False, \"shape\": (2,3,4)}",
        "{'descr':'<f4','fortran_order':False,'shape':(2L, 3L, 4L),}",
        "  {'descr': u'<f4', 'fortran_order': False, 'shape': (2, 3, 4)}\r\n  \t",
        "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }",
    };
    size_t n;
    unsigned char *items = make_items(2, 3, 4, 4, 0, 0, &n);
    for (size_t t = 0; t < sizeof dicts / sizeof dicts[0]; t++)
        for (int pad = 0; pad < 2; pad++) {
            sdc_membuf m = { 0 };
            build_npy(&m, t % 2 ? 2 : 1, 0, dicts[t], pad, items, n);
            sdc_grid g;
            sdc_diag d = { { 0 }, 0, 0 };
            sdc_status st = sdc_grid_read_npy_mem(&g, m.data, m.size, &d);
            CHECKF(st == SDC_OK && check_known(&g, 2, 3, 4), "dict %zu pad %d: %s", t, pad, d.msg);
            sdc_grid_free(&g);
            sdc_membuf_free(&m);
        }
    free(items);
}

typedef struct npy_case {
    int major, minor;
    const char *dict;
    long adjust; /* bytes added to (or removed from) the 96 data bytes of a (2,3,4) '<f4' */
    sdc_status st;
    const char *sub; /* the message must contain this */
} npy_case;

static void test_npy_errors(void)
{
#define D(descr) "{'descr': '" descr "', 'fortran_order': False, 'shape': (2, 3, 4), }"
#define S(shape) "{'descr': '<f4', 'fortran_order': False, 'shape': " shape ", }"
    static const npy_case cases[] = {
        { 1, 0, D("<i4"), 0, SDC_ERR_UNSUPPORTED, "'<i4'" },
        { 1, 0, D("<c8"), 0, SDC_ERR_UNSUPPORTED, "'<c8'" },
        { 1, 0, D("|O"), 0, SDC_ERR_UNSUPPORTED, "'|O'" },
        { 1, 0, D("<f2"), 0, SDC_ERR_UNSUPPORTED, "'<f2'" },
        { 1, 0, D("<U8"), 0, SDC_ERR_UNSUPPORTED, "'<U8'" },
        { 1, 0, D("|u1"), 0, SDC_ERR_UNSUPPORTED, "'|u1'" },
        { 1, 0, D("<f16"), 0, SDC_ERR_UNSUPPORTED, "'<f16'" },
        { 1, 0, D("=f4"), 0, SDC_ERR_UNSUPPORTED, "byte order" },
        { 1, 0, D("|f8"), 0, SDC_ERR_UNSUPPORTED, "byte order" },
        { 3, 0, D("<f\xc3\xa9"), 0, SDC_ERR_UNSUPPORTED, "'<f?" "?'" },
        { 1, 0, "{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (2, 3, 4), }", 0,
          SDC_ERR_UNSUPPORTED, "structured" },
        { 1, 0, S("(4, 6)"), 0, SDC_ERR_UNSUPPORTED, "2-D" },
        { 1, 0, S("(2, 2, 2, 3)"), 0, SDC_ERR_UNSUPPORTED, "4-D" },
        { 1, 0, S("()"), 0, SDC_ERR_UNSUPPORTED, "0-D" },
        { 1, 0, S("(24,)"), 0, SDC_ERR_UNSUPPORTED, "1-D" },
        { 1, 0, S("(1, 4, 6)"), 0, SDC_ERR_UNSUPPORTED, "1 node along x" },
        { 1, 0, S("(4, 0, 6)"), 0, SDC_ERR_UNSUPPORTED, "0 nodes along y" },
        { 1, 0, S("(4294967296, 4294967296, 4294967296)"), 0, SDC_ERR_RANGE, "overflows" },
        { 1, 0, S("(2048, 2048, 1024)"), 0, SDC_ERR_RANGE, "limit" },
        { 1, 0, S("(99999999999999999999999, 2, 2)"), 0, SDC_ERR_RANGE, "too large" },
        { 1, 0, S("(65)"), 0, SDC_ERR_FORMAT, "not a tuple" },
        { 1, 0, S("[2, 3, 4]"), 0, SDC_ERR_FORMAT, "tuple" },
        { 1, 0, S("(2, 3; 4)"), 0, SDC_ERR_FORMAT, "expected ',' or ')'" },
        { 1, 0, S("(2, -3, 4)"), 0, SDC_ERR_FORMAT, "integer" },
        { 1, 0, "{'fortran_order': False, 'shape': (2, 3, 4), }", 0, SDC_ERR_FORMAT, "'descr'" },
        { 1, 0, "{'descr': '<f4', 'shape': (2, 3, 4), }", 0, SDC_ERR_FORMAT, "'fortran_order'" },
        { 1, 0, "{'descr': '<f4', 'fortran_order': False}", 0, SDC_ERR_FORMAT, "'shape'" },
        { 1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), 'foo': 1}", 0,
          SDC_ERR_FORMAT, "unknown key 'foo'" },
        { 1, 0, "{'descr': '<f4', 'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4)}", 0,
          SDC_ERR_FORMAT, "duplicate" },
        { 1, 0, "{'descr': '<f4', 'fortran_order': 0, 'shape': (2, 3, 4)}", 0, SDC_ERR_FORMAT,
          "True or False" },
        { 1, 0, "{'descr': '<f4', 'fortran_order': Truely, 'shape': (2, 3, 4)}", 0,
          SDC_ERR_FORMAT, "True or False" },
        { 1, 0, "('descr', '<f4')", 0, SDC_ERR_FORMAT, "expected '{'" },
        { 1, 0, "{'descr: '<f4', 'fortran_order': False, 'shape': (2, 3, 4)}", 0, SDC_ERR_FORMAT,
          "expected ':'" },
        { 1, 0, "{'descr': '<f4", 0, SDC_ERR_FORMAT, "unterminated" },
        { 1, 0, "{'descr': '<f\\x34', 'fortran_order': False, 'shape': (2, 3, 4)}", 0,
          SDC_ERR_FORMAT, "escape" },
        { 1, 0, "{'descr': '<f4' 'fortran_order': False, 'shape': (2, 3, 4)}", 0, SDC_ERR_FORMAT,
          "expected ',' or '}'" },
        { 1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4)} x", 0,
          SDC_ERR_FORMAT, "after the header" },
        { 1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4)", 0, SDC_ERR_FORMAT,
          "expected ',' or '}'" },
        { 1, 0, D("<f4"), -1, SDC_ERR_FORMAT, "expected 96 bytes" },
        { 1, 0, D("<f4"), -96, SDC_ERR_FORMAT, "got 0" },
        { 2, 0, D("<f8"), 0, SDC_ERR_FORMAT, "expected 192 bytes" },
        { 1, 0, D("<f4"), 4, SDC_ERR_FORMAT, "4 unexpected bytes" },
        { 4, 0, D("<f4"), 0, SDC_ERR_UNSUPPORTED, "version 4.0" },
        { 1, 1, D("<f4"), 0, SDC_ERR_UNSUPPORTED, "version 1.1" },
        { 0, 0, D("<f4"), 0, SDC_ERR_UNSUPPORTED, "version 0.0" },
    };
#undef D
#undef S
    size_t n;
    unsigned char *items = make_items(2, 3, 4, 4, 0, 0, &n);
    unsigned char big[200] = { 0 };
    memcpy(big, items, n);
    for (size_t t = 0; t < sizeof cases / sizeof cases[0]; t++) {
        const npy_case *c = &cases[t];
        sdc_membuf m = { 0 };
        build_npy(&m, c->major, c->minor, c->dict, 1, big, (size_t)((long)n + c->adjust));
        sdc_grid g;
        sdc_diag d = { { 0 }, 0, 0 };
        sdc_status st = sdc_grid_read_npy_mem(&g, m.data, m.size, &d);
        CHECKF(st == c->st && has(&d, c->sub) && zeroed(&g),
               "case %zu (%s): status %d, want %d; message \"%s\" should contain \"%s\"", t,
               c->dict, (int)st, (int)c->st, d.msg, c->sub);
        sdc_membuf_free(&m);
    }
    free(items);

    /* Preamble problems. */
    sdc_grid g;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_grid_read_npy_mem(&g, "\x93NUMPX\x01\x00\x10\x00", 10, &d) == SDC_ERR_FORMAT);
    CHECK(has(&d, "magic") && zeroed(&g));
    CHECK(sdc_grid_read_npy_mem(&g, "", 0, &d) == SDC_ERR_FORMAT && has(&d, "empty"));
    /* Content dispatch of an empty buffer must not blame the .sdf reader (issue 16). */
    CHECK(sdc_grid_read_mem(&g, "", 0, &d) == SDC_ERR_FORMAT && has(&d, "empty"));
    CHECKF(!has(&d, ".sdf"), "%s", d.msg);
    CHECK(sdc_grid_read_npy_mem(&g, "\x93NUMPY\x01", 7, &d) == SDC_ERR_FORMAT &&
          has(&d, "truncated"));
    CHECK(sdc_grid_read_npy_mem(&g, "\x93NUMPY\x02\x00\x10\x00", 10, &d) == SDC_ERR_FORMAT &&
          has(&d, "preamble"));
    CHECK(sdc_grid_read_npy_mem(&g, "\x93NUMPY\x01\x00\x10\x00{}", 12, &d) == SDC_ERR_FORMAT &&
          has(&d, "header declares 16 bytes but only 2 follow"));
    /* A header longer than 1 MiB is refused before anything is allocated for it, even when
     * the file holds that many bytes. */
    {
        size_t hl = SDC_NPY_MAX_HEADER_BYTES + 1, sz = 12 + hl;
        unsigned char *b = calloc(sz, 1);
        CHECK(b != NULL);
        memcpy(b, "\x93NUMPY\x02\x00", 8);
        b[8] = (unsigned char)(hl & 0xff), b[9] = (unsigned char)(hl >> 8 & 0xff);
        b[10] = (unsigned char)(hl >> 16 & 0xff), b[11] = (unsigned char)(hl >> 24 & 0xff);
        CHECKF(sdc_grid_read_npy_mem(&g, b, sz, &d) == SDC_ERR_RANGE && has(&d, "header of") &&
                   zeroed(&g),
               "%s", d.msg);
        free(b);
    }
    CHECK(sdc_grid_read_npy_mem(NULL, "", 0, &d) == SDC_ERR_INVALID);
    CHECK(sdc_grid_read_npy_mem(&g, NULL, 10, &d) == SDC_ERR_INVALID);
}

/* Non-finite and out-of-range values name the first bad node in C order. */
static void test_npy_numeric(void)
{
    for (int fo = 0; fo < 2; fo++)
        for (int f8 = 0; f8 < 2; f8++) {
            size_t n;
            int item = f8 ? 8 : 4;
            unsigned char *items = make_items(2, 3, 4, item, 0, fo, &n);
            /* Bad values at nodes (1,2,3) and (1,0,0); (1,0,0) comes first in C order. */
            size_t s1 = fo ? 1 + 2 * (2 + 3 * 3) : (1 * 3 + 2) * 4 + 3;
            size_t s2 = fo ? 1 : 12;
            if (f8) {
                put_f64(items + 8 * s1, NAN, 0);
                put_f64(items + 8 * s2, INFINITY, 0);
            } else {
                put_f32(items + 4 * s1, NAN, 0);
                put_f32(items + 4 * s2, -INFINITY, 0);
            }
            char dict[128];
            snprintf(dict, sizeof dict, "{'descr': '<f%d', 'fortran_order': %s, 'shape': (2, 3, 4)}",
                     item, fo ? "True" : "False");
            sdc_membuf m = { 0 };
            build_npy(&m, 1, 0, dict, 1, items, n);
            sdc_grid g;
            sdc_diag d = { { 0 }, 0, 0 };
            CHECK(sdc_grid_read_npy_mem(&g, m.data, m.size, &d) == SDC_ERR_NUMERIC);
            CHECKF(has(&d, "(1,0,0)") && has(&d, "non-finite") && zeroed(&g), "%s", d.msg);
            /* Only the later one left. */
            sdc_membuf_free(&m);
            if (f8) put_f64(items + 8 * s2, 1.0, 0);
            else put_f32(items + 4 * s2, 1.0f, 0);
            build_npy(&m, 1, 0, dict, 1, items, n);
            CHECK(sdc_grid_read_npy_mem(&g, m.data, m.size, &d) == SDC_ERR_NUMERIC);
            CHECKF(has(&d, "(1,2,3)"), "%s", d.msg);
            sdc_membuf_free(&m);
            free(items);
        }
    /* float64 outside float32 range. */
    size_t n;
    unsigned char *items = make_items(2, 3, 4, 8, 1, 0, &n);
    put_f64(items + 8 * 5, -1e300, 1);
    sdc_membuf m = { 0 };
    build_npy(&m, 1, 0, "{'descr': '>f8', 'fortran_order': False, 'shape': (2, 3, 4)}", 1,
              items, n);
    sdc_grid g;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_grid_read_npy_mem(&g, m.data, m.size, &d) == SDC_ERR_NUMERIC);
    CHECKF(has(&d, "float32 range") && has(&d, "(0,1,1)"), "%s", d.msg);
    sdc_membuf_free(&m);
    /* Largest float32 and tiny values convert fine. */
    put_f64(items + 8 * 5, 3.40282347e38, 1); /* FLT_MAX to 9 digits: just above it */
    put_f64(items + 8 * 6, 1e-300, 1);
    put_f64(items + 8 * 7, -3.4028235e38, 1);
    build_npy(&m, 1, 0, "{'descr': '>f8', 'fortran_order': False, 'shape': (2, 3, 4)}", 1,
              items, n);
    CHECK(sdc_grid_read_npy_mem(&g, m.data, m.size, &d) == SDC_OK);
    CHECK(g.values[5] == FLT_MAX && g.values[6] == 0.0f && g.values[7] == -FLT_MAX);
    sdc_grid_free(&g);
    sdc_membuf_free(&m);
    put_f64(items + 8 * 7, -0x1.ffffffp+127, 1); /* the midpoint rounds to infinity */
    build_npy(&m, 1, 0, "{'descr': '>f8', 'fortran_order': False, 'shape': (2, 3, 4)}", 1,
              items, n);
    CHECK(sdc_grid_read_npy_mem(&g, m.data, m.size, &d) == SDC_ERR_NUMERIC && has(&d, "(0,1,3)"));
    sdc_grid_free(&g);
    sdc_membuf_free(&m);
    free(items);
}

/* ---- .sdf -------------------------------------------------------------------------------- */

static void test_sdf_binary(void)
{
    sdc_grid g, r;
    CHECK(sdc_grid_init(&g, 3, 4, 5) == SDC_OK);
    fill_known(&g);
    sdc_membuf m = { 0 };
    sdc_sink sink = sdc_membuf_sink(&m);
    CHECK(sdc_grid_write_sdf_sink(&g, &sink) == SDC_OK);
    const char *hdr = "#sdf 1\ndim 3 4 5\ndata\n";
    CHECK(m.size == strlen(hdr) + 60 * 4 && memcmp(m.data, hdr, strlen(hdr)) == 0);
    /* Little-endian, x slowest: bytes of value (0,0,1) follow those of (0,0,0). */
    unsigned char want[4];
    put_f32(want, (float)known_value(0, 0, 1), 0);
    CHECK(memcmp(m.data + strlen(hdr) + 4, want, 4) == 0);
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_grid_read_sdf_mem(&r, m.data, m.size, &d) == SDC_OK);
    CHECK(check_known(&r, 3, 4, 5) && r.has_geometry == 0 && r.origin[2] == -0.5);
    sdc_grid_free(&r);
    CHECK(sdc_grid_read_mem(&r, m.data, m.size, &d) == SDC_OK && check_known(&r, 3, 4, 5));
    sdc_grid_free(&r);
    sdc_membuf_free(&m);
    sdc_grid_free(&g);

    /* CRLF line ends and extra blanks. */
    size_t n;
    unsigned char *items = make_items(2, 3, 4, 4, 0, 0, &n);
    const char *h2 = "#sdf 1 \r\ndim  2\t3 4 \r\ndata\r\n";
    append(&m, h2, strlen(h2));
    append(&m, items, n);
    CHECK(sdc_grid_read_sdf_mem(&r, m.data, m.size, &d) == SDC_OK && check_known(&r, 2, 3, 4));
    sdc_grid_free(&r);
    sdc_membuf_free(&m);

    static const struct {
        const char *hdr;
        long adjust;
        sdc_status st;
        const char *sub;
    } cases[] = {
        { "#sdf 2\ndim 2 3 4\ndata\n", 0, SDC_ERR_UNSUPPORTED, "version 2" },
        { "#sdf\ndim 2 3 4\ndata\n", 0, SDC_ERR_FORMAT, "expected '#sdf 1'" },
        { "#sdf x\ndim 2 3 4\ndata\n", 0, SDC_ERR_FORMAT, "version number" },
        { "#sdf 1 extra\ndim 2 3 4\ndata\n", 0, SDC_ERR_FORMAT, "after '#sdf 1'" },
        { "#sdf 1\ndims 2 3 4\ndata\n", 0, SDC_ERR_FORMAT, "expected 'dim NX NY NZ'" },
        { "#sdf 1\ndim 2 3\ndata\n", 0, SDC_ERR_FORMAT, "expected 'dim NX NY NZ'" },
        { "#sdf 1\ndim 2 3 4 5\ndata\n", 0, SDC_ERR_FORMAT, "after 'dim NX NY NZ'" },
        { "#sdf 1\ndim 2 -3 4\ndata\n", 0, SDC_ERR_FORMAT, "non-negative integers" },
        { "#sdf 1\ndim 2 3 4\nfoo\n", 0, SDC_ERR_FORMAT, "expected 'data'" },
        { "#sdf 1\ndim 2 3 4\ndata", 0, SDC_ERR_FORMAT, "line 3" },
        { "#sdf 1\ndim 1 3 4\ndata\n", 0, SDC_ERR_UNSUPPORTED, "1 node along x" },
        { "#sdf 1\ndim 2 3 0\ndata\n", 0, SDC_ERR_UNSUPPORTED, "0 nodes along z" },
        { "#sdf 1\ndim 99999999999999999999999 3 4\ndata\n", 0, SDC_ERR_RANGE, "too large" },
        { "#sdf 1\ndim 2048 2048 1024\ndata\n", 0, SDC_ERR_RANGE, "limit" },
        { "#sdf 1\ndim 2 3 4\ndata\n", -1, SDC_ERR_FORMAT, "expected 96 bytes" },
        { "#sdf 1\ndim 2 3 4\ndata\n", -96, SDC_ERR_FORMAT, "got 0" },
        { "#sdf 1\ndim 2 3 4\ndata\n", 3, SDC_ERR_FORMAT, "3 unexpected bytes" },
    };
    unsigned char buf[200] = { 0 };
    memcpy(buf, items, n);
    for (size_t t = 0; t < sizeof cases / sizeof cases[0]; t++) {
        append(&m, cases[t].hdr, strlen(cases[t].hdr));
        append(&m, buf, (size_t)((long)n + cases[t].adjust));
        sdc_status st = sdc_grid_read_sdf_mem(&r, m.data, m.size, &d);
        CHECKF(st == cases[t].st && has(&d, cases[t].sub) && zeroed(&r),
               "case %zu: status %d want %d, message \"%s\" should contain \"%s\"", t, (int)st,
               (int)cases[t].st, d.msg, cases[t].sub);
        sdc_membuf_free(&m);
    }
    /* Non-finite value at node (1,2,3). */
    put_f32(buf + 4 * ((1 * 3 + 2) * 4 + 3), NAN, 0);
    append(&m, "#sdf 1\ndim 2 3 4\ndata\n", 22);
    append(&m, buf, n);
    CHECK(sdc_grid_read_sdf_mem(&r, m.data, m.size, &d) == SDC_ERR_NUMERIC);
    CHECKF(has(&d, "(1,2,3)") && zeroed(&r), "%s", d.msg);
    sdc_membuf_free(&m);
    free(items);
}

/* Batty's SDFGen text: values i fastest, with origin and dx. */
static char *sdfgen_text(size_t ni, size_t nj, size_t nk, const char *head)
{
    size_t cap = 64 + ni * nj * nk * 32;
    char *s = malloc(cap), *p = s;
    p += snprintf(p, cap, "%s", head);
    for (size_t k = 0; k < nk; k++)
        for (size_t j = 0; j < nj; j++)
            for (size_t i = 0; i < ni; i++)
                p += snprintf(p, cap - (size_t)(p - s), "%g\n", known_value(i, j, k));
    return s;
}

static void test_sdf_text(void)
{
    char *s = sdfgen_text(2, 3, 4, "2 3 4\n1.5 -2 0.5\n0.25\n");
    sdc_grid g;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECKF(sdc_grid_read_sdf_mem(&g, s, strlen(s), &d) == SDC_OK, "%s", d.msg);
    CHECK(check_known(&g, 2, 3, 4));
    CHECK(g.has_geometry == 1 && g.origin[0] == 1.5 && g.origin[1] == -2 && g.origin[2] == 0.5);
    CHECK(g.spacing[0] == 0.25 && g.spacing[1] == 0.25 && g.spacing[2] == 0.25);
    /* Value 1 of the file (i fastest) is node (1,0,0). */
    CHECK(g.values[sdc_grid_index(&g, 1, 0, 0)] == (float)known_value(1, 0, 0));
    sdc_grid_free(&g);
    CHECK(sdc_grid_read_mem(&g, s, strlen(s), &d) == SDC_OK && check_known(&g, 2, 3, 4));
    sdc_grid_free(&g);
    free(s);
    /* Values on one line, CRLF, exponents. */
    const char *t = "2 2 2\r\n0 0 0\r\n1e-1\r\n-1 2 3 4 5e0 6 7 +8\r\n";
    CHECK(sdc_grid_read_sdf_mem(&g, t, strlen(t), &d) == SDC_OK);
    CHECK(g.values[sdc_grid_index(&g, 1, 1, 1)] == 8.0f && g.values[sdc_grid_index(&g, 0, 0, 1)] == 5.0f);
    CHECK(g.values[sdc_grid_index(&g, 1, 0, 0)] == 2.0f && g.spacing[0] == 0.1);
    sdc_grid_free(&g);
    t = "2 2 2 0 0 0 1 3.40282347e+38 -3.40282347e+38 0 0 0 0 0 1e-50\n";
    CHECK(sdc_grid_read_sdf_mem(&g, t, strlen(t), &d) == SDC_OK);
    CHECK(g.values[0] == FLT_MAX && g.values[sdc_grid_index(&g, 1, 0, 0)] == -FLT_MAX);
    CHECK(g.values[sdc_grid_index(&g, 1, 1, 1)] == 0.0f);
    sdc_grid_free(&g);

    static const struct {
        const char *text;
        sdc_status st;
        const char *sub;
    } cases[] = {
        { "hello world\n", SDC_ERR_FORMAT, "not a grid .sdf file" },
        { "", SDC_ERR_FORMAT, "empty" },
        { "  \n", SDC_ERR_FORMAT, "truncated SDFGen .sdf header" },
        { "2 2", SDC_ERR_FORMAT, "truncated" },
        { "2 2 x\n", SDC_ERR_FORMAT, "'x' is not a node count" },
        { "2 2 2.5\n", SDC_ERR_FORMAT, "'2.5' is not a node count" },
        { "2 2 99999999999999999999999\n", SDC_ERR_RANGE, "too large" },
        { "2 2 2\n0 0\n", SDC_ERR_FORMAT, "missing origin z" },
        { "2 2 2\n0 0 q\n1\n", SDC_ERR_FORMAT, "origin z 'q' is not a number" },
        { "2 2 2\n0 0 0\n", SDC_ERR_FORMAT, "missing spacing dx" },
        { "2 2 2\n0 0 0\n0\n1 2 3 4 5 6 7 8\n", SDC_ERR_FORMAT, "must be positive" },
        { "2 2 2\n0 0 0\n-1\n1 2 3 4 5 6 7 8\n", SDC_ERR_FORMAT, "must be positive" },
        { "2 2 2\n0 0 0\nnan\n1 2 3 4 5 6 7 8\n", SDC_ERR_NUMERIC, "spacing dx is not finite" },
        /* Geometry must fit the float32 coordinates of mesh vertices (issue 16). */
        { "2 2 2\n1e39 0 0\n1\n1 2 3 4 5 6 7 8\n", SDC_ERR_RANGE, "float32 range" },
        { "3 2 2\n1e38 0 0\n2e38\n1 2 3 4 5 6 7 8 9 10 11 12\n", SDC_ERR_RANGE,
          "nodes along x span [1e+38, 5e+38]" },
        { "2 2 2\n0 3e38 0\n1e38\n1 2 3 4 5 6 7 8\n", SDC_ERR_RANGE, "along y" },
        { "2 2 2\n0 0 0\n1e-39\n1 2 3 4 5 6 7 8\n", SDC_ERR_RANGE, "smallest normal float32" },
        { "2 2 2\ninf 0 0\n1\n1 2 3 4 5 6 7 8\n", SDC_ERR_NUMERIC, "origin x is not finite" },
        { "1 2 2\n0 0 0\n1\n1 2 3 4\n", SDC_ERR_UNSUPPORTED, "1 node along x" },
        { "2048 2048 1024\n0 0 0\n1\n1\n", SDC_ERR_RANGE, "limit" },
        { "100 100 100\n0 0 0\n1\n1 2 3\n", SDC_ERR_FORMAT, "need at least" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4 5 6 7\n", SDC_ERR_FORMAT, "expected 8 values, found 7" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4 5 6 7 8 9\n", SDC_ERR_FORMAT, "unexpected text after the 8" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4\n5 6 7 8\n9\n", SDC_ERR_FORMAT, "line 6" },
        { "2 2 2\n0 0 0\n1\n1 2 nan 4 5 6 7 8\n", SDC_ERR_NUMERIC, "(0,1,0)" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4 5 -inf 7 8\n", SDC_ERR_NUMERIC, "(1,0,1)" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4 5 6 1e39 8\n", SDC_ERR_NUMERIC, "float32 range" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4 5 6 -3.5e38 8\n", SDC_ERR_NUMERIC, "float32 range" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4 1.5x 6 7 8\n", SDC_ERR_FORMAT, "'1.5x' is not a number" },
        { "2 2 2\n0 0 0\n1\n1 2 3 4 5 6 7 "
          "8888888888888888888888888888888888888888888888888888888888888888888\n",
          SDC_ERR_FORMAT, "is not a number" },
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        size_t len = strlen(cases[c].text);
        char *copy = malloc(len + 1); /* exact size, so ASan sees any over-read */
        memcpy(copy, cases[c].text, len);
        sdc_status st = sdc_grid_read_sdf_mem(&g, copy, len, &d);
        CHECKF(st == cases[c].st && has(&d, cases[c].sub) && zeroed(&g),
               "case %zu: status %d want %d, message \"%s\" should contain \"%s\"", c, (int)st,
               (int)cases[c].st, d.msg, cases[c].sub);
        free(copy);
    }
}

/* ---- truncation and corruption sweeps ---------------------------------------------------- */

typedef struct fixture {
    const char *name;
    unsigned char *data;
    size_t size;
    size_t ok_prefix; /* shortest prefix that is still valid (text may lose its last '\n') */
} fixture;

static size_t make_fixtures(fixture *fx)
{
    sdc_grid g;
    sdc_grid_init(&g, 2, 2, 3);
    fill_known(&g);
    size_t nf = 0;
    sdc_membuf m = { 0 };
    sdc_sink sink = sdc_membuf_sink(&m);
    sdc_grid_write_npy_sink(&g, &sink);
    fx[nf++] = (fixture){ "npy v1", m.data, m.size, m.size };
    memset(&m, 0, sizeof m);
    size_t n;
    unsigned char *items = make_items(2, 2, 3, 8, 1, 1, &n);
    build_npy(&m, 2, 0, "{'descr': '>f8', 'fortran_order': True, 'shape': (2, 2, 3), }", 1,
              items, n);
    free(items);
    fx[nf++] = (fixture){ "npy v2", m.data, m.size, m.size };
    memset(&m, 0, sizeof m);
    sink = sdc_membuf_sink(&m);
    sdc_grid_write_sdf_sink(&g, &sink);
    fx[nf++] = (fixture){ "sdf binary", m.data, m.size, m.size };
    memset(&m, 0, sizeof m);
    /* Last value a single digit, so only dropping the final '\n' keeps a valid file. */
    const char *t = "2 2 3\n-0.5 -0.5 -0.5\n0.5\n-1.25\n2\n3e-1\n4\n5\n6\n7\n8\n9\n10\n-11\n7\n";
    append(&m, t, strlen(t));
    fx[nf++] = (fixture){ "sdf text", m.data, m.size, m.size - 1 };
    sdc_grid_free(&g);
    return nf;
}

static void test_truncation_sweep(void)
{
    fixture fx[4];
    size_t nf = make_fixtures(fx);
    for (size_t f = 0; f < nf; f++) {
        sdc_grid g;
        sdc_diag d = { { 0 }, 0, 0 };
        CHECKF(sdc_grid_read_mem(&g, fx[f].data, fx[f].size, &d) == SDC_OK, "%s: %s",
               fx[f].name, d.msg);
        sdc_grid_free(&g);
        for (size_t len = 0; len < fx[f].size; len++) {
            unsigned char *copy = malloc(len ? len : 1);
            memcpy(copy, fx[f].data, len);
            sdc_status st = sdc_grid_read_mem(&g, copy, len, &d);
            if (len < fx[f].ok_prefix)
                CHECKF(st != SDC_OK && zeroed(&g) && d.msg[0], "%s truncated to %zu: %d",
                       fx[f].name, len, (int)st);
            else
                CHECKF(st == SDC_OK, "%s truncated to %zu: %s", fx[f].name, len, d.msg);
            sdc_grid_free(&g);
            /* The format-specific readers too. */
            if (f < 2) st = sdc_grid_read_npy_mem(&g, copy, len, &d);
            else st = sdc_grid_read_sdf_mem(&g, copy, len, &d);
            CHECK((st != SDC_OK) == (len < fx[f].ok_prefix));
            sdc_grid_free(&g);
            free(copy);
        }
        free(fx[f].data);
    }
}

static void test_corruption_sweep(void)
{
    fixture fx[4];
    size_t nf = make_fixtures(fx);
    uint64_t s = 0x9e3779b97f4a7c15ull;
    size_t ok = 0, bad = 0;
    for (size_t f = 0; f < nf; f++) {
        for (int it = 0; it < 1000; it++) {
            unsigned char *copy = malloc(fx[f].size);
            memcpy(copy, fx[f].data, fx[f].size);
            int flips = 1 + (int)(rng_next(&s) % 4);
            for (int c = 0; c < flips; c++) {
                /* Mostly in the header, where the parsing is. */
                size_t span = rng_next(&s) % 4 ? (fx[f].size < 140 ? fx[f].size : 140) : fx[f].size;
                size_t at = (size_t)(rng_next(&s) % span);
                uint64_t r = rng_next(&s);
                if (r % 3 == 0) copy[at] = (unsigned char)(r >> 8);
                else if (r % 3 == 1) copy[at] ^= (unsigned char)(1u << (r >> 8 & 7));
                else copy[at] = "0123456789 ,()'{}:\n-.e#"[(r >> 8) % 24];
            }
            size_t len = rng_next(&s) % 8 ? fx[f].size : (size_t)(rng_next(&s) % fx[f].size);
            sdc_grid g;
            sdc_diag d = { { 0 }, 0, 0 };
            sdc_status st = sdc_grid_read_mem(&g, copy, len, &d);
            if (st == SDC_OK) {
                ok++;
                size_t nn = g.nx * g.ny * g.nz;
                int fine = g.nx >= 2 && g.ny >= 2 && g.nz >= 2 && nn <= 4096;
                for (size_t t = 0; fine && t < nn; t++) fine = isfinite(g.values[t]);
                CHECK(fine);
            } else {
                bad++;
                CHECK(zeroed(&g) && d.msg[0] != 0);
            }
            sdc_grid_free(&g);
            free(copy);
        }
        free(fx[f].data);
    }
    CHECK(ok + bad == 4000 && bad > 1000);
}

/* sdc_grid_read streams .npy files (straight into the grid, or by chunks): for every version,
 * dtype, byte order and array order it must give the grid and the diagnostics (message after
 * the "'PATH': " prefix, offset) that sdc_grid_read_npy_mem gives on the same bytes. Sizes
 * include grids of several read chunks, and files with non-finite values, placed so the first
 * bad value in file order is not the first in C order. */
static void put_item(unsigned char *items, size_t s, int item, int big, double v)
{
    if (item == 4) put_f32(items + 4 * s, (float)v, big);
    else put_f64(items + 8 * s, v, big);
}

static void file_vs_mem(const char *path, const sdc_membuf *m, const char *what)
{
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(m->data, 1, m->size, f) == m->size);
    fclose(f);
    sdc_grid gm, gf;
    sdc_diag dm = { { 0 }, 0, -1 }, df = { { 0 }, 0, -1 };
    sdc_status sm = sdc_grid_read_npy_mem(&gm, m->data, m->size, &dm);
    sdc_status sf = sdc_grid_read(&gf, path, &df);
    CHECKF(sm == sf, "%s: mem %d (%s), file %d (%s)", what, (int)sm, dm.msg, (int)sf, df.msg);
    if (sm == SDC_OK && sf == SDC_OK) {
        size_t n = gm.nx * gm.ny * gm.nz;
        CHECKF(gf.nx == gm.nx && gf.ny == gm.ny && gf.nz == gm.nz && gf.has_geometry == 0 &&
                   memcmp(gf.values, gm.values, n * sizeof(float)) == 0 &&
                   memcmp(gf.origin, gm.origin, sizeof gm.origin) == 0 &&
                   memcmp(gf.spacing, gm.spacing, sizeof gm.spacing) == 0,
               "%s: grids differ", what);
    } else if (sm == sf) {
        char want[sizeof df.msg + 512];
        snprintf(want, sizeof want, "'%s': %s", path, dm.msg);
        CHECKF(strcmp(df.msg, want) == 0 && df.offset == dm.offset, "%s: '%s' @%lld vs '%s' @%lld",
               what, df.msg, df.offset, want, dm.offset);
        CHECK(zeroed(&gf));
    }
    sdc_grid_free(&gf);
    /* sdc_grid_read_mapped: the same grid and diagnostics; mapped for '<f4' C order. */
    sdc_grid gp;
    sdc_diag dp = { { 0 }, 0, -1 };
    sdc_status sp = sdc_grid_read_mapped(&gp, path, &dp);
    CHECKF(sp == sf && strcmp(dp.msg, df.msg) == 0 && dp.offset == df.offset,
           "%s: mapped %d (%s), read %d (%s)", what, (int)sp, dp.msg, (int)sf, df.msg);
    if (sp == SDC_OK && sm == SDC_OK) {
        size_t n = gm.nx * gm.ny * gm.nz;
        /* the header's text (the preamble holds NUL bytes): a little-endian float32 C-order
           file whose data start 4-byte aligned is mapped */
        char hdr[512] = "";
        size_t hl = m->size < sizeof hdr - 1 ? m->size : sizeof hdr - 1, o = 0;
        for (size_t q = 0; q < hl; q++)
            if (m->data[q]) hdr[o++] = (char)m->data[q];
        hdr[o] = 0;
        size_t off = 0;
        for (size_t q = 0; q < m->size && q < 70000; q++)
            if (m->data[q] == '\n') {
                off = q + 1;
                break;
            }
        int plain = strstr(hdr, "'<f4'") && !strstr(hdr, "True") && off % 4 == 0;
        CHECKF(gp.nx == gm.nx && gp.ny == gm.ny && gp.nz == gm.nz &&
                   memcmp(gp.values, gm.values, n * sizeof(float)) == 0 &&
                   (gp.mapping != NULL) == (plain != 0),
               "%s: mapped grid differs (mapping %p)", what, gp.mapping);
        /* Copy-on-write: the process's values change, the file does not. */
        gp.values[0] = 12345.0f;
        sdc_grid again;
        CHECK(sdc_grid_read(&again, path, &dp) == SDC_OK && again.values[0] == gm.values[0]);
        sdc_grid_free(&again);
    } else if (sp) {
        CHECK(zeroed(&gp));
    }
    sdc_grid_free(&gp);
    sdc_grid_free(&gm);
}

static void test_npy_file_vs_mem(void)
{
    char dir[] = "/tmp/sdc-npyf-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[300];
    snprintf(path, sizeof path, "%s/g.npy", dir);
    static const char *const descr[2][2] = { { "<f4", ">f4" }, { "<f8", ">f8" } };
    static const size_t shapes[4][3] = { { 2, 3, 4 }, { 3, 1, 5 }, { 70, 66, 65 },
                                         { 110, 100, 96 } };
    for (int sh = 0; sh < 4; sh++)
        for (int major = 1; major <= 3; major++)
            for (int f8 = 0; f8 < 2; f8++)
                for (int big = 0; big < 2; big++)
                    for (int fo = 0; fo < 2; fo++)
                        for (int bad = 0; bad < 3; bad++) {
                            if (sh == 2 && major != 1 + (f8 + big + fo) % 3) continue;
                            /* Several pieces of the read-into-place path. */
                            if (sh == 3 && (major != 1 || f8 || big || fo)) continue;
                            size_t nx = shapes[sh][0], ny = shapes[sh][1], nz = shapes[sh][2];
                            int item = f8 ? 8 : 4;
                            char dict[128], what[160];
                            snprintf(dict, sizeof dict,
                                     "{'descr': '%s', 'fortran_order': %s, 'shape': (%zu, %zu, "
                                     "%zu), }", descr[f8][big], fo ? "True" : "False", nx, ny, nz);
                            snprintf(what, sizeof what, "v%d %s bad=%d", major, dict, bad);
                            size_t n;
                            unsigned char *items = make_items(nx, ny, nz, item, big, fo, &n);
                            size_t nodes = nx * ny * nz;
                            if (bad == 1) {
                                /* Item 1 is node (1,0,0) in a Fortran-order file, item
                                 * nx*ny*(nz-1) node (0,0,nz-1): the later one in the file
                                 * is the first bad node in C order. */
                                put_item(items, 1, item, big, NAN);
                                put_item(items, nx * ny * (nz - 1), item, big,
                                         f8 ? 1e300 : (double)INFINITY);
                                put_item(items, nodes / 2, item, big, -INFINITY);
                            } else if (bad == 2) {
                                put_item(items, sh == 3 ? nodes - 3 : 2, item, big,
                                         f8 ? -1e39 : (double)NAN);
                            }
                            sdc_membuf m = { 0 };
                            build_npy(&m, major, 0, dict, 1, items, n);
                            file_vs_mem(path, &m, what);
                            if (bad == 0 && sh != 1) {
                                /* Truncated in the data (the last byte, and half of it), and
                                 * one byte too many. */
                                sdc_membuf t = m;
                                t.size = m.size - 1;
                                file_vs_mem(path, &t, "truncated by 1");
                                t.size = m.size - n / 2;
                                file_vs_mem(path, &t, "truncated by half");
                                append(&m, "", 1);
                                file_vs_mem(path, &m, "one extra byte");
                                /* Truncated in the preamble and header. */
                                for (size_t len = 1; len < 140 && len < m.size; len += 7) {
                                    t.size = len;
                                    file_vs_mem(path, &t, "truncated header");
                                }
                            }
                            sdc_membuf_free(&m);
                            free(items);
                        }
    /* A truncated payload read from a file: the message says how much is missing. */
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 4, 5, 6) == SDC_OK);
    fill_known(&g);
    sdc_diag d = { { 0 }, 0, -1 };
    CHECK(sdc_grid_write_npy(&g, path, &d) == SDC_OK);
    sdc_grid_free(&g);
    CHECK(truncate(path, 128 + 4 * 120 - 10) == 0);
    CHECK(sdc_grid_read(&g, path, &d) == SDC_ERR_FORMAT && zeroed(&g));
    CHECKF(has(&d, path) && has(&d, "truncated .npy data: expected 480 bytes (4 x 5 x 6 x 4), "
                                    "got 470"), "%s", d.msg);
    unlink(path);
    CHECK(rmdir(dir) == 0);
}

/* ---- path API and atomic writes ---------------------------------------------------------- */

static void test_path_api(void)
{
    char dir[] = "/tmp/sdc-grid-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char pn[256], ps[256], pbad[256], pmiss[256];
    snprintf(pn, sizeof pn, "%s/g.npy", dir);
    snprintf(ps, sizeof ps, "%s/g.sdf", dir);
    snprintf(pbad, sizeof pbad, "%s/bad.sdf", dir);
    snprintf(pmiss, sizeof pmiss, "%s/missing.npy", dir);
    sdc_grid g, r;
    CHECK(sdc_grid_init(&g, 4, 3, 5) == SDC_OK);
    fill_known(&g);
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_grid_write_npy(&g, pn, &d) == SDC_OK);
    CHECK(sdc_grid_write_sdf(&g, ps, &d) == SDC_OK);
    CHECK(sdc_grid_read(&r, pn, &d) == SDC_OK && check_known(&r, 4, 3, 5));
    sdc_grid_free(&r);
    CHECK(sdc_grid_read(&r, ps, &d) == SDC_OK && check_known(&r, 4, 3, 5));
    sdc_grid_free(&r);

    /* Errors name the file. */
    CHECK(sdc_grid_read(&r, pmiss, &d) == SDC_ERR_IO && has(&d, pmiss) && zeroed(&r));
    FILE *f = fopen(pbad, "wb");
    fputs("2 2 2\n0 0 0\n1\n1 2 3\n", f);
    fclose(f);
    CHECK(sdc_grid_read(&r, pbad, &d) == SDC_ERR_FORMAT);
    CHECKF(has(&d, pbad) && has(&d, "need at least"), "%s", d.msg);
    CHECK(sdc_grid_read(&r, dir, &d) == SDC_ERR_IO && has(&d, dir));

    /* An empty file is named by its extension, not by the reader content dispatch falls to
     * (an empty .npy was "empty .sdf input", issue 16). */
    static const char *const empties[3][2] = { { "e.npy", "empty .npy file" },
                                               { "e.sdf", "empty .sdf file" },
                                               { "e.grid", "empty file" } };
    for (int e = 0; e < 3; e++) {
        char pe[300];
        snprintf(pe, sizeof pe, "%s/%s", dir, empties[e][0]);
        f = fopen(pe, "wb");
        fclose(f);
        CHECK(sdc_grid_read(&r, pe, &d) == SDC_ERR_FORMAT && zeroed(&r));
        CHECKF(has(&d, pe) && has(&d, empties[e][1]), "%s", d.msg);
        CHECKF(e == 1 || !has(&d, ".sdf"), "%s", d.msg);
        unlink(pe);
    }

    /* A failing write (NaN found after the temporary was created) leaves the old file. */
    unsigned char *before, *after;
    size_t nb, na;
    CHECK(sdc_read_file(pn, 1 << 20, &before, &nb, &d) == SDC_OK);
    g.values[sdc_grid_index(&g, 1, 2, 3)] = NAN;
    CHECK(sdc_grid_write_npy(&g, pn, &d) == SDC_ERR_NUMERIC);
    CHECKF(has(&d, pn) && has(&d, "(1,2,3)"), "%s", d.msg);
    CHECK(sdc_read_file(pn, 1 << 20, &after, &na, &d) == SDC_OK);
    CHECK(na == nb && memcmp(before, after, nb) == 0);
    free(before);
    free(after);
    CHECK(sdc_read_file(ps, 1 << 20, &before, &nb, &d) == SDC_OK);
    CHECK(sdc_grid_write_sdf(&g, ps, &d) == SDC_ERR_NUMERIC && has(&d, "(1,2,3)"));
    CHECK(sdc_read_file(ps, 1 << 20, &after, &na, &d) == SDC_OK);
    CHECK(na == nb && memcmp(before, after, nb) == 0);
    free(before);
    free(after);
    /* Invalid grid, unwritable destination. */
    sdc_grid empty = { 0 };
    CHECK(sdc_grid_write_npy(&empty, pn, &d) == SDC_ERR_INVALID && has(&d, pn));
    char nodir[300];
    snprintf(nodir, sizeof nodir, "%s/no/such/g.npy", dir);
    g.values[sdc_grid_index(&g, 1, 2, 3)] = 0;
    CHECK(sdc_grid_write_npy(&g, nodir, &d) == SDC_ERR_IO && has(&d, "no/such"));
    sdc_grid_free(&g);
    unlink(pn);
    unlink(ps);
    unlink(pbad);
    CHECK(rmdir(dir) == 0); /* fails if a temporary was left behind */
}

/* sdc_grid_read_summary: the geometry and summary of sdc_grid_read_mapped + sdc_grid_stats
 * for a streamed .npy (rows of 70 nodes: several 1 MiB chunks would need more; one chunk here,
 * the 129^3 grid below several) and an .sdf read whole; a non-finite value refused with the
 * reader's message, the outputs zeroed. */
static void test_read_summary(void)
{
    char dir[] = "/tmp/sdc-sum-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char p32[256], psdf[256], pbad[256];
    snprintf(p32, sizeof p32, "%s/a.npy", dir);
    snprintf(psdf, sizeof psdf, "%s/a.sdf", dir);
    snprintf(pbad, sizeof pbad, "%s/bad.npy", dir);
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 9, 7, 70) == SDC_OK);
    fill_known(&g);
    for (size_t i = 0; i < 9 * 7 * 70; i += 5) g.values[i] = -g.values[i];
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_grid_write_npy(&g, p32, &d) == SDC_OK && sdc_grid_write_sdf(&g, psdf, &d) == SDC_OK);
    const char *paths[2] = { p32, psdf };
    for (int k = 0; k < 2; k++)
        for (int l = 0; l < 2; l++) {
            double level = l ? 0.25 : 0.0;
            sdc_grid a, b;
            sdc_grid_summary sa, sb;
            CHECK(sdc_grid_read_mapped(&a, paths[k], &d) == SDC_OK);
            CHECK(sdc_grid_stats(&a, level, &sa) == SDC_OK);
            CHECK(sdc_grid_read_summary(&b, paths[k], level, &sb, &d) == SDC_OK);
            CHECK(a.nx == b.nx && a.ny == b.ny && a.nz == b.nz && b.values == NULL &&
                  memcmp(a.origin, b.origin, sizeof a.origin) == 0 &&
                  memcmp(a.spacing, b.spacing, sizeof a.spacing) == 0 &&
                  a.has_geometry == b.has_geometry);
            CHECK(memcmp(&sa, &sb, sizeof sa) == 0 && sb.sign_change_cells > 0);
            sdc_grid_free(&a);
            sdc_grid_free(&b);
        }
    {
        /* 129^3 nodes: nine 1 MiB chunks of rows */
        char pbig[256];
        snprintf(pbig, sizeof pbig, "%s/big.npy", dir);
        sdc_grid h;
        CHECK(sdc_grid_init(&h, 129, 129, 129) == SDC_OK);
        for (size_t i = 0; i < 129 * 129 * 129; i++)
            h.values[i] = (float)sin(0.37 * (double)i) - 0.1f;
        CHECK(sdc_grid_write_npy(&h, pbig, &d) == SDC_OK);
        sdc_grid_summary sa, sb;
        sdc_grid b;
        CHECK(sdc_grid_stats(&h, 0.0, &sa) == SDC_OK);
        CHECK(sdc_grid_read_summary(&b, pbig, 0.0, &sb, &d) == SDC_OK);
        CHECK(memcmp(&sa, &sb, sizeof sa) == 0 && b.nx == 129 && b.values == NULL);
        sdc_grid_free(&b);
        sdc_grid_free(&h);
        remove(pbig);
    }
    g.values[9 * 7 * 70 - 3] = NAN;
    /* written by hand: the writers refuse non-finite values */
    sdc_membuf m = { 0 };
    build_npy(&m, 1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (9, 7, 70), }", 1,
              g.values, 9 * 7 * 70 * sizeof(float));
    FILE *f = fopen(pbad, "wb");
    CHECK(f && fwrite(m.data, 1, m.size, f) == m.size && fclose(f) == 0);
    sdc_membuf_free(&m);
    sdc_grid r, r2;
    sdc_grid_summary s;
    sdc_diag d2 = { { 0 }, 0, 0 };
    CHECK(sdc_grid_read_summary(&r, pbad, 0.0, &s, &d) == SDC_ERR_NUMERIC);
    CHECK(sdc_grid_read_mapped(&r2, pbad, &d2) == SDC_ERR_NUMERIC);
    CHECKF(strcmp(d.msg, d2.msg) == 0 && has(&d, "(8,6,67)"), "%s | %s", d.msg, d2.msg);
    CHECK(zeroed(&r) && s.nodes == 0);
    CHECK(sdc_grid_read_summary(&r, p32, NAN, &s, &d) == SDC_ERR_INVALID);
    CHECK(sdc_grid_read_summary(&r, pbad, 0.0, NULL, &d) == SDC_ERR_INVALID);
    remove(p32);
    remove(psdf);
    remove(pbad);
    rmdir(dir);
    sdc_grid_free(&g);
}

static void test_writer_invalid(void)
{
    sdc_membuf m = { 0 };
    sdc_sink sink = sdc_membuf_sink(&m);
    sdc_grid g = { 0 };
    CHECK(sdc_grid_write_npy_sink(NULL, &sink) == SDC_ERR_INVALID);
    CHECK(sdc_grid_write_npy_sink(&g, &sink) == SDC_ERR_INVALID);
    CHECK(sdc_grid_write_sdf_sink(&g, &sink) == SDC_ERR_INVALID);
    CHECK(sdc_grid_init(&g, 2, 2, 2) == SDC_OK);
    CHECK(sdc_grid_write_npy_sink(&g, NULL) == SDC_ERR_INVALID);
    g.values[3] = INFINITY;
    CHECK(sdc_grid_write_npy_sink(&g, &sink) == SDC_ERR_NUMERIC);
    CHECK(sdc_grid_write_sdf_sink(&g, &sink) == SDC_ERR_NUMERIC);
    CHECK(m.size == 0); /* nothing written before the check */
    sdc_grid_free(&g);
    sdc_membuf_free(&m);
}

/* ---- geometry ---------------------------------------------------------------------------- */

/* Node positions must be finite float32 (meshes store float32 vertices) and the spacing at
 * least the smallest normal float32; sdc_grid_set_bounds refuses anything else and leaves the
 * grid as it was (issue 16: --bounds 0 0 0 1e308 1 1 was accepted, then blamed on the output). */
static void test_geometry(void)
{
    sdc_grid g;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_grid_init(&g, 2, 3, 3) == SDC_OK);
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_OK);
    double lo[3] = { 0, 0, 0 }, hi[3] = { 1e308, 1, 1 };
    CHECK(sdc_grid_set_bounds(&g, lo, hi) == SDC_ERR_RANGE);
    CHECK(g.origin[0] == -0.5 && g.spacing[0] == 1.0 && g.spacing[1] == 0.5 && !g.has_geometry);
    CHECK(sdc_grid_check_bounds(&g, lo, hi, &d) == SDC_ERR_RANGE);
    CHECKF(has(&d, "along x") && has(&d, "float32 range"), "%s", d.msg);
    lo[0] = -3e38, hi[0] = 3e38; /* a spacing beyond FLT_MAX is fine: the nodes are not */
    CHECK(sdc_grid_check_bounds(&g, lo, hi, &d) == SDC_OK);
    CHECK(sdc_grid_set_bounds(&g, lo, hi) == SDC_OK && g.spacing[0] == 6e38 && g.has_geometry);
    lo[0] = 0, hi[0] = 1, hi[1] = 2e-38; /* 3 nodes along y: spacing 1e-38 < FLT_MIN */
    CHECK(sdc_grid_set_bounds(&g, lo, hi) == SDC_ERR_RANGE && g.spacing[0] == 6e38);
    CHECK(sdc_grid_check_bounds(&g, lo, hi, &d) == SDC_ERR_RANGE);
    CHECKF(has(&d, "spacing along y") && has(&d, "smallest normal float32"), "%s", d.msg);
    hi[1] = 1, lo[2] = 1; /* hi == lo */
    CHECK(sdc_grid_check_bounds(&g, lo, hi, &d) == SDC_ERR_INVALID && has(&d, "z"));
    lo[2] = NAN;
    CHECK(sdc_grid_set_bounds(&g, lo, hi) == SDC_ERR_INVALID);
    CHECK(sdc_grid_check_bounds(&g, lo, hi, &d) == SDC_ERR_INVALID && has(&d, "finite"));
    CHECK(sdc_grid_check_bounds(&g, NULL, hi, &d) == SDC_ERR_INVALID);
    /* A geometry set by hand is checked the same way. */
    sdc_grid_free(&g);
    CHECK(sdc_grid_init(&g, 2, 3, 3) == SDC_OK);
    g.origin[2] = 1e39;
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_ERR_RANGE && has(&d, "along z"));
    g.origin[2] = INFINITY;
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_ERR_INVALID && has(&d, "origin z"));
    g.origin[2] = 0, g.spacing[2] = 2e38; /* last node at 4e38 */
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_ERR_RANGE && has(&d, "4e+38"));
    g.spacing[2] = 0;
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_ERR_INVALID && has(&d, "spacing along z"));
    g.spacing[2] = NAN;
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_ERR_INVALID);
    g.spacing[2] = 1, g.nz = 1;
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_ERR_INVALID);
    g.nz = 3;
    CHECK(sdc_grid_check_geometry(&g, &d) == SDC_OK);
    CHECK(sdc_grid_check_geometry(NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_grid_check_geometry(&g, NULL) == SDC_OK);
    sdc_grid_free(&g);
}

/* ---- sdc_grid_stats ---------------------------------------------------------------------- */

static void naive_stats(const sdc_grid *g, double level, sdc_grid_summary *s)
{
    memset(s, 0, sizeof *s);
    s->min = INFINITY;
    s->max = -INFINITY;
    for (size_t i = 0; i < g->nx; i++)
        for (size_t j = 0; j < g->ny; j++)
            for (size_t k = 0; k < g->nz; k++) {
                double v = g->values[sdc_grid_index(g, i, j, k)];
                s->nodes++;
                if (!isfinite(v)) {
                    s->nonfinite++;
                } else {
                    if (v < s->min) s->min = v;
                    if (v > s->max) s->max = v;
                    if (v < level) s->inside++;
                }
                if (i + 1 < g->nx && j + 1 < g->ny && k + 1 < g->nz) {
                    int in = 0;
                    for (int c = 0; c < 8; c++)
                        in += g->values[sdc_grid_index(g, i + (c & 1), j + (c >> 1 & 1),
                                                       k + (c >> 2))] < level;
                    s->sign_change_cells += in != 0 && in != 8;
                }
            }
    s->cells = (g->nx - 1) * (g->ny - 1) * (g->nz - 1);
}

static int same_stats(const sdc_grid_summary *a, const sdc_grid_summary *b)
{
    return a->nodes == b->nodes && a->cells == b->cells && a->min == b->min && a->max == b->max &&
           a->nonfinite == b->nonfinite && a->inside == b->inside &&
           a->sign_change_cells == b->sign_change_cells;
}

static void test_stats(void)
{
    sdc_grid g;
    sdc_grid_summary s, ref;
    CHECK(sdc_grid_init(&g, 3, 3, 3) == SDC_OK);
    for (size_t t = 0; t < 27; t++) g.values[t] = 1;
    g.values[sdc_grid_index(&g, 1, 1, 1)] = -1;
    CHECK(sdc_grid_stats(&g, 0, &s) == SDC_OK);
    CHECK(s.nodes == 27 && s.cells == 8 && s.min == -1 && s.max == 1 && s.inside == 1);
    CHECK(s.sign_change_cells == 8 && s.nonfinite == 0);
    CHECK(sdc_grid_stats(&g, 2, &s) == SDC_OK && s.inside == 27 && s.sign_change_cells == 0);
    CHECK(sdc_grid_stats(&g, NAN, &s) == SDC_ERR_INVALID);
    CHECK(sdc_grid_stats(NULL, 0, &s) == SDC_ERR_INVALID);
    sdc_grid_free(&g);

    CHECK(sdc_grid_init(&g, 37, 29, 33) == SDC_OK);
    double c[3] = { 0.03, -0.05, 0.02 };
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_TORUS, c) == SDC_OK);
    g.values[100] = NAN;
    naive_stats(&g, 0.01, &ref);
    CHECK(ref.sign_change_cells > 100);
    int saved = omp_get_max_threads();
    for (int th = 1; th <= 3; th++) {
        omp_set_num_threads(th);
        CHECK(sdc_grid_stats(&g, 0.01, &s) == SDC_OK);
        CHECKF(same_stats(&s, &ref), "threads %d: %zu/%zu sign cells, %zu/%zu inside", th,
               s.sign_change_cells, ref.sign_change_cells, s.inside, ref.inside);
    }
    omp_set_num_threads(saved);
    sdc_grid_free(&g);

    /* Rows across the 64-node words, exact-level values, infinities and NaN, levels that are
     * not floats: the bit-sliced counts equal the naive ones. */
    static const size_t nzs[] = { 2, 3, 63, 64, 65, 66, 127, 128, 129, 200 };
    static const double levels[] = { 0.0, 0.1, -0.3, 1e-40, 0.5 };
    uint32_t r = 12345;
    for (size_t t = 0; t < sizeof nzs / sizeof *nzs; t++) {
        CHECK(sdc_grid_init(&g, 3 + t % 3, 2 + t % 4, nzs[t]) == SDC_OK);
        for (size_t x = 0; x < g.nx * g.ny * g.nz; x++) {
            r = r * 1664525u + 1013904223u;
            unsigned q = r >> 24;
            g.values[x] = q < 8 ? INFINITY : q < 16 ? -INFINITY : q < 20 ? NAN
                          : q < 60 ? 0.0f : q < 80 ? 0.1f : (float)((int)(q % 7) - 3) * 0.25f;
        }
        for (size_t l = 0; l < sizeof levels / sizeof *levels; l++) {
            naive_stats(&g, levels[l], &ref);
            CHECK(sdc_grid_stats(&g, levels[l], &s) == SDC_OK);
            CHECKF(same_stats(&s, &ref), "nz %zu level %g: %zu/%zu sign cells, %zu/%zu inside, "
                   "%zu/%zu nonfinite, min %g/%g max %g/%g", nzs[t], levels[l],
                   s.sign_change_cells, ref.sign_change_cells, s.inside, ref.inside,
                   s.nonfinite, ref.nonfinite, s.min, ref.min, s.max, ref.max);
        }
        sdc_grid_free(&g);
    }
}

/* ---- tool mode for the numpy interop script ---------------------------------------------- */

static int tool(int argc, char **argv)
{
    sdc_diag d = { { 0 }, 0, 0 };
    if (argc == 6 && strcmp(argv[1], "--write-npy") == 0) {
        sdc_grid g;
        if (sdc_grid_init(&g, strtoul(argv[3], NULL, 10), strtoul(argv[4], NULL, 10),
                          strtoul(argv[5], NULL, 10)))
            return 2;
        fill_known(&g);
        sdc_status st = sdc_grid_write_npy(&g, argv[2], &d);
        sdc_grid_free(&g);
        if (st) fprintf(stderr, "%s\n", d.msg);
        return st ? 1 : 0;
    }
    if (argc == 3 && strcmp(argv[1], "--dump") == 0) {
        sdc_grid g;
        if (sdc_grid_read(&g, argv[2], &d)) {
            fprintf(stderr, "%s\n", d.msg);
            return 1;
        }
        printf("%zu %zu %zu %d\n", g.nx, g.ny, g.nz, g.has_geometry);
        for (size_t t = 0; t < g.nx * g.ny * g.nz; t++) printf("%.9g\n", (double)g.values[t]);
        sdc_grid_free(&g);
        return 0;
    }
    fprintf(stderr, "usage: test_grid_io [--write-npy PATH NX NY NZ | --dump PATH]\n");
    return 2;
}

int main(int argc, char **argv)
{
    if (argc > 1) return tool(argc, argv);
    RUN(test_npy_roundtrip);
    RUN(test_npy_variants);
    RUN(test_npy_fortran_explicit);
    RUN(test_npy_header_formatting);
    RUN(test_npy_errors);
    RUN(test_npy_numeric);
    RUN(test_sdf_binary);
    RUN(test_sdf_text);
    RUN(test_truncation_sweep);
    RUN(test_corruption_sweep);
    RUN(test_path_api);
    RUN(test_npy_file_vs_mem);
    RUN(test_read_summary);
    RUN(test_writer_invalid);
    RUN(test_geometry);
    RUN(test_stats);
    return check_report();
}
