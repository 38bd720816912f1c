/* SSIM (sdc/image.h) against its naive reference on random and structured images, identity,
 * symmetry, thread determinism and bad input; the rendering comparison (sdc_render_ssim) of a
 * mesh with itself, a moved copy and an empty mesh. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/image.h"
#include "sdc/render.h"
#include "image/image_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rs = 12345;

static float *image(int w, int h, int kind)
{
    float *p = malloc((size_t)w * (size_t)h * sizeof *p);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double v = kind == 0 ? 255 * fixture_unit(&rs)
                                 : 128 + 100 * sin(0.3 * x) * cos(0.2 * y) + 20 * fixture_unit(&rs);
            p[(size_t)y * (size_t)w + (size_t)x] = (float)v;
        }
    return p;
}

static void test_against_reference(void)
{
    const int sizes[][2] = { { 11, 11 }, { 12, 17 }, { 40, 23 }, { 64, 64 } };
    for (int s = 0; s < 4; s++)
        for (int kind = 0; kind < 2; kind++) {
            int w = sizes[s][0], h = sizes[s][1];
            float *a = image(w, h, kind), *b = image(w, h, kind);
            double fast, ref, one, sym;
            CHECK(sdc_ssim(a, b, w, h, 255, 1, &fast) == SDC_OK);
            CHECK(sdc__ssim_ref(a, b, w, h, 255, &ref) == SDC_OK);
            CHECKF(fabs(fast - ref) <= 1e-12, "%dx%d kind %d: %.15g vs %.15g", w, h, kind, fast, ref);
            CHECK(sdc_ssim(a, a, w, h, 255, 1, &one) == SDC_OK && fabs(one - 1) < 1e-12);
            CHECK(sdc_ssim(b, a, w, h, 255, 1, &sym) == SDC_OK && fabs(sym - fast) < 1e-12);
            CHECK(fast < 1);
            free(a);
            free(b);
        }
}

/* hand-checked properties: a constant offset lowers only the luminance term; larger noise
 * gives a lower index */
static void test_properties(void)
{
    int w = 48, h = 40;
    size_t n = (size_t)w * (size_t)h;
    float *a = image(w, h, 1), *b = malloc(n * sizeof *b), *c = malloc(n * sizeof *c);
    for (size_t i = 0; i < n; i++) {
        b[i] = a[i] + 5.0f * (float)(fixture_unit(&rs) - 0.5);
        c[i] = a[i] + 40.0f * (float)(fixture_unit(&rs) - 0.5);
    }
    double sb, sc;
    CHECK(sdc_ssim(a, b, w, h, 255, 1, &sb) == SDC_OK);
    CHECK(sdc_ssim(a, c, w, h, 255, 1, &sc) == SDC_OK);
    CHECKF(sb > sc && sb < 1 && sc > 0, "%g %g", sb, sc);
    /* two constant images: only the luminance term, (2 m1 m2 + C1) / (m1^2 + m2^2 + C1) */
    for (size_t i = 0; i < n; i++) b[i] = 100, c[i] = 120;
    double k, c1 = (0.01 * 255) * (0.01 * 255);
    CHECK(sdc_ssim(b, c, w, h, 255, 1, &k) == SDC_OK);
    double want = (2 * 100.0 * 120 + c1) / (100.0 * 100 + 120.0 * 120 + c1);
    CHECKF(fabs(k - want) < 1e-12, "%.15g vs %.15g", k, want);
    free(a);
    free(b);
    free(c);
}

static void test_threads_and_errors(void)
{
    int w = 300, h = 211;
    float *a = image(w, h, 1), *b = image(w, h, 0);
    double s1, s2;
    CHECK(sdc_ssim(a, b, w, h, 255, 1, &s1) == SDC_OK);
    CHECK(sdc_ssim(a, b, w, h, 255, 2, &s2) == SDC_OK);
    CHECK(s1 == s2);
    CHECK(sdc_ssim(a, b, 10, 30, 255, 1, &s1) == SDC_ERR_INVALID);
    CHECK(sdc_ssim(a, b, w, h, 0, 1, &s1) == SDC_ERR_INVALID);
    CHECK(sdc_ssim(NULL, b, w, h, 255, 1, &s1) == SDC_ERR_INVALID);
    a[77] = NAN;
    CHECK(sdc_ssim(a, b, w, h, 255, 1, &s1) == SDC_ERR_INVALID);
    free(a);
    free(b);
}

static void test_render_ssim(void)
{
    sdc_mesh m = { 0 }, moved = { 0 }, empty = { 0 };
    const double c[3] = { 0, 0, 0 }, c2[3] = { 0.05, 0, 0 };
    fixture_icosphere_mesh(&m, 3, 0.3, c);
    fixture_icosphere_mesh(&moved, 3, 0.3, c2);
    sdc_render_ssim_options o;
    sdc_render_ssim_options_default(&o);
    o.size = 96;
    o.views = 4;
    double same, shift, none, pv[4];
    CHECK(sdc_render_ssim(&m, &m, &o, 1, &same, pv) == SDC_OK);
    CHECK(fabs(same - 1) < 1e-12 && pv[3] == pv[0]);
    CHECK(sdc_render_ssim(&moved, &m, &o, 2, &shift, NULL) == SDC_OK);
    CHECK(sdc_render_ssim(&empty, &m, &o, 1, &none, NULL) == SDC_OK);
    CHECKF(shift < 0.99 && none < shift, "same %g shift %g empty %g", same, shift, none);
    CHECK(sdc_render_ssim(&m, &empty, &o, 1, &none, NULL) == SDC_ERR_INVALID);
    o.views = 0;
    CHECK(sdc_render_ssim(&m, &m, &o, 1, &none, NULL) == SDC_ERR_INVALID);
    sdc_mesh_free(&m);
    sdc_mesh_free(&moved);
}

int main(void)
{
    RUN(test_against_reference);
    RUN(test_properties);
    RUN(test_threads_and_errors);
    RUN(test_render_ssim);
    return check_report();
}
