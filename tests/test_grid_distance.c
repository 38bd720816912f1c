/* sdc_grid_distance_estimate: (v - level) / |grad v| is the SDF near the surface for an SDF and
 * for a density sigmoid(-sdf / w); signs (and zeros) are kept exactly; capped far away;
 * thread-independent; bad input. */
#include <math.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"
#include "support/fixtures.h"

static void sphere(sdc_grid *g, size_t n, double w)
{
    CHECK(sdc_grid_init(g, n, n, n) == SDC_OK);
    fixture_cubic_bounds(g);
    double c[3] = { 0.013, 0.007, 0.003 };
    CHECK(sdc_grid_fill_shape(g, SDC_SHAPE_SPHERE, c) == SDC_OK);
    if (w > 0.0)
        for (size_t t = 0; t < n * n * n; t++)
            g->values[t] = (float)(1.0 / (1.0 + exp((double)g->values[t] / w)));
}

/* Largest |estimate - sdf| over nodes within `band` cells of the surface, in cells. */
static double band_error(const sdc_grid *est, const sdc_grid *sdf, double band, double sign)
{
    double h = sdf->spacing[0], worst = 0.0;
    for (size_t t = 0; t < sdf->nx * sdf->ny * sdf->nz; t++) {
        double s = (double)sdf->values[t];
        if (fabs(s) > band * h) continue;
        worst = fmax(worst, fabs(sign * (double)est->values[t] - s) / h);
    }
    return worst;
}

static void test_sdf_and_density(void)
{
    sdc_grid sdf, dens, e1, e2;
    sphere(&sdf, 41, 0.0);
    double h = sdf.spacing[0];
    sphere(&dens, 41, 1.5 * h);
    CHECK(sdc_grid_distance_estimate(&sdf, 0.0, 1, &e1) == SDC_OK);
    double err = band_error(&e1, &sdf, 1.0, 1.0);
    CHECKF(err < 0.01, "exact SDF: %g cells", err);
    /* a density is inside-positive: the estimate of -(v - 0.5) is the SDF */
    CHECK(sdc_grid_distance_estimate(&dens, 0.5, 1, &e2) == SDC_OK);
    err = band_error(&e2, &sdf, 1.0, -1.0);
    double err_half = band_error(&e2, &sdf, 0.5, -1.0);
    /* measured 0.10 and 0.026 cells (width 1.5 cells): first order, so it grows off the surface */
    CHECKF(err < 0.15 && err_half < 0.04, "density: %g cells from the SDF within a cell of the "
           "surface, %g within half a cell", err, err_half);
    /* signs exact, capped */
    size_t bad = 0, n = dens.nx * dens.ny * dens.nz;
    double cap = SDC_GRID_DISTANCE_CAP * h * (1.0 + 1e-6);
    for (size_t t = 0; t < n; t++) {
        double v = (double)dens.values[t] - 0.5, d = (double)e2.values[t];
        bad += (v > 0) != (d > 0) || (v < 0) != (d < 0) || fabs(d) > cap;
    }
    CHECK(bad == 0);
    /* threads */
    sdc_grid e3;
    CHECK(sdc_grid_distance_estimate(&dens, 0.5, 2, &e3) == SDC_OK);
    CHECK(memcmp(e2.values, e3.values, n * sizeof(float)) == 0);
    CHECK(e3.spacing[0] == dens.spacing[0] && e3.origin[1] == dens.origin[1]);
    sdc_grid_free(&e3);
    /* a value exactly on the level stays 0; a tiny one keeps its sign */
    dens.values[0] = 0.5f;
    dens.values[1] = nextafterf(0.5f, 1.0f);
    CHECK(sdc_grid_distance_estimate(&dens, 0.5, 1, &e3) == SDC_OK);
    CHECK(e3.values[0] == 0.0f && e3.values[1] > 0.0f);
    sdc_grid_free(&e3);
    /* bad input */
    dens.values[5] = NAN;
    CHECK(sdc_grid_distance_estimate(&dens, 0.5, 1, &e3) == SDC_ERR_NUMERIC && !e3.values);
    CHECK(sdc_grid_distance_estimate(&sdf, NAN, 1, &e3) == SDC_ERR_INVALID);
    CHECK(sdc_grid_distance_estimate(NULL, 0.0, 1, &e3) == SDC_ERR_INVALID);
    CHECK(sdc_grid_distance_estimate(&sdf, 0.0, 1, NULL) == SDC_ERR_INVALID);
    sdc_grid_free(&sdf);
    sdc_grid_free(&dens);
    sdc_grid_free(&e1);
    sdc_grid_free(&e2);
}

int main(void)
{
    RUN(test_sdf_and_density);
    return check_report();
}
