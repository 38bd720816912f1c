/* Single-view reconstruction's views (sdc/svr.h): viewpoints in range and fixed by (id, seed,
 * k), the greyscale rendering (the shape in the middle on white, the same bits for 1 and 2
 * threads, luma of the RGB render), the .sdcv round trip to the same bytes, and every
 * truncation and a sweep of corruptions refused with the views zeroed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"
#include "sdc/render.h"
#include "support/check.h"
#include "support/fixtures.h"

static void test_viewpoints(void)
{
    float a0, e0, a1, e1;
    int distinct = 0;
    for (int k = 0; k < 200; k++) {
        sdc_svr_viewpoint("shape-1", 7, k, &a0, &e0);
        sdc_svr_viewpoint("shape-1", 7, k, &a1, &e1);
        CHECK(a0 == a1 && e0 == e1);
        CHECK(a0 >= 0.0f && a0 < 360.0f && e0 >= 10.0f && e0 < 40.0f);
        sdc_svr_viewpoint("shape-2", 7, k, &a1, &e1);
        distinct += a0 != a1;
        sdc_svr_viewpoint("shape-1", 8, k, &a1, &e1);
        distinct += a0 != a1;
    }
    CHECK(distinct == 400);
}

static void test_render(void)
{
    sdc_mesh m = { 0 };
    double c[3] = { 0, 0, 0 };
    fixture_icosphere_mesh(&m, 3, 0.25, c);
    int S = 48;
    uint8_t *g1 = malloc((size_t)S * S), *g2 = malloc((size_t)S * S);
    CHECK(sdc_svr_render(&m, 30.0f, 20.0f, S, 1, g1) == SDC_OK);
    CHECK(sdc_svr_render(&m, 30.0f, 20.0f, S, 2, g2) == SDC_OK);
    CHECK(memcmp(g1, g2, (size_t)S * S) == 0);
    /* white corners, a shaded (grey) centre */
    CHECK(g1[0] == 255 && g1[S - 1] == 255 && g1[(size_t)S * S - 1] == 255);
    CHECK(g1[(size_t)(S / 2) * S + S / 2] < 250 && g1[(size_t)(S / 2) * S + S / 2] > 20);
    /* the luma of the renderer's own RGB image */
    sdc_render_options o;
    sdc_render_options_default(&o);
    o.width = o.height = S;
    o.ss = 3;
    o.azimuth = 30;
    o.elevation = 20;
    o.perspective = 1;
    o.fov = SDC_SVR_FOV;
    o.margin = 0;
    o.fit_bounds = 1;
    for (int a = 0; a < 3; a++) o.lo[a] = -SDC_SVR_FIT, o.hi[a] = SDC_SVR_FIT;
    uint8_t *rgb = malloc(3 * (size_t)S * S);
    CHECK(sdc_render_mesh(&m, NULL, &o, 1, rgb) == SDC_OK);
    int same = 1;
    for (size_t i = 0; i < (size_t)S * S; i++)
        same &= g1[i] == (uint8_t)((77u * rgb[3 * i] + 150u * rgb[3 * i + 1] + 29u * rgb[3 * i + 2] + 128u) >> 8);
    CHECK(same);
    CHECK(sdc_svr_render(&m, 0, 0, 7, 1, g1) == SDC_ERR_INVALID);
    CHECK(sdc_svr_render(&m, NAN, 0, S, 1, g1) == SDC_ERR_INVALID);
    free(rgb);
    free(g1);
    free(g2);
    sdc_mesh_free(&m);
}

static void test_file(void)
{
    sdc_svr_views v;
    CHECK(sdc_svr_views_alloc(&v, 3, 8) == SDC_OK);
    const char *ids[3] = { "a", "kicad-DIP-8_W7.62mm", "a" };
    for (size_t i = 0; i < 3; i++) {
        strcpy(v.id[i], ids[i]);
        sdc_svr_viewpoint(ids[i], 0, (int)i, &v.az[i], &v.el[i]);
        for (int p = 0; p < 64; p++) v.pixels[i * 64 + (size_t)p] = (uint8_t)(i * 64 + (size_t)p);
    }
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    CHECK(sdc_svr_views_write_sink(&v, &sink) == SDC_OK);
    sdc_svr_views r;
    sdc_diag d = { { 0 }, 0, -1 };
    CHECK(sdc_svr_views_read_mem(&r, mb.data, mb.size, &d) == SDC_OK);
    CHECK(r.count == 3 && r.size == 8 && strcmp(r.id[1], ids[1]) == 0 && r.az[2] == v.az[2] &&
          memcmp(r.pixels, v.pixels, 3 * 64) == 0);
    sdc_membuf mb2 = { 0 };
    sdc_sink sink2 = sdc_membuf_sink(&mb2);
    CHECK(sdc_svr_views_write_sink(&r, &sink2) == SDC_OK);
    CHECK(mb2.size == mb.size && memcmp(mb2.data, mb.data, mb.size) == 0);
    sdc_svr_views_free(&r);
    sdc_membuf_free(&mb2);
    /* every truncation, and a flipped byte anywhere (the checksum or a field catches it) */
    int all = 1;
    for (size_t n = 0; n < mb.size; n++) {
        sdc_status st = sdc_svr_views_read_mem(&r, mb.data, n, &d);
        all &= st != SDC_OK && r.count == 0 && r.pixels == NULL;
    }
    CHECK(all);
    unsigned char *c = malloc(mb.size);
    for (size_t i = 0; i < mb.size; i++) {
        memcpy(c, mb.data, mb.size);
        c[i] ^= 0x41;
        sdc_status st = sdc_svr_views_read_mem(&r, c, mb.size, &d);
        all &= st != SDC_OK && r.pixels == NULL;
    }
    CHECK(all);
    free(c);
    /* what the writer refuses */
    strcpy(v.id[0], "tab\there");
    CHECK(sdc_svr_views_write_sink(&v, &sink) == SDC_ERR_INVALID);
    v.id[0][0] = 0;
    CHECK(sdc_svr_views_write_sink(&v, &sink) == SDC_ERR_INVALID);
    strcpy(v.id[0], "a");
    v.el[1] = INFINITY;
    CHECK(sdc_svr_views_write_sink(&v, &sink) == SDC_ERR_INVALID);
    CHECK(sdc_svr_views_alloc(&r, 1, 7) == SDC_ERR_INVALID);
    sdc_membuf_free(&mb);
    sdc_svr_views_free(&v);
}

/* A picture made into a view: unchanged at the views' size, white padding to a square, exact
 * area means when shrinking, constant pictures constant; the luma formula; bad arguments. */
static void test_image_fit(void)
{
    uint8_t a[32 * 32], b[32 * 32], c[16 * 16];
    for (int i = 0; i < 32 * 32; i++) a[i] = (uint8_t)(i * 7 % 251);
    CHECK(sdc_svr_image_fit(a, 32, 32, 32, b) == SDC_OK && memcmp(a, b, sizeof a) == 0);
    /* 2 x 2 blocks of (0, 255 / 255, 0) -> 127.5 -> 128 */
    for (int y = 0; y < 32; y++)
        for (int x = 0; x < 32; x++) a[y * 32 + x] = (uint8_t)(((x + y) & 1) ? 255 : 0);
    CHECK(sdc_svr_image_fit(a, 32, 32, 16, c) == SDC_OK);
    int all = 1;
    for (int i = 0; i < 256; i++) all &= c[i] == 128;
    CHECK(all);
    /* a black 32 x 16 picture: padded with 8 white rows above and below */
    memset(a, 0, sizeof a);
    CHECK(sdc_svr_image_fit(a, 32, 16, 16, c) == SDC_OK);
    all = 1;
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 16; x++) all &= c[y * 16 + x] == ((y < 4 || y >= 12) ? 255 : 0);
    CHECK(all);
    /* 24 -> 16 (1.5 pixels per output pixel): a constant stays constant */
    memset(a, 77, sizeof a);
    CHECK(sdc_svr_image_fit(a, 24, 24, 16, c) == SDC_OK);
    all = 1;
    for (int i = 0; i < 256; i++) all &= c[i] == 77;
    CHECK(all);
    /* growing 9 -> 18: each pixel repeated 2 x 2 */
    for (int i = 0; i < 81; i++) a[i] = (uint8_t)(i * 3);
    CHECK(sdc_svr_image_fit(a, 9, 9, 18, b) == SDC_OK);
    all = 1;
    for (int y = 0; y < 18; y++)
        for (int x = 0; x < 18; x++) all &= b[y * 18 + x] == a[(y / 2) * 9 + x / 2];
    CHECK(all);
    uint8_t rgb[6] = { 255, 0, 0, 10, 200, 30 }, g[2];
    sdc_svr_luma(rgb, 2, g);
    CHECK(g[0] == (77 * 255 + 128) >> 8 && g[1] == (77 * 10 + 150 * 200 + 29 * 30 + 128) >> 8);
    CHECK(sdc_svr_image_fit(NULL, 8, 8, 8, c) == SDC_ERR_INVALID);
    CHECK(sdc_svr_image_fit(a, 0, 8, 8, c) == SDC_ERR_INVALID);
    CHECK(sdc_svr_image_fit(a, 8, 8, 7, c) == SDC_ERR_INVALID);
    CHECK(sdc_svr_image_fit(a, 20000, 8, 8, c) == SDC_ERR_INVALID);
}

int main(void)
{
    RUN(test_viewpoints);
    RUN(test_render);
    RUN(test_file);
    RUN(test_image_fit);
    return check_report();
}
