/* The mesh regulariser L_SDR (sdc/sdr.h): its loss part against the brute-force reference, the
 * direct value gradient and the full gradient through the built-in SDC and NDC networks against
 * central differences, thread determinism, descent, the no-surface case and bad input. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/sdr.h"
#include "sdc/nn.h"
#include "sdc/dual.h"
#include "sdr/sdr_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng_state = 0x5D1E5EEDull;
static double rnd(void) { return fixture_unit(&rng_state); }

/* n^3 cubic grid over [-0.5, 0.5]^3 with shape s, centre shifted off the nodes. */
static void make_grid(sdc_grid *g, sdc_shape s, size_t n)
{
    CHECK(sdc_grid_init(g, n, n, n) == SDC_OK);
    fixture_cubic_bounds(g);
    double c[3] = { 0.013, -0.007, 0.009 };
    CHECK(sdc_grid_fill_shape(g, s, c) == SDC_OK);
}

static double sdr_loss(const sdc_grid *g, sdc_nn_model *m, int threads)
{
    sdc_sdr_options o;
    sdc_sdr_options_default(&o);
    o.threads = threads;
    sdc_sdr_terms t;
    CHECK(sdc_sdr_eval(g, m, &o, &t, NULL, NULL) == SDC_OK);
    return t.loss;
}

static void loss_part_vs_reference(int by_mesh)
{
    sdc_grid g;
    make_grid(&g, SDC_SHAPE_TORUS, 14);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    CHECK(d.ncells > 20);
    size_t n = 3 * d.ncells, nn = g.nx * g.ny * g.nz;
    float *v = malloc(n * sizeof *v), *gv = malloc(n * sizeof *gv), *dv = malloc(nn * sizeof *dv);
    double *vd = malloc(n * sizeof *vd), *rgv = malloc(n * sizeof *rgv);
    double *rdv = malloc(nn * sizeof *rdv);
    for (size_t i = 0; i < n; i++) {
        v[i] = (float)((double)d.cells[i] + 0.1 + 0.8 * rnd());
        vd[i] = (double)v[i];
    }
    sdc_sdr_terms t;
    sdc_sdr_options o;
    sdc_sdr_options_default(&o);
    o.nodes = by_mesh ? SDC_SDR_NODES_MESH : SDC_SDR_NODES_VALUE;
    CHECK(sdc_sdr_eval_verts(&g, v, d.ncells, &o, &t, gv, dv, NULL) == SDC_OK);
    double rl;
    size_t rn;
    CHECK(sdc__sdr_ref_loss(&g, &d, vd, 1.5, by_mesh, &rl, &rn, rgv, rdv) == SDC_OK);
    CHECK(rn > 100);
    CHECKF(fabs(t.loss - rl) <= 1e-9 * rl + 1e-12, "loss %.12g ref %.12g", t.loss, rl);
    CHECK(t.nodes == rn && t.verts == d.ncells && t.tris == 2 * d.nquads);
    double emax = 0, gmax = 0;
    for (size_t i = 0; i < n; i++) {
        emax = fmax(emax, fabs(gv[i] - rgv[i]));
        gmax = fmax(gmax, fabs(rgv[i]));
    }
    CHECKF(emax <= 1e-5 * gmax, "dverts err %g of %g", emax, gmax);
    emax = gmax = 0;
    for (size_t i = 0; i < nn; i++) {
        emax = fmax(emax, fabs(dv[i] - rdv[i]));
        gmax = fmax(gmax, fabs(rdv[i]));
    }
    CHECKF(gmax > 0 && emax <= 1e-5 * gmax, "dvalues err %g of %g", emax, gmax);
    /* wrong vertex count */
    CHECK(sdc_sdr_eval_verts(&g, v, d.ncells - 1, NULL, &t, NULL, NULL, NULL) == SDC_ERR_INVALID);
    o.nodes = 5;
    CHECK(sdc_sdr_eval_verts(&g, v, d.ncells, &o, &t, NULL, NULL, NULL) == SDC_ERR_INVALID);
    free(v);
    free(gv);
    free(dv);
    free(vd);
    free(rgv);
    free(rdv);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

static void test_loss_part_matches_reference(void)
{
    loss_part_vs_reference(1);
    loss_part_vs_reference(0);
}

/* dL/dvalues of the whole composition (network vertices + loss) against central differences at
 * the nodes with the largest gradients, for the built-in model `name`. */
static void fd_through(const char *name, sdc_shape s)
{
    sdc_nn_model m;
    CHECK(sdc_nn_model_builtin(&m, name, NULL) == SDC_OK);
    sdc_grid g;
    make_grid(&g, s, 16);
    size_t nn = g.nx * g.ny * g.nz;
    float *dv = malloc(nn * sizeof *dv);
    sdc_sdr_terms t;
    CHECK(sdc_sdr_eval(&g, &m, NULL, &t, dv, NULL) == SDC_OK);
    CHECK(t.loss > 0 && t.nodes > 0 && t.verts > 0);
    double h = g.spacing[0], eps = 2e-3 * h;
    /* the 12 largest |dvalue| nodes away from the level and the band's edge, plus 4 nodes the
     * network alone reaches (outside the band) */
    int picked = 0, outside = 0, checked = 0;
    char *used = calloc(nn, 1);
    for (int round = 0; round < 40 && picked < 16; round++) {
        size_t best = SIZE_MAX;
        for (size_t i = 0; i < nn; i++) {
            double f = fabs((double)g.values[i]) / h;
            if (used[i] || dv[i] == 0.0f || f < 0.05 || fabs(f - 1.5) < 0.05) continue;
            int in_band = f < 1.5;
            if (!in_band && outside >= 4) continue;
            if (in_band && picked - outside >= 12) continue;
            if (best == SIZE_MAX || fabs(dv[i]) > fabs(dv[best])) best = i;
        }
        if (best == SIZE_MAX) break;
        used[best] = 1;
        if (fabs((double)g.values[best]) / h >= 1.5) outside++;
        picked++;
        float f0 = g.values[best];
        g.values[best] = (float)(f0 + eps);
        double lp = sdr_loss(&g, &m, 1);
        g.values[best] = (float)(f0 - eps);
        double lm = sdr_loss(&g, &m, 1);
        double e2 = (double)(float)(f0 + eps) - (double)(float)(f0 - eps);
        g.values[best] = f0;
        double fd = (lp - lm) / e2, an = dv[best];
        CHECKF(fabs(fd - an) <= 0.03 * fabs(an) + 1e-4 * fabs(dv[0] != 0 ? dv[0] : an),
               "%s node %zu (|f| %.3f cells): analytic %.6g fd %.6g", name, best,
               fabs((double)f0) / h, an, fd);
        checked++;
    }
    CHECKF(checked >= 12, "%s: only %d nodes checked", name, checked);
    CHECKF(outside >= 1, "%s: no node outside the band has a gradient (the network's part)", name);
    free(used);
    free(dv);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

static void test_gradient_through_sdc(void) { fd_through("sdc-default", SDC_SHAPE_TORUS); }
static void test_gradient_through_ndc(void) { fd_through("ndc-default", SDC_SHAPE_CSG); }

static void test_threads_identical(void)
{
    sdc_nn_model m;
    CHECK(sdc_nn_model_builtin(&m, "sdc-default", NULL) == SDC_OK);
    sdc_grid g;
    make_grid(&g, SDC_SHAPE_CSG, 24);
    size_t nn = g.nx * g.ny * g.nz;
    float *a = malloc(nn * sizeof *a), *b = malloc(nn * sizeof *b);
    sdc_sdr_options o;
    sdc_sdr_options_default(&o);
    sdc_sdr_terms ta, tb;
    CHECK(sdc_sdr_eval(&g, &m, &o, &ta, a, NULL) == SDC_OK);
    o.threads = 2;
    CHECK(sdc_sdr_eval(&g, &m, &o, &tb, b, NULL) == SDC_OK);
    CHECK(ta.loss == tb.loss && ta.nodes == tb.nodes);
    CHECK(memcmp(a, b, nn * sizeof *a) == 0);
    free(a);
    free(b);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

/* A few plain gradient steps on the values lower L_SDR. */
static void test_descent(void)
{
    sdc_nn_model m;
    CHECK(sdc_nn_model_builtin(&m, "sdc-default", NULL) == SDC_OK);
    sdc_grid g;
    make_grid(&g, SDC_SHAPE_BOX, 20);
    size_t nn = g.nx * g.ny * g.nz;
    /* perturb the SDF so it is not a distance field */
    for (size_t i = 0; i < nn; i++) g.values[i] *= (float)(1.0 + 0.3 * sin(0.7 * (double)i));
    float *dv = malloc(nn * sizeof *dv);
    sdc_sdr_terms t0, t;
    CHECK(sdc_sdr_eval(&g, &m, NULL, &t0, dv, NULL) == SDC_OK);
    double h = g.spacing[0], l = t0.loss;
    for (int it = 0; it < 5; it++) {
        /* a third of the way to the direct term's minimum: dv ~ 2 res / (h |B|) */
        double step = 0.3 * h * h * (double)t0.nodes / 2.0;
        for (size_t i = 0; i < nn; i++) g.values[i] -= (float)(step * dv[i]);
        CHECK(sdc_sdr_eval(&g, &m, NULL, &t, dv, NULL) == SDC_OK);
        l = t.loss;
    }
    CHECKF(l < 0.9 * t0.loss, "L_SDR %.6g -> %.6g", t0.loss, l);
    free(dv);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

static void test_no_surface_and_errors(void)
{
    sdc_nn_model m;
    CHECK(sdc_nn_model_builtin(&m, "sdc-default", NULL) == SDC_OK);
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 8, 8, 8) == SDC_OK);
    fixture_cubic_bounds(&g);
    size_t nn = 512;
    for (size_t i = 0; i < nn; i++) g.values[i] = 0.3f;
    float *dv = malloc(nn * sizeof *dv);
    for (size_t i = 0; i < nn; i++) dv[i] = 7.0f;
    sdc_sdr_terms t;
    CHECK(sdc_sdr_eval(&g, &m, NULL, &t, dv, NULL) == SDC_OK);
    CHECK(t.loss == 0 && t.nodes == 0 && t.verts == 0);
    int zero = 1;
    for (size_t i = 0; i < nn; i++) zero &= dv[i] == 0.0f;
    CHECK(zero);
    sdc_diag d = { { 0 }, 0, -1 };
    CHECK(sdc_sdr_eval(NULL, &m, NULL, &t, NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_sdr_eval(&g, NULL, NULL, &t, NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_sdr_eval(&g, &m, NULL, NULL, NULL, &d) == SDC_ERR_INVALID);
    g.values[100] = -0.1f;
    g.values[37] = NAN;
    CHECK(sdc_sdr_eval(&g, &m, NULL, &t, dv, &d) == SDC_ERR_NUMERIC);
    CHECK(d.msg[0] != 0);
    sdc_grid thin = g; /* a view: 1 x 8 x 64 of the same values */
    thin.nx = 1;
    thin.nz = 64;
    CHECK(sdc_sdr_eval(&thin, &m, NULL, &t, NULL, &d) == SDC_ERR_INVALID);
    free(dv);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

int main(void)
{
    RUN(test_loss_part_matches_reference);
    RUN(test_gradient_through_sdc);
    RUN(test_gradient_through_ndc);
    RUN(test_threads_identical);
    RUN(test_descent);
    RUN(test_no_surface_and_errors);
    return check_report();
}
