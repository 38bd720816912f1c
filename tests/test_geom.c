/* Geometry core: point-triangle distance, solid angles, BVH nearest and winding, k-d tree,
 * each against a brute-force or independent reference on random inputs. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/geom.h"
#include "support/check.h"
#include "support/fixtures.h"
#include "sdf/bvh4.h"
#include "sdf/tri_fast.h"

#define PI 3.14159265358979323846

static double rng_range(uint64_t *s, double lo, double hi) { return lo + (hi - lo) * fixture_unit(s); }

static double d2pt(const double *a, const double *b)
{
    double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
    return x * x + y * y + z * z;
}

/* Independent reference: closest of the three segments, and the plane projection when it
 * falls inside the triangle (barycentrics from the 2x2 normal equations). */
static double ref_seg(const double *p, const double *a, const double *b)
{
    double ab[3], ap[3], l2 = 0, t = 0;
    for (int i = 0; i < 3; i++) {
        ab[i] = b[i] - a[i];
        ap[i] = p[i] - a[i];
        l2 += ab[i] * ab[i];
        t += ab[i] * ap[i];
    }
    t = l2 > 0 ? t / l2 : 0;
    if (t < 0) t = 0;
    if (t > 1) t = 1;
    double q[3];
    for (int i = 0; i < 3; i++) q[i] = a[i] + t * ab[i];
    return d2pt(p, q);
}

static double ref_tri(const double *p, const double *a, const double *b, const double *c)
{
    double best = ref_seg(p, a, b);
    double x = ref_seg(p, b, c);
    if (x < best) best = x;
    x = ref_seg(p, c, a);
    if (x < best) best = x;
    double u[3], v[3], w[3];
    for (int i = 0; i < 3; i++) {
        u[i] = b[i] - a[i];
        v[i] = c[i] - a[i];
        w[i] = p[i] - a[i];
    }
    double uu = 0, uv = 0, vv = 0, wu = 0, wv = 0;
    for (int i = 0; i < 3; i++) {
        uu += u[i] * u[i];
        uv += u[i] * v[i];
        vv += v[i] * v[i];
        wu += w[i] * u[i];
        wv += w[i] * v[i];
    }
    double det = uu * vv - uv * uv;
    if (det > 1e-20 * uu * vv) {
        double s = (vv * wu - uv * wv) / det, t = (uu * wv - uv * wu) / det;
        if (s >= 0 && t >= 0 && s + t <= 1) {
            double q[3];
            for (int i = 0; i < 3; i++) q[i] = a[i] + s * u[i] + t * v[i];
            x = d2pt(p, q);
            if (x < best) best = x;
        }
    }
    return best;
}

/* A random triangle, one in three degenerate or a sliver. */
static void random_triangle(uint64_t *s, double *a, double *b, double *c)
{
    for (int i = 0; i < 3; i++) {
        a[i] = rng_range(s, -1, 1);
        b[i] = rng_range(s, -1, 1);
        c[i] = rng_range(s, -1, 1);
    }
    switch (fixture_splitmix64(s) % 9) {
    case 0: memcpy(b, a, 3 * sizeof *a); break;                       /* repeated vertex */
    case 1: memcpy(b, a, 3 * sizeof *a); memcpy(c, a, 3 * sizeof *a); break; /* a point */
    case 2: { double t = fixture_unit(s); for (int i = 0; i < 3; i++) c[i] = a[i] + t * (b[i] - a[i]); } break; /* collinear */
    case 3: { double t = fixture_unit(s), e = pow(10, -rng_range(s, 3, 14));
              for (int i = 0; i < 3; i++) c[i] = a[i] + t * (b[i] - a[i]) + e * rng_range(s, -1, 1); } break; /* sliver */
    case 4: for (int i = 0; i < 3; i++) { b[i] = a[i] + 1e-9 * (b[i] - a[i]); } break; /* tiny edge */
    default: break;
    }
}

/* A query point: random, or exactly on a vertex / edge / the face, or in the plane. */
static void random_query(uint64_t *s, const double *a, const double *b, const double *c, double *p)
{
    double u = fixture_unit(s), v = fixture_unit(s);
    if (u + v > 1) { u = 1 - u; v = 1 - v; }
    switch (fixture_splitmix64(s) % 8) {
    case 0: memcpy(p, a, 3 * sizeof *p); break;
    case 1: memcpy(p, c, 3 * sizeof *p); break;
    case 2: for (int i = 0; i < 3; i++) p[i] = a[i] + u * (b[i] - a[i]); break;
    case 3: for (int i = 0; i < 3; i++) p[i] = b[i] + u * (c[i] - b[i]); break;
    case 4: for (int i = 0; i < 3; i++) p[i] = a[i] + u * (b[i] - a[i]) + v * (c[i] - a[i]); break;
    case 5: { double t = rng_range(s, -2, 2), r = rng_range(s, -2, 2);
              for (int i = 0; i < 3; i++) p[i] = a[i] + t * (b[i] - a[i]) + r * (c[i] - a[i]); } break;
    default: for (int i = 0; i < 3; i++) p[i] = rng_range(s, -3, 3); break;
    }
}

static void test_closest_point_random(void)
{
    uint64_t s = 1;
    int bad = 0, badprop = 0;
    for (int it = 0; it < 200000; it++) {
        double a[3], b[3], c[3], p[3];
        random_triangle(&s, a, b, c);
        random_query(&s, a, b, c, p);
        sdc_tri_closest cl;
        double d2 = sdc_tri_closest_point(p, a, b, c, &cl);
        double r2 = ref_tri(p, a, b, c);
        /* Flatness s = 2 area / longest edge^2 and the longest edge L. */
        double L2 = fmax(d2pt(a, b), fmax(d2pt(b, c), d2pt(c, a))), u[3], w[3], n[3];
        for (int i = 0; i < 3; i++) { u[i] = b[i] - a[i]; w[i] = c[i] - a[i]; }
        n[0] = u[1] * w[2] - u[2] * w[1];
        n[1] = u[2] * w[0] - u[0] * w[2];
        n[2] = u[0] * w[1] - u[1] * w[0];
        double flat = L2 > 0 ? sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) / L2 : 0;
        /* Never worse than the reference by more than 1e-8 of the longest edge (the
         * documented sliver bound); ordinary triangles (flatness >= 1e-3, where the
         * reference is accurate) agree to 1e-9. The point-in-triangle contract below bounds
         * the distance from the other side. */
        double dd = sqrt(d2), dr = sqrt(r2);
        int dist_ok = dd <= dr + 1e-8 * sqrt(L2) + 1e-12;
        if (flat >= 1e-3) dist_ok = dist_ok && fabs(dd - dr) <= 1e-9;
        if (!dist_ok) {
            if (bad++ < 5)
                fprintf(stderr, "it %d: d %.17g ref %.17g feature %d flat %g\n", it, dd, dr, cl.feature, flat);
        }
        /* Contract: the point is the barycentric combination, bary >= 0 summing to 1,
         * dist2 is |p - point|^2, and vertex features return the vertex exactly. */
        double q[3];
        for (int i = 0; i < 3; i++) q[i] = cl.bary[0] * a[i] + cl.bary[1] * b[i] + cl.bary[2] * c[i];
        double tolq = flat >= 1e-3 ? 1e-10 : 1e-7;
        int ok = cl.bary[0] >= 0 && cl.bary[1] >= 0 && cl.bary[2] >= 0 &&
                 fabs(cl.bary[0] + cl.bary[1] + cl.bary[2] - 1) < 1e-12 && sqrt(d2pt(q, cl.point)) < tolq &&
                 cl.dist2 == d2 && d2pt(p, cl.point) == d2;
        if (cl.feature == SDC_TRI_FEATURE_VERT0) ok = ok && memcmp(cl.point, a, sizeof a) == 0;
        if (cl.feature == SDC_TRI_FEATURE_VERT1) ok = ok && memcmp(cl.point, b, sizeof b) == 0;
        if (cl.feature == SDC_TRI_FEATURE_VERT2) ok = ok && memcmp(cl.point, c, sizeof c) == 0;
        if (cl.feature >= SDC_TRI_FEATURE_EDGE0 && cl.feature <= SDC_TRI_FEATURE_EDGE2)
            ok = ok && cl.bary[(cl.feature - SDC_TRI_FEATURE_EDGE0 + 2) % 3] == 0;
        if (!ok && badprop < 5)
            fprintf(stderr, "bary %g %g %g sum-1 %g |q-point| %g flat %g\n", cl.bary[0], cl.bary[1], cl.bary[2],
                    cl.bary[0] + cl.bary[1] + cl.bary[2] - 1, sqrt(d2pt(q, cl.point)), flat);
        if (!ok && badprop++ < 5) fprintf(stderr, "it %d: contract broken, feature %d\n", it, cl.feature);
    }
    CHECKF(bad == 0, "%d distance mismatches", bad);
    CHECKF(badprop == 0, "%d contract violations", badprop);
}

static void test_closest_point_features(void)
{
    double a[3] = { 0, 0, 0 }, b[3] = { 1, 0, 0 }, c[3] = { 0, 1, 0 };
    sdc_tri_closest cl;
    double p[3] = { 0.25, 0.25, 2 };
    CHECK(fabs(sdc_tri_closest_point(p, a, b, c, &cl) - 4) < 1e-15 && cl.feature == SDC_TRI_FEATURE_FACE);
    double pe0[3] = { 0.5, -1, 0 };
    CHECK(fabs(sdc_tri_closest_point(pe0, a, b, c, &cl) - 1) < 1e-15 && cl.feature == SDC_TRI_FEATURE_EDGE0);
    double pe1[3] = { 1, 1, 0 };
    CHECK(fabs(sdc_tri_closest_point(pe1, a, b, c, &cl) - 0.5) < 1e-15 && cl.feature == SDC_TRI_FEATURE_EDGE1);
    double pe2[3] = { -1, 0.5, 0 };
    CHECK(fabs(sdc_tri_closest_point(pe2, a, b, c, &cl) - 1) < 1e-15 && cl.feature == SDC_TRI_FEATURE_EDGE2);
    double pv0[3] = { -1, -1, 1 };
    CHECK(fabs(sdc_tri_closest_point(pv0, a, b, c, &cl) - 3) < 1e-15 && cl.feature == SDC_TRI_FEATURE_VERT0);
    double pv1[3] = { 2, -1, 0 };
    CHECK(fabs(sdc_tri_closest_point(pv1, a, b, c, &cl) - 2) < 1e-15 && cl.feature == SDC_TRI_FEATURE_VERT1);
    double pv2[3] = { -0.5, 2, 0 };
    CHECK(fabs(sdc_tri_closest_point(pv2, a, b, c, &cl) - 1.25) < 1e-15 && cl.feature == SDC_TRI_FEATURE_VERT2);
    /* Exactly on vertices and edges: distance 0. */
    CHECK(sdc_tri_closest_point(a, a, b, c, &cl) == 0);
    CHECK(sdc_tri_closest_point(b, a, b, c, &cl) == 0);
    double mid[3] = { 0.5, 0.5, 0 };
    CHECK(sdc_tri_closest_point(mid, a, b, c, &cl) < 1e-30);
    /* Fully degenerate: a point. */
    double q[3] = { 1, 2, 2 };
    CHECK(sdc_tri_closest_point(q, a, a, a, &cl) == 9 && cl.feature == SDC_TRI_FEATURE_VERT0);
    /* Collinear: the segment a..b, query above its middle. */
    double m2[3] = { 0.5, 0, 0 }, q2[3] = { 0.3, 0, 1 };
    CHECK(fabs(sdc_tri_closest_point(q2, a, b, m2, &cl) - 1) < 1e-15);
    /* NaN in, NaN out. */
    double n[3] = { NAN, 0, 0 };
    CHECK(isnan(sdc_tri_closest_point(n, a, b, c, &cl)));
}

static void test_solid_angle(void)
{
    double o[3] = { 0, 0, 0 }, a[3] = { 1, 0, 0 }, b[3] = { 0, 1, 0 }, c[3] = { 0, 0, 1 };
    CHECK(fabs(sdc_tri_solid_angle(o, a, b, c) - PI / 2) < 1e-14);
    CHECK(fabs(sdc_tri_solid_angle(o, a, c, b) + PI / 2) < 1e-14);
    double far[3] = { 5, 5, 0 };
    CHECK(sdc_tri_solid_angle(far, a, b, (double[3]){ 2, 2, 0 }) == 0); /* in the plane */
    double *v;
    uint32_t *f;
    size_t nv, nt;
    double ctr[3] = { 0.1, -0.2, 0.05 };
    fixture_icosphere(1, 1, ctr, &v, &nv, &f, &nt);
    uint64_t s = 7;
    for (int it = 0; it < 200; it++) {
        double p[3];
        for (int i = 0; i < 3; i++) p[i] = ctr[i] + rng_range(&s, -2, 2);
        double r = sqrt(d2pt(p, ctr));
        if (fabs(r - 1) < 0.2) continue;
        double sum = 0;
        for (size_t t = 0; t < nt; t++)
            sum += sdc_tri_solid_angle(p, v + 3 * f[3 * t], v + 3 * f[3 * t + 1], v + 3 * f[3 * t + 2]);
        double expect = r < 0.8 ? 4 * PI : 0;
        CHECKF(fabs(sum - expect) < 1e-10, "r %g sum %g", r, sum);
    }
    free(v);
    free(f);
}

/* Random soup: nt random small triangles in [-1,1]^3 (some degenerate), plus shared vertices. */
static void random_soup(uint64_t *s, size_t nt, double **pv, uint32_t **pt)
{
    double *v = malloc(nt * 9 * sizeof *v);
    uint32_t *f = malloc(nt * 3 * sizeof *f);
    for (size_t t = 0; t < nt; t++) {
        double c[3], a[3], b[3], d[3];
        for (int i = 0; i < 3; i++) c[i] = rng_range(s, -1, 1);
        random_triangle(s, a, b, d);
        double sc = rng_range(s, 0.01, 0.3);
        for (int i = 0; i < 3; i++) {
            v[9 * t + i] = c[i] + sc * a[i];
            v[9 * t + 3 + i] = c[i] + sc * b[i];
            v[9 * t + 6 + i] = c[i] + sc * d[i];
        }
        for (int k = 0; k < 3; k++) f[3 * t + k] = (uint32_t)(3 * t + k);
        /* Some triangles reuse an earlier triangle's vertex (exact shared positions). */
        if (t > 0 && fixture_splitmix64(s) % 4 == 0) f[3 * t] = f[3 * (t - 1) + 1];
    }
    *pv = v;
    *pt = f;
}

static void brute_nearest(const double *v, const uint32_t *f, size_t nt, const double *p, double *bd2,
                          size_t *bt)
{
    *bd2 = INFINITY;
    *bt = SIZE_MAX;
    for (size_t t = 0; t < nt; t++) {
        double d2 = sdc_tri_closest_point(p, v + 3 * f[3 * t], v + 3 * f[3 * t + 1], v + 3 * f[3 * t + 2], NULL);
        if (d2 < *bd2) {
            *bd2 = d2;
            *bt = t;
        }
    }
}

static void test_bvh_nearest_brute(void)
{
    uint64_t s = 42;
    const size_t sizes[] = { 1, 2, 5, 37, 600, 3000 };
    int bad = 0, badhint = 0, badcut = 0;
    for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++) {
        size_t nt = sizes[si];
        double *v;
        uint32_t *f;
        random_soup(&s, nt, &v, &f);
        for (int variant = 0; variant < 3; variant++) {
            sdc_bvh_options o = { variant == 1 ? 1 : 0, variant == 2 ? 1 : 0 };
            sdc_bvh bvh;
            CHECK(sdc_bvh_build(&bvh, v, 3 * nt, f, nt, &o, NULL) == SDC_OK);
            CHECK(bvh.depth <= SDC_BVH_MAX_DEPTH);
            int nq = nt >= 3000 ? 1500 : 600;
            for (int q = 0; q < nq; q++) {
                double p[3];
                size_t t0 = fixture_splitmix64(&s) % nt;
                random_query(&s, v + 3 * f[3 * t0], v + 3 * f[3 * t0 + 1], v + 3 * f[3 * t0 + 2], p);
                double bd2;
                size_t bt;
                brute_nearest(v, f, nt, p, &bd2, &bt);
                sdc_bvh_hit h;
                int found = sdc_bvh_nearest(&bvh, p, INFINITY, SDC_BVH_NO_HINT, &h);
                if (!found || h.closest.dist2 != bd2 || h.tri != bt) {
                    if (bad++ < 5)
                        fprintf(stderr, "nt %zu: bvh %g (%zu) brute %g (%zu)\n", nt, h.closest.dist2, h.tri, bd2, bt);
                }
                uint32_t hint = (uint32_t)(fixture_splitmix64(&s) % nt);
                sdc_bvh_hit h2;
                found = sdc_bvh_nearest(&bvh, p, INFINITY, hint, &h2);
                if (!found || h2.closest.dist2 != bd2 || h2.tri != bt) badhint++;
                /* Cutoff: inclusive at the distance, nothing just below it. */
                double dd = sqrt(bd2);
                if (dd > 1e-9) {
                    if (sdc_bvh_nearest(&bvh, p, dd * (1 - 1e-9), SDC_BVH_NO_HINT, &h2)) badcut++;
                    if (!sdc_bvh_nearest(&bvh, p, dd * (1 + 1e-12), SDC_BVH_NO_HINT, &h2) || h2.tri != bt) badcut++;
                }
            }
            sdc_bvh_free(&bvh);
        }
        free(v);
        free(f);
    }
    CHECKF(bad == 0, "%d mismatches", bad);
    CHECKF(badhint == 0, "%d mismatches with hints", badhint);
    CHECKF(badcut == 0, "%d cutoff errors", badcut);
}

/* The fast four-lane filter (sdf/tri_fast.h) against the reference: the lower bound never
 * exceeds the reference distance (so nothing that could win is skipped), the scalar and AVX2
 * kernels agree bitwise, and for well-shaped triangles the fast value is tight. Triangles and
 * queries are also shifted far from the origin and scaled down, to exercise the rounding. */
static void test_tri4_filter(void)
{
    uint64_t s = 7;
    int have = sdc__geom_have_avx2(), unsound = 0, differ = 0, loose = 0, fast_lanes = 0;
    for (int it = 0; it < 100000; it++) {
        sdc__tri4 blk;
        sdc__tri4_clear(&blk);
        double v[4][9], p[3];
        double sc = it % 3 == 0 ? 1e-4 : 1, off = it % 5 == 0 ? 1e3 : 0;
        for (int l = 0; l < 4; l++) {
            random_triangle(&s, v[l], v[l] + 3, v[l] + 6);
            for (int i = 0; i < 9; i++) v[l][i] = off + sc * v[l][i];
            sdc__tri4_set(&blk, l, v[l], (uint32_t)l);
        }
        int l0 = (int)(fixture_splitmix64(&s) % 4);
        random_query(&s, v[l0], v[l0] + 3, v[l0] + 6, p);
        double d2f[4], d2v[4];
        unsigned m = sdc__tri4_dist2_scalar(&blk, p, 0, d2f);
        if (have) {
            unsigned mv = sdc__tri4_dist2_avx2(&blk, p, 0, d2v);
            if (memcmp(d2f, d2v, sizeof d2f) != 0 || m != mv) differ++;
        }
        for (int l = 0; l < 4; l++) {
            double r2 = sdc_tri_closest_point(p, v[l], v[l] + 3, v[l] + 6, NULL), dr = sqrt(r2);
            /* Sound: a triangle exactly at the best distance may always beat it. */
            if (!sdc__tri4_may_beat(d2f[l], blk.slack[l], dr)) {
                if (unsound++ < 5) fprintf(stderr, "it %d lane %d: fast %.17g ref %.17g slack %g\n", it, l, sqrt(d2f[l]), dr, blk.slack[l]);
            }
            if (isfinite(blk.slack[l])) {
                fast_lanes++;
                double L = sqrt(fmax(d2pt(v[l], v[l] + 3), fmax(d2pt(v[l] + 3, v[l] + 6), d2pt(v[l] + 6, v[l]))));
                /* Tight where the coordinates do not dwarf the triangle (off = 0). */
                if (off == 0 && fabs(sqrt(d2f[l]) - dr) > 1e-9 * (dr + L)) loose++;
            }
        }
        /* The mask is may_beat of each lane in use. */
        unsigned want = 0;
        for (int l = 0; l < 4; l++) want |= (unsigned)sdc__tri4_may_beat(d2f[l], blk.slack[l], 0) << l;
        if (m != want) differ++;
    }
    CHECKF(unsound == 0, "%d lanes skipped that could win", unsound);
    CHECKF(differ == 0, "%d blocks where the AVX2 kernel differs from the scalar one", differ);
    CHECKF(loose == 0, "%d fast values off by more than 1e-9 (d + L)", loose);
    CHECKF(fast_lanes > 100000, "only %d lanes took the fast path", fast_lanes);
    /* Degenerate and non-finite triangles are always sent to the reference. */
    sdc__tri4 blk;
    sdc__tri4_clear(&blk);
    double pt[9] = { 1, 1, 1, 1, 1, 1, 1, 1, 1 }, line[9] = { 0, 0, 0, 1, 0, 0, 2, 0, 0 },
           nan[9] = { 0, 0, 0, 1, 0, 0, 0, NAN, 0 };
    sdc__tri4_set(&blk, 0, pt, 0);
    sdc__tri4_set(&blk, 1, line, 1);
    sdc__tri4_set(&blk, 2, nan, 2);
    CHECK(blk.count == 3 && isinf(blk.slack[0]) && isinf(blk.slack[1]) && isinf(blk.slack[2]));
    double d2f[4], q[3] = { 5, 5, 5 };
    CHECK(sdc__tri4_dist2_scalar(&blk, q, 0, d2f) == 7);
}

/* The 4-wide BVH query against brute force: the same squared distance (bitwise) and the
 * lowest-index triangle, for the scalar and the AVX2 kernels, with and without hints. */
static void test_bvh4_nearest_brute(void)
{
    uint64_t s = 43;
    const size_t sizes[] = { 1, 2, 5, 37, 600, 3000 };
    int bad = 0, badhint = 0;
    for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++) {
        size_t nt = sizes[si];
        double *v;
        uint32_t *f;
        random_soup(&s, nt, &v, &f);
        for (int variant = 0; variant < 3; variant++) {
            sdc_bvh_options o = { variant == 1 ? 1 : 0, variant == 2 ? 13 : 0 };
            sdc_bvh bvh;
            CHECK(sdc_bvh_build(&bvh, v, 3 * nt, f, nt, &o, NULL) == SDC_OK);
            for (int simd = 0; simd < 2; simd++) {
                sdc__bvh4 t;
                CHECK(sdc__bvh4_build(&t, &bvh, simd) == SDC_OK);
                int nq = nt >= 3000 ? 1000 : 400;
                uint32_t chain = SDC_BVH_NO_HINT;
                for (int q = 0; q < nq; q++) {
                    double p[3];
                    size_t t0 = fixture_splitmix64(&s) % nt;
                    random_query(&s, v + 3 * f[3 * t0], v + 3 * f[3 * t0 + 1], v + 3 * f[3 * t0 + 2], p);
                    double bd2, d2;
                    size_t bt;
                    uint32_t slot;
                    brute_nearest(v, f, nt, p, &bd2, &bt);
                    sdc__bvh4_nearest(&t, p, SDC_BVH_NO_HINT, &slot, &d2);
                    if (d2 != bd2 || slot >= nt || bvh.tri_index[slot] != bt) {
                        if (bad++ < 5)
                            fprintf(stderr, "nt %zu simd %d: bvh4 %g (%u) brute %g (%zu)\n", nt, t.simd, d2,
                                    slot < nt ? bvh.tri_index[slot] : 0u, bd2, bt);
                    }
                    uint32_t hint = q % 2 ? (uint32_t)(fixture_splitmix64(&s) % nt) : chain;
                    sdc__bvh4_nearest(&t, p, hint, &slot, &d2);
                    if (d2 != bd2 || bvh.tri_index[slot] != bt) badhint++;
                    chain = slot;
                }
                sdc__bvh4_free(&t);
            }
            sdc_bvh_free(&bvh);
        }
        free(v);
        free(f);
    }
    CHECKF(bad == 0, "%d mismatches", bad);
    CHECKF(badhint == 0, "%d mismatches with hints", badhint);
}

/* Flat patches tilted off an axis by less than 2.4e-4 (where cos rounds to 1.0f, so the float
 * frame of such a node has a diagonal of exactly 1 and only the sine off the diagonal): the
 * face x = x0 + theta z, its height a function of z alone (as SDC's vertices are next to
 * curved features), so the y component of its area vector is exactly 0. Such nodes once got
 * their axis-aligned box as the bounds of their tilted frame, whose lower bound then exceeded
 * the true distance: the nearest triangle was missed (an overestimate of ~1e-4 relative) and
 * sdc_sdf's sign propagation leaked across the surface. Patches facing every axis, both
 * ways, with larger tilts as controls. */
static void tilted_patches(double **pv, size_t *pnv, uint32_t **pt, size_t *pnt)
{
    static const double tilt[] = { 1e-6, 1e-5, 6.6e-5, 2e-4, 1e-3 };
    const int nq = 8, nth = (int)(sizeof tilt / sizeof tilt[0]);
    size_t np = (size_t)nth * 6, vpp = (size_t)(nq + 1) * (nq + 1), tpp = 2 * (size_t)nq * nq;
    double *v = malloc(np * vpp * 3 * sizeof *v);
    uint32_t *f = malloc(np * tpp * 3 * sizeof *f);
    size_t nv = 0, nt = 0;
    for (int ti = 0; ti < nth; ti++)
        for (int a = 0; a < 3; a++)
            for (int side = 0; side < 2; side++) {
                int b = (a + 1) % 3, c = (a + 2) % 3;
                uint32_t v0 = (uint32_t)nv;
                for (int j = 0; j <= nq; j++)
                    for (int k = 0; k <= nq; k++) {
                        double *x = v + 3 * nv++;
                        /* Tangential coordinates away from 0, so the tilted interval of the
                         * normal coordinate does not contain the plane's offset. */
                        x[b] = 0.2 + 0.4 * j / nq + 1.5 * (double)(ti * 6 + a * 2 + side);
                        x[c] = 0.2 + 0.4 * k / nq;
                        x[a] = 0.3 + tilt[ti] * x[c];
                    }
                for (int j = 0; j < nq; j++)
                    for (int k = 0; k < nq; k++) {
                        uint32_t q00 = v0 + (uint32_t)(j * (nq + 1) + k), q10 = q00 + (uint32_t)(nq + 1);
                        uint32_t tri[2][3] = { { q00, q10, q00 + 1 }, { q10, q10 + 1, q00 + 1 } };
                        for (int h = 0; h < 2; h++) {
                            uint32_t *o = f + 3 * nt++;
                            o[0] = tri[h][0];
                            o[1] = side ? tri[h][2] : tri[h][1];
                            o[2] = side ? tri[h][1] : tri[h][2];
                        }
                    }
            }
    *pv = v;
    *pnv = nv;
    *pt = f;
    *pnt = nt;
}

/* Slots [*s, *e) below node i. */
static void node_slots(const sdc_bvh *bvh, uint32_t i, uint32_t *s, uint32_t *e)
{
    const sdc_bvh_node *n = &bvh->nodes[i];
    if (n->count) {
        *s = n->first;
        *e = n->first + n->count;
        return;
    }
    uint32_t s1, e1;
    node_slots(bvh, n->first, s, e);
    node_slots(bvh, n->first + 1, &s1, &e1);
    if (s1 < *s) *s = s1;
    if (e1 > *e) *e = e1;
}

static void test_bvh_tilted_flat_nodes(void)
{
    double *v;
    uint32_t *f;
    size_t nv, nt;
    tilted_patches(&v, &nv, &f, &nt);
    sdc_bvh bvh;
    CHECK(sdc_bvh_build(&bvh, v, nv, f, nt, NULL, NULL) == SDC_OK);
    /* Every query box bounds its vertices, projected as the query projects (float rows
     * widened to double): lo <= x <= hi exactly. */
    size_t outside = 0, tilted_unit_diag = 0;
    for (uint32_t i = 0; i < bvh.n_nodes; i++) {
        const sdc_bvh_qnode *q = &bvh.qnodes[i];
        uint32_t s, e;
        node_slots(&bvh, i, &s, &e);
        if (q->axis[0] == 1 && q->axis[4] == 1 && q->axis[8] == 1 && (q->axis[2] != 0 || q->axis[6] != 0))
            tilted_unit_diag++;
        for (uint32_t t = s; t < e; t++)
            for (int k = 0; k < 3; k++) {
                const double *x = bvh.tri_verts + 9 * (size_t)t + 3 * k;
                for (int r = 0; r < 3; r++) {
                    const float *ax = q->axis + 3 * r;
                    double y = (double)ax[0] * x[0] + (double)ax[1] * x[1] + (double)ax[2] * x[2];
                    if (y < (double)q->lo[r] || y > (double)q->hi[r]) {
                        if (outside++ < 5)
                            fprintf(stderr, "node %u row %d: %.17g outside [%.17g, %.17g]\n", i, r, y,
                                    (double)q->lo[r], (double)q->hi[r]);
                    }
                }
            }
    }
    CHECKF(outside == 0, "%zu vertex projections outside their node's box", outside);
    /* The case above must actually occur (else this test tests nothing). */
    CHECKF(tilted_unit_diag > 0, "no tilted frame with a unit diagonal");
    /* Nearest triangle, binary and 4-wide (both kernels), against brute force, at points up to
     * 0.02 off the patches on both sides. */
    uint64_t rs = 99;
    size_t bad = 0, bad4 = 0;
    sdc__bvh4 t4[2];
    CHECK(sdc__bvh4_build(&t4[0], &bvh, 0) == SDC_OK);
    CHECK(sdc__bvh4_build(&t4[1], &bvh, 1) == SDC_OK);
    for (int q = 0; q < 6000; q++) {
        size_t t0 = fixture_splitmix64(&rs) % nt;
        const double *a = v + 3 * f[3 * t0], *b = v + 3 * f[3 * t0 + 1], *c = v + 3 * f[3 * t0 + 2];
        double u = fixture_unit(&rs), w = fixture_unit(&rs) * (1 - u), p[3];
        double nrm[3] = { (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1]),
                          (b[2] - a[2]) * (c[0] - a[0]) - (b[0] - a[0]) * (c[2] - a[2]),
                          (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) };
        double ln = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        double off = rng_range(&rs, -0.02, 0.02);
        for (int i = 0; i < 3; i++)
            p[i] = a[i] + u * (b[i] - a[i]) + w * (c[i] - a[i]) + off * nrm[i] / ln;
        double bd2;
        size_t bt;
        brute_nearest(v, f, nt, p, &bd2, &bt);
        sdc_bvh_hit h;
        if (!sdc_bvh_nearest(&bvh, p, INFINITY, SDC_BVH_NO_HINT, &h) || h.closest.dist2 != bd2) {
            if (bad++ < 5) fprintf(stderr, "bvh: %.17g brute %.17g\n", sqrt(h.closest.dist2), sqrt(bd2));
        }
        for (int k = 0; k < 2; k++) {
            uint32_t slot;
            double d2;
            sdc__bvh4_nearest(&t4[k], p, SDC_BVH_NO_HINT, &slot, &d2);
            if (d2 != bd2) {
                if (bad4++ < 5) fprintf(stderr, "bvh4 simd %d: %.17g brute %.17g\n", t4[k].simd, sqrt(d2), sqrt(bd2));
            }
        }
    }
    CHECKF(bad == 0, "%zu binary BVH distances differ from brute force", bad);
    CHECKF(bad4 == 0, "%zu 4-wide BVH distances differ from brute force", bad4);
    sdc__bvh4_free(&t4[0]);
    sdc__bvh4_free(&t4[1]);
    sdc_bvh_free(&bvh);
    free(v);
    free(f);
}

static void test_bvh_many_threads(void)
{
    uint64_t s = 5;
    size_t nt = 2000, nq = 5000;
    double *v;
    uint32_t *f;
    random_soup(&s, nt, &v, &f);
    sdc_bvh bvh;
    CHECK(sdc_bvh_build(&bvh, v, 3 * nt, f, nt, NULL, NULL) == SDC_OK);
    double *q = malloc(nq * 3 * sizeof *q);
    for (size_t i = 0; i < 3 * nq; i++) q[i] = rng_range(&s, -1.5, 1.5);
    double *d1 = malloc(nq * sizeof *d1), *d2 = malloc(nq * sizeof *d2);
    double *c1 = malloc(nq * 3 * sizeof *c1), *c2 = malloc(nq * 3 * sizeof *c2);
    size_t *t1 = malloc(nq * sizeof *t1), *t2 = malloc(nq * sizeof *t2);
    CHECK(sdc_bvh_nearest_many(&bvh, q, nq, INFINITY, 1, d1, t1, c1) == SDC_OK);
    CHECK(sdc_bvh_nearest_many(&bvh, q, nq, INFINITY, 2, d2, t2, c2) == SDC_OK);
    CHECK(memcmp(d1, d2, nq * sizeof *d1) == 0 && memcmp(t1, t2, nq * sizeof *t1) == 0 &&
          memcmp(c1, c2, nq * 3 * sizeof *c1) == 0);
    int bad = 0;
    for (size_t i = 0; i < nq; i += 7) {
        double bd2;
        size_t bt;
        brute_nearest(v, f, nt, q + 3 * i, &bd2, &bt);
        if (bd2 != d1[i] || bt != t1[i]) bad++;
    }
    CHECK(bad == 0);
    /* Cutoff: nothing within 0 of a far point. */
    double far[3] = { 10, 10, 10 };
    CHECK(sdc_bvh_nearest_many(&bvh, far, 1, 1.0, 1, d1, t1, c1) == SDC_OK);
    CHECK(isinf(d1[0]) && t1[0] == SIZE_MAX && isnan(c1[0]));
    CHECK(sdc_bvh_nearest_many(&bvh, NULL, 1, 1.0, 1, d1, t1, c1) == SDC_ERR_INVALID);
    sdc_bvh_free(&bvh);
    free(q); free(d1); free(d2); free(c1); free(c2); free(t1); free(t2); free(v); free(f);
}

static void test_bvh_winding(void)
{
    double *v;
    uint32_t *f;
    size_t nv, nt;
    double ctr[3] = { 0.02, 0.01, -0.03 };
    fixture_icosphere(4, 0.4, ctr, &v, &nv, &f, &nt); /* 5120 triangles */
    sdc_bvh bvh;
    CHECK(sdc_bvh_build(&bvh, v, nv, f, nt, NULL, NULL) == SDC_OK);
    CHECK(sdc_bvh_prepare_winding(&bvh) == SDC_OK);
    CHECK(sdc_bvh_prepare_winding(&bvh) == SDC_OK);
    uint64_t s = 3;
    double maxerr_fast = 0, maxerr_exact = 0;
    int wrong = 0;
    for (int it = 0; it < 3000; it++) {
        double p[3];
        for (int i = 0; i < 3; i++) p[i] = ctr[i] + rng_range(&s, -1, 1);
        if (it % 3 == 0) { /* near the surface */
            double l = sqrt(d2pt(p, ctr)), r = 0.4 * (1 + rng_range(&s, -0.05, 0.05));
            for (int i = 0; i < 3; i++) p[i] = ctr[i] + (p[i] - ctr[i]) * r / l;
        }
        double ex = 0;
        for (size_t t = 0; t < nt; t++)
            ex += sdc_tri_solid_angle(p, v + 3 * f[3 * t], v + 3 * f[3 * t + 1], v + 3 * f[3 * t + 2]);
        ex /= 4 * PI;
        double w = sdc_bvh_winding(&bvh, p, 2), we = sdc_bvh_winding(&bvh, p, INFINITY);
        if (fabs(w - ex) > maxerr_fast) maxerr_fast = fabs(w - ex);
        if (fabs(we - ex) > maxerr_exact) maxerr_exact = fabs(we - ex);
        if ((w >= 0.5) != (ex >= 0.5)) wrong++;
    }
    CHECKF(maxerr_fast < 1e-2, "fast winding error %g", maxerr_fast);
    CHECKF(maxerr_exact < 1e-10, "exact winding error %g", maxerr_exact);
    CHECK(wrong == 0);
    /* Every order of the expansion of a closed surface vanishes outside (divergence theorem). */
    double pf[3] = { 4.3, -3.7, 2.9 }; /* the root's expansion: exact for a closed mesh */
    double ex = 0;
    for (size_t t = 0; t < nt; t++)
        ex += sdc_tri_solid_angle(pf, v + 3 * f[3 * t], v + 3 * f[3 * t + 1], v + 3 * f[3 * t + 2]);
    CHECKF(fabs(sdc_bvh_winding(&bvh, pf, 2) - ex / (4 * PI)) < 1e-6, "far %g exact %g", sdc_bvh_winding(&bvh, pf, 2), ex / (4 * PI));
    sdc_bvh_free(&bvh);
    free(v);
    free(f);
}

/* A single open triangle far away: the winding number is its solid angle / 4pi, which tests
 * the expansion of a node with net area vector against the exact value. */
static void test_winding_expansion_order(void)
{
    uint64_t s = 11;
    size_t nt = 400;
    double *v;
    uint32_t *f;
    random_soup(&s, nt, &v, &f);
    sdc_bvh bvh;
    CHECK(sdc_bvh_build(&bvh, v, 3 * nt, f, nt, NULL, NULL) == SDC_OK);
    CHECK(sdc_bvh_prepare_winding(&bvh) == SDC_OK);
    /* Error should fall roughly as (size / distance)^4 for a second-order expansion. */
    double e1 = 0, e2 = 0;
    for (int it = 0; it < 50; it++) {
        double dir[3], l = 0;
        for (int i = 0; i < 3; i++) { dir[i] = rng_range(&s, -1, 1); l += dir[i] * dir[i]; }
        l = sqrt(l);
        double p1[3], p2[3];
        for (int i = 0; i < 3; i++) { p1[i] = 8 * dir[i] / l; p2[i] = 16 * dir[i] / l; }
        double x1 = sdc_bvh_winding(&bvh, p1, INFINITY), x2 = sdc_bvh_winding(&bvh, p2, INFINITY);
        double a1 = sdc_bvh_winding(&bvh, p1, 2), a2 = sdc_bvh_winding(&bvh, p2, 2);
        e1 += fabs(a1 - x1);
        e2 += fabs(a2 - x2);
    }
    /* Doubling the distance divides the far-field error by about 2^5 (the dipole field decays
     * as r^-2 and the first neglected term has two more powers). Allow slack. */
    CHECKF(e2 < e1 / 12, "e1 %g e2 %g", e1, e2);
    sdc_bvh_free(&bvh);
    free(v);
    free(f);
}

static void test_bvh_bad_input(void)
{
    double v[9] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
    uint32_t f[3] = { 0, 1, 2 }, fb[3] = { 0, 1, 3 };
    sdc_bvh bvh;
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_bvh_build(&bvh, v, 3, f, 0, NULL, &d) == SDC_ERR_INVALID);
    CHECK(sdc_bvh_build(&bvh, v, 3, fb, 1, NULL, &d) == SDC_ERR_FORMAT);
    CHECK(strstr(d.msg, "vertex 3") != NULL);
    v[4] = NAN;
    CHECK(sdc_bvh_build(&bvh, v, 3, f, 1, NULL, &d) == SDC_ERR_NUMERIC);
    CHECK(bvh.nodes == NULL);
    v[4] = 0;
    CHECK(sdc_bvh_build(&bvh, v, 3, f, 1, NULL, &d) == SDC_OK);
    sdc_bvh_hit h;
    double p[3] = { 0, 0, 1 };
    CHECK(sdc_bvh_nearest(&bvh, p, NAN, SDC_BVH_NO_HINT, &h) == 0);
    CHECK(sdc_bvh_nearest(&bvh, p, -1, SDC_BVH_NO_HINT, &h) == 0);
    CHECK(sdc_bvh_nearest(&bvh, p, 1, 12345, &h) == 1 && h.tri == 0); /* bad hint ignored */
    CHECK(isnan(sdc_bvh_winding(&bvh, p, 2))); /* not prepared */
    sdc_bvh_free(&bvh);
    sdc_bvh_free(&bvh);
    sdc_mesh m = { 0 };
    CHECK(sdc_bvh_build_mesh(&bvh, &m, 1, NULL, NULL, &d) == SDC_ERR_INVALID);
}

static void brute_nn(const double *pts, size_t n, const double *q, size_t *bi, double *bd)
{
    *bd = INFINITY;
    *bi = SIZE_MAX;
    for (size_t i = 0; i < n; i++) {
        double d = d2pt(pts + 3 * i, q);
        if (d < *bd) {
            *bd = d;
            *bi = i;
        }
    }
}

static void test_kdtree_brute(void)
{
    uint64_t s = 99;
    const size_t sizes[] = { 1, 7, 9, 100, 5000 };
    int bad = 0;
    for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++) {
        size_t n = sizes[si];
        double *pts = malloc(n * 3 * sizeof *pts);
        for (size_t i = 0; i < n; i++) {
            for (int a = 0; a < 3; a++) pts[3 * i + a] = rng_range(&s, -1, 1);
            if (i % 5 == 1) memcpy(pts + 3 * i, pts + 3 * (i - 1), 3 * sizeof *pts); /* duplicates */
            if (i % 11 == 3) pts[3 * i + 2] = 0.25;                                   /* coplanar */
        }
        sdc_kdtree t;
        CHECK(sdc_kdtree_build(&t, pts, n) == SDC_OK);
        size_t nq = 2000;
        double *q = malloc(nq * 3 * sizeof *q);
        for (size_t i = 0; i < nq; i++) {
            if (i % 4 == 0) memcpy(q + 3 * i, pts + 3 * (fixture_splitmix64(&s) % n), 3 * sizeof *q); /* exact hits */
            else for (int a = 0; a < 3; a++) q[3 * i + a] = rng_range(&s, -1.3, 1.3);
        }
        size_t *i1 = malloc(nq * sizeof *i1), *i2 = malloc(nq * sizeof *i2);
        double *d1 = malloc(nq * sizeof *d1), *d2 = malloc(nq * sizeof *d2);
        CHECK(sdc_kdtree_nearest_many(&t, q, nq, INFINITY, 1, i1, d1) == SDC_OK);
        CHECK(sdc_kdtree_nearest_many(&t, q, nq, INFINITY, 2, i2, d2) == SDC_OK);
        CHECK(memcmp(i1, i2, nq * sizeof *i1) == 0 && memcmp(d1, d2, nq * sizeof *d1) == 0);
        for (size_t i = 0; i < nq; i++) {
            size_t bi;
            double bd;
            brute_nn(pts, n, q + 3 * i, &bi, &bd);
            if (bi != i1[i] || bd != d1[i]) {
                if (bad++ < 5) fprintf(stderr, "n %zu q %zu: kd %zu %g brute %zu %g\n", n, i, i1[i], d1[i], bi, bd);
            }
            /* Cutoff just below the distance finds nothing; at it, the same point. */
            if (bd > 0) {
                size_t k;
                double dd;
                if (sdc_kdtree_nearest(&t, q + 3 * i, sqrt(bd) * (1 - 1e-9), &k, &dd)) bad++;
                if (!sdc_kdtree_nearest(&t, q + 3 * i, sqrt(bd) * (1 + 1e-12), &k, &dd) || k != bi) bad++;
            }
        }
        sdc_kdtree_free(&t);
        free(pts); free(q); free(i1); free(i2); free(d1); free(d2);
    }
    CHECKF(bad == 0, "%d mismatches", bad);
    sdc_kdtree t;
    double p[3] = { 0, NAN, 0 };
    CHECK(sdc_kdtree_build(&t, p, 0) == SDC_ERR_INVALID);
    CHECK(sdc_kdtree_build(&t, p, 1) == SDC_ERR_NUMERIC);
    CHECK(t.nodes == NULL);
    sdc_kdtree_free(&t);
}

int main(void)
{
    RUN(test_closest_point_features);
    RUN(test_closest_point_random);
    RUN(test_solid_angle);
    RUN(test_bvh_nearest_brute);
    RUN(test_tri4_filter);
    RUN(test_bvh4_nearest_brute);
    RUN(test_bvh_tilted_flat_nodes);
    RUN(test_bvh_many_threads);
    RUN(test_bvh_winding);
    RUN(test_winding_expansion_order);
    RUN(test_bvh_bad_input);
    RUN(test_kdtree_brute);
    return check_report();
}
