/* The supervised NDC baseline: the segment/triangle test and the BVH queries built on it,
 * ground-truth DC vertices (a plane, a box's corners, a sphere's vertices on its surface, the
 * normalised frame of `sdc sdf`), thread-count independence, bad arguments, and the masked MSE
 * loss (fast == naive reference, finite-difference gradient, determinism). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/ndc.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void) { return fixture_unit(&rng_state); }

/* ---- meshes ------------------------------------------------------------------------------ */

/* SDF grid of m (identity transform) with res cells per axis on [-0.5, 0.5]^3. */
static void sdf_grid(sdc_grid *g, const sdc_mesh *m, const sdc_sdf_transform *xf, size_t res)
{
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, res) == SDC_OK);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    CHECK(sdc_sdf_from_mesh(m, xf, &dom, &o, g, NULL, NULL) == SDC_OK);
}

/* Targets of g's dual against m: *d, *off, *mask are the caller's to free. */
static void targets(const sdc_grid *g, const sdc_mesh *m, const sdc_sdf_transform *xf,
                    int threads, sdc_dual *d, float **off, uint8_t **mask, sdc_ndc_stats *st)
{
    CHECK(sdc_dual_build(g, 0.0f, 1, d) == SDC_OK);
    *off = malloc((d->ncells * 3 + 1) * sizeof(float));
    *mask = malloc(d->ncells + 1);
    sdc_ndc_options o = { 0, threads };
    CHECK(sdc_ndc_targets_mesh(g, d, m, xf, &o, *off, *mask, st, NULL) == SDC_OK);
}

static void world_of(const sdc_grid *g, const uint32_t cell[3], const float off[3], double w[3])
{
    for (int a = 0; a < 3; a++) w[a] = g->origin[a] + g->spacing[a] * ((double)cell[a] + off[a]);
}

/* ---- segment / triangle ------------------------------------------------------------------ */

static void test_segment_triangle(void)
{
    double a[3] = { 0, 0, 0 }, b[3] = { 1, 0, 0 }, c[3] = { 0, 1, 0 };
    double p[3] = { 0.25, 0.25, -1 }, q[3] = { 0.25, 0.25, 3 };
    sdc_tri_segment_hit h;
    CHECK(sdc_tri_segment_intersect(p, q, a, b, c, &h) == 1);
    CHECK(fabs(h.t - 0.25) < 1e-15 && h.point[0] == 0.25 && h.point[1] == 0.25 &&
          fabs(h.point[2]) < 1e-15);
    CHECK(fabs(h.bary[0] - 0.5) < 1e-15 && fabs(h.bary[1] - 0.25) < 1e-15);
    /* the reverse direction and the reversed triangle give the same point */
    sdc_tri_segment_hit h2;
    CHECK(sdc_tri_segment_intersect(q, p, a, c, b, &h2) == 1 && fabs(h2.t - 0.75) < 1e-15);
    /* misses: beside the triangle, short of the plane, in the plane, degenerate, p == q */
    double p2[3] = { 0.8, 0.8, -1 }, q2[3] = { 0.8, 0.8, 1 };
    CHECK(sdc_tri_segment_intersect(p2, q2, a, b, c, NULL) == 0);
    double q3[3] = { 0.25, 0.25, -0.5 };
    CHECK(sdc_tri_segment_intersect(p, q3, a, b, c, NULL) == 0);
    double pc[3] = { -1, 0.2, 0 }, qc[3] = { 2, 0.2, 0 };
    CHECK(sdc_tri_segment_intersect(pc, qc, a, b, c, NULL) == 0);
    CHECK(sdc_tri_segment_intersect(p, q, a, b, b, NULL) == 0);
    CHECK(sdc_tri_segment_intersect(p, p, a, b, c, NULL) == 0);
    /* an endpoint on the triangle counts (closed segment) */
    double pe[3] = { 0.25, 0.25, 0 };
    CHECK(sdc_tri_segment_intersect(pe, q, a, b, c, &h) == 1 && h.t == 0);
    /* through the shared edge of two triangles (b, c): both are hit at the same point, and
     * slightly beside it exactly one is */
    double d[3] = { 1, 1, 0 };
    double pm[3] = { 0.5, 0.5, -1 }, qm[3] = { 0.5, 0.5, 1 };
    CHECK(sdc_tri_segment_intersect(pm, qm, a, b, c, &h) == 1);
    CHECK(sdc_tri_segment_intersect(pm, qm, c, b, d, &h2) == 1);
    CHECK(h.t == h2.t);
    int miss = 0;
    for (int i = 0; i < 2000; i++) {
        /* random points on random shared edges of a pair (away from the ends, where other
         * triangles of the fans would take over): never missed */
        double t = 0.1 + 0.8 * rnd(), e0[3] = { rnd(), rnd(), rnd() }, e1[3] = { rnd(), rnd(), rnd() };
        /* third vertices on opposite sides of the edge seen along z (a surface, not a fold) */
        double perp[3] = { -(e1[1] - e0[1]), e1[0] - e0[0], 0 }, mid[3];
        for (int k = 0; k < 3; k++) mid[k] = 0.5 * (e0[k] + e1[k]);
        double u[3] = { mid[0] + perp[0], mid[1] + perp[1], rnd() };
        double w[3] = { mid[0] - perp[0], mid[1] - perp[1], rnd() };
        double x[3], pp[3], qq[3];
        for (int k = 0; k < 3; k++) x[k] = e0[k] + t * (e1[k] - e0[k]);
        double dir[3] = { 0, 0, 1 }; /* axis-aligned, as grid edges */
        for (int k = 0; k < 3; k++) pp[k] = x[k] - dir[k], qq[k] = x[k] + dir[k];
        int h1 = sdc_tri_segment_intersect(pp, qq, e0, e1, u, NULL);
        int hb = sdc_tri_segment_intersect(pp, qq, e1, e0, w, NULL);
        if (!h1 && !hb) miss++;
    }
    CHECK(miss == 0);
}

static void test_bvh_queries(void)
{
    sdc_mesh m;
    double c[3] = { 0.01, -0.02, 0.03 };
    fixture_icosphere_mesh(&m, 3, 0.3, c);
    sdc_bvh bvh;
    CHECK(sdc_bvh_build_mesh(&bvh, &m, 1.0, NULL, NULL, NULL) == SDC_OK);
    sdc_bvh_segment_hit hits[16];
    int bad = 0;
    for (int i = 0; i < 300; i++) {
        double p[3], q[3];
        for (int a = 0; a < 3; a++) p[a] = rnd() - 0.5, q[a] = rnd() - 0.5;
        if (i % 3 == 0) q[1] = p[1], q[2] = p[2]; /* axis-aligned ones too */
        size_t n = sdc_bvh_segment_hits(&bvh, p, q, hits, 16);
        /* brute force */
        size_t nb = 0;
        double tmin = INFINITY;
        for (size_t t = 0; t < bvh.n_tris; t++) {
            const double *v = bvh.tri_verts + 9 * t;
            sdc_tri_segment_hit h;
            if (sdc_tri_segment_intersect(p, q, v, v + 3, v + 6, &h)) {
                nb++;
                if (h.t < tmin) tmin = h.t;
            }
        }
        if (n != nb || (n && hits[0].hit.t != tmin)) bad++;
        for (size_t k = 1; k < n && k < 16; k++)
            if (hits[k].hit.t < hits[k - 1].hit.t) bad++;
        /* box query == brute force count of overlapping triangle boxes */
        double lo[3], hi[3];
        for (int a = 0; a < 3; a++) lo[a] = fmin(p[a], q[a]) * 0.3, hi[a] = lo[a] + 0.05;
        size_t nbox = sdc_bvh_box_triangles(&bvh, lo, hi, NULL, 0), nbb = 0;
        for (size_t t = 0; t < bvh.n_tris; t++) {
            const double *v = bvh.tri_verts + 9 * t;
            int in = 1;
            for (int a = 0; a < 3; a++) {
                double mn = fmin(fmin(v[a], v[3 + a]), v[6 + a]);
                double mx = fmax(fmax(v[a], v[3 + a]), v[6 + a]);
                if (hi[a] < mn || lo[a] > mx) in = 0;
            }
            nbb += (size_t)in;
        }
        if (nbox != nbb) bad++;
    }
    CHECK(bad == 0);
    /* a closed mesh: a segment from the centre to far outside crosses it an odd number of
     * times (once for a convex one) */
    double p[3] = { c[0], c[1], c[2] }, q[3] = { 2, 1.3, 0.7 };
    CHECK(sdc_bvh_segment_hits(&bvh, p, q, hits, 16) == 1);
    sdc_bvh_free(&bvh);
    sdc_mesh_free(&m);
}

/* ---- targets ----------------------------------------------------------------------------- */

/* A tilted plane (a big quad): every active cell has a target, on the plane. */
static void test_plane(void)
{
    double n[3] = { 0.3, -0.5, 0.8 }, len = sqrt(0.09 + 0.25 + 0.64), c0 = 0.0371;
    for (int a = 0; a < 3; a++) n[a] /= len;
    sdc_grid g = { 0 };
    CHECK(sdc_grid_init(&g, 17, 17, 17) == SDC_OK);
    for (size_t i = 0; i < 17; i++)
        for (size_t j = 0; j < 17; j++)
            for (size_t k = 0; k < 17; k++) {
                double x[3] = { -0.5 + i / 16.0, -0.5 + j / 16.0, -0.5 + k / 16.0 };
                g.values[sdc_grid_index(&g, i, j, k)] =
                    (float)(n[0] * x[0] + n[1] * x[1] + n[2] * x[2] - c0);
            }
    /* the quad: two triangles spanning far beyond the grid, normal n */
    double u[3] = { n[1], -n[0], 0 }, ul = sqrt(u[0] * u[0] + u[1] * u[1]);
    for (int a = 0; a < 3; a++) u[a] /= ul;
    double w[3] = { n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0] };
    double v[12];
    const int s[4][2] = { { -1, -1 }, { 1, -1 }, { 1, 1 }, { -1, 1 } };
    for (int k = 0; k < 4; k++)
        for (int a = 0; a < 3; a++) v[3 * k + a] = c0 * n[a] + 3 * (s[k][0] * u[a] + s[k][1] * w[a]);
    uint32_t t[6] = { 0, 1, 2, 0, 2, 3 };
    sdc_mesh m;
    fixture_mesh_from(&m, v, 4, t, 2);
    sdc_dual d;
    float *off;
    uint8_t *mask;
    sdc_ndc_stats st;
    targets(&g, &m, NULL, 1, &d, &off, &mask, &st);
    CHECK(st.cells == d.ncells && st.targets == d.ncells && d.ncells > 200 && st.fallbacks == 0);
    double worst = 0;
    int in = 1;
    for (size_t c = 0; c < d.ncells; c++) {
        double x[3];
        world_of(&g, d.cells + 3 * c, off + 3 * c, x);
        /* the mesh's plane (its float vertices) is within 1e-7 of the analytic one */
        double dist = fabs(n[0] * x[0] + n[1] * x[1] + n[2] * x[2] - c0) * 16.0;
        if (dist > worst) worst = dist;
        for (int a = 0; a < 3; a++) in &= off[3 * c + a] >= 0 && off[3 * c + a] <= 1 && mask[c];
    }
    CHECKF(worst < 1e-4, "plane: worst %.3g cells", worst);
    CHECK(in);
    free(off);
    free(mask);
    sdc_dual_free(&d);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

/* A box: the 8 corners are recovered exactly in their cells, the faces' vertices lie on them. */
static void test_box_corners(void)
{
    const double lo[3] = { -0.3137, -0.2291, -0.1773 }, hi[3] = { 0.2719, 0.2473, 0.3011 };
    sdc_mesh m;
    fixture_box_mesh(&m, lo, hi);
    sdc_grid g = { 0 };
    sdf_grid(&g, &m, NULL, 24);
    sdc_dual d;
    float *off;
    uint8_t *mask;
    sdc_ndc_stats st;
    targets(&g, &m, NULL, 2, &d, &off, &mask, &st);
    CHECK(st.targets == st.cells && st.fallbacks == 0);
    double worst_corner = 0;
    int found = 0;
    for (int k = 0; k < 8; k++) {
        double cw[3];
        uint32_t cell[3];
        double local[3];
        for (int a = 0; a < 3; a++) {
            /* the corner as the mesh holds it (float) */
            cw[a] = (double)(float)(((k >> (2 - a)) & 1) ? hi[a] : lo[a]);
            double x = (cw[a] - g.origin[a]) / g.spacing[a];
            cell[a] = (uint32_t)floor(x);
            local[a] = x - floor(x);
        }
        long long ci = sdc_dual_find_cell(&d, cell[0], cell[1], cell[2]);
        if (ci < 0) continue;
        found++;
        CHECK(mask[ci]);
        for (int a = 0; a < 3; a++) {
            double e = fabs(off[3 * ci + a] - local[a]);
            if (e > worst_corner) worst_corner = e;
        }
    }
    CHECK(found == 8);
    CHECKF(worst_corner < 1e-5, "box corner error %.3g cells", worst_corner);
    /* every vertex on the box's surface (distance to the mesh) */
    sdc_bvh bvh;
    CHECK(sdc_bvh_build_mesh(&bvh, &m, 1.0, NULL, NULL, NULL) == SDC_OK);
    double worst = 0;
    for (size_t c = 0; c < d.ncells; c++) {
        double x[3];
        world_of(&g, d.cells + 3 * c, off + 3 * c, x);
        sdc_bvh_hit h;
        if (sdc_bvh_nearest(&bvh, x, INFINITY, SDC_BVH_NO_HINT, &h)) {
            double dd = sqrt(h.closest.dist2) / g.spacing[0];
            if (dd > worst) worst = dd;
        }
    }
    CHECKF(worst < 1e-5, "box: worst distance %.3g cells", worst);
    sdc_bvh_free(&bvh);
    free(off);
    free(mask);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
}

/* Distances (cells) of the target vertices of g's dual to the mesh m (mapped by xf): mean,
 * max, and the share within 1e-3 cell among the vertices at least 1e-3 cell from their cell's
 * faces (the cells whose QEF minimiser was inside the cell, not pulled in by a raised lambda). */
static void vertex_distances(const sdc_grid *g, const sdc_dual *d, const float *off,
                             const sdc_mesh *m, const sdc_sdf_transform *xf, double *mean,
                             double *mx, double *inner_ok)
{
    sdc_bvh bvh;
    CHECK(sdc_bvh_build_mesh(&bvh, m, xf ? xf->scale : 1.0, xf ? xf->translate : NULL, NULL,
                             NULL) == SDC_OK);
    double sum = 0, worst = 0;
    size_t inner = 0, ok = 0;
    for (size_t c = 0; c < d->ncells; c++) {
        double x[3];
        world_of(g, d->cells + 3 * c, off + 3 * c, x);
        sdc_bvh_hit h;
        CHECK(sdc_bvh_nearest(&bvh, x, INFINITY, SDC_BVH_NO_HINT, &h));
        double dd = sqrt(h.closest.dist2) / g->spacing[0];
        sum += dd;
        if (dd > worst) worst = dd;
        int away = 1;
        for (int a = 0; a < 3; a++) away &= off[3 * c + a] > 1e-3 && off[3 * c + a] < 1 - 1e-3;
        inner += (size_t)away;
        ok += (size_t)(away && dd <= 1e-3);
    }
    *mean = sum / (double)(d->ncells ? d->ncells : 1);
    *mx = worst;
    *inner_ok = inner ? (double)ok / (double)inner : 0;
    sdc_bvh_free(&bvh);
}

/* Spheres. A coarse polyhedral one (320 faces, each ~ 3 cells across), through the
 * normalisation of `sdc sdf` from far outside the unit cube: most vertices whose QEF minimiser
 * lies in the cell are on the mesh within 1e-3 cell (not those of cells holding two features:
 * a face and an edge, two edges); the others were pulled in by a raised lambda and stay within 0.1 cell. Identical for 1 and 3
 * threads. A finely tessellated one (20480 faces, ~0.4 cell): DC's QEF of nearly tangent planes
 * puts the vertex outside a convex surface by about spread^2 / (2R) (R the radius in cells),
 * ~0.01 cell here. */
static void test_spheres(void)
{
    double c[3] = { 2.1, -0.7, 5.3 };
    sdc_mesh m;
    fixture_icosphere_mesh(&m, 2, 13.0, c);
    sdc_sdf_transform xf;
    CHECK(sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, NULL) == SDC_OK);
    sdc_grid g = { 0 };
    sdf_grid(&g, &m, &xf, 32);
    sdc_dual d, d3;
    float *off, *off3;
    uint8_t *mask, *mask3;
    sdc_ndc_stats st, st3;
    targets(&g, &m, &xf, 1, &d, &off, &mask, &st);
    targets(&g, &m, &xf, 3, &d3, &off3, &mask3, &st3);
    CHECK(d.ncells == d3.ncells && memcmp(off, off3, d.ncells * 3 * sizeof(float)) == 0 &&
          memcmp(mask, mask3, d.ncells) == 0 && memcmp(&st, &st3, sizeof st) == 0);
    CHECK(st.targets == st.cells && st.cells > 1000 && st.fallbacks == 0);
    double mean, mx, inner_ok;
    vertex_distances(&g, &d, off, &m, &xf, &mean, &mx, &inner_ok);
    fprintf(stderr, "  coarse sphere: %zu targets, %zu raised; distance to the mesh mean %.2g "
                    "max %.2g cells; %.2f%% of the inner ones within 1e-3\n",
            st.targets, st.raised, mean, mx, 100 * inner_ok);
    CHECKF(inner_ok >= 0.9 && mean < 0.01 && mx < 0.1, "coarse sphere: %.4f within, max %.3g", inner_ok, mx);
    free(off), free(off3), free(mask), free(mask3);
    sdc_dual_free(&d);
    sdc_dual_free(&d3);
    sdc_grid_free(&g);
    sdc_mesh_free(&m);

    double c0[3] = { 0.01, -0.02, 0.013 };
    fixture_icosphere_mesh(&m, 5, 0.35, c0);
    sdf_grid(&g, &m, NULL, 32);
    targets(&g, &m, NULL, 2, &d, &off, &mask, &st);
    CHECK(st.targets == st.cells && st.fallbacks == 0);
    vertex_distances(&g, &d, off, &m, NULL, &mean, &mx, &inner_ok);
    fprintf(stderr, "  fine sphere: %zu targets, %zu raised; distance to the mesh mean %.2g max "
                    "%.2g cells\n", st.targets, st.raised, mean, mx);
    CHECKF(mean < 0.02 && mx < 0.05, "fine sphere: mean %.3g max %.3g", mean, mx);
    free(off), free(mask);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
}

/* A cell with a sign change but no crossing gets mask 0: the grid of one sphere, the mesh of
 * another one elsewhere. */
static void test_mask_and_bad_args(void)
{
    double c1[3] = { -0.2, 0, 0 }, c2[3] = { 0.25, 0, 0 };
    sdc_mesh a, b;
    fixture_icosphere_mesh(&a, 2, 0.15, c1);
    fixture_icosphere_mesh(&b, 2, 0.15, c2);
    sdc_grid g = { 0 };
    sdf_grid(&g, &a, NULL, 16);
    sdc_dual d;
    float *off;
    uint8_t *mask;
    sdc_ndc_stats st;
    targets(&g, &b, NULL, 1, &d, &off, &mask, &st);
    CHECK(d.ncells > 0 && st.targets == 0);
    int centred = 1;
    for (size_t c = 0; c < d.ncells; c++)
        centred &= !mask[c] && off[3 * c] == 0.5f && off[3 * c + 1] == 0.5f && off[3 * c + 2] == 0.5f;
    CHECK(centred);
    /* bad arguments */
    sdc_bvh bvh;
    CHECK(sdc_bvh_build_mesh(&bvh, &a, 1.0, NULL, NULL, NULL) == SDC_OK);
    CHECK(sdc_ndc_targets(NULL, &d, &bvh, NULL, off, mask, &st) == SDC_ERR_INVALID);
    CHECK(sdc_ndc_targets(&g, NULL, &bvh, NULL, off, mask, &st) == SDC_ERR_INVALID);
    CHECK(sdc_ndc_targets(&g, &d, NULL, NULL, off, mask, &st) == SDC_ERR_INVALID);
    CHECK(sdc_ndc_targets(&g, &d, &bvh, NULL, NULL, mask, &st) == SDC_ERR_INVALID);
    CHECK(sdc_ndc_targets(&g, &d, &bvh, NULL, off, NULL, &st) == SDC_ERR_INVALID);
    sdc_dual bad = d;
    bad.dims[1] = 5;
    CHECK(sdc_ndc_targets(&g, &bad, &bvh, NULL, off, mask, &st) == SDC_ERR_INVALID);
    sdc_grid gs = g;
    gs.spacing[2] = 0;
    CHECK(sdc_ndc_targets(&gs, &d, &bvh, NULL, off, mask, &st) == SDC_ERR_INVALID);
    sdc_bvh empty;
    memset(&empty, 0, sizeof empty);
    CHECK(sdc_ndc_targets(&g, &d, &empty, NULL, off, mask, &st) == SDC_ERR_INVALID);
    sdc_mesh none;
    memset(&none, 0, sizeof none);
    sdc_diag dg;
    memset(&dg, 0, sizeof dg);
    CHECK(sdc_ndc_targets_mesh(&g, &d, &none, NULL, NULL, off, mask, &st, &dg) == SDC_ERR_INVALID &&
          dg.msg[0]);
    CHECK(sdc_ndc_targets_mesh(&g, &d, NULL, NULL, NULL, off, mask, &st, NULL) == SDC_ERR_INVALID);
    /* the regulariser option: a larger start pulls toward the mean, still inside */
    sdc_bvh bvh_b;
    CHECK(sdc_bvh_build_mesh(&bvh_b, &a, 1.0, NULL, NULL, NULL) == SDC_OK);
    sdc_ndc_options o = { 10.0, 1 };
    CHECK(sdc_ndc_targets(&g, &d, &bvh_b, &o, off, mask, &st) == SDC_OK && st.targets == st.cells);
    sdc_bvh_free(&bvh_b);
    sdc_bvh_free(&bvh);
    free(off);
    free(mask);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
}

/* ---- loss -------------------------------------------------------------------------------- */

static void test_loss(void)
{
    for (int rep = 0; rep < 5; rep++) {
        size_t n = rep == 4 ? 9000 : 1 + (size_t)(rnd() * 50);
        float *p = malloc(n * 3 * sizeof(float)), *t = malloc(n * 3 * sizeof(float));
        float *g = calloc(n * 3, sizeof(float)), *gr = malloc(n * 3 * sizeof(float));
        uint8_t *m = malloc(n);
        for (size_t i = 0; i < 3 * n; i++) p[i] = (float)(2 * rnd() - 0.5), t[i] = (float)rnd();
        for (size_t c = 0; c < n; c++) m[c] = rnd() < 0.7;
        m[0] = 1;
        sdc_ndc_loss_terms lt, lt2;
        CHECK(sdc_ndc_loss_forward(&lt, p, t, m, n, 1) == SDC_OK);
        CHECK(sdc_ndc_loss_forward(&lt2, p, t, m, n, 3) == SDC_OK);
        CHECK(memcmp(&lt, &lt2, sizeof lt) == 0);
        double ref = sdc_ndc_loss_ref(p, t, m, n, gr);
        CHECKF(fabs(lt.loss - ref) <= 1e-12 * fabs(ref), "loss %.17g ref %.17g", lt.loss, ref);
        sdc_ndc_loss_backward(g, 1.0, p, t, m, n, lt.count, 2);
        double gerr = 0;
        for (size_t i = 0; i < 3 * n; i++) gerr = fmax(gerr, fabs(g[i] - gr[i]));
        CHECK(gerr <= 1e-7);
        /* finite differences along a random direction, in double via the reference */
        double dir_dot = 0, eps = 1e-3;
        float *pp = malloc(n * 3 * sizeof(float)), *pm = malloc(n * 3 * sizeof(float));
        double *r = malloc(n * 3 * sizeof(double));
        for (size_t i = 0; i < 3 * n; i++) {
            r[i] = 2 * rnd() - 1;
            dir_dot += r[i] * g[i];
            pp[i] = (float)(p[i] + eps * r[i]);
            pm[i] = (float)(p[i] - eps * r[i]);
        }
        /* the step actually taken in float */
        double fd = (sdc_ndc_loss_ref(pp, t, m, n, NULL) - sdc_ndc_loss_ref(pm, t, m, n, NULL));
        double step_dot = 0;
        for (size_t i = 0; i < 3 * n; i++) step_dot += ((double)pp[i] - pm[i]) * g[i];
        double rel = fabs(fd - step_dot) / fmax(fabs(fd), 1e-12);
        CHECKF(rel < 1e-4, "fd %.9g analytic %.9g (rel %.3g)", fd, step_dot, rel);
        (void)dir_dot;
        /* backward accumulates (+=) */
        sdc_ndc_loss_backward(g, 1.0, p, t, m, n, lt.count, 1);
        double acc = 0;
        for (size_t i = 0; i < 3 * n; i++) acc = fmax(acc, fabs(g[i] - 2 * gr[i]));
        CHECK(acc <= 2e-7);
        free(pp), free(pm), free(r), free(p), free(t), free(g), free(gr), free(m);
    }
    /* nothing masked: 0, and nothing added */
    float p[3] = { 1, 2, 3 }, t[3] = { 0, 0, 0 }, g[3] = { 0, 0, 0 };
    uint8_t m0 = 0, m1 = 1;
    sdc_ndc_loss_terms lt;
    CHECK(sdc_ndc_loss_forward(&lt, p, t, &m0, 1, 1) == SDC_OK && lt.loss == 0 && lt.count == 0);
    sdc_ndc_loss_backward(g, 1.0, p, t, &m0, 1, lt.count, 1);
    CHECK(g[0] == 0 && g[1] == 0 && g[2] == 0);
    CHECK(sdc_ndc_loss_forward(&lt, p, t, &m1, 1, 1) == SDC_OK && lt.count == 1 &&
          fabs(lt.loss - 14.0 / 3.0) < 1e-12 && lt.max_err == 3);
    /* errors */
    CHECK(sdc_ndc_loss_forward(NULL, p, t, &m1, 1, 1) == SDC_ERR_INVALID);
    CHECK(sdc_ndc_loss_forward(&lt, NULL, t, &m1, 1, 1) == SDC_ERR_INVALID);
    CHECK(sdc_ndc_loss_forward(&lt, NULL, NULL, NULL, 0, 1) == SDC_OK && lt.loss == 0);
    p[1] = NAN;
    CHECK(sdc_ndc_loss_forward(&lt, p, t, &m1, 1, 1) == SDC_ERR_NUMERIC);
    CHECK(sdc_ndc_loss_forward(&lt, p, t, &m0, 1, 1) == SDC_OK); /* masked out: ignored */
}

int main(void)
{
    RUN(test_segment_triangle);
    RUN(test_bvh_queries);
    RUN(test_plane);
    RUN(test_box_corners);
    RUN(test_spheres);
    RUN(test_mask_and_bad_args);
    RUN(test_loss);
    return check_report();
}
