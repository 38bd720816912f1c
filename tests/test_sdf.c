/* Mesh to SDF: distances against brute force, signs against analytic shapes and the exact
 * winding number, robustness (holes, duplicated and flipped faces, soups, overlapping shells),
 * determinism across thread counts, normalisation, the JSON sidecar and bad input. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "sdc/sdc.h"
#include "sdc/geom.h"
#include "sdc/sdf.h"
#include "support/check.h"
#include "support/fixtures.h"
#include "sdf/sdf_internal.h"

#define PI 3.14159265358979323846

/* Axis-aligned box [lo, hi] as 12 outward triangles. */
static void box_mesh(sdc_mesh *m, const double lo[3], const double hi[3])
{
    memset(m, 0, sizeof *m);
    for (int i = 0; i < 8; i++)
        sdc_mesh_push_vertex(m, (float)(i & 1 ? hi[0] : lo[0]), (float)(i & 2 ? hi[1] : lo[1]),
                             (float)(i & 4 ? hi[2] : lo[2]));
    static const uint32_t f[12][3] = { { 0, 2, 1 }, { 1, 2, 3 }, { 4, 5, 6 }, { 5, 7, 6 },
                                       { 0, 1, 4 }, { 1, 5, 4 }, { 2, 6, 3 }, { 3, 6, 7 },
                                       { 0, 4, 2 }, { 2, 4, 6 }, { 1, 3, 5 }, { 3, 7, 5 } };
    for (int t = 0; t < 12; t++) sdc_mesh_push_triangle(m, f[t][0], f[t][1], f[t][2]);
}

static void node_pos(const sdc_grid *g, size_t x, double p[3])
{
    size_t i = x / (g->ny * g->nz), j = (x / g->nz) % g->ny, k = x % g->nz;
    p[0] = g->origin[0] + g->spacing[0] * (double)i;
    p[1] = g->origin[1] + g->spacing[1] * (double)j;
    p[2] = g->origin[2] + g->spacing[2] * (double)k;
}

/* Brute force over all triangles in double: distance and exact winding number. */
static void brute(const sdc_mesh *m, const double p[3], double *dist, double *wind)
{
    double best = INFINITY, w = 0;
    for (size_t t = 0; t < m->nt; t++) {
        double v[3][3];
        for (int k = 0; k < 3; k++)
            for (int a = 0; a < 3; a++) v[k][a] = m->verts[3 * (size_t)m->tris[3 * t + k] + a];
        double d2 = sdc_tri_closest_point(p, v[0], v[1], v[2], NULL);
        if (d2 < best) best = d2;
        w += sdc_tri_solid_angle(p, v[0], v[1], v[2]);
    }
    *dist = sqrt(best);
    *wind = w / (4 * PI);
}

static sdc_status make_sdf(const sdc_mesh *m, size_t res, sdc_sdf_sign sign, int threads, sdc_grid *g,
                           sdc_sdf_stats *st)
{
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, res);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.sign = sign;
    o.threads = threads;
    return sdc_sdf_from_mesh(m, NULL, &dom, &o, g, st, NULL);
}

/* Full-grid comparison with brute force: every distance, and the sign at every node that is
 * not within tol of the surface. */
static void check_brute(const sdc_mesh *m, const sdc_grid *g, double tol, const char *what)
{
    size_t n = g->nx * g->ny * g->nz, bad_d = 0, bad_s = 0;
    double maxerr = 0;
    for (size_t x = 0; x < n; x++) {
        double p[3], d, w;
        node_pos(g, x, p);
        brute(m, p, &d, &w);
        double err = fabs(fabs((double)g->values[x]) - d);
        if (err > maxerr) maxerr = err;
        if (err > 1e-6) bad_d++;
        if (d > tol && ((g->values[x] < 0) != (w >= 0.5))) bad_s++;
    }
    CHECKF(bad_d == 0, "%s: %zu distances off (max error %g)", what, bad_d, maxerr);
    CHECKF(bad_s == 0, "%s: %zu signs differ from the exact winding number", what, bad_s);
}

static void test_sphere(void)
{
    sdc_mesh m;
    double c[3] = { 0.013, -0.021, 0.007 };
    fixture_icosphere_mesh(&m, 3, 0.35, c); /* 1280 triangles */
    CHECK(sdc_sdf_mesh_is_closed(&m) == 1);
    sdc_grid g;
    sdc_sdf_stats st;
    CHECK(make_sdf(&m, 20, SDC_SDF_SIGN_AUTO, 1, &g, &st) == SDC_OK);
    CHECK(st.closed == 1 && st.sign_used == SDC_SDF_SIGN_AUTO && st.components >= 2);
    CHECK(st.checked > 0 && st.check_failed == 0 && st.fell_back == 0);
    CHECK(g.nx == 21 && g.has_geometry && fabs(g.origin[0] + 0.5) < 1e-15 && fabs(g.spacing[0] - 0.05) < 1e-15);
    check_brute(&m, &g, 1e-9, "sphere");
    /* Against the analytic sphere, away from the facets (the mesh lies within 0.35 * (1 -
     * cos(edge angle / 2)) < 0.004 of the sphere). */
    size_t n = g.nx * g.ny * g.nz, bad = 0;
    for (size_t x = 0; x < n; x++) {
        double p[3];
        node_pos(&g, x, p);
        double r = sqrt((p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]) + (p[2] - c[2]) * (p[2] - c[2]));
        if (fabs(r - 0.35) < 0.01) continue;
        if ((g.values[x] < 0) != (r < 0.35)) bad++;
        if (fabs(fabs(g.values[x]) - fabs(r - 0.35)) > 0.01) bad++;
    }
    CHECK(bad == 0);
    /* Propagated signs equal per-node winding signs on the whole grid. */
    sdc_grid gw;
    CHECK(make_sdf(&m, 20, SDC_SDF_SIGN_WINDING, 1, &gw, &st) == SDC_OK);
    CHECK(st.sign_used == SDC_SDF_SIGN_WINDING && st.winding_evals == n);
    CHECK(memcmp(g.values, gw.values, n * sizeof(float)) == 0);
    sdc_grid_free(&gw);
    /* Unsigned. */
    CHECK(make_sdf(&m, 20, SDC_SDF_SIGN_NONE, 1, &gw, &st) == SDC_OK);
    for (size_t x = 0; x < n; x++) if (gw.values[x] != fabsf(g.values[x])) bad++;
    CHECK(bad == 0);
    sdc_grid_free(&gw);
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
}

/* A box whose faces lie exactly on grid planes: nodes on the surface get 0 (to rounding of the
 * edge parameter, 1e-17), the rest the
 * analytic distance and sign. */
static void test_box_on_grid(void)
{
    sdc_mesh m;
    double lo[3] = { -0.25, -0.125, -0.375 }, hi[3] = { 0.25, 0.3125, 0.125 };
    box_mesh(&m, lo, hi);
    sdc_grid g;
    sdc_sdf_stats st;
    CHECK(make_sdf(&m, 16, SDC_SDF_SIGN_AUTO, 2, &g, &st) == SDC_OK);
    size_t n = g.nx * g.ny * g.nz, bad = 0;
    for (size_t x = 0; x < n; x++) {
        double p[3], q[3], out2 = 0, in = INFINITY;
        node_pos(&g, x, p);
        int inside = 1;
        for (int a = 0; a < 3; a++) {
            q[a] = p[a] < lo[a] ? lo[a] - p[a] : p[a] > hi[a] ? p[a] - hi[a] : 0;
            out2 += q[a] * q[a];
            if (p[a] <= lo[a] || p[a] >= hi[a]) inside = 0;
            double e = fmin(p[a] - lo[a], hi[a] - p[a]);
            if (e < in) in = e;
        }
        double d = inside ? in : sqrt(out2);
        int wrong = fabs(fabs((double)g.values[x]) - d) > 1e-7 || (d > 1e-9 && (g.values[x] < 0) != inside) ||
                    (d == 0 && fabsf(g.values[x]) > 1e-12f);
        if (wrong && bad++ < 5) fprintf(stderr, "node (%g %g %g): %g, expected %s%g\n", p[0], p[1], p[2], g.values[x], inside ? "-" : "", d);
    }
    CHECKF(bad == 0, "%zu nodes wrong", bad);
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
}

/* Signs far from a defect must match the intact sphere. */
static void check_defect(const sdc_mesh *m, const double c[3], const double defect[3], double keep_away,
                         int expect_closed, const char *what)
{
    sdc_grid g;
    sdc_sdf_stats st;
    CHECK(make_sdf(m, 24, SDC_SDF_SIGN_AUTO, 1, &g, &st) == SDC_OK);
    CHECKF(st.closed == expect_closed, "%s: closed %d", what, st.closed);
    size_t n = g.nx * g.ny * g.nz, bad = 0;
    for (size_t x = 0; x < n; x++) {
        double p[3];
        node_pos(&g, x, p);
        double r = sqrt((p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]) + (p[2] - c[2]) * (p[2] - c[2]));
        double dd = defect ? sqrt((p[0] - defect[0]) * (p[0] - defect[0]) + (p[1] - defect[1]) * (p[1] - defect[1]) +
                                  (p[2] - defect[2]) * (p[2] - defect[2]))
                           : INFINITY;
        if (fabs(r - 0.35) < 0.01 || dd < keep_away) continue;
        if ((g.values[x] < 0) != (r < 0.35)) bad++;
    }
    CHECKF(bad == 0, "%s: %zu wrong signs", what, bad);
    sdc_grid_free(&g);
}

static void test_robust_signs(void)
{
    double c[3] = { 0, 0, 0 };
    sdc_mesh m;
    /* A hole: remove the 16 triangles nearest the +x pole. */
    fixture_icosphere_mesh(&m, 3, 0.35, c);
    double pole[3] = { 0.35, 0, 0 };
    size_t w = 0;
    for (size_t t = 0; t < m.nt; t++) {
        double cx = 0, cy = 0, cz = 0;
        for (int k = 0; k < 3; k++) {
            cx += m.verts[3 * m.tris[3 * t + k]] / 3.0;
            cy += m.verts[3 * m.tris[3 * t + k] + 1] / 3.0;
            cz += m.verts[3 * m.tris[3 * t + k] + 2] / 3.0;
        }
        if ((cx - 0.35) * (cx - 0.35) + cy * cy + cz * cz < 0.08 * 0.08) continue;
        memmove(m.tris + 3 * w++, m.tris + 3 * t, 3 * sizeof *m.tris);
    }
    CHECK(w < m.nt);
    m.nt = w;
    check_defect(&m, c, pole, 0.15, 0, "hole");
    sdc_mesh_free(&m);

    /* Duplicated faces (every tenth face twice) and flipped faces (every 17th). */
    fixture_icosphere_mesh(&m, 3, 0.35, c);
    size_t nt = m.nt;
    for (size_t t = 0; t < nt; t += 10)
        sdc_mesh_push_triangle(&m, m.tris[3 * t], m.tris[3 * t + 1], m.tris[3 * t + 2]);
    check_defect(&m, c, NULL, 0, 0, "duplicated");
    m.nt = nt;
    for (size_t t = 0; t < nt; t += 17) {
        uint32_t x = m.tris[3 * t + 1];
        m.tris[3 * t + 1] = m.tris[3 * t + 2];
        m.tris[3 * t + 2] = x;
    }
    check_defect(&m, c, NULL, 0, 0, "flipped");
    sdc_mesh_free(&m);

    /* Polygon soup: every triangle with its own three vertices. */
    sdc_mesh s0, soup = { 0 };
    fixture_icosphere_mesh(&s0, 3, 0.35, c);
    for (size_t t = 0; t < s0.nt; t++) {
        for (int k = 0; k < 3; k++) {
            const float *v = s0.verts + 3 * (size_t)s0.tris[3 * t + k];
            sdc_mesh_push_vertex(&soup, v[0], v[1], v[2]);
        }
        sdc_mesh_push_triangle(&soup, (uint32_t)(3 * t), (uint32_t)(3 * t + 1), (uint32_t)(3 * t + 2));
    }
    check_defect(&soup, c, NULL, 0, 0, "soup");
    sdc_grid g;
    CHECK(make_sdf(&soup, 12, SDC_SDF_SIGN_AUTO, 1, &g, NULL) == SDC_OK);
    check_brute(&soup, &g, 1e-9, "soup");
    sdc_grid_free(&g);
    sdc_mesh_free(&soup);
    sdc_mesh_free(&s0);

    /* Two overlapping spheres in one mesh (closed, self-intersecting: w = 2 in the overlap). */
    sdc_mesh a, b;
    double ca[3] = { -0.1, 0, 0 }, cb[3] = { 0.12, 0.03, 0 };
    fixture_icosphere_mesh(&a, 3, 0.3, ca);
    fixture_icosphere_mesh(&b, 3, 0.25, cb);
    uint32_t off = (uint32_t)a.nv;
    for (size_t i = 0; i < b.nv; i++) sdc_mesh_push_vertex(&a, b.verts[3 * i], b.verts[3 * i + 1], b.verts[3 * i + 2]);
    for (size_t t = 0; t < b.nt; t++)
        sdc_mesh_push_triangle(&a, off + b.tris[3 * t], off + b.tris[3 * t + 1], off + b.tris[3 * t + 2]);
    CHECK(sdc_sdf_mesh_is_closed(&a) == 1);
    sdc_sdf_stats st;
    CHECK(make_sdf(&a, 16, SDC_SDF_SIGN_AUTO, 1, &g, &st) == SDC_OK);
    CHECK(st.closed == 1);
    check_brute(&a, &g, 1e-9, "overlap");
    size_t n = g.nx * g.ny * g.nz, bad = 0;
    for (size_t x = 0; x < n; x++) {
        double p[3];
        node_pos(&g, x, p);
        double ra = sqrt((p[0] - ca[0]) * (p[0] - ca[0]) + (p[1] - ca[1]) * (p[1] - ca[1]) + p[2] * p[2]);
        double rb = sqrt((p[0] - cb[0]) * (p[0] - cb[0]) + (p[1] - cb[1]) * (p[1] - cb[1]) + p[2] * p[2]);
        if (fabs(ra - 0.3) < 0.01 || fabs(rb - 0.25) < 0.01) continue;
        if ((g.values[x] < 0) != (ra < 0.3 || rb < 0.25)) bad++;
    }
    CHECK(bad == 0);
    sdc_grid_free(&g);
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
}

static void test_threads_identical(void)
{
    sdc_mesh m;
    double c[3] = { 0.02, 0.01, -0.015 };
    fixture_icosphere_mesh(&m, 4, 0.33, c);
    /* Open it a little so both sign paths run. */
    for (int mode = 0; mode < 2; mode++) {
        if (mode == 1) m.nt -= 7;
        sdc_grid g1, g2;
        sdc_sdf_stats s1, s2;
        CHECK(make_sdf(&m, 31, SDC_SDF_SIGN_AUTO, 1, &g1, &s1) == SDC_OK);
        CHECK(make_sdf(&m, 31, SDC_SDF_SIGN_AUTO, 2, &g2, &s2) == SDC_OK);
        CHECK(s1.closed == (mode == 0));
        CHECK(memcmp(g1.values, g2.values, g1.nx * g1.ny * g1.nz * sizeof(float)) == 0);
        CHECK(s1.inside == s2.inside && s1.components == s2.components);
        sdc_grid_free(&g1);
        sdc_grid_free(&g2);
    }
    sdc_mesh_free(&m);
}

/* --band K: every node holds sign * min(|full|, (float)(K h)) of the full grid, bit for bit,
 * for both sign paths and no sign, any thread count; band_nodes counts the nodes within. */
static void test_band(void)
{
    sdc_mesh m;
    double c[3] = { 0.02, 0.01, -0.015 };
    fixture_icosphere_mesh(&m, 3, 0.31, c);
    sdc_mesh bx = { 0 };
    double lo[3] = { -0.3, -0.2, -0.25 }, hi[3] = { 0.25, 0.3, 0.05 };
    fixture_box_mesh(&bx, lo, hi);
    static const double bands[] = { 0.5, 1, 3, 100 };
    for (int mesh = 0; mesh < 3; mesh++) {
        sdc_mesh *mm = mesh == 1 ? &bx : &m;
        if (mesh == 2) m.nt -= 5; /* open: the winding number at every node */
        for (int sg = 0; sg < 2; sg++) {
            sdc_sdf_sign sign = sg ? SDC_SDF_SIGN_NONE : SDC_SDF_SIGN_AUTO;
            sdc_grid full;
            sdc_sdf_stats fs;
            CHECK(make_sdf(mm, 23, sign, 1, &full, &fs) == SDC_OK);
            CHECK(fs.band == 0 && fs.band_nodes == 0);
            size_t n = full.nx * full.ny * full.nz;
            for (size_t b = 0; b < sizeof bands / sizeof *bands; b++) {
                float far = (float)(bands[b] * full.spacing[0]);
                size_t within = 0;
                for (size_t x = 0; x < n; x++) within += fabsf(full.values[x]) < far;
                for (int th = 1; th <= (b == 2 ? 3 : 1); th += 2) {
                    sdc_sdf_domain dom;
                    sdc_sdf_domain_ndc(&dom, 23);
                    sdc_sdf_options o;
                    sdc_sdf_options_default(&o);
                    o.sign = sign;
                    o.threads = th;
                    o.band = bands[b];
                    sdc_grid g;
                    sdc_sdf_stats st;
                    CHECK(sdc_sdf_from_mesh(mm, NULL, &dom, &o, &g, &st, NULL) == SDC_OK);
                    size_t bad = 0;
                    for (size_t x = 0; x < n; x++) {
                        float a = full.values[x], want = fabsf(a) < far ? a : a < 0 ? -far : far;
                        uint32_t u, w;
                        memcpy(&u, &g.values[x], 4);
                        memcpy(&w, &want, 4);
                        bad += u != w;
                    }
                    CHECKF(bad == 0, "mesh %d sign %d band %g threads %d: %zu nodes differ", mesh,
                           sg, bands[b], th, bad);
                    CHECK(st.band == bands[b] && st.band_nodes >= within &&
                          st.inside == fs.inside && st.sign_used == fs.sign_used);
                    if (bands[b] == 100) CHECK(st.band_nodes == n);
                    sdc_grid_free(&g);
                }
            }
            sdc_grid_free(&full);
        }
    }
    /* A band must be finite and >= 0. */
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, 8);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    sdc_grid g;
    o.band = -1;
    CHECK(sdc_sdf_from_mesh(&bx, NULL, &dom, &o, &g, NULL, NULL) == SDC_ERR_INVALID);
    o.band = NAN;
    CHECK(sdc_sdf_from_mesh(&bx, NULL, &dom, &o, &g, NULL, NULL) == SDC_ERR_INVALID);
    sdc_mesh_free(&bx);
    sdc_mesh_free(&m);
}

static void test_normalize(void)
{
    sdc_mesh m;
    double c[3] = { 10, -4, 3 }, lo[3] = { 7, -5, 2 }, hi[3] = { 12, -1, 3.5 };
    box_mesh(&m, lo, hi);
    (void)c;
    sdc_sdf_transform xf;
    CHECK(sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, NULL) == SDC_OK);
    /* Centre to the origin, half diagonal to 0.5 - margin. */
    double half = 0.5 * sqrt(5.0 * 5.0 + 4.0 * 4.0 + 1.5 * 1.5);
    CHECK(fabs(xf.scale - (0.5 - SDC_SDF_DEFAULT_MARGIN) / half) < 1e-12);
    CHECK(fabs(xf.scale * 9.5 + xf.translate[0]) < 1e-12 && fabs(xf.scale * -3 + xf.translate[1]) < 1e-12);
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 32) == SDC_OK);
    sdc_grid g;
    CHECK(sdc_sdf_from_mesh(&m, &xf, &dom, NULL, &g, NULL, NULL) == SDC_OK);
    /* Every boundary node is outside, at least the margin away. */
    size_t bad = 0;
    for (size_t i = 0; i < g.nx; i++)
        for (size_t j = 0; j < g.ny; j++)
            for (size_t k = 0; k < g.nz; k++) {
                if (i && j && k && i + 1 < g.nx && j + 1 < g.ny && k + 1 < g.nz) continue;
                if (!(g.values[sdc_grid_index(&g, i, j, k)] >= SDC_SDF_DEFAULT_MARGIN - 1e-6)) bad++;
            }
    CHECK(bad == 0);
    sdc_grid_free(&g);
    CHECK(sdc_sdf_normalize(&m, 0.5, &xf, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdf_normalize(&m, -0.1, &xf, NULL) == SDC_ERR_INVALID);
    /* All vertices at one point: no extent. */
    for (size_t i = 0; i < m.nv * 3; i++) m.verts[i] = 1;
    CHECK(sdc_sdf_normalize(&m, 0.01, &xf, NULL) == SDC_ERR_NUMERIC);
    sdc_mesh_free(&m);
}

static void test_meta_json(void)
{
    sdc_sdf_meta meta;
    memset(&meta, 0, sizeof meta);
    meta.source = "dir/we\"ird\\name.stl";
    meta.triangles = 12;
    meta.vertices = 8;
    meta.res = 64;
    sdc_sdf_domain_ndc(&meta.domain, 64);
    meta.transform.scale = 0.125;
    meta.transform.translate[0] = -1.0 / 3.0;
    meta.normalized = 1;
    meta.margin = SDC_SDF_DEFAULT_MARGIN;
    meta.stats.closed = 1;
    sdc_membuf b = { 0 };
    sdc_sink s = sdc_membuf_sink(&b);
    CHECK(sdc_sdf_write_meta_sink(&meta, &s) == SDC_OK);
    CHECK(s.write(s.ctx, "", 1) == SDC_OK);
    const char *j = (const char *)b.data;
    CHECK(strstr(j, "\"version\": 1") && strstr(j, "\"res\": 64") && strstr(j, "\"nodes\": [65, 65, 65]"));
    CHECK(strstr(j, "\"scale\": 0.125") && strstr(j, "-0.33333333333333331"));
    CHECK(strstr(j, "\"source\": \"dir/we\\\"ird\\\\name.stl\""));
    CHECK(strstr(j, "\"bounds\": [[-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]]"));
    CHECK(strstr(j, "\"closed\": true") && strstr(j, "\"triangles\": 12"));
    sdc_membuf_free(&b);
    char dir[] = "/tmp/sdc-sdf-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[256];
    snprintf(path, sizeof path, "%s/x.npy.json", dir);
    CHECK(sdc_sdf_write_meta(&meta, path, NULL) == SDC_OK);
    CHECK(access(path, R_OK) == 0);
    unlink(path);
    CHECK(rmdir(dir) == 0);
}

static void test_bad_input(void)
{
    sdc_mesh m = { 0 };
    sdc_grid g;
    sdc_diag d = { { 0 }, 0, 0 };
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 0) == SDC_ERR_INVALID);
    CHECK(sdc_sdf_domain_ndc(&dom, 100000) == SDC_ERR_RANGE);
    CHECK(sdc_sdf_domain_ndc(&dom, (size_t)-1) == SDC_ERR_RANGE);
    CHECK(sdc_sdf_domain_ndc(&dom, 8) == SDC_OK);
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dom, NULL, &g, NULL, &d) == SDC_ERR_INVALID);
    CHECK(g.values == NULL && strstr(d.msg, "no triangles"));
    double lo[3] = { -0.2, -0.2, -0.2 }, hi[3] = { 0.2, 0.2, 0.2 };
    box_mesh(&m, lo, hi);
    m.tris[5] = 99;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dom, NULL, &g, NULL, &d) == SDC_ERR_FORMAT);
    CHECK(strstr(d.msg, "vertex 99") != NULL);
    m.tris[5] = 3;
    m.verts[4] = NAN;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dom, NULL, &g, NULL, &d) == SDC_ERR_NUMERIC);
    m.verts[4] = INFINITY;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dom, NULL, &g, NULL, &d) == SDC_ERR_NUMERIC);
    sdc_sdf_transform xf;
    CHECK(sdc_sdf_normalize(&m, 0.01, &xf, &d) == SDC_ERR_NUMERIC);
    m.verts[4] = 0.2f;
    sdc_sdf_transform bad = { 0, { 0, 0, 0 } };
    CHECK(sdc_sdf_from_mesh(&m, &bad, &dom, NULL, &g, NULL, &d) == SDC_ERR_INVALID);
    bad.scale = NAN;
    CHECK(sdc_sdf_from_mesh(&m, &bad, &dom, NULL, &g, NULL, &d) == SDC_ERR_INVALID);
    sdc_sdf_domain dd = dom;
    dd.nodes[1] = 1;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dd, NULL, &g, NULL, &d) == SDC_ERR_INVALID);
    dd = dom;
    dd.hi[2] = dd.lo[2];
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dd, NULL, &g, NULL, &d) == SDC_ERR_INVALID);
    dd = dom;
    dd.nodes[0] = dd.nodes[1] = dd.nodes[2] = 5000;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dd, NULL, &g, NULL, &d) == SDC_ERR_RANGE);
    dd.nodes[0] = (size_t)1 << 40;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dd, NULL, &g, NULL, &d) == SDC_ERR_RANGE);
    /* A domain whose nodes leave the float32 range, or whose spacing is below FLT_MIN, is
     * refused before any work (issue 16), never given another geometry. */
    dd = dom;
    dd.hi[0] = 1e39;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dd, NULL, &g, NULL, &d) == SDC_ERR_RANGE && !g.values);
    CHECKF(strstr(d.msg, "domain") && strstr(d.msg, "float32 range"), "%s", d.msg);
    dd = dom;
    dd.lo[1] = 0, dd.hi[1] = 1e-40;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dd, NULL, &g, NULL, &d) == SDC_ERR_RANGE && !g.values);
    CHECKF(strstr(d.msg, "spacing along y"), "%s", d.msg);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.sign = (sdc_sdf_sign)7;
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dom, &o, &g, NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_sdf_from_mesh(&m, NULL, NULL, NULL, &g, NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_sdf_from_mesh(&m, NULL, &dom, NULL, NULL, NULL, &d) == SDC_ERR_INVALID);
    /* Degenerate-only mesh: distances still defined, everything outside. */
    sdc_mesh z = { 0 };
    sdc_mesh_push_vertex(&z, 0, 0, 0);
    sdc_mesh_push_vertex(&z, 0.1f, 0, 0);
    sdc_mesh_push_triangle(&z, 0, 1, 1);
    CHECK(sdc_sdf_from_mesh(&z, NULL, &dom, NULL, &g, NULL, &d) == SDC_OK);
    size_t neg = 0;
    for (size_t x = 0; x < g.nx * g.ny * g.nz; x++) neg += g.values[x] < 0;
    CHECK(neg == 0);
    sdc_grid_free(&g);
    sdc_mesh_free(&z);
    sdc_mesh_free(&m);
    CHECK(sdc_sdf_mesh_is_closed(NULL) == 0);
}

/* A real mesh from the shared data, against brute force on the whole grid. */
static void test_real_mesh(void)
{
    const char *path = check_shared_path("data/meshes/cgal-joint.off");
    if (!path) {
        fprintf(stderr, "test_real_mesh: shared data not found, skipped\n");
        return;
    }
    sdc_mesh m = { 0 };
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_mesh_read(&m, path, &d) == SDC_OK);
    if (m.nt == 0) return;
    sdc_sdf_transform xf;
    CHECK(sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, &d) == SDC_OK);
    /* Bake the transform into the mesh so brute force sees the same coordinates. */
    sdc_mesh t = { 0 };
    for (size_t i = 0; i < m.nv; i++)
        sdc_mesh_push_vertex(&t, (float)(xf.scale * m.verts[3 * i] + xf.translate[0]),
                             (float)(xf.scale * m.verts[3 * i + 1] + xf.translate[1]),
                             (float)(xf.scale * m.verts[3 * i + 2] + xf.translate[2]));
    for (size_t q = 0; q < m.nt; q++) sdc_mesh_push_triangle(&t, m.tris[3 * q], m.tris[3 * q + 1], m.tris[3 * q + 2]);
    sdc_grid g;
    sdc_sdf_stats st;
    CHECK(make_sdf(&t, 24, SDC_SDF_SIGN_AUTO, 2, &g, &st) == SDC_OK);
    CHECK(st.closed == 1);
    check_brute(&t, &g, 1e-7, "cgal-joint");
    sdc_grid_free(&g);
    sdc_mesh_free(&t);
    sdc_mesh_free(&m);
}

/* ---- sign propagation on SDC meshes (issue 12) --------------------------------------------- */

/* The SDC mesh (built-in model) of a grid: how the failing meshes were made. */
static int sdc_mesh_of(const sdc_grid *g, sdc_mesh *out)
{
    sdc_nn_model model;
    sdc_diag d = { { 0 }, 0, 0 };
    memset(out, 0, sizeof *out);
    if (sdc_nn_model_builtin(&model, "sdc-default", &d)) {
        fprintf(stderr, "no built-in model: %s\n", d.msg);
        return 1;
    }
    sdc_sdc_options o;
    memset(&o, 0, sizeof o);
    o.threads = 2;
    sdc_status st = sdc_sdc_extract(g, &model, &o, out, NULL);
    sdc_nn_model_free(&model);
    return st != SDC_OK || out->nt == 0;
}

/* Propagated signs equal the winding number's at every node (identical bytes), with no
 * fallback, for mesh m normalised as 'sdc sdf' does, at resolutions r0..r1 (step dr).
 * Returns the resolutions that differ. */
static int propagated_equals_winding(const sdc_mesh *m, size_t r0, size_t r1, size_t dr,
                                     const char *what)
{
    sdc_sdf_transform xf;
    CHECK(sdc_sdf_normalize(m, SDC_SDF_DEFAULT_MARGIN, &xf, NULL) == SDC_OK);
    int differ = 0;
    for (size_t r = r0; r <= r1; r += dr) {
        sdc_sdf_domain dom;
        sdc_sdf_domain_ndc(&dom, r);
        sdc_sdf_options o;
        sdc_sdf_options_default(&o);
        o.threads = 2;
        sdc_grid ga, gw;
        sdc_sdf_stats sa, sw;
        CHECK(sdc_sdf_from_mesh(m, &xf, &dom, &o, &ga, &sa, NULL) == SDC_OK);
        o.sign = SDC_SDF_SIGN_WINDING;
        CHECK(sdc_sdf_from_mesh(m, &xf, &dom, &o, &gw, &sw, NULL) == SDC_OK);
        size_t n = ga.nx * ga.ny * ga.nz, signs = 0;
        for (size_t x = 0; x < n; x++) signs += (ga.values[x] < 0) != (gw.values[x] < 0);
        int same = sa.closed && sa.sign_used == SDC_SDF_SIGN_AUTO && !sa.fell_back &&
                   sa.check_failed == 0 && sa.checked > 0 && sa.inside == sw.inside && signs == 0 &&
                   memcmp(ga.values, gw.values, n * sizeof(float)) == 0;
        if (!same) {
            if (differ++ < 4)
                fprintf(stderr, "%s at %zu^3: propagated %zu inside (fell back %d, %zu of %zu checks "
                        "failed), winding %zu, %zu signs differ\n", what, r, sa.inside, sa.fell_back,
                        sa.check_failed, sa.checked, sw.inside, signs);
        }
        sdc_grid_free(&ga);
        sdc_grid_free(&gw);
    }
    return differ;
}

/* The case, made the same way from an analytic shape: the SDC mesh of the box (faces
 * off the grid planes) at 64^3, closed, manifold, free of self-intersections, re-sampled at
 * 20, 22, .., 44 cells. Before the BVH fix (nearly axis-aligned flat nodes got wrong bounds,
 * so a few distances were too large), propagation leaked at 7 of these 13 (12 of all 25 in
 * 20..44; e.g. 22^3 gave 70 inside instead of 1,483). */
static void test_sdc_mesh_box(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 65, 65, 65) == SDC_OK);
    double lo[3] = { -0.5, -0.5, -0.5 }, hi[3] = { 0.5, 0.5, 0.5 }, c[3] = { 0.0123, 0.0271, -0.0317 };
    CHECK(sdc_grid_set_bounds(&g, lo, hi) == SDC_OK);
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_BOX, c) == SDC_OK);
    sdc_mesh m;
    int bad = sdc_mesh_of(&g, &m);
    CHECK(bad == 0);
    sdc_grid_free(&g);
    if (bad) return;
    CHECK(sdc_sdf_mesh_is_closed(&m) == 1);
    int differ = propagated_equals_winding(&m, 20, 44, 2, "SDC box");
    CHECKF(differ == 0, "%d of 13 resolutions", differ);
    sdc_mesh_free(&m);
}

/* A real shape: the SDC mesh of cgal-joint's 128^3 SDF (73,820 triangles, 6 of them
 * self-intersecting), re-sampled at two of the ten resolutions of 40..70 where propagation
 * used to fail (48^3: 348 inside instead of 8,324). */
static void test_sdc_mesh_real(void)
{
    const char *path = check_shared_path("data/meshes/cgal-joint.off");
    if (!path) {
        fprintf(stderr, "test_sdc_mesh_real: shared data not found, skipped\n");
        return;
    }
    sdc_mesh src = { 0 };
    CHECK(sdc_mesh_read(&src, path, NULL) == SDC_OK);
    sdc_sdf_transform xf;
    CHECK(sdc_sdf_normalize(&src, SDC_SDF_DEFAULT_MARGIN, &xf, NULL) == SDC_OK);
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, 128);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.threads = 2;
    sdc_grid g;
    CHECK(sdc_sdf_from_mesh(&src, &xf, &dom, &o, &g, NULL, NULL) == SDC_OK);
    sdc_mesh m;
    int bad = sdc_mesh_of(&g, &m);
    CHECK(bad == 0);
    sdc_grid_free(&g);
    sdc_mesh_free(&src);
    if (bad) return;
    CHECK(sdc_sdf_mesh_is_closed(&m) == 1);
    int differ = propagated_equals_winding(&m, 42, 48, 6, "SDC cgal-joint");
    CHECKF(differ == 0, "%d of 2 resolutions", differ);
    sdc_mesh_free(&m);
}

/* The net under propagation: fed distances that are too large (every one by 3%, so balls
 * overlap across the surface and inside joins outside), the sign pass must notice at its
 * check nodes and fall back to w at every node, giving exactly the winding signs; fed the
 * true distances it must pass its check and agree. */
static void test_sign_check_fallback(void)
{
    sdc_mesh m;
    double c[3] = { 0.013, -0.021, 0.007 };
    fixture_icosphere_mesh(&m, 3, 0.35, c);
    sdc_grid gw, gu;
    sdc_sdf_stats sw, su;
    CHECK(make_sdf(&m, 24, SDC_SDF_SIGN_WINDING, 1, &gw, &sw) == SDC_OK);
    CHECK(make_sdf(&m, 24, SDC_SDF_SIGN_NONE, 1, &gu, &su) == SDC_OK);
    size_t n = gw.nx * gw.ny * gw.nz;
    sdc_bvh bvh;
    CHECK(sdc_bvh_build_mesh(&bvh, &m, 1, NULL, NULL, NULL) == SDC_OK);
    CHECK(sdc_bvh_prepare_winding(&bvh) == SDC_OK);
    for (int corrupt = 0; corrupt < 2; corrupt++) {
        sdc_grid g;
        CHECK(sdc_grid_init(&g, gu.nx, gu.ny, gu.nz) == SDC_OK);
        double lo[3] = { -0.5, -0.5, -0.5 }, hi[3] = { 0.5, 0.5, 0.5 };
        CHECK(sdc_grid_set_bounds(&g, lo, hi) == SDC_OK);
        for (size_t x = 0; x < n; x++) g.values[x] = corrupt ? 1.03f * gu.values[x] : gu.values[x];
        sdc_sdf_stats s;
        memset(&s, 0, sizeof s);
        CHECK(sdc__sdf_sign_closed(&bvh, &g, 2, 2, &s) == SDC_OK);
        CHECK(s.checked > 0 && s.inside == sw.inside);
        size_t signs = 0;
        for (size_t x = 0; x < n; x++) signs += (g.values[x] < 0) != (gw.values[x] < 0);
        CHECKF(signs == 0, "corrupt %d: %zu signs differ from the winding number's", corrupt, signs);
        if (corrupt) {
            CHECKF(s.fell_back == 1 && s.check_failed > 0 && s.sign_used == SDC_SDF_SIGN_WINDING,
                   "no fallback: fell_back %d, %zu of %zu check nodes disagreed", s.fell_back,
                   s.check_failed, s.checked);
            CHECK(s.winding_evals == s.components + s.checked + n);
        } else {
            CHECK(s.fell_back == 0 && s.check_failed == 0 && s.sign_used == SDC_SDF_SIGN_AUTO);
            CHECK(s.winding_evals == s.components + s.checked);
            CHECK(memcmp(g.values, gw.values, n * sizeof(float)) == 0);
        }
        sdc_grid_free(&g);
    }
    sdc_bvh_free(&bvh);
    sdc_grid_free(&gw);
    sdc_grid_free(&gu);
    sdc_mesh_free(&m);
}

/* The progress callback: called with done <= total, never decreasing, the last call at
 * done == total, the same calls for any thread count, and no change to a single byte of the
 * grid or its stats (issue 12). */
typedef struct prog_log {
    size_t calls, last_done, total, bad;
    char stages[64];
} prog_log;

static void prog_cb(void *user, const char *stage, size_t done, size_t total)
{
    prog_log *l = user;
    if (done > total || (l->calls && (done < l->last_done || total != l->total)) || !stage) l->bad++;
    size_t k = strlen(l->stages);
    if (stage && (!k || l->stages[k - 1] != stage[0]) && k + 1 < sizeof l->stages)
        l->stages[k] = stage[0];
    l->calls++;
    l->last_done = done;
    l->total = total;
}

static void test_progress(void)
{
    sdc_mesh m;
    double c[3] = { 0.01, -0.02, 0.03 };
    fixture_icosphere_mesh(&m, 3, 0.3, c);
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, 40);
    size_t n = dom.nodes[0] * dom.nodes[1] * dom.nodes[2];
    sdc_sdf_sign signs[3] = { SDC_SDF_SIGN_AUTO, SDC_SDF_SIGN_WINDING, SDC_SDF_SIGN_NONE };
    for (int si = 0; si < 3; si++) {
        sdc_grid ref;
        sdc_sdf_stats sref;
        CHECK(make_sdf(&m, 40, signs[si], 1, &ref, &sref) == SDC_OK);
        size_t calls1 = 0;
        for (int threads = 1; threads <= 3; threads += 2) {
            sdc_sdf_options o;
            sdc_sdf_options_default(&o);
            CHECK(o.progress == NULL && o.progress_user == NULL);
            o.sign = signs[si];
            o.threads = threads;
            prog_log l;
            memset(&l, 0, sizeof l);
            o.progress = prog_cb;
            o.progress_user = &l;
            sdc_grid g;
            sdc_sdf_stats s;
            CHECK(sdc_sdf_from_mesh(&m, NULL, &dom, &o, &g, &s, NULL) == SDC_OK);
            size_t want = signs[si] == SDC_SDF_SIGN_NONE ? n : 2 * n;
            CHECKF(l.bad == 0 && l.calls >= 3 && l.total == want && l.last_done == want,
                   "sign %d threads %d: %zu bad of %zu calls, last %zu/%zu (want %zu)", si, threads,
                   l.bad, l.calls, l.last_done, l.total, want);
            CHECKF(strcmp(l.stages, signs[si] == SDC_SDF_SIGN_NONE ? "d" : "ds") == 0, "stages %s",
                   l.stages);
            if (threads == 1) calls1 = l.calls;
            else CHECK(l.calls == calls1);
            CHECK(g.nx == ref.nx && memcmp(g.values, ref.values, n * sizeof(float)) == 0);
            CHECK(memcmp(&s, &sref, sizeof s) == 0);
            sdc_grid_free(&g);
        }
        sdc_grid_free(&ref);
    }
    sdc_mesh_free(&m);
}

int main(void)
{
    RUN(test_sphere);
    RUN(test_box_on_grid);
    RUN(test_robust_signs);
    RUN(test_threads_identical);
    RUN(test_band);
    RUN(test_normalize);
    RUN(test_meta_json);
    RUN(test_bad_input);
    RUN(test_real_mesh);
    RUN(test_sdc_mesh_box);
    RUN(test_sdc_mesh_real);
    RUN(test_sign_check_fallback);
    RUN(test_progress);
    return check_report();
}
