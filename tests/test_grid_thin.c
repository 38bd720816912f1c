/* Thin features closed for the meshers (sdc_grid_thin_close): exact distance fields of a sheet
 * and a wire thinner than a cell between the nodes are meshed by nobody before and by MC, DC
 * and SDC after, within half a cell of the truth; solids thicker than a cell (a sphere, a thick
 * slab, the analytic shapes) are left exactly as they were; ties, the level, the grid's edge,
 * any thread count; counting without changing; bad arguments. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"
#include "support/fixtures.h"

/* Fills g (n^3 nodes over [-0.5, 0.5]^3) with the exact distance to a slab of thickness t
 * centred on the plane z = z0 (axis 2), or, wire != 0, to a cylinder of radius t/2 along x
 * through (y0, z0) = (z0, z0), plus `add`. */
static int fill_thin(sdc_grid *g, size_t n, double z0, double t, int wire, float add)
{
    if (sdc_grid_init(g, n, n, n)) return 1;
    fixture_cubic_bounds(g);
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            for (size_t k = 0; k < n; k++) {
                double y = g->origin[1] + g->spacing[1] * (double)j;
                double z = g->origin[2] + g->spacing[2] * (double)k;
                double d = wire ? hypot(y - z0, z - z0) - 0.5 * t : fabs(z - z0) - 0.5 * t;
                g->values[(i * n + j) * n + k] = (float)d + add;
            }
    return 0;
}

static size_t inside_nodes(const sdc_grid *g, float level)
{
    size_t c = 0, nn = g->nx * g->ny * g->nz;
    for (size_t i = 0; i < nn; i++) c += g->values[i] < level;
    return c;
}

/* The largest (mean = 0) or mean (mean = 1) |z - z0| of a mesh's vertices (axis 2). */
static double z_offset(const sdc_mesh *m, double z0, int mean)
{
    double worst = 0.0, sum = 0.0;
    for (size_t v = 0; v < m->nv; v++) {
        double d = fabs(m->verts[3 * v + 2] - z0);
        worst = fmax(worst, d);
        sum += d;
    }
    return mean ? sum / (double)(m->nv ? m->nv : 1) : worst;
}

static void test_sheet(void)
{
    const size_t n = 33;
    const double h = 1.0 / 32.0;
    /* a sheet 0.2 cell thick, 0.3 cell above node plane k = 16 (z = 0) */
    const double z0 = 0.3 * h, t = 0.2 * h;
    sdc_grid g;
    CHECK(fill_thin(&g, n, z0, t, 0, 0.0f) == 0);
    CHECK(inside_nodes(&g, 0.0f) == 0);
    sdc_mesh m = { 0 };
    CHECK(sdc_mc_extract(&g, NULL, &m, NULL) == SDC_OK && m.nt == 0); /* no sign change */
    size_t counted = 0, closed = 0;
    CHECK(sdc_grid_thin_count(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 1, &counted) == SDC_OK);
    CHECK(inside_nodes(&g, 0.0f) == 0); /* counting changes nothing */
    CHECK(sdc_grid_thin_close(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 1, &closed) == SDC_OK);
    /* one layer: the nodes of plane k = 16, the valley bottom (the interior ones: the grid's
     * edge nodes along y have no second neighbour along y, but have one along z) */
    CHECKF(closed == n * n && counted == closed, "%zu closed, %zu counted", closed, counted);
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            for (size_t k = 0; k < n; k++) {
                float v = g.values[(i * n + j) * n + k];
                if (k == 16) CHECK(v == (float)(-SDC_THIN_DEPTH * h));
                else CHECK(v > 0.0f);
            }
    /* every mesher now finds it, within half a cell of the sheet */
    CHECK(sdc_mc_extract(&g, NULL, &m, NULL) == SDC_OK && m.nt > 0);
    CHECKF(z_offset(&m, z0, 0) < 0.5 * h, "MC %g cells off", z_offset(&m, z0, 0) / h);
    CHECK(sdc_dc_extract(&g, NULL, &m, NULL) == SDC_OK && m.nt > 0);
    CHECKF(z_offset(&m, z0, 0) < 0.5 * h, "DC %g cells off", z_offset(&m, z0, 0) / h);
    sdc_nn_model model = { 0 };
    CHECK(sdc_nn_model_builtin(&model, "sdc-default", NULL) == SDC_OK);
    CHECK(sdc_sdc_extract(&g, &model, NULL, &m, NULL) == SDC_OK && m.nt > 0);
    /* the network reads a slab 0.1 cell thick; its vertices are in the cells either side */
    CHECKF(z_offset(&m, z0, 1) < 0.5 * h && z_offset(&m, z0, 0) < h, "SDC %g / %g cells off",
           z_offset(&m, z0, 1) / h, z_offset(&m, z0, 0) / h);
    sdc_nn_model_free(&model);
    /* closing is idempotent: the closed layer now has inside nodes, its neighbours see them */
    CHECK(sdc_grid_thin_close(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 1, &closed) == SDC_OK);
    CHECK(closed == 0);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

static void test_tie_level_wire(void)
{
    const size_t n = 17;
    const double h = 1.0 / 16.0;
    /* midway between planes k = 8 and 9: equal values on both; the upper plane closes */
    sdc_grid g;
    CHECK(fill_thin(&g, n, 0.5 * h, 0.1 * h, 0, 0.0f) == 0);
    size_t closed = 0;
    CHECK(sdc_grid_thin_close(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 2, &closed) == SDC_OK);
    CHECKF(closed == n * n, "%zu", closed);
    CHECK(g.values[(3 * n + 4) * n + 9] < 0.0f && g.values[(3 * n + 4) * n + 8] > 0.0f);
    sdc_grid_free(&g);
    /* 0.003 cell above the midpoint: the two nodes' values differ by less than the flat step;
     * the lower value (plane 9, nearer the sheet) closes */
    CHECK(fill_thin(&g, n, 0.503 * h, 0.1 * h, 0, 0.0f) == 0);
    CHECK(sdc_grid_thin_close(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 2, &closed) == SDC_OK);
    CHECKF(closed == n * n, "%zu", closed);
    CHECK(g.values[(3 * n + 4) * n + 9] < 0.0f && g.values[(3 * n + 4) * n + 8] > 0.0f);
    sdc_grid_free(&g);
    /* the same sheet at level 0.25 (values + 0.25): the same nodes, just below the level */
    CHECK(fill_thin(&g, n, 0.5 * h, 0.1 * h, 0, 0.25f) == 0);
    CHECK(sdc_grid_thin_close(&g, 0.25, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 2, &closed) == SDC_OK);
    CHECKF(closed == n * n, "%zu", closed);
    CHECK(g.values[(3 * n + 4) * n + 9] == (float)(0.25 - SDC_THIN_DEPTH * h));
    sdc_grid_free(&g);
    /* a wire of radius 0.15 cell along x, 0.2 cell off the node line (j, k) = (8, 8) in y and
     * z: that line closes (one node per x), a tube is meshed */
    CHECK(fill_thin(&g, n, 0.2 * h, 0.3 * h, 1, 0.0f) == 0);
    CHECK(sdc_grid_thin_close(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 1, &closed) == SDC_OK);
    CHECKF(closed == n, "%zu", closed);
    for (size_t i = 0; i < n; i++) CHECK(g.values[(i * n + 8) * n + 8] < 0.0f);
    sdc_mesh m = { 0 };
    CHECK(sdc_mc_extract(&g, NULL, &m, NULL) == SDC_OK && m.nt > 0);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
    /* a sheet farther than the radius from every node is left open: 0.6 cell thick sheet at
     * the midplane leaves 0.2 cell to the nodes; radius 0.1 cell excludes them */
    CHECK(fill_thin(&g, n, 0.5 * h, 0.6 * h, 0, 0.0f) == 0);
    CHECK(sdc_grid_thin_count(&g, 0.0, 0.1, SDC_THIN_DEPTH, 1, &closed) == SDC_OK && closed == 0);
    CHECK(sdc_grid_thin_count(&g, 0.0, 0.25, SDC_THIN_DEPTH, 1, &closed) == SDC_OK &&
          closed == n * n);
    sdc_grid_free(&g);
}

/* Solids thicker than a cell have a neighbour inside next to every near node, and a value
 * constant along an axis (beside the box's edges, up to its corners) is no valley: nothing
 * closes. */
static void test_thick_unchanged(void)
{
    const sdc_shape shapes[] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_BOX, SDC_SHAPE_CSG };
    for (size_t s = 0; s < sizeof shapes / sizeof shapes[0]; s++) {
        for (size_t n = 33; n <= 65; n += 32) {
            sdc_grid g;
            CHECK(sdc_grid_init(&g, n, n, n) == SDC_OK);
            fixture_cubic_bounds(&g);
            double c[3] = { 0.013, 0.007, 0.003 };
            CHECK(sdc_grid_fill_shape(&g, shapes[s], c) == SDC_OK);
            size_t closed = 1;
            CHECK(sdc_grid_thin_count(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 2, &closed) ==
                  SDC_OK);
            CHECKF(closed == 0, "%s at %zu: %zu", sdc_shape_name(shapes[s]), n, closed);
            sdc_grid_free(&g);
        }
    }
    /* a slab 3 cells thick, 0.3 cell off the nodes */
    sdc_grid g;
    CHECK(fill_thin(&g, 33, 0.3 / 32.0, 3.0 / 32.0, 0, 0.0f) == 0);
    size_t closed = 1;
    CHECK(sdc_grid_thin_count(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 1, &closed) == SDC_OK);
    CHECK(closed == 0);
    sdc_grid_free(&g);
}

/* A field with many valleys (a product of sines), closed with 1, 2 and 3 threads: the same
 * bytes, and the count agrees. */
static void test_threads(void)
{
    sdc_grid a[3];
    size_t closed[3], counted = 0;
    const size_t nx = 23, ny = 19, nz = 27;
    for (int t = 0; t < 3; t++) {
        CHECK(sdc_grid_init(&a[t], nx, ny, nz) == SDC_OK);
        fixture_cubic_bounds(&a[t]);
        for (size_t i = 0; i < nx * ny * nz; i++) {
            size_t x = i / (ny * nz), y = i / nz % ny, z = i % nz;
            a[t].values[i] = (float)(0.04 + 0.03 * sin(1.3 * (double)x) * cos(0.7 * (double)y) *
                                                  sin(2.1 * (double)z + 0.3));
        }
        if (t == 0)
            CHECK(sdc_grid_thin_count(&a[t], 0.0, 1.0, SDC_THIN_DEPTH, 2, &counted) == SDC_OK);
        CHECK(sdc_grid_thin_close(&a[t], 0.0, 1.0, SDC_THIN_DEPTH, t + 1, &closed[t]) == SDC_OK);
    }
    CHECK(closed[0] > 10 && closed[0] == counted);
    for (int t = 1; t < 3; t++) {
        CHECK(closed[t] == closed[0]);
        CHECK(memcmp(a[t].values, a[0].values, nx * ny * nz * sizeof(float)) == 0);
    }
    for (int t = 0; t < 3; t++) sdc_grid_free(&a[t]);
}

static void test_bad(void)
{
    sdc_grid g;
    CHECK(fill_thin(&g, 9, 0.01, 0.01, 0, 0.0f) == 0);
    size_t closed = 7;
    CHECK(sdc_grid_thin_close(NULL, 0.0, 0.5, 0.05, 1, &closed) == SDC_ERR_INVALID && closed == 0);
    CHECK(sdc_grid_thin_close(&g, NAN, 0.5, 0.05, 1, &closed) == SDC_ERR_INVALID);
    CHECK(sdc_grid_thin_close(&g, 0.0, 0.0, 0.05, 1, &closed) == SDC_ERR_INVALID);
    CHECK(sdc_grid_thin_close(&g, 0.0, 1.5, 0.05, 1, &closed) == SDC_ERR_INVALID);
    CHECK(sdc_grid_thin_close(&g, 0.0, 0.5, 0.0, 1, &closed) == SDC_ERR_INVALID);
    CHECK(sdc_grid_thin_count(&g, 0.0, 0.5, NAN, 1, &closed) == SDC_ERR_INVALID);
    /* a level so large that depth * h is below its float step */
    CHECK(sdc_grid_thin_close(&g, 1e9, 0.5, 0.05, 1, &closed) == SDC_ERR_RANGE);
    float *copy = malloc(729 * sizeof(float));
    CHECK(copy != NULL);
    if (copy) {
        g.values[100] = NAN;
        memcpy(copy, g.values, 729 * sizeof(float));
        CHECK(sdc_grid_thin_close(&g, 0.0, 0.5, 0.05, 1, &closed) == SDC_ERR_NUMERIC);
        CHECK(memcmp(copy, g.values, 729 * sizeof(float)) == 0); /* unchanged */
        free(copy);
    }
    g.spacing[1] = 0.0;
    CHECK(sdc_grid_thin_count(&g, 0.0, 0.5, 0.05, 1, &closed) == SDC_ERR_INVALID);
    sdc_grid_free(&g);
}

int main(void)
{
    RUN(test_sheet);
    RUN(test_tie_level_wire);
    RUN(test_thick_unchanged);
    RUN(test_threads);
    RUN(test_bad);
    return check_report();
}
