/* Metrics: exact predicates against an integer reference, self-intersection rules on
 * hand-built cases, seeded sampling, sdc_eval on analytic spheres, determinism, bad inputs. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "sdc/metrics.h"
#include "metrics/predicates.h"
#include "support/check.h"

/* ---- helpers ------------------------------------------------------------------------------ */

static uint64_t rng_state = 12345;
static uint64_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}

/* A mesh from a vertex list and a triangle list. */
static sdc_mesh make_mesh(const float *v, size_t nv, const uint32_t *t, size_t nt)
{
    sdc_mesh m = { 0 };
    for (size_t i = 0; i < nv; i++) sdc_mesh_push_vertex(&m, v[3 * i], v[3 * i + 1], v[3 * i + 2]);
    for (size_t i = 0; i < nt; i++) sdc_mesh_push_triangle(&m, t[3 * i], t[3 * i + 1], t[3 * i + 2]);
    return m;
}

/* Icosphere-like: an octahedron subdivided `levels` times, projected to radius r, centred at
 * c. Closed, outward, 8 * 4^levels triangles; vertices shared (midpoints found by search). */
static uint32_t midpoint(sdc_mesh *m, uint32_t a, uint32_t b, uint32_t *cache, size_t *nc)
{
    uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
    for (size_t i = 0; i < *nc; i++)
        if (cache[3 * i] == lo && cache[3 * i + 1] == hi) return cache[3 * i + 2];
    const float *p = m->verts + 3 * a, *q = m->verts + 3 * b;
    sdc_mesh_push_vertex(m, 0.5f * (p[0] + q[0]), 0.5f * (p[1] + q[1]), 0.5f * (p[2] + q[2]));
    cache[3 * *nc] = lo;
    cache[3 * *nc + 1] = hi;
    cache[3 * *nc + 2] = (uint32_t)(m->nv - 1);
    (*nc)++;
    return (uint32_t)(m->nv - 1);
}

static sdc_mesh sphere_mesh(int levels, double r, double cx)
{
    static const float ov[] = { 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1 };
    static const uint32_t ot[] = { 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4,
                                   2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5 };
    sdc_mesh m = make_mesh(ov, 6, ot, 8);
    for (int l = 0; l < levels; l++) {
        sdc_mesh n = { 0 };
        for (size_t i = 0; i < m.nv; i++)
            sdc_mesh_push_vertex(&n, m.verts[3 * i], m.verts[3 * i + 1], m.verts[3 * i + 2]);
        size_t ne = 0;
        uint32_t *cache = malloc(m.nt * 3 * 3 * sizeof *cache);
        for (size_t t = 0; t < m.nt; t++) {
            uint32_t a = m.tris[3 * t], b = m.tris[3 * t + 1], c = m.tris[3 * t + 2];
            uint32_t ab = midpoint(&n, a, b, cache, &ne), bc = midpoint(&n, b, c, cache, &ne),
                     ca = midpoint(&n, c, a, cache, &ne);
            sdc_mesh_push_triangle(&n, a, ab, ca);
            sdc_mesh_push_triangle(&n, ab, b, bc);
            sdc_mesh_push_triangle(&n, ca, bc, c);
            sdc_mesh_push_triangle(&n, ab, bc, ca);
        }
        free(cache);
        sdc_mesh_free(&m);
        m = n;
    }
    for (size_t i = 0; i < m.nv; i++) {
        float *p = m.verts + 3 * i;
        double l = sqrt((double)p[0] * p[0] + (double)p[1] * p[1] + (double)p[2] * p[2]);
        for (int a = 0; a < 3; a++) p[a] = (float)(p[a] / l * r + (a == 0 ? cx : 0));
    }
    return m;
}

/* Axis-aligned box [lo, hi]^3 as 12 outward triangles. */
static sdc_mesh box_mesh(float lo, float hi)
{
    float v[24];
    for (int i = 0; i < 8; i++) {
        v[3 * i] = (i & 4) ? hi : lo;
        v[3 * i + 1] = (i & 2) ? hi : lo;
        v[3 * i + 2] = (i & 1) ? hi : lo;
    }
    static const uint32_t t[] = { 0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1,
                                  2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3 };
    return make_mesh(v, 8, t, 12);
}

/* ---- exact predicates --------------------------------------------------------------------- */

/* Reference orient3d for points with integer coordinates, in __int128. */
static int orient3d_int(const long long *a, const long long *b, const long long *c,
                        const long long *d)
{
    __int128 ad[3], bd[3], cd[3];
    for (int i = 0; i < 3; i++) {
        ad[i] = a[i] - d[i];
        bd[i] = b[i] - d[i];
        cd[i] = c[i] - d[i];
    }
    __int128 det = ad[2] * (bd[0] * cd[1] - cd[0] * bd[1]) + bd[2] * (cd[0] * ad[1] - ad[0] * cd[1]) +
                   cd[2] * (ad[0] * bd[1] - bd[0] * ad[1]);
    return det > 0 ? 1 : det < 0 ? -1 : 0;
}

static void test_orient3d_exact(void)
{
    /* Nearly coplanar points on a fine lattice (integers k * 2^-20 with |k| < 2^24: floats):
     * d = a + s (b - a) + t (c - a) rounded to the lattice, so most determinants are tiny or 0
     * and the double evaluation alone cannot be trusted. */
    int mismatches = 0, zeros = 0, filtered_wrong = 0;
    const double unit = ldexp(1.0, -20);
    for (int it = 0; it < 20000; it++) {
        long long P[4][3];
        for (int k = 0; k < 3; k++)
            for (int i = 0; i < 3; i++) P[k][i] = (long long)(rnd() % (1u << 23)) - (1 << 22);
        double s = (double)(rnd() % 1000) / 997.0, t = (double)(rnd() % 1000) / 991.0;
        for (int i = 0; i < 3; i++)
            P[3][i] = llround(P[0][i] + s * (double)(P[1][i] - P[0][i]) + t * (double)(P[2][i] - P[0][i]));
        /* the occasional exact case: a lattice point on the plane through integer steps */
        if (it % 5 == 0)
            for (int i = 0; i < 3; i++) P[3][i] = P[0][i] + 2 * (P[1][i] - P[0][i]) - (P[2][i] - P[0][i]);
        float f[4][3];
        int ok = 1;
        for (int k = 0; k < 4; k++)
            for (int i = 0; i < 3; i++) {
                if (llabs(P[k][i]) >= (1 << 24)) ok = 0;
                f[k][i] = (float)((double)P[k][i] * unit);
            }
        if (!ok) continue;
        int ref = orient3d_int(P[0], P[1], P[2], P[3]);
        int got = sdc__orient3d(f[0], f[1], f[2], f[3]);
        int ex = sdc__orient3d_exact(f[0], f[1], f[2], f[3]);
        mismatches += got != ref;
        filtered_wrong += ex != ref;
        zeros += ref == 0;
    }
    CHECKF(mismatches == 0 && filtered_wrong == 0, "%d filtered, %d exact mismatches", mismatches,
           filtered_wrong);
    CHECK(zeros > 1000);
    /* Mixed magnitudes: a point 2^-100 off a plane through large coordinates. */
    float a[3] = { 1e6f, 0, 0 }, b[3] = { 0, 1e6f, 0 }, c[3] = { 0, 0, 0 };
    float d0[3] = { 3, 4, 0 }, dp[3] = { 3, 4, 0x1p-100f }, dn[3] = { 3, 4, -0x1p-100f };
    CHECK(sdc__orient3d(a, b, c, d0) == 0);
    CHECK(sdc__orient3d(a, b, c, dp) == -sdc__orient3d(a, b, c, dn));
    CHECK(sdc__orient3d(a, b, c, dp) != 0);
    /* Differences not exact in double (1 - 2^-100 needs 101 bits): the 48-term fallback. */
    float c1[3] = { 0, 0, 1 };
    float e0[3] = { 3, 4, 0x1p-100f };
    CHECK(sdc__orient3d(a, b, c1, e0) == sdc__orient3d_exact(a, b, c1, e0));
    CHECK(sdc__orient3d(a, b, c1, e0) != 0);
    /* Filtered + two-stage against the 48-term expansion on nearly coplanar points of mixed
     * magnitudes (each coordinate scaled by 2^k, k in [-60, 60]: some differences exact in
     * double, some not), and exactly coplanar ones (d = a + (b - a) + (c - a) on a lattice). */
    int disagree = 0, zero_cases = 0;
    for (int it = 0; it < 20000; it++) {
        float f[4][3];
        int k = (int)(rnd() % 121) - 60;
        for (int v = 0; v < 3; v++)
            for (int i = 0; i < 3; i++)
                f[v][i] = ldexpf((float)((int)(rnd() % 2001) - 1000), (it % 3 == 0) ? k : -8);
        for (int i = 0; i < 3; i++) {
            double dd = (double)f[1][i] + (double)f[2][i] - (double)f[0][i];
            f[3][i] = (float)dd;
            if (it % 2) f[3][i] = nextafterf(f[3][i], (rnd() & 1) ? INFINITY : -INFINITY);
            if (it % 7 == 0) f[3][i] = ldexpf(f[3][i], (int)(rnd() % 5));
        }
        int got = sdc__orient3d(f[0], f[1], f[2], f[3]), ex = sdc__orient3d_exact(f[0], f[1], f[2], f[3]);
        disagree += got != ex;
        zero_cases += ex == 0;
    }
    CHECKF(disagree == 0 && zero_cases > 1000, "%d disagreements, %d zeros", disagree, zero_cases);
    /* orient2d and collinearity. */
    float p[3] = { 0, 0, 0 }, q[3] = { 1, 1, 1 }, r[3] = { 0.5f, 0.5f, 0.5f }, s2[3] = { 0.5f, 0.5f, 0.5000001f };
    CHECK(sdc__collinear(p, q, r));
    CHECK(!sdc__collinear(p, q, s2));
    CHECK(sdc__collinear(p, p, q));
}

/* ---- self-intersections ------------------------------------------------------------------- */

static sdc_si_result si_of(const float *v, size_t nv, const uint32_t *t, size_t nt)
{
    sdc_mesh m = make_mesh(v, nv, t, nt);
    sdc_si_result r;
    memset(&r, 0xff, sizeof r);
    CHECK(sdc_si_count(&m, 2, &r, NULL, NULL) == SDC_OK);
    sdc_mesh_free(&m);
    return r;
}

static void test_si_rules(void)
{
    /* Two crossing triangles, no shared vertex: 1 pair, 2 triangles. */
    {
        float v[] = { 0, 0, 0, 2, 0, 0, 0, 2, 0, 0.5f, 0.5f, -1, 0.5f, 0.5f, 1, 3, 3, 0 };
        uint32_t t[] = { 0, 1, 2, 3, 4, 5 };
        sdc_si_result r = si_of(v, 6, t, 2);
        CHECK(r.pairs == 1 && r.triangles == 2 && r.si == 2 && r.degenerate == 0);
    }
    /* Disjoint triangles. */
    {
        float v[] = { 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1 };
        uint32_t t[] = { 0, 1, 2, 3, 4, 5 };
        CHECK(si_of(v, 6, t, 2).si == 0);
    }
    /* Touching only, no shared vertex: a vertex of one on the face of the other counts
     * (closed triangles), as in CGAL. */
    {
        float v[] = { 0, 0, 0, 2, 0, 0, 0, 2, 0, 0.5f, 0.5f, 0, 0.5f, 0.5f, 1, 1, 0.5f, 1 };
        uint32_t t[] = { 0, 1, 2, 3, 4, 5 };
        CHECK(si_of(v, 6, t, 2).si == 2);
    }
    /* Shared edge, folded onto each other (coplanar, third vertices on the same side). */
    {
        float v[] = { 0, 0, 0, 1, 0, 0, 0.3f, 1, 0, 0.6f, 0.5f, 0 };
        uint32_t t[] = { 0, 1, 2, 1, 0, 3 };
        sdc_si_result r = si_of(v, 4, t, 2);
        CHECK(r.pairs == 1 && r.si == 2);
    }
    /* Shared edge, flat (coplanar, opposite sides): clean. */
    {
        float v[] = { 0, 0, 0, 1, 0, 0, 0.3f, 1, 0, 0.6f, -0.5f, 0 };
        uint32_t t[] = { 0, 1, 2, 1, 0, 3 };
        CHECK(si_of(v, 4, t, 2).si == 0);
    }
    /* Shared edge, a sharp fold (not coplanar): clean, however thin the dihedral angle. */
    {
        float v[] = { 0, 0, 0, 1, 0, 0, 0.3f, 1, 0, 0.3f, 1, 1e-6f };
        uint32_t t[] = { 0, 1, 2, 1, 0, 3 };
        CHECK(si_of(v, 4, t, 2).si == 0);
    }
    /* (A third vertex on the shared edge's line would make that triangle degenerate.) */
    /* Shared vertex, the other triangle's opposite edge pierces the first: 2. */
    {
        float v[] = { 0, 0, 0, 2, 0, 0, 0, 2, 0, 0.5f, 0.5f, -1, 0.5f, 0.5f, 1 };
        uint32_t t[] = { 0, 1, 2, 0, 3, 4 };
        sdc_si_result r = si_of(v, 5, t, 2);
        CHECK(r.pairs == 1 && r.si == 2);
    }
    /* Shared vertex, touching only at it (a fan around a vertex): clean. */
    {
        float v[] = { 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0.5f, 0, -1, 0.5f };
        uint32_t t[] = { 0, 1, 2, 0, 3, 4 };
        CHECK(si_of(v, 5, t, 2).si == 0);
    }
    /* Shared vertex, coplanar, the second inside the first's angle: its opposite edge lies in
     * the first triangle: 2. */
    {
        float v[] = { 0, 0, 0, 4, 0, 0, 0, 4, 0, 1, 0.5f, 0, 0.5f, 1, 0 };
        uint32_t t[] = { 0, 1, 2, 0, 3, 4 };
        CHECK(si_of(v, 5, t, 2).si == 2);
    }
    /* Shared vertex, the opposite edge of one touches the other's opposite edge at a point
     * (touching counts under the closed-segment rule). */
    {
        float v[] = { 0, 0, 0, 2, 0, 0, 0, 2, 0, 1, 1, -1, 1, 1, 1 };
        uint32_t t[] = { 0, 1, 2, 0, 3, 4 };
        CHECK(si_of(v, 5, t, 2).si == 2);
    }
    /* Duplicated triangle (either orientation): 1 pair. */
    {
        float v[] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
        uint32_t t[] = { 0, 1, 2, 0, 2, 1 };
        sdc_si_result r = si_of(v, 3, t, 2);
        CHECK(r.pairs == 1 && r.si == 2);
    }
    /* Degenerate triangles (collinear; repeated index) are counted, not tested. */
    {
        float v[] = { 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0 };
        uint32_t t[] = { 0, 1, 2, 0, 0, 3, 0, 1, 3 };
        sdc_si_result r = si_of(v, 4, t, 3);
        CHECK(r.degenerate == 2 && r.pairs == 0 && r.si == 2);
    }
    /* Clean closed meshes: a box and a subdivided sphere. */
    {
        sdc_mesh m = box_mesh(-1, 1);
        sdc_si_result r;
        uint8_t flags[12];
        CHECK(sdc_si_count(&m, 1, &r, flags, NULL) == SDC_OK && r.si == 0 && r.tested > 0);
        sdc_mesh_free(&m);
        m = sphere_mesh(4, 0.4, 0);
        CHECK(sdc_si_count(&m, 2, &r, NULL, NULL) == SDC_OK && r.si == 0);
        sdc_mesh_free(&m);
    }
    /* Empty mesh: zeros; bad index: error. */
    {
        sdc_mesh m = { 0 };
        sdc_si_result r;
        CHECK(sdc_si_count(&m, 1, &r, NULL, NULL) == SDC_OK && r.si == 0);
        float v[] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
        uint32_t t[] = { 0, 1, 5 };
        m = make_mesh(v, 3, t, 1);
        CHECK(sdc_si_count(&m, 1, &r, NULL, NULL) == SDC_ERR_INVALID);
        sdc_mesh_free(&m);
    }
}

/* Two interpenetrating spheres: the pairs found with the grid equal brute force over all
 * pairs, for 1 and 2 threads, with the pair list sorted. */
static void test_si_brute_force(void)
{
    sdc_mesh a = sphere_mesh(2, 0.4, 0), b = sphere_mesh(2, 0.35, 0.3);
    sdc_mesh m = { 0 };
    for (size_t i = 0; i < a.nv; i++) sdc_mesh_push_vertex(&m, a.verts[3 * i], a.verts[3 * i + 1], a.verts[3 * i + 2]);
    for (size_t i = 0; i < b.nv; i++) sdc_mesh_push_vertex(&m, b.verts[3 * i], b.verts[3 * i + 1], b.verts[3 * i + 2]);
    for (size_t t = 0; t < a.nt; t++) sdc_mesh_push_triangle(&m, a.tris[3 * t], a.tris[3 * t + 1], a.tris[3 * t + 2]);
    for (size_t t = 0; t < b.nt; t++)
        sdc_mesh_push_triangle(&m, b.tris[3 * t] + (uint32_t)a.nv, b.tris[3 * t + 1] + (uint32_t)a.nv,
                               b.tris[3 * t + 2] + (uint32_t)a.nv);
    size_t brute = 0;
    for (size_t f = 0; f < m.nt; f++)
        for (size_t g = f + 1; g < m.nt; g++) {
            sdc_mesh pair = { 0 };
            const uint32_t *tf = m.tris + 3 * f, *tg = m.tris + 3 * g;
            /* a two-triangle mesh keeping the shared indices */
            uint32_t ids[6], map[6], nu = 0;
            for (int k = 0; k < 6; k++) {
                uint32_t id = k < 3 ? tf[k] : tg[k - 3];
                uint32_t j = 0;
                while (j < nu && ids[j] != id) j++;
                if (j == nu) ids[nu++] = id;
                map[k] = j;
            }
            for (uint32_t j = 0; j < nu; j++)
                sdc_mesh_push_vertex(&pair, m.verts[3 * ids[j]], m.verts[3 * ids[j] + 1], m.verts[3 * ids[j] + 2]);
            sdc_mesh_push_triangle(&pair, map[0], map[1], map[2]);
            sdc_mesh_push_triangle(&pair, map[3], map[4], map[5]);
            sdc_si_result r;
            sdc_si_count(&pair, 1, &r, NULL, NULL);
            brute += r.pairs;
            sdc_mesh_free(&pair);
        }
    sdc_si_result r1, r2;
    uint32_t *p1 = NULL, *p2 = NULL;
    CHECK(sdc_si_count(&m, 1, &r1, NULL, &p1) == SDC_OK);
    CHECK(sdc_si_count(&m, 2, &r2, NULL, &p2) == SDC_OK);
    CHECKF(r1.pairs == brute && brute > 0, "grid %zu, brute force %zu", r1.pairs, brute);
    CHECK(r2.pairs == r1.pairs && r2.si == r1.si && p1 && p2 &&
          memcmp(p1, p2, r1.pairs * 2 * sizeof *p1) == 0);
    for (size_t i = 0; i + 1 < r1.pairs; i++)
        CHECK(p1[2 * i] < p1[2 * i + 2] || (p1[2 * i] == p1[2 * i + 2] && p1[2 * i + 1] < p1[2 * i + 3]));
    free(p1);
    free(p2);
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
    sdc_mesh_free(&m);
}

/* ---- sampling ----------------------------------------------------------------------------- */

static void test_sampling(void)
{
    /* Two triangles of areas 1 and 3 (in the z = 0 plane): 25% / 75% of the samples. */
    float v[] = { 0, 0, 0, 1, 0, 0, 0, 2, 0, 10, 0, 0, 13, 0, 0, 10, 2, 0 };
    uint32_t t[] = { 0, 1, 2, 3, 4, 5 };
    sdc_mesh m = make_mesh(v, 6, t, 2);
    const size_t n = 40000;
    double *p = malloc(n * 3 * sizeof *p), *nr = malloc(n * 3 * sizeof *nr), *p2 = malloc(n * 3 * sizeof *p2);
    uint32_t *tri = malloc(n * sizeof *tri);
    CHECK(sdc_surface_sample(&m, n, 7, 0, 1.0, NULL, 1, p, nr, tri) == SDC_OK);
    size_t second = 0, bad = 0;
    double mx = 0;
    for (size_t i = 0; i < n; i++) {
        second += tri[i] == 1;
        if (fabs(p[3 * i + 2]) > 0 || fabs(nr[3 * i + 2] - 1) > 1e-15) bad++;
        if (tri[i] == 0) {
            /* inside triangle 0: x, y >= 0, x + y/2 <= 1 */
            if (p[3 * i] < 0 || p[3 * i + 1] < 0 || p[3 * i] + p[3 * i + 1] / 2 > 1 + 1e-12) bad++;
            mx += p[3 * i];
        }
    }
    CHECK(bad == 0);
    CHECKF(fabs((double)second / n - 0.75) < 0.01, "fraction %g", (double)second / n);
    /* The centroid of triangle 0 has x = 1/3. */
    CHECKF(fabs(mx / (double)(n - second) - 1.0 / 3) < 0.01, "mean x %g", mx / (double)(n - second));
    /* Same seed, any thread count: identical; another seed or stream: different. */
    CHECK(sdc_surface_sample(&m, n, 7, 0, 1.0, NULL, 2, p2, NULL, NULL) == SDC_OK);
    CHECK(memcmp(p, p2, n * 3 * sizeof *p) == 0);
    /* A prefix of a longer run is the shorter run (sample i depends only on i). */
    CHECK(sdc_surface_sample(&m, 100, 7, 0, 1.0, NULL, 1, p2, NULL, NULL) == SDC_OK);
    CHECK(memcmp(p, p2, 100 * 3 * sizeof *p) == 0);
    CHECK(sdc_surface_sample(&m, 100, 8, 0, 1.0, NULL, 1, p2, NULL, NULL) == SDC_OK);
    CHECK(memcmp(p, p2, 100 * 3 * sizeof *p) != 0);
    CHECK(sdc_surface_sample(&m, 100, 7, 1, 1.0, NULL, 1, p2, NULL, NULL) == SDC_OK);
    CHECK(memcmp(p, p2, 100 * 3 * sizeof *p) != 0);
    /* Transform applied. */
    double tr[3] = { 1, 2, 3 };
    CHECK(sdc_surface_sample(&m, 100, 7, 0, 2.0, tr, 1, p2, NULL, NULL) == SDC_OK);
    CHECK(fabs(p2[0] - (2 * p[0] + 1)) < 1e-12 && fabs(p2[2] - 3) < 1e-12);
    /* Zero area and empty meshes are errors. */
    float z[] = { 0, 0, 0, 1, 1, 1, 2, 2, 2 };
    uint32_t zt[] = { 0, 1, 2 };
    sdc_mesh zm = make_mesh(z, 3, zt, 1), em = { 0 };
    CHECK(sdc_surface_sample(&zm, 10, 1, 0, 1.0, NULL, 1, p2, NULL, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_surface_sample(&em, 10, 1, 0, 1.0, NULL, 1, p2, NULL, NULL) == SDC_ERR_INVALID);
    sdc_mesh_free(&zm);
    sdc_mesh_free(&m);
    free(p);
    free(nr);
    free(p2);
    free(tri);
}

/* ---- evaluation --------------------------------------------------------------------------- */

static sdc_eval_options small_opts(void)
{
    sdc_eval_options o;
    memset(&o, 0, sizeof o);
    o.samples = 20000;
    o.seed = 3;
    o.threads = 2;
    o.lsdp_res = 32;
    o.iou_res = 32;
    return o;
}

static void test_eval_self(void)
{
    sdc_mesh m = sphere_mesh(4, 0.4, 0);
    sdc_eval_options o = small_opts();
    sdc_eval_result r;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_eval(&m, &m, &o, &r, &d) == SDC_OK);
    /* Two independent sample sets of one surface: CD at the sampling floor (about the mean
     * spacing, ~ 1/sqrt(density)), point-to-surface 0 up to rounding. */
    double spacing = sqrt(4 * 3.14159265358979 * 0.16 / 20000.0);
    CHECKF(r.cd > 0.2 * spacing && r.cd < 2 * spacing, "cd %g spacing %g", r.cd, spacing);
    CHECKF(r.p2s < 1e-6 && r.lsd_a < 1e-6, "p2s %g", r.p2s);
    CHECKF(r.lsd_p < 1e-6 && r.lsd_p_nodes > 1000, "lsd_p %g over %zu", r.lsd_p, r.lsd_p_nodes);
    CHECKF(r.nc > 0.995, "nc %g", r.nc);
    CHECKF(r.iou == 1.0 && r.occupied_gt > 1000, "iou %g", r.iou);
    CHECK(r.si_done && r.si_pred.si == 0 && r.si_gt.si == 0);
    CHECK(r.topo_pred.boundary_edges == 0 && r.topo_pred.nonmanifold_edges == 0);
    CHECK(r.pred_triangles == m.nt && r.gt_vertices == m.nv);
    /* A smooth sphere has no edge points: ECD is 0 by convention and flagged. */
    CHECK(r.edge_gt == 0 && r.ecd_case == SDC_ECD_NO_GT_EDGES && r.ecd == 0 && isnan(r.edge_f1));
    CHECK(r.angles_pred.angles == 3 * m.nt && r.angles_pred.below[0] == 0);
    sdc_mesh_free(&m);
}

static void test_eval_spheres(void)
{
    /* GT radius 0.4, prediction its copy scaled to 0.41: the surfaces are parallel polyhedra
     * 0.01 * (face distance / radius) apart, within 0.3% of 0.01 at this subdivision. */
    const double r0 = 0.4, r1 = 0.41, dr = r1 - r0;
    sdc_mesh g = sphere_mesh(5, r0, 0), p = sphere_mesh(5, r1, 0);
    sdc_eval_options o = small_opts();
    sdc_eval_result r;
    CHECK(sdc_eval(&p, &g, &o, &r, NULL) == SDC_OK);
    CHECKF(fabs(r.p2s_gt_to_pred - dr) < 0.003 * dr && fabs(r.p2s_pred_to_gt - dr) < 0.003 * dr,
           "p2s %g %g", r.p2s_gt_to_pred, r.p2s_pred_to_gt);
    CHECK(r.lsd_a == r.p2s_gt_to_pred);
    /* LSD-P: | |d_gt| - |d_pred| | = dr at nodes outside both or inside both, less between. */
    CHECKF(r.lsd_p <= dr * 1.003 && r.lsd_p > 0.5 * dr, "lsd_p %g", r.lsd_p);
    /* Sampled CD is at least the surface gap each way and at most gap + the floor. */
    CHECKF(r.cd > 2 * dr && r.cd < 2 * dr + 0.01, "cd %g", r.cd);
    CHECK(r.nc > 0.99);
    /* IoU of two concentric spheres: about (r0 / r1)^3 = 0.928 on a 32^3 voxel grid. */
    double ideal = pow(r0 / r1, 3);
    CHECKF(fabs(r.iou - ideal) < 0.02, "iou %g ideal %g", r.iou, ideal);
    /* F1 at tau = 0.003 with a 0.01 gap: nothing matches. */
    CHECK(r.f1 == 0 && r.precision == 0);
    sdc_mesh_free(&g);
    sdc_mesh_free(&p);
}

static void test_eval_edges(void)
{
    /* GT a box (sharp edges), prediction a sphere (none): ECD undefined (NaN), flagged, with
     * the finite alternative (GT edge points to the predicted surface). */
    sdc_mesh g = box_mesh(-0.3f, 0.3f), p = sphere_mesh(4, 0.4, 0);
    sdc_eval_options o = small_opts();
    o.edge_radius = 0.01; /* 20000 samples: about 3 samples per radius disc */
    sdc_eval_result r;
    CHECK(sdc_eval(&p, &g, &o, &r, NULL) == SDC_OK);
    CHECKF(r.edge_gt > 100 && r.edge_pred == 0, "edge points %zu %zu", r.edge_gt, r.edge_pred);
    CHECK(r.ecd_case == SDC_ECD_NO_PRED_EDGES && isnan(r.ecd) && r.edge_f1 == 0);
    CHECKF(isfinite(r.edge_to_surface) && r.edge_to_surface > 0.05, "edge_to_surface %g",
           r.edge_to_surface);
    /* The box against itself: edge points on both sides, ECD at its (sparse) sampling floor,
     * NC below 1 only where the nearest sample is across an edge. Edge
     * points lie within the edge radius of an edge: their share of the samples is about the
     * edge band's share of the area, 12 * 0.6 * 2 * 0.004 / (6 * 0.36) = 4.4%. */
    CHECK(sdc_eval(&g, &g, &o, &r, NULL) == SDC_OK);
    CHECKF(r.ecd_case == SDC_ECD_OK && r.ecd < 0.04 && r.edge_f1 > 0.05, "ecd %g edge f1 %g",
           r.ecd, r.edge_f1);
    double share = (double)r.edge_gt / o.samples;
    CHECKF(share > 0.025 && share < 0.06, "edge share %g", share);
    CHECKF(r.nc > 0.97 && r.p2s < 1e-6 && r.angles_pred.below[2] == 0, "nc %g", r.nc);
    sdc_mesh_free(&g);
    sdc_mesh_free(&p);
}

/* The progress callback: stages 0..SDC_EVAL_STAGES in order, the last "done", the same for
 * any thread count and skipped stages, and not one byte of the result changed (issue 12). */
typedef struct eval_prog {
    size_t calls, last, bad;
    char stage0[32];
} eval_prog;

static void eval_prog_cb(void *user, const char *stage, size_t done, size_t total)
{
    eval_prog *l = user;
    if (!stage || total != SDC_EVAL_STAGES || done != l->calls) l->bad++;
    if (!l->calls && stage) snprintf(l->stage0, sizeof l->stage0, "%s", stage);
    l->calls++;
    l->last = done;
}

static void test_eval_progress(void)
{
    sdc_mesh g = box_mesh(-0.3f, 0.3f), p = sphere_mesh(3, 0.38, 0.01);
    for (int skip = 0; skip < 2; skip++)
        for (int threads = 1; threads <= 2; threads++) {
            sdc_eval_options o = small_opts();
            o.threads = threads;
            if (skip) o.skip = SDC_EVAL_SKIP_IOU | SDC_EVAL_SKIP_LSDP | SDC_EVAL_SKIP_SI;
            sdc_eval_result a, b;
            memset(&a, 0, sizeof a);
            memset(&b, 0, sizeof b);
            CHECK(sdc_eval(&p, &g, &o, &a, NULL) == SDC_OK);
            eval_prog l;
            memset(&l, 0, sizeof l);
            o.progress = eval_prog_cb;
            o.progress_user = &l;
            CHECK(sdc_eval(&p, &g, &o, &b, NULL) == SDC_OK);
            CHECKF(l.bad == 0 && l.calls == SDC_EVAL_STAGES + 1 && l.last == SDC_EVAL_STAGES &&
                       strcmp(l.stage0, "sampling") == 0,
                   "skip %d threads %d: %zu bad of %zu calls, last %zu, first '%s'", skip, threads,
                   l.bad, l.calls, l.last, l.stage0);
            CHECK(memcmp(&a, &b, sizeof a) == 0);
        }
    sdc_mesh_free(&g);
    sdc_mesh_free(&p);
}

static void test_eval_determinism(void)
{
    sdc_mesh g = box_mesh(-0.3f, 0.3f), p = sphere_mesh(3, 0.38, 0.01);
    sdc_eval_options o = small_opts();
    sdc_eval_result a, b, c;
    o.threads = 1;
    CHECK(sdc_eval(&p, &g, &o, &a, NULL) == SDC_OK);
    o.threads = 2;
    CHECK(sdc_eval(&p, &g, &o, &b, NULL) == SDC_OK);
    CHECK(sdc_eval(&p, &g, &o, &c, NULL) == SDC_OK);
    /* Every number identical (compare the doubles bitwise, NaNs included). */
    CHECK(memcmp(&a.cd, &b.cd, sizeof a.cd) == 0 && memcmp(&a.nc, &b.nc, sizeof a.nc) == 0);
    CHECK(memcmp(&a.p2s, &b.p2s, sizeof a.p2s) == 0 && memcmp(&a.lsd_p, &b.lsd_p, sizeof a.lsd_p) == 0);
    CHECK(memcmp(&a.iou, &b.iou, sizeof a.iou) == 0 && memcmp(&a.ecd, &b.ecd, sizeof a.ecd) == 0);
    CHECK(memcmp(&a.edge_to_surface, &b.edge_to_surface, sizeof a.edge_to_surface) == 0);
    CHECK(a.edge_pred == b.edge_pred && a.edge_gt == b.edge_gt && a.f1 == b.f1);
    CHECK(b.cd == c.cd && b.lsd_p == c.lsd_p && b.edge_gt == c.edge_gt);
    /* The GT samples do not depend on the prediction: the GT edge-point count is the same for
     * another prediction. */
    sdc_mesh p2 = sphere_mesh(2, 0.3, 0);
    CHECK(sdc_eval(&p2, &g, &o, &c, NULL) == SDC_OK);
    CHECK(c.edge_gt == a.edge_gt);
    /* Another seed changes the samples. */
    o.seed = 4;
    CHECK(sdc_eval(&p, &g, &o, &c, NULL) == SDC_OK);
    CHECK(c.cd != a.cd);
    sdc_mesh_free(&g);
    sdc_mesh_free(&p);
    sdc_mesh_free(&p2);
}

static void test_eval_bad_inputs(void)
{
    sdc_mesh g = box_mesh(-0.3f, 0.3f), e = { 0 };
    sdc_eval_options o = small_opts();
    sdc_eval_result r;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_eval(&e, &g, &o, &r, &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, "predicted") && strstr(d.msg, "empty"));
    CHECK(sdc_eval(&g, &e, &o, &r, &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, "ground-truth") && strstr(d.msg, "empty"));
    CHECK(sdc_eval(NULL, &g, &o, &r, &d) == SDC_ERR_INVALID);
    /* Zero area. */
    float z[] = { 0, 0, 0, 1, 1, 1, 2, 2, 2 };
    uint32_t zt[] = { 0, 1, 2 };
    sdc_mesh zm = make_mesh(z, 3, zt, 1);
    CHECK(sdc_eval(&zm, &g, &o, &r, &d) == SDC_ERR_INVALID);
    CHECK(strstr(d.msg, "zero surface area") != NULL);
    /* Bad index. */
    zm.tris[2] = 7;
    CHECK(sdc_eval(&zm, &g, &o, &r, &d) == SDC_ERR_INVALID);
    /* Non-finite coordinate. */
    zm.tris[2] = 2;
    zm.verts[4] = NAN;
    CHECK(sdc_eval(&zm, &g, &o, &r, &d) != SDC_OK);
    /* Bad option. */
    o.iou_res = 1;
    CHECK(sdc_eval(&g, &g, &o, &r, &d) == SDC_ERR_INVALID);
    sdc_mesh_free(&zm);
    sdc_mesh_free(&g);
}

static void test_eval_normalize(void)
{
    /* NDC normalisation: a box twice the size evaluated against itself gives the same
     * numbers as the normalised box. */
    sdc_mesh a = box_mesh(-0.3f, 0.3f), b = box_mesh(-0.6f, 0.6f);
    sdc_eval_options o = small_opts();
    o.normalize = SDC_EVAL_NORMALIZE_GT_DIAG;
    o.skip = SDC_EVAL_SKIP_IOU | SDC_EVAL_SKIP_LSDP;
    sdc_eval_result ra, rb;
    CHECK(sdc_eval(&a, &a, &o, &ra, NULL) == SDC_OK);
    CHECK(sdc_eval(&b, &b, &o, &rb, NULL) == SDC_OK);
    CHECKF(fabs(ra.gt_scale * 0.6 * sqrt(3.0) - 1) < 1e-6, "scale %.17g", ra.gt_scale);
    CHECKF(fabs(ra.cd - rb.cd) < 1e-9 && ra.edge_gt == rb.edge_gt, "cd %g %g", ra.cd, rb.cd);
    CHECK(isnan(ra.iou) && isnan(ra.lsd_p));
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
}

int main(void)
{
    RUN(test_orient3d_exact);
    RUN(test_si_rules);
    RUN(test_si_brute_force);
    RUN(test_sampling);
    RUN(test_eval_self);
    RUN(test_eval_spheres);
    RUN(test_eval_edges);
    RUN(test_eval_determinism);
    RUN(test_eval_progress);
    RUN(test_eval_bad_inputs);
    RUN(test_eval_normalize);
    return check_report();
}
