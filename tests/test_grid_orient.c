/* sdc_grid_orientation: inside-out and occupancy grids are told from ordinary SDFs. */
#include <math.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"

enum { SDF, POSITIVE, OCCUPANCY };

/* A sphere of radius 0.3 on an n^3 grid over [-0.5,0.5]^3, as an SDF (negative inside), its
 * negation, or 0/1 occupancy (1 inside). */
static void sphere(sdc_grid *g, size_t n, int kind)
{
    CHECK(sdc_grid_init(g, n, n, n) == SDC_OK);
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            for (size_t k = 0; k < n; k++) {
                double x = -0.5 + (double)i / (double)(n - 1), y = -0.5 + (double)j / (double)(n - 1),
                       z = -0.5 + (double)k / (double)(n - 1);
                double d = sqrt(x * x + y * y + z * z) - 0.3;
                g->values[sdc_grid_index(g, i, j, k)] =
                    (float)(kind == SDF ? d : kind == POSITIVE ? -d : d < 0 ? 1.0 : 0.0);
            }
}

static void test_sdf(void)
{
    sdc_grid g;
    sphere(&g, 12, SDF);
    sdc_grid_orient o;
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(o.boundary == 12 * 12 * 12 - 10 * 10 * 10);
    CHECK(o.boundary_inside == 0);
    CHECK(!o.inside_out && !o.occupancy && !o.unit_range && !o.interior_outside);
    sdc_grid_free(&g);
}

static void test_positive_inside(void)
{
    sdc_grid g;
    sphere(&g, 12, POSITIVE);
    sdc_grid_orient o;
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(o.boundary_inside == o.boundary);
    CHECK(o.interior_outside && o.inside_out && !o.occupancy);
    /* Everything inside (no outside node in the interior) is not inside out. */
    for (size_t n = 0; n < 12 * 12 * 12; n++) g.values[n] = -1.0f;
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(o.boundary_inside == o.boundary && !o.interior_outside && !o.inside_out);
    sdc_grid_free(&g);
}

static void test_occupancy(void)
{
    sdc_grid g;
    sphere(&g, 12, OCCUPANCY);
    sdc_grid_orient o;
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(o.unit_range && o.occupancy && !o.inside_out && o.boundary_inside == 0);
    /* At its level 0.5 the boundary (0) is inside and the centre (1) outside: inside out. */
    CHECK(sdc_grid_orientation(&g, 0.5, &o) == SDC_OK);
    CHECK(o.inside_out && !o.occupancy && !o.unit_range);
    /* One value outside [0, 1] makes it no occupancy grid. */
    g.values[sdc_grid_index(&g, 6, 6, 6)] = -0.25f;
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(!o.unit_range && !o.occupancy);
    sdc_grid_free(&g);
}

/* 90% is the threshold: a boundary 90% inside is not inside out, just over it is. */
static void test_threshold(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 2, 2, 10) == SDC_OK); /* every node on the boundary */
    for (size_t n = 0; n < 40; n++) g.values[n] = n < 36 ? -1.0f : 1.0f;
    sdc_grid_orient o;
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(o.boundary == 40 && o.boundary_inside == 36 && !o.inside_out);
    sdc_grid_free(&g);
    CHECK(sdc_grid_init(&g, 3, 3, 10) == SDC_OK); /* 90 nodes, 8 interior */
    for (size_t n = 0; n < 90; n++) g.values[n] = -1.0f;
    g.values[sdc_grid_index(&g, 1, 1, 5)] = 1.0f; /* an interior node outside */
    g.values[sdc_grid_index(&g, 0, 0, 0)] = 1.0f; /* 81 of 82 boundary nodes inside */
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(o.boundary == 82 && o.boundary_inside == 81 && o.interior_outside && o.inside_out);
    for (size_t k = 0; k < 10; k++) g.values[sdc_grid_index(&g, 0, 1, k)] = 1.0f; /* 71 of 82 */
    g.values[sdc_grid_index(&g, 0, 0, 0)] = -1.0f;
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_OK);
    CHECK(o.boundary_inside == 72 && !o.inside_out && !o.interior_outside);
    sdc_grid_free(&g);
}

static void test_bad(void)
{
    sdc_grid g;
    sdc_grid_orient o;
    memset(&o, 0xff, sizeof o);
    CHECK(sdc_grid_orientation(NULL, 0.0, &o) == SDC_ERR_INVALID);
    CHECK(o.boundary == 0 && o.inside_out == 0);
    sphere(&g, 4, SDF);
    CHECK(sdc_grid_orientation(&g, NAN, &o) == SDC_ERR_INVALID);
    CHECK(sdc_grid_orientation(&g, 0.0, NULL) == SDC_ERR_INVALID);
    sdc_grid_free(&g);
    CHECK(sdc_grid_orientation(&g, 0.0, &o) == SDC_ERR_INVALID); /* zeroed grid */
}

int main(void)
{
    RUN(test_sdf);
    RUN(test_positive_inside);
    RUN(test_occupancy);
    RUN(test_threshold);
    RUN(test_bad);
    return check_report();
}
