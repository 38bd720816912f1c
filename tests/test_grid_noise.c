/* The grid noise estimate and the built-in model choice: exact analytic SDFs read well under
 * 0.05 cell, Gaussian noise of a known std reads within 10 % of it, the same for any thread
 * count, and refinement's noise threshold separates the two; bad arguments. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/refine.h"
#include "sdc/train.h"
#include "support/check.h"
#include "support/fixtures.h"

static int make_grid(sdc_grid *g, sdc_shape s, size_t n)
{
    if (sdc_grid_init(g, n, n, n)) return 1;
    fixture_cubic_bounds(g);
    double c[3] = { 0.013, 0.007, 0.003 };
    return sdc_grid_fill_shape(g, s, c) != SDC_OK;
}

static void test_estimate(void)
{
    const sdc_shape shapes[] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_BOX, SDC_SHAPE_CSG };
    for (size_t t = 0; t < sizeof shapes / sizeof shapes[0]; t++) {
        sdc_grid g;
        CHECK(make_grid(&g, shapes[t], 65) == 0);
        sdc_grid_noise a, b;
        CHECK(sdc_grid_noise_estimate(&g, 0.0, 1, &a) == SDC_OK);
        CHECK(sdc_grid_noise_estimate(&g, 0.0, 2, &b) == SDC_OK);
        CHECK(memcmp(&a, &b, sizeof a) == 0);
        CHECKF(a.samples > 1000 && a.sigma < 0.05, "%s: sigma %g (%zu samples)",
               sdc_shape_name(shapes[t]), a.sigma, a.samples);
        CHECK(a.sigma < SDC_REFINE_NOISY_SIGMA);
        const double stds[] = { 0.1, 0.2, 1.0 / 3.0 };
        for (int k = 0; k < 3; k++) {
            sdc_grid n = g;
            size_t nn = g.nx * g.ny * g.nz;
            n.values = malloc(nn * sizeof(float));
            CHECK(n.values != NULL);
            if (!n.values) break;
            memcpy(n.values, g.values, nn * sizeof(float));
            sdc_train_add_noise(&n, stds[k] * g.spacing[0], 42 + (uint64_t)k, 1);
            sdc_grid_noise e;
            CHECK(sdc_grid_noise_estimate(&n, 0.0, 2, &e) == SDC_OK);
            CHECKF(fabs(e.sigma - stds[k]) <= 0.1 * stds[k] + 0.01, "%s std %g: sigma %g",
                   sdc_shape_name(shapes[t]), stds[k], e.sigma);
            CHECK(e.sigma >= SDC_REFINE_NOISY_SIGMA);
            free(n.values);
        }
        sdc_grid_free(&g);
    }
}

static void test_bad(void)
{
    sdc_grid_noise e;
    CHECK(sdc_grid_noise_estimate(NULL, 0.0, 1, &e) == SDC_ERR_INVALID);
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_SPHERE, 17) == 0);
    CHECK(sdc_grid_noise_estimate(&g, 0.0, 1, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_grid_noise_estimate(&g, NAN, 1, &e) == SDC_ERR_INVALID);
    g.values[5 * 17 * 17 + 5 * 17 + 5] = NAN;
    CHECK(sdc_grid_noise_estimate(&g, 0.0, 1, &e) == SDC_ERR_NUMERIC);
    sdc_grid_free(&g);
    CHECK(sdc_grid_init(&g, 2, 9, 9) == SDC_OK);
    fixture_cubic_bounds(&g);
    CHECK(sdc_grid_noise_estimate(&g, 0.0, 1, &e) == SDC_OK && e.samples == 0 && e.sigma == 0.0);
    sdc_grid_free(&g);
}

/* sdc_grid_gradient_scale: 1 on exact SDFs (a sphere, a box with its kinks, a CSG shape), the
 * scale of a scaled one, the same for 1 and 2 threads, no samples without a sign change or
 * interior, NaN and bad arguments refused */
static void test_gradient_scale(void)
{
    const sdc_shape shapes[3] = { SDC_SHAPE_SPHERE, SDC_SHAPE_BOX, SDC_SHAPE_CSG };
    for (int s = 0; s < 3; s++) {
        sdc_grid g;
        CHECK(sdc_grid_init(&g, 41, 37, 45) == SDC_OK);
        fixture_cubic_bounds(&g);
        double c[3] = { 0.013, -0.007, 0.004 };
        CHECK(sdc_grid_fill_shape(&g, shapes[s], c) == SDC_OK);
        sdc_grid_gradient a, b;
        CHECK(sdc_grid_gradient_scale(&g, 0.0, 1, &a) == SDC_OK);
        CHECK(sdc_grid_gradient_scale(&g, 0.0, 2, &b) == SDC_OK);
        CHECK(memcmp(&a, &b, sizeof a) == 0 && a.samples > 100);
        CHECKF(a.median > 0.98 && a.median < 1.15, "shape %d: %g", s, a.median);
        for (size_t i = 0; i < 41 * 37 * 45; i++) g.values[i] *= 0.25f;
        CHECK(sdc_grid_gradient_scale(&g, 0.0, 2, &b) == SDC_OK);
        CHECKF(fabs(b.median - 0.25 * a.median) < 0.01, "scaled: %g vs %g", b.median, a.median);
        sdc_grid_free(&g);
    }
    {
        /* over 2^22 nodes: every 3rd x-slab of a 205^3 grid, still 1 */
        sdc_grid b;
        CHECK(sdc_grid_init(&b, 205, 205, 205) == SDC_OK);
        double c[3] = { 0.013, -0.007, 0.004 };
        CHECK(sdc_grid_fill_shape(&b, SDC_SHAPE_SPHERE, c) == SDC_OK);
        sdc_grid_gradient a;
        CHECK(sdc_grid_gradient_scale(&b, 0.0, 2, &a) == SDC_OK);
        CHECKF(a.median > 0.98 && a.median < 1.05 && a.samples > 10000, "%g %zu", a.median,
               a.samples);
        /* a third of the surface nodes: a sphere of radius 0.3 at h = 1/204 has about 6.5e4 */
        CHECKF(a.samples < 40000, "%zu samples: not subsampled", a.samples);
        sdc_grid_free(&b);
    }
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 9, 9, 9) == SDC_OK);
    for (size_t i = 0; i < 729; i++) g.values[i] = 1.0f;
    sdc_grid_gradient o;
    CHECK(sdc_grid_gradient_scale(&g, 0.0, 1, &o) == SDC_OK && o.samples == 0 && o.median == 0);
    g.values[4 * 81 + 4 * 9 + 4] = -1.0f;
    CHECK(sdc_grid_gradient_scale(&g, 0.0, 1, &o) == SDC_OK && o.samples == 7);
    g.values[4 * 81 + 4 * 9 + 5] = NAN;
    CHECK(sdc_grid_gradient_scale(&g, 0.0, 1, &o) == SDC_ERR_NUMERIC);
    CHECK(sdc_grid_gradient_scale(&g, NAN, 1, &o) == SDC_ERR_INVALID);
    CHECK(sdc_grid_gradient_scale(NULL, 0.0, 1, &o) == SDC_ERR_INVALID);
    sdc_grid_free(&g);
}

int main(void)
{
    RUN(test_estimate);
    RUN(test_bad);
    RUN(test_gradient_scale);
    return check_report();
}
