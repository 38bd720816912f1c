/* Vertex offsets (sdc_vertex_offsets): a unit cube GT (sharp edges, flat faces) against patches
 * displaced by a known signed amount along the face normals, a fine icosphere against its own
 * vertices displaced radially (curved), classification, the frame, soups and misoriented GT
 * faces, thread-count independence and bad inputs. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "sdc/metrics.h"
#include "support/check.h"
#include "support/fixtures.h"

static const double CTR[3] = { 0.013, 0.007, 0.003 };

/* Six square patches, one per face of [-0.5, 0.5]^3, each an n x n grid over
 * [-0.5 + m, 0.5 - m]^2 of its face, moved by delta along the outward normal (delta < 0:
 * inward). With m > |delta| every vertex is exactly |delta| from the cube: its nearest point is
 * its projection on its own face. */
static void cube_patches(sdc_mesh *p, int n, double m, double delta)
{
    memset(p, 0, sizeof *p);
    for (int f = 0; f < 6; f++) {
        int a = f / 2, b = (a + 1) % 3, c = (a + 2) % 3;
        double s = (f & 1) ? 1 : -1;
        uint32_t base = (uint32_t)p->nv;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double x[3];
                x[a] = s * (0.5 + delta);
                x[b] = -0.5 + m + (1 - 2 * m) * i / (n - 1);
                x[c] = -0.5 + m + (1 - 2 * m) * j / (n - 1);
                CHECK(sdc_mesh_push_vertex(p, (float)x[0], (float)x[1], (float)x[2]) == SDC_OK);
            }
        for (int i = 0; i + 1 < n; i++)
            for (int j = 0; j + 1 < n; j++) {
                uint32_t q = base + (uint32_t)(i * n + j);
                sdc_mesh_push_triangle(p, q, q + (uint32_t)n, q + (uint32_t)n + 1);
                sdc_mesh_push_triangle(p, q, q + (uint32_t)n + 1, q + 1);
            }
    }
}

/* The region a patch vertex must get for radius r: sharp when its projection on its face is
 * within r of the face's border. */
static int cube_region(const float *v, double r)
{
    double e = INFINITY;
    int a = 0;
    for (int k = 1; k < 3; k++)
        if (fabs(v[k]) > fabs(v[a])) a = k;
    for (int k = 0; k < 3; k++)
        if (k != a) e = fmin(e, 0.5 - fabs(v[k]));
    return e <= r ? SDC_REGION_SHARP : SDC_REGION_FLAT;
}

static sdc_vertex_offset_options opts(double radius, int threads)
{
    sdc_vertex_offset_options o;
    memset(&o, 0, sizeof o);
    o.radius = radius;
    o.threads = threads;
    return o;
}

static void unit_cube(sdc_mesh *g)
{
    const double lo[3] = { -0.5, -0.5, -0.5 }, hi[3] = { 0.5, 0.5, 0.5 };
    fixture_box_mesh(g, lo, hi);
}

/* The GT icosphere (level 5: 10242 vertices) and its vertices moved radially by delta. */
static void sphere_pair(sdc_mesh *g, sdc_mesh *p, double radius, double delta)
{
    fixture_icosphere_mesh(g, 5, radius, CTR);
    memset(p, 0, sizeof *p);
    for (size_t i = 0; i < g->nv; i++) {
        double d[3], l = 0;
        for (int a = 0; a < 3; a++) {
            d[a] = (double)g->verts[3 * i + a] - CTR[a];
            l += d[a] * d[a];
        }
        l = sqrt(l);
        float x[3];
        for (int a = 0; a < 3; a++) x[a] = (float)(CTR[a] + d[a] * (1 + delta / l));
        sdc_mesh_push_vertex(p, x[0], x[1], x[2]);
    }
    for (size_t t = 0; t < g->nt; t++)
        sdc_mesh_push_triangle(p, g->tris[3 * t], g->tris[3 * t + 1], g->tris[3 * t + 2]);
}

static void test_cube(void)
{
    sdc_mesh g, p;
    unit_cube(&g);
    const double r = 0.05;
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        const double delta = 0.004 * sgn;
        cube_patches(&p, 41, 0.01, delta);
        sdc_vertex_offset_options o = opts(r, 2);
        sdc_vertex_offset_result res;
        double *off = malloc(p.nv * sizeof *off);
        uint8_t *reg = malloc(p.nv);
        sdc_diag d = { { 0 }, 0, 0 };
        CHECKF(sdc_vertex_offsets(&p, &g, &o, &res, off, reg, &d) == SDC_OK, "%s", d.msg);
        CHECKF(res.gt_sharp_edges == 12, "sharp edges %zu", res.gt_sharp_edges);
        size_t want[SDC_REGION_COUNT] = { 0 }, wrong = 0, far = 0;
        for (size_t i = 0; i < p.nv; i++) {
            int w = cube_region(p.verts + 3 * i, r);
            want[w]++;
            wrong += reg[i] != w;
            far += fabs(off[i] - delta) > 1e-7;
        }
        CHECKF(wrong == 0 && far == 0, "delta %g: %zu misclassified, %zu off", delta, wrong, far);
        /* 41 x 41 per face, the 37 x 37 inner ones farther than r from the border. */
        CHECK(want[SDC_REGION_FLAT] == 6 * 37 * 37 && want[SDC_REGION_SHARP] == 6 * (41 * 41 - 37 * 37));
        for (int k = 0; k < SDC_REGION_COUNT; k++) CHECK(res.region[k].count == want[k]);
        CHECK(res.region[SDC_REGION_CURVED].count == 0 && isnan(res.region[SDC_REGION_CURVED].bias));
        for (int k = 0; k < SDC_REGION_COUNT; k += 2) {
            const sdc_offset_stats *s = &res.region[k];
            CHECKF(fabs(s->bias - delta) < 1e-7 && s->std < 1e-7 &&
                       fabs(s->mean_abs - fabs(delta)) < 1e-7 && fabs(s->max_abs - fabs(delta)) < 1e-7,
                   "region %d: bias %.9g std %.3g (delta %g)", k, s->bias, s->std, delta);
        }
        CHECK(res.all.count == p.nv && res.unreferenced == 0 && fabs(res.all.bias - delta) < 1e-7);
        CHECK(res.radius == r && res.pred_scale == 1 && res.gt_scale == 1);
        free(off);
        free(reg);
        sdc_mesh_free(&p);
    }
    sdc_mesh_free(&g);
}

static void test_sphere(void)
{
    sdc_mesh g, p;
    const double R = 0.4;
    /* Outward: each displaced vertex lies in its GT vertex's normal cone (the GT is convex
     * with every vertex on the sphere), so its distance is exactly delta. Inward the nearest
     * point is on a face: |delta| cos(beta), beta ~ 0.02 rad the faces' tilt at the vertex. */
    for (int sgn = 1; sgn >= -1; sgn -= 2) {
        const double delta = 0.004 * sgn;
        sphere_pair(&g, &p, R, delta);
        sdc_vertex_offset_options o = opts(0.05, 2); /* normals turn by >= r / R = 7 degrees */
        sdc_vertex_offset_result res;
        uint8_t *reg = malloc(p.nv);
        CHECK(sdc_vertex_offsets(&p, &g, &o, &res, NULL, reg, NULL) == SDC_OK);
        CHECK(res.gt_sharp_edges == 0);
        const sdc_offset_stats *s = &res.region[SDC_REGION_CURVED];
        CHECKF(s->count == p.nv && res.region[SDC_REGION_FLAT].count == 0 &&
                   res.region[SDC_REGION_SHARP].count == 0,
               "curved %zu of %zu", s->count, p.nv);
        double tol = sgn > 0 ? 1e-6 : 1e-3 * fabs(delta);
        CHECKF(fabs(s->bias - delta) < tol && s->std < tol, "delta %g: bias %.9g std %.3g", delta,
               s->bias, s->std);
        size_t curved = 0;
        for (size_t i = 0; i < p.nv; i++) curved += reg[i] == SDC_REGION_CURVED;
        CHECK(curved == p.nv);
        /* A small radius on a finely tessellated sphere: the normals within r turn by less
         * than a large threshold, so it is flat. */
        o.curved_deg = 30;
        CHECK(sdc_vertex_offsets(&p, &g, &o, &res, NULL, NULL, NULL) == SDC_OK);
        CHECK(res.region[SDC_REGION_FLAT].count == p.nv);
        free(reg);
        sdc_mesh_free(&g);
        sdc_mesh_free(&p);
    }
}

static void test_frame_and_soups(void)
{
    sdc_mesh g, p;
    unit_cube(&g);
    cube_patches(&p, 21, 0.01, 0.003);
    sdc_vertex_offset_options o = opts(0.05, 1);
    sdc_vertex_offset_result a, b;
    double *oa = malloc(p.nv * sizeof *oa), *ob = malloc(p.nv * sizeof *ob);
    uint8_t *ra = malloc(p.nv), *rb = malloc(p.nv);
    CHECK(sdc_vertex_offsets(&p, &g, &o, &a, oa, ra, NULL) == SDC_OK);
    /* NDC's frame: both meshes scaled by 1 / diagonal = 1 / sqrt(3); offsets scale with it. */
    const double s = 1 / sqrt(3.0);
    o.normalize = SDC_EVAL_NORMALIZE_GT_DIAG;
    o.radius = 0.05 * s;
    CHECK(sdc_vertex_offsets(&p, &g, &o, &b, ob, rb, NULL) == SDC_OK);
    CHECKF(fabs(b.gt_scale - s) < 1e-12 && b.pred_scale == b.gt_scale, "scale %.17g", b.gt_scale);
    CHECK(memcmp(ra, rb, p.nv) == 0);
    CHECKF(fabs(b.all.bias - 0.003 * s) < 1e-7 && b.all.std < 1e-7, "bias %.9g", b.all.bias);
    /* The GT as a soup (every triangle its own corners): edges are joined by position, so the
     * same 12 sharp edges and bitwise the same answer. */
    sdc_mesh soup = { 0 };
    for (size_t t = 0; t < g.nt; t++)
        for (int k = 0; k < 3; k++) {
            const float *v = g.verts + 3 * (size_t)g.tris[3 * t + k];
            sdc_mesh_push_vertex(&soup, v[0], v[1], v[2]);
        }
    for (uint32_t t = 0; t < (uint32_t)g.nt; t++) sdc_mesh_push_triangle(&soup, 3 * t, 3 * t + 1, 3 * t + 2);
    o = opts(0.05, 1);
    CHECK(sdc_vertex_offsets(&p, &soup, &o, &b, ob, rb, NULL) == SDC_OK);
    CHECK(b.gt_sharp_edges == 12 && memcmp(ra, rb, p.nv) == 0);
    CHECK(memcmp(oa, ob, p.nv * sizeof *oa) == 0);
    /* One GT triangle flipped: a misoriented pair has one normal turned back first, so the
     * face diagonal stays smooth and the cube edges stay sharp. */
    uint32_t x = soup.tris[0];
    soup.tris[0] = soup.tris[1];
    soup.tris[1] = x;
    CHECK(sdc_vertex_offsets(&p, &soup, &o, &b, NULL, rb, NULL) == SDC_OK);
    CHECK(b.gt_sharp_edges == 12 && memcmp(ra, rb, p.nv) == 0);
    /* An unreferenced predicted vertex is reported, not measured. */
    sdc_mesh_push_vertex(&p, 3, 3, 3);
    double *oc = malloc(p.nv * sizeof *oc);
    uint8_t *rc = malloc(p.nv);
    CHECK(sdc_vertex_offsets(&p, &g, &o, &b, oc, rc, NULL) == SDC_OK);
    CHECK(b.unreferenced == 1 && b.all.count == p.nv - 1 && isnan(oc[p.nv - 1]) &&
          rc[p.nv - 1] == SDC_REGION_NONE);
    CHECK(memcmp(&b.all, &a.all, sizeof a.all) == 0);
    free(oa);
    free(ob);
    free(oc);
    free(ra);
    free(rb);
    free(rc);
    sdc_mesh_free(&soup);
    sdc_mesh_free(&g);
    sdc_mesh_free(&p);
}

static int same_stats(const sdc_vertex_offset_result *a, const sdc_vertex_offset_result *b)
{
    for (int k = 0; k < SDC_REGION_COUNT; k++)
        if (memcmp(&a->region[k], &b->region[k], sizeof a->region[k])) return 0;
    return memcmp(&a->all, &b->all, sizeof a->all) == 0 && a->gt_sharp_edges == b->gt_sharp_edges;
}

static void test_threads(void)
{
    /* A sphere with seeded noise along the radius against a box (flat and sharp regions),
     * and the cube patches against a sphere (curved): identical bits for 1, 2 and 3 threads. */
    sdc_mesh g, p, box;
    sphere_pair(&g, &p, 0.36, 0.0);
    uint64_t rs = 99;
    for (size_t i = 0; i < p.nv; i++)
        for (int a = 0; a < 3; a++)
            p.verts[3 * i + a] = (float)(p.verts[3 * i + a] + 0.01 * (fixture_unit(&rs) - 0.5));
    const double lo[3] = { -0.3, -0.28, -0.25 }, hi[3] = { 0.3, 0.28, 0.25 };
    fixture_box_mesh(&box, lo, hi);
    sdc_mesh patches;
    cube_patches(&patches, 45, 0.01, 0.02);
    const sdc_mesh *pred[2] = { &p, &patches }, *gt[2] = { &box, &g };
    for (int c = 0; c < 2; c++) {
        size_t nv = pred[c]->nv;
        sdc_vertex_offset_result r[3];
        double *off[3];
        uint8_t *reg[3];
        for (int t = 0; t < 3; t++) {
            off[t] = malloc(nv * sizeof *off[t]);
            reg[t] = malloc(nv);
            sdc_vertex_offset_options o = opts(0.03, t + 1);
            CHECK(sdc_vertex_offsets(pred[c], gt[c], &o, &r[t], off[t], reg[t], NULL) == SDC_OK);
        }
        size_t nonempty = 0;
        for (int k = 0; k < SDC_REGION_COUNT; k++) nonempty += r[0].region[k].count > 0;
        CHECKF(nonempty >= (c == 0 ? 2u : 1u), "case %d: %zu regions", c, nonempty);
        CHECK(r[0].all.count == nv && nv > 2 * 4096);
        for (int t = 1; t < 3; t++) {
            CHECK(same_stats(&r[0], &r[t]));
            CHECK(memcmp(off[0], off[t], nv * sizeof *off[0]) == 0 && memcmp(reg[0], reg[t], nv) == 0);
        }
        for (int t = 0; t < 3; t++) {
            free(off[t]);
            free(reg[t]);
        }
    }
    sdc_mesh_free(&g);
    sdc_mesh_free(&p);
    sdc_mesh_free(&box);
    sdc_mesh_free(&patches);
}

static void test_bad_inputs(void)
{
    sdc_mesh g, p, e = { 0 };
    unit_cube(&g);
    cube_patches(&p, 5, 0.01, 0.003);
    sdc_vertex_offset_options o = opts(0.05, 1);
    sdc_vertex_offset_result r;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_vertex_offsets(&e, &g, &o, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, "predicted") && strstr(d.msg, "empty"));
    CHECK(sdc_vertex_offsets(&p, &e, &o, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, "ground-truth") && strstr(d.msg, "empty"));
    CHECK(sdc_vertex_offsets(NULL, &g, &o, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_vertex_offsets(&p, &g, NULL, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_vertex_offsets(&p, &g, &o, NULL, NULL, NULL, &d) == SDC_ERR_INVALID);
    /* Options. */
    sdc_vertex_offset_options b = o;
    b.radius = 0;
    CHECK(sdc_vertex_offsets(&p, &g, &b, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    b.radius = INFINITY;
    CHECK(sdc_vertex_offsets(&p, &g, &b, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    b = o;
    b.curved_deg = 90;
    CHECK(sdc_vertex_offsets(&p, &g, &b, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    b = o;
    b.sharp_cos = 1.5;
    CHECK(sdc_vertex_offsets(&p, &g, &b, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    b = o;
    b.normalize = (sdc_eval_normalize)7;
    CHECK(sdc_vertex_offsets(&p, &g, &b, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    /* A NaN vertex in either mesh, even an unreferenced one. */
    float keep = p.verts[4];
    p.verts[4] = NAN;
    CHECK(sdc_vertex_offsets(&p, &g, &o, &r, NULL, NULL, &d) == SDC_ERR_NUMERIC);
    CHECK(strstr(d.msg, "predicted") && strstr(d.msg, "vertex 1"));
    p.verts[4] = keep;
    g.verts[0] = NAN;
    CHECK(sdc_vertex_offsets(&p, &g, &o, &r, NULL, NULL, &d) == SDC_ERR_NUMERIC);
    CHECK(strstr(d.msg, "ground-truth") != NULL);
    g.verts[0] = -0.5f;
    /* A bad index. */
    uint32_t t0 = p.tris[0];
    p.tris[0] = (uint32_t)p.nv;
    CHECK(sdc_vertex_offsets(&p, &g, &o, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    p.tris[0] = t0;
    /* A GT of zero area. */
    const double z[9] = { 0, 0, 0, 1, 1, 1, 2, 2, 2 };
    const uint32_t zt[3] = { 0, 1, 2 };
    sdc_mesh zm;
    fixture_mesh_from(&zm, z, 3, zt, 1);
    CHECK(sdc_vertex_offsets(&p, &zm, &o, &r, NULL, NULL, &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, "non-zero area") != NULL);
    /* And the good call still works. */
    CHECK(sdc_vertex_offsets(&p, &g, &o, &r, NULL, NULL, &d) == SDC_OK);
    sdc_mesh_free(&zm);
    sdc_mesh_free(&g);
    sdc_mesh_free(&p);
}

int main(void)
{
    RUN(test_cube);
    RUN(test_sphere);
    RUN(test_frame_and_soups);
    RUN(test_threads);
    RUN(test_bad_inputs);
    return check_report();
}
