/* SDC losses: finite-difference gradient checks (double), the exact nearest-triangle search
 * against brute force (vertices inside and outside their cells), orientation of L_N, thread
 * determinism, the ordering DC < mass points < cell centres, and a direct minimisation over
 * the offsets. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/loss.h"
#include "sdc/geom.h"
#include "sdc/metrics.h"
#include "loss/loss_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void) { return fixture_unit(&rng_state); } /* uniform [0,1) */

/* Grid of nx*ny*nz nodes over the cube [-0.5,0.5]^3 scaled so the cells are cubes (cubic = 1)
 * or the default per-axis spacing 1/(n-1) (cubic = 0), filled with shape s moved by a small
 * random shift (no symmetric ties). */
static int make_grid(sdc_grid *g, sdc_shape s, size_t nx, size_t ny, size_t nz, int cubic)
{
    if (sdc_grid_init(g, nx, ny, nz)) return 1;
    if (cubic) fixture_cubic_bounds(g);
    double c[3] = { 0.03 * (rnd() - 0.5), 0.03 * (rnd() - 0.5), 0.03 * (rnd() - 0.5) };
    return sdc_grid_fill_shape(g, s, c) != SDC_OK;
}

static double *random_verts(const sdc_dual *d, double lo, double hi)
{
    double *v = malloc((d->ncells ? d->ncells : 1) * 3 * sizeof *v);
    for (size_t c = 0; c < 3 * d->ncells; c++) v[c] = (double)d->cells[c] + lo + (hi - lo) * rnd();
    return v;
}

static double eval_d(const sdc_grid *in, const sdc_grid *tg, const sdc_dual *d, const double *v,
                     const sdc_loss_options *o, double *grad)
{
    sdc_loss_terms t;
    sdc_status st = sdc__loss_eval_d(in, tg, d, v, o, &t, grad);
    CHECK(st == SDC_OK);
    return t.total;
}

/* dL/dv against central differences along a random direction and along single coordinates. */
static void grad_check(const sdc_grid *in, const sdc_grid *tg, const sdc_loss_options *o,
                       const char *what)
{
    sdc_dual d;
    CHECK(sdc_dual_build(in, 0.0f, 1, &d) == SDC_OK);
    if (d.ncells == 0) return;
    size_t n = 3 * d.ncells;
    double *v = random_verts(&d, 0.05, 0.95), *g = malloc(n * sizeof *g);
    double *r = malloc(n * sizeof *r), *vp = malloc(n * sizeof *vp);
    eval_d(in, tg, &d, v, o, g);
    const double eps = 1e-6;
    for (int rep = 0; rep < 3; rep++) {
        double an = 0.0;
        for (size_t i = 0; i < n; i++) {
            r[i] = 2.0 * rnd() - 1.0;
            an += g[i] * r[i];
        }
        for (size_t i = 0; i < n; i++) vp[i] = v[i] + eps * r[i];
        double lp = eval_d(in, tg, &d, vp, o, NULL);
        for (size_t i = 0; i < n; i++) vp[i] = v[i] - eps * r[i];
        double lm = eval_d(in, tg, &d, vp, o, NULL);
        double fd = (lp - lm) / (2.0 * eps);
        CHECKF(fabs(fd - an) <= 1e-5 * fabs(an) + 1e-10, "%s: projection fd %.10g analytic %.10g",
               what, fd, an);
    }
    /* Single coordinates: error relative to the largest gradient component (robust metric). */
    double gmax = 0.0;
    for (size_t i = 0; i < n; i++) gmax = fabs(g[i]) > gmax ? fabs(g[i]) : gmax;
    memcpy(vp, v, n * sizeof *v);
    double worst = 0.0;
    for (int s = 0; s < 24; s++) {
        size_t i = (size_t)(rnd() * (double)n);
        vp[i] = v[i] + eps;
        double lp = eval_d(in, tg, &d, vp, o, NULL);
        vp[i] = v[i] - eps;
        double lm = eval_d(in, tg, &d, vp, o, NULL);
        vp[i] = v[i];
        double e = fabs((lp - lm) / (2.0 * eps) - g[i]) / gmax;
        worst = e > worst ? e : worst;
    }
    CHECKF(worst < 1e-5, "%s: coordinate error %.3g of max |grad| %.3g", what, worst, gmax);
    free(v);
    free(g);
    free(r);
    free(vp);
    sdc_dual_free(&d);
}

static void test_gradients(void)
{
    const sdc_shape shapes[3] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_CSG };
    for (int s = 0; s < 3; s++) {
        size_t n = 12 + (size_t)(rnd() * 9.0);
        sdc_grid g;
        CHECK(make_grid(&g, shapes[s], n, n, n, 1) == 0);
        sdc_loss_options o = { 1.5, 0.01, 1 };
        grad_check(&g, &g, &o, sdc_shape_name(shapes[s]));
        sdc_loss_options on = { 1.5, 1.0, 1 }; /* L_N weighted up so its part is checked too */
        grad_check(&g, &g, &on, "normal-weighted");
        sdc_loss_options od = { 2.5, 0.0, 1 };
        grad_check(&g, &g, &od, "distance only, band 2.5");
        sdc_grid_free(&g);
    }
}

/* Noisy input (its own connectivity and crossings), clean target; and a non-cubic grid with
 * per-axis spacing (the scaled frame). */
static void test_gradients_noisy_and_anisotropic(void)
{
    sdc_grid clean, noisy;
    CHECK(make_grid(&clean, SDC_SHAPE_CSG, 16, 16, 16, 1) == 0);
    CHECK(make_grid(&noisy, SDC_SHAPE_CSG, 16, 16, 16, 1) == 0);
    memcpy(noisy.values, clean.values, 16 * 16 * 16 * sizeof(float));
    for (size_t i = 0; i < 16 * 16 * 16; i++)
        noisy.values[i] += (float)((rnd() - 0.5) * (2.0 / 15.0) / 3.0 * 1.7);
    sdc_loss_options o = { 1.5, 0.5, 1 };
    grad_check(&noisy, &clean, &o, "noisy input");
    sdc_grid an;
    CHECK(make_grid(&an, SDC_SHAPE_TORUS, 15, 19, 13, 0) == 0);
    CHECK(an.spacing[0] != an.spacing[1]);
    grad_check(&an, &an, &o, "anisotropic");
    sdc_grid_free(&clean);
    sdc_grid_free(&noisy);
    sdc_grid_free(&an);
}

/* L_D recomputed by brute force over every triangle. */
static double brute_dist_loss(const sdc_grid *g, const sdc_dual *d, const double *v, double band,
                              size_t *nb)
{
    double h = g->spacing[0], sum = 0.0;
    *nb = 0;
    for (size_t i = 0; i < g->nx; i++)
        for (size_t j = 0; j < g->ny; j++)
            for (size_t k = 0; k < g->nz; k++) {
                double f = fabs((double)g->values[sdc_grid_index(g, i, j, k)]) / h;
                if (!(f < band)) continue;
                double p[3] = { (double)i, (double)j, (double)k }, best = INFINITY;
                for (size_t q = 0; q < d->nquads; q++)
                    for (int t = 0; t < 2; t++) {
                        const uint32_t *qq = d->quads[q].q;
                        double d2 = sdc_tri_closest_point(p, v + 3 * (size_t)qq[0],
                                                          v + 3 * (size_t)qq[t ? 2 : 1],
                                                          v + 3 * (size_t)qq[t ? 3 : 2], NULL);
                        best = d2 < best ? d2 : best;
                    }
                double r = f - sqrt(best);
                sum += r * r;
                ++*nb;
            }
    return *nb ? sum / (double)*nb : 0.0;
}

static void test_search_exact(void)
{
    const sdc_shape shapes[3] = { SDC_SHAPE_TORUS, SDC_SHAPE_CSG, SDC_SHAPE_BOX };
    for (int s = 0; s < 3; s++) {
        sdc_grid g;
        CHECK(make_grid(&g, shapes[s], 14, 17, 15, 1) == 0);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
        /* Inside the cells, then up to half a cell outside (as unclamped DC vertices are). */
        for (int out = 0; out < 2; out++) {
            double *v = out ? random_verts(&d, -0.5, 1.5) : random_verts(&d, 0.0, 1.0);
            for (int b = 0; b < 2; b++) {
                double band = b ? 3.0 : 1.5;
                sdc_loss_options o = { band, 0.0, 1 };
                sdc_loss_terms t;
                CHECK(sdc__loss_eval_d(&g, &g, &d, v, &o, &t, NULL) == SDC_OK);
                size_t nb;
                double ref = brute_dist_loss(&g, &d, v, band, &nb);
                CHECK(t.band_nodes == nb);
                CHECKF(fabs(t.dist - ref) <= 1e-12 * (ref + 1.0),
                       "%s out=%d band %g: %.15g vs brute force %.15g", sdc_shape_name(shapes[s]),
                       out, band, t.dist, ref);
            }
            free(v);
        }
        sdc_dual_free(&d);
        sdc_grid_free(&g);
    }
}

/* A plane f = x - c (and its flip c - x): the quads are planar with the exact normal, so
 * L_N = 0 for both orientations (the connectivity flips its winding, the gradient flips its
 * direction) when the vertices lie on the plane. */
static void test_plane_orientation(void)
{
    for (int flip = 0; flip < 2; flip++) {
        sdc_grid g;
        CHECK(sdc_grid_init(&g, 12, 12, 12) == SDC_OK);
        double h = g.spacing[0], cx = 5.37;
        for (size_t i = 0; i < 12; i++)
            for (size_t j = 0; j < 12; j++)
                for (size_t k = 0; k < 12; k++)
                    g.values[sdc_grid_index(&g, i, j, k)] =
                        (float)((flip ? -1.0 : 1.0) * ((double)i - cx) * h);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
        float *v = malloc(d.ncells * 3 * sizeof *v), *grad = malloc(d.ncells * 3 * sizeof *v);
        for (size_t c = 0; c < d.ncells; c++) {
            v[3 * c] = (float)cx;
            v[3 * c + 1] = (float)(d.cells[3 * c + 1] + 0.5);
            v[3 * c + 2] = (float)(d.cells[3 * c + 2] + 0.5);
        }
        sdc_loss_terms t;
        CHECK(sdc_loss_eval(&g, &g, &d, v, NULL, &t, grad) == SDC_OK);
        CHECKF(t.normal < 1e-12, "flip %d: L_N %g", flip, t.normal);
        CHECK(t.normal_edges == d.nquads);
        CHECK(t.alpha == 0.01);
        CHECK(t.band_nodes > 0);
        sdc_dual_free(&d);
        free(v);
        free(grad);
        sdc_grid_free(&g);
    }
}

static void test_threads_identical(void)
{
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_CSG, 24, 24, 24, 1) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    size_t n = 3 * d.ncells;
    float *v = malloc(n * sizeof *v), *g1 = malloc(n * sizeof *v), *g2 = malloc(n * sizeof *v);
    for (size_t i = 0; i < n; i++) v[i] = (float)(d.cells[i] + 0.05 + 0.9 * rnd());
    sdc_loss_terms t1, t2;
    sdc_loss_options o1 = { 1.5, 0.01, 1 }, o2 = { 1.5, 0.01, 2 };
    CHECK(sdc_loss_eval(&g, &g, &d, v, &o1, &t1, g1) == SDC_OK);
    CHECK(sdc_loss_eval(&g, &g, &d, v, &o2, &t2, g2) == SDC_OK);
    CHECK(memcmp(&t1, &t2, sizeof t1) == 0);
    CHECK(memcmp(g1, g2, n * sizeof *g1) == 0);
    free(v);
    free(g1);
    free(g2);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

static void test_bad_args(void)
{
    sdc_grid g, g2;
    CHECK(make_grid(&g, SDC_SHAPE_SPHERE, 10, 10, 10, 1) == 0);
    CHECK(make_grid(&g2, SDC_SHAPE_SPHERE, 10, 10, 11, 1) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    float *v = malloc(d.ncells * 3 * sizeof *v);
    for (size_t i = 0; i < 3 * d.ncells; i++) v[i] = (float)d.cells[i] + 0.5f;
    sdc_loss_terms t;
    CHECK(sdc_loss_eval(NULL, &g, &d, v, NULL, &t, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_loss_eval(&g, NULL, &d, v, NULL, &t, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_loss_eval(&g, &g, NULL, v, NULL, &t, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_loss_eval(&g, &g, &d, NULL, NULL, &t, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_loss_eval(&g, &g, &d, v, NULL, NULL, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_loss_eval(&g, &g2, &d, v, NULL, &t, NULL) == SDC_ERR_INVALID);
    v[4] = NAN;
    CHECK(sdc_loss_eval(&g, &g, &d, v, NULL, &t, NULL) == SDC_ERR_INVALID);
    v[4] = (float)d.cells[4] + 0.5f;
    g.values[7] = INFINITY;
    CHECK(sdc_loss_eval(&g, &g, &d, v, NULL, &t, NULL) == SDC_ERR_NUMERIC);
    g.values[7] = 1.0f;
    uint32_t saved = d.quads[0].q[1];
    d.quads[0].q[1] = (uint32_t)d.ncells;
    CHECK(sdc_loss_eval(&g, &g, &d, v, NULL, &t, NULL) == SDC_ERR_INVALID);
    d.quads[0].q[1] = saved;
    CHECK(sdc_loss_eval(&g, &g, &d, v, NULL, &t, NULL) == SDC_OK);
    /* An empty mesh: both terms 0, nothing counted. */
    sdc_grid e;
    CHECK(sdc_grid_init(&e, 6, 6, 6) == SDC_OK);
    for (size_t i = 0; i < 216; i++) e.values[i] = 1.0f;
    sdc_dual de;
    CHECK(sdc_dual_build(&e, 0.0f, 1, &de) == SDC_OK);
    CHECK(sdc_loss_eval(&e, &e, &de, NULL, NULL, &t, NULL) == SDC_OK);
    CHECK(t.total == 0.0 && t.band_nodes == 0 && t.normal_edges == 0);
    sdc_dual_free(&de);
    sdc_grid_free(&e);
    free(v);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
    sdc_grid_free(&g2);
}

/* The loss of DC, mass-point and cell-centre vertices (cell units). */
static void baseline_losses(const sdc_grid *g, const sdc_dual *d, double out[3][2])
{
    size_t n = 3 * d->ncells;
    float *w = malloc(n * sizeof *w);
    for (int b = 0; b < 3; b++) {
        sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
        if (b == 0) CHECK(sdc_dc_solve(g, d, &o, w, NULL) == SDC_OK);
        if (b == 1) CHECK(sdc_dc_mass_points(g, d, &o, w, NULL) == SDC_OK);
        if (b < 2) sdc_loss_world_to_cell(g, w, d->ncells, w);
        else
            for (size_t i = 0; i < n; i++) w[i] = (float)d->cells[i] + 0.5f;
        sdc_loss_terms t;
        CHECK(sdc_loss_eval(g, g, d, w, NULL, &t, NULL) == SDC_OK);
        out[b][0] = t.dist;
        out[b][1] = t.normal;
    }
    free(w);
}

static void test_baseline_order(void)
{
    const sdc_shape shapes[4] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_BOX, SDC_SHAPE_CSG };
    for (int s = 0; s < 4; s++) {
        sdc_grid g;
        CHECK(make_grid(&g, shapes[s], 33, 33, 33, 1) == 0);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
        double L[3][2];
        baseline_losses(&g, &d, L);
        CHECKF(L[0][0] < L[1][0] && L[1][0] < L[2][0], "%s: L_D dc %.4g mass %.4g centre %.4g",
               sdc_shape_name(shapes[s]), L[0][0], L[1][0], L[2][0]);
        CHECKF(L[0][1] < L[2][1], "%s: L_N dc %.4g centre %.4g", sdc_shape_name(shapes[s]),
               L[0][1], L[2][1]);
        /* The order of magnitude of REFERENCE.md's prototype on real grids. */
        CHECK(L[0][0] < 0.05 && L[2][0] > 0.02 && L[2][0] < 0.5);
        sdc_dual_free(&d);
        sdc_grid_free(&g);
    }
}

/* Adam directly over the offsets, clamped inside the cells, starting from the cell centres. */
static void test_minimise(void)
{
    sdc_grid g;
    CHECK(make_grid(&g, SDC_SHAPE_CSG, 20, 20, 20, 1) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    size_t n = 3 * d.ncells;
    double *v = malloc(n * sizeof *v), *gr = malloc(n * sizeof *v);
    double *m = calloc(n, sizeof *v), *s2 = calloc(n, sizeof *v);
    for (size_t i = 0; i < n; i++) v[i] = d.cells[i] + 0.5;
    sdc_loss_options o = { 1.5, 0.01, 2 };
    double l0 = eval_d(&g, &g, &d, v, &o, gr), l = l0, lr = 0.02;
    for (int it = 1; it <= 150; it++) {
        double b1 = 1.0 - pow(0.9, it), b2 = 1.0 - pow(0.999, it);
        for (size_t i = 0; i < n; i++) {
            m[i] = 0.9 * m[i] + 0.1 * gr[i];
            s2[i] = 0.999 * s2[i] + 0.001 * gr[i] * gr[i];
            v[i] -= lr * (m[i] / b1) / (sqrt(s2[i] / b2) + 1e-12);
            double lo = d.cells[i] + 1e-3, hi = d.cells[i] + 1.0 - 1e-3;
            v[i] = v[i] < lo ? lo : (v[i] > hi ? hi : v[i]);
        }
        l = eval_d(&g, &g, &d, v, &o, gr);
    }
    double L[3][2];
    baseline_losses(&g, &d, L);
    double ldc = L[0][0] + 0.01 * L[0][1];
    CHECKF(l < 0.25 * l0 && l < ldc, "L from %.4g to %.4g (DC %.4g)", l0, l, ldc);
    free(v);
    free(gr);
    free(m);
    free(s2);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

/* The table of docs/sdc-losses.md, run only when SDC_LOSS_MEASURE is set (it takes minutes):
 * SDC_LOSS_MEASURE=1 build/release/tests/test_loss. SDC_LOSS_MEASURE_ALPHA=A sets the normal
 * weight of the loss (default 0.01); SDC_LOSS_MEASURE_SHAPES=box,csg picks the shapes. */
static void measure_table(void)
{
    double alpha = getenv("SDC_LOSS_MEASURE_ALPHA") ? atof(getenv("SDC_LOSS_MEASURE_ALPHA")) : 0.01;
    const char *only = getenv("SDC_LOSS_MEASURE_SHAPES");
    for (int s = 0; s < SDC_SHAPE_COUNT; s++) {
        if (only && !strstr(only, sdc_shape_name((sdc_shape)s))) continue;
        sdc_grid g, gt;
        double c[3] = { 0.011, -0.007, 0.013 };
        CHECK(sdc_grid_init(&g, 65, 65, 65) == SDC_OK && sdc_grid_init(&gt, 257, 257, 257) == SDC_OK);
        sdc_grid_fill_shape(&g, (sdc_shape)s, c);
        sdc_grid_fill_shape(&gt, (sdc_shape)s, c);
        sdc_mesh gtm = { 0 };
        sdc_mc_options mo = { 0.0f, 2 };
        CHECK(sdc_mc_extract(&gt, &mo, &gtm, NULL) == SDC_OK);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0.0f, 2, &d) == SDC_OK);
        size_t n = 3 * d.ncells;
        float *w = malloc(n * sizeof *w), *gr = malloc(n * sizeof *w), *ww = malloc(n * sizeof *w);
        double *x = malloc(n * sizeof *x), *m = malloc(n * sizeof *x), *v = malloc(n * sizeof *x);
        sdc_loss_options lo = { 1.5, alpha, 2 };
        static const char *names[5] = { "DC", "DC clamped", "mass", "centres", "optimum" };
        for (int b = 0; b < 5; b++) {
            sdc_dc_options o = { 0.0f, b == 1, 0.0, 2 };
            if (b <= 1) CHECK(sdc_dc_solve(&g, &d, &o, w, NULL) == SDC_OK);
            else CHECK(sdc_dc_mass_points(&g, &d, &o, w, NULL) == SDC_OK);
            sdc_loss_world_to_cell(&g, w, d.ncells, w);
            if (b == 3)
                for (size_t i = 0; i < n; i++) w[i] = (float)d.cells[i] + 0.5f;
            if (b == 4) { /* 300 Adam steps over the offsets from the mass points */
                for (size_t i = 0; i < n; i++) x[i] = w[i], m[i] = v[i] = 0.0;
                for (int it = 1; it <= 300; it++) {
                    sdc_loss_terms t;
                    for (size_t i = 0; i < n; i++) w[i] = (float)x[i];
                    CHECK(sdc_loss_eval(&g, &g, &d, w, &lo, &t, gr) == SDC_OK);
                    double b1 = 1.0 - pow(0.9, it), b2 = 1.0 - pow(0.999, it);
                    for (size_t i = 0; i < n; i++) {
                        m[i] = 0.9 * m[i] + 0.1 * gr[i];
                        v[i] = 0.999 * v[i] + 0.001 * (double)gr[i] * gr[i];
                        x[i] -= 0.01 * (m[i] / b1) / (sqrt(v[i] / b2) + 1e-12);
                        double l0 = d.cells[i] + 1e-3, h0 = d.cells[i] + 1.0 - 1e-3;
                        x[i] = x[i] < l0 ? l0 : (x[i] > h0 ? h0 : x[i]);
                    }
                }
                for (size_t i = 0; i < n; i++) w[i] = (float)x[i];
            }
            sdc_loss_terms t;
            CHECK(sdc_loss_eval(&g, &g, &d, w, &lo, &t, NULL) == SDC_OK);
            for (size_t i = 0; i < d.ncells; i++)
                for (int a = 0; a < 3; a++)
                    ww[3 * i + a] = (float)(g.origin[a] + g.spacing[a] * w[3 * i + a]);
            sdc_mesh pm = { 0 };
            CHECK(sdc_dual_to_mesh(&d, ww, &pm) == SDC_OK);
            sdc_eval_options eo;
            memset(&eo, 0, sizeof eo);
            eo.threads = 2;
            eo.skip = SDC_EVAL_SKIP_GT_SI | SDC_EVAL_SKIP_IOU | SDC_EVAL_SKIP_LSDP;
            sdc_eval_result er;
            CHECK(sdc_eval(&pm, &gtm, &eo, &er, NULL) == SDC_OK);
            printf("| %s | %s | %.3g | %.3g | %.3g | %.3f | %.3f | %.3f | %.2f | %zu |\n",
                   sdc_shape_name((sdc_shape)s), names[b], t.dist, t.normal, t.total, 1e3 * er.cd,
                   1e3 * er.p2s, 1e3 * er.lsd_a, 100.0 * er.nc, er.si_pred.triangles);
            fflush(stdout);
            sdc_mesh_free(&pm);
        }
        free(w); free(gr); free(ww); free(x); free(m); free(v);
        sdc_dual_free(&d);
        sdc_mesh_free(&gtm);
        sdc_grid_free(&g);
        sdc_grid_free(&gt);
    }
}

int main(void)
{
    RUN(test_bad_args);
    RUN(test_gradients);
    RUN(test_gradients_noisy_and_anisotropic);
    RUN(test_search_exact);
    RUN(test_plane_orientation);
    RUN(test_threads_identical);
    RUN(test_baseline_order);
    RUN(test_minimise);
    if (getenv("SDC_LOSS_MEASURE")) RUN(measure_table);
    return check_report();
}
