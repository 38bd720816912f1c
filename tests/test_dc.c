/* Dual Contouring: the QEF solver, vertex accuracy on smooth and sharp shapes, clamping,
 * degenerate QEFs and their fallback, exact zeros, world coordinates, thread determinism. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "core/qef.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng_state = 0x243F6A8885A308D3ull;
static double rnd(void) { return fixture_unit(&rng_state); } /* uniform [0,1) */

static double tri_area2(const sdc_mesh *m, size_t t) /* squared doubled area */
{
    const float *a = m->verts + 3 * m->tris[3 * t], *b = m->verts + 3 * m->tris[3 * t + 1],
                *c = m->verts + 3 * m->tris[3 * t + 2];
    double e1[3], e2[3];
    for (int x = 0; x < 3; x++) {
        e1[x] = (double)b[x] - a[x];
        e2[x] = (double)c[x] - a[x];
    }
    double n[3] = { e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                    e1[0] * e2[1] - e1[1] * e2[0] };
    return n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
}

static int cmp_u32x3(const void *pa, const void *pb)
{
    const uint32_t *a = pa, *b = pb;
    for (int i = 0; i < 3; i++)
        if (a[i] != b[i]) return a[i] < b[i] ? -1 : 1;
    return 0;
}

/* Triangles with the same vertex set as another one (either orientation). */
static size_t duplicate_triangles(const sdc_mesh *m)
{
    uint32_t *t = malloc((m->nt + 1) * 3 * sizeof *t);
    for (size_t i = 0; i < m->nt; i++) {
        uint32_t a = m->tris[3 * i], b = m->tris[3 * i + 1], c = m->tris[3 * i + 2], x;
        if (a > b) x = a, a = b, b = x;
        if (b > c) x = b, b = c, c = x;
        if (a > b) x = a, a = b, b = x;
        t[3 * i] = a, t[3 * i + 1] = b, t[3 * i + 2] = c;
    }
    qsort(t, m->nt, 3 * sizeof *t, cmp_u32x3);
    size_t dup = 0;
    for (size_t i = 1; i < m->nt; i++) dup += cmp_u32x3(t + 3 * i - 3, t + 3 * i) == 0;
    free(t);
    return dup;
}

static void check_closed(const sdc_mesh *m, long long chi, const char *what)
{
    sdc_mesh_topology t;
    CHECK(sdc_mesh_topology_compute(m, &t) == SDC_OK);
    CHECKF(t.boundary_edges == 0 && t.misoriented_edges == 0 && t.nonmanifold_edges == 0 &&
               t.degenerate_triangles == 0 && t.euler == chi,
           "%s: boundary %zu misoriented %zu nonmanifold %zu degenerate %zu euler %lld", what,
           t.boundary_edges, t.misoriented_edges, t.nonmanifold_edges, t.degenerate_triangles,
           t.euler);
    CHECKF(fixture_signed_volume(m) > 0, "%s: volume %g", what, fixture_signed_volume(m));
}

static sdc_grid shape_grid(sdc_shape s, size_t n, const double *centre)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, n, n, n) == SDC_OK);
    CHECK(sdc_grid_fill_shape(&g, s, centre) == SDC_OK);
    return g;
}

/* ---- the QEF solver ---- */
static void test_sym3_eigen(void)
{
    double worst = 0.0;
    for (int trial = 0; trial < 500; trial++) {
        double a[6];
        for (int i = 0; i < 6; i++) a[i] = 2 * rnd() - 1;
        if (trial % 5 == 0) a[1] = a[2] = a[4] = 0;           /* already diagonal */
        if (trial % 7 == 0) a[0] = a[3], a[2] = a[4] = 0;      /* repeated eigenvalue */
        double w[3], v[9];
        sdc__sym3_eigen(a, w, v);
        const int idx[3][3] = { { 0, 1, 2 }, { 1, 3, 4 }, { 2, 4, 5 } };
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                double rec = 0, dot = 0;
                for (int e = 0; e < 3; e++) {
                    rec += v[r * 3 + e] * w[e] * v[c * 3 + e];
                    dot += v[e * 3 + r] * v[e * 3 + c];
                }
                worst = fmax(worst, fabs(rec - a[idx[r][c]]));
                worst = fmax(worst, fabs(dot - (r == c)));
            }
    }
    CHECKF(worst < 1e-13, "worst reconstruction/orthogonality error %g", worst);
}

static void test_qef_solve(void)
{
    /* Three planes through P: the corner P, whatever the sample positions on the planes. */
    const double P[3] = { 0.3, -0.2, 0.7 };
    sdc__qef q;
    memset(&q, 0, sizeof q);
    const double n1[3] = { 1, 0, 0 }, n2[3] = { 0, 0.6, 0.8 }, n3[3] = { 0, 0, -1 };
    double p1[3] = { P[0], 1.0, 2.0 }, p2[3] = { 5.0, P[1] + 0.8, P[2] - 0.6 };
    double p3[3] = { -1.0, 0.25, P[2] };
    sdc__qef_add(&q, p1, n1);
    sdc__qef_add(&q, p2, n2);
    sdc__qef_add(&q, p3, n3);
    double x[3];
    CHECK(sdc__qef_solve(&q, 0.1, x) == 0);
    for (int a = 0; a < 3; a++) CHECK(fabs(x[a] - P[a]) < 1e-12);
    /* Two planes (rank 2): the point of their line nearest the mass point. */
    memset(&q, 0, sizeof q);
    double s1[3] = { 0.5, 0.1, 0.0 }, s2[3] = { 0.2, 0.5, 0.9 };
    const double ex[3] = { 1, 0, 0 }, ey[3] = { 0, 1, 0 };
    sdc__qef_add(&q, s1, ex); /* plane x = 0.5 */
    sdc__qef_add(&q, s2, ey); /* plane y = 0.5 */
    CHECK(sdc__qef_solve(&q, 0.1, x) == 0);
    CHECK(fabs(x[0] - 0.5) < 1e-12 && fabs(x[1] - 0.5) < 1e-12 && fabs(x[2] - 0.45) < 1e-12);
    /* A weak third direction is dropped by the cutoff, kept below it. */
    const double tilt[3] = { 0, 0, 1 };
    double s3[3] = { 0.5, 0.5, 0.8 };
    sdc__qef q2 = q;
    for (int a = 0; a < 6; a++) q2.ata[a] *= 20; /* the two planes 20 times each */
    for (int a = 0; a < 3; a++) q2.atb[a] *= 20;
    sdc__qef_add(&q2, s3, tilt);
    CHECK(sdc__qef_solve(&q2, 0.1, x) == 0); /* 1/20 < 0.1: dropped, z from the mass point */
    CHECK(fabs(x[2] - (0.9 + 0.8) / 3) < 1e-12);
    CHECK(sdc__qef_solve(&q2, 0.01, x) == 0); /* kept: z = 0.8 */
    CHECK(fabs(x[2] - 0.8) < 1e-12);
    /* Zero normals: every eigenvalue is 0, fall back to the mass point. */
    memset(&q, 0, sizeof q);
    const double zero[3] = { 0, 0, 0 };
    sdc__qef_add(&q, s1, zero);
    sdc__qef_add(&q, s2, zero);
    CHECK(sdc__qef_solve(&q, 0.1, x) == 1);
    CHECK(fabs(x[0] - 0.35) < 1e-15 && fabs(x[1] - 0.3) < 1e-15 && fabs(x[2] - 0.45) < 1e-15);
    /* Non-finite statistics: fallback. */
    q.ata[0] = NAN;
    CHECK(sdc__qef_solve(&q, 0.1, x) == 1);
}

/* ---- DC meshes ---- */
static void test_bad_args(void)
{
    sdc_grid g = shape_grid(SDC_SHAPE_SPHERE, 10, NULL);
    sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
    sdc_mesh m = { 0 };
    sdc_dc_stats s;
    CHECK(sdc_dc_extract(NULL, &o, &m, &s) == SDC_ERR_INVALID && s.cells == 0);
    CHECK(sdc_dc_extract(&g, &o, NULL, &s) == SDC_ERR_INVALID);
    o.level = NAN;
    CHECK(sdc_dc_extract(&g, &o, &m, NULL) == SDC_ERR_INVALID && m.nt == 0);
    o.level = 0;
    CHECK(sdc_dc_extract(&g, NULL, &m, &s) == SDC_OK && s.cells > 0 && m.nv == s.cells);
    CHECK(sdc_dc_extract(&g, &o, &m, &s) == SDC_OK); /* out is replaced, not leaked */
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK);
    float *v = malloc(d.ncells * 3 * sizeof *v);
    CHECK(sdc_dc_solve(&g, &d, &o, v, &s) == SDC_OK);
    CHECK(sdc_dc_solve(&g, &d, NULL, v, &s) == SDC_ERR_INVALID);
    CHECK(sdc_dc_solve(&g, &d, &o, NULL, &s) == SDC_ERR_INVALID);
    CHECK(sdc_dc_solve(NULL, &d, &o, v, &s) == SDC_ERR_INVALID);
    o.level = 0.01f; /* d was built at 0 */
    CHECK(sdc_dc_solve(&g, &d, &o, v, &s) == SDC_ERR_INVALID);
    CHECK(sdc_dc_mass_points(&g, &d, &o, v, &s) == SDC_ERR_INVALID);
    o.level = 0;
    sdc_grid h = shape_grid(SDC_SHAPE_SPHERE, 11, NULL);
    CHECK(sdc_dc_solve(&h, &d, &o, v, &s) == SDC_ERR_INVALID); /* other dims */
    sdc_grid_free(&h);
    /* Nodes beyond the float32 range would give infinite vertices (issue 16). */
    sdc_grid far = g;
    far.spacing[1] = 1e308;
    CHECK(sdc_dc_extract(&far, &o, &m, &s) == SDC_ERR_RANGE && m.nv == 0 && m.verts == NULL);
    CHECK(sdc_dc_solve(&far, &d, &o, v, &s) == SDC_ERR_RANGE);
    far.spacing[1] = g.spacing[1], far.origin[2] = -1e39;
    CHECK(sdc_dc_mass_points(&far, &d, &o, v, &s) == SDC_ERR_RANGE);
    far.origin[2] = NAN;
    CHECK(sdc_dc_solve(&far, &d, &o, v, &s) == SDC_ERR_INVALID);
    g.values[5] = NAN;
    CHECK(sdc_dc_extract(&g, &o, &m, &s) == SDC_ERR_NUMERIC && m.nv == 0 && m.verts == NULL);
    free(v);
    sdc_dual_free(&d);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

/* Smooth shapes: closed, oriented, right Euler characteristic, vertices on the surface. */
static void test_smooth_accuracy(void)
{
    const double offs[][3] = { { 0, 0, 0 }, { 0.017, -0.009, 0.023 } };
    const size_t res[] = { 16, 24, 33, 64 };
    for (int shape = 0; shape < 2; shape++)
        for (size_t r = 0; r < 4; r++)
            for (int o = 0; o < 2; o++) {
                sdc_shape s = shape ? SDC_SHAPE_TORUS : SDC_SHAPE_SPHERE;
                size_t n = res[r];
                if (s == SDC_SHAPE_TORUS && n < 24) continue; /* minor radius < 3 cells */
                sdc_grid g = shape_grid(s, n, offs[o]);
                sdc_dc_options opt = { 0.0f, 0, 0.0, 2 };
                sdc_mesh m = { 0 };
                sdc_dc_stats st;
                CHECK(sdc_dc_extract(&g, &opt, &m, &st) == SDC_OK);
                char what[64];
                snprintf(what, sizeof what, "%s n=%zu o=%d", sdc_shape_name(s), n, o);
                check_closed(&m, s == SDC_SHAPE_SPHERE ? 2 : 0, what);
                CHECK(m.nt == 2 * st.quads && m.nv == st.cells && st.fallbacks == 0);
                if (s == SDC_SHAPE_SPHERE) CHECK(m.nt == 2 * m.nv - 4);
                double h = g.spacing[0], worst = 0, sum = 0;
                for (size_t v = 0; v < m.nv; v++) {
                    double p[3] = { m.verts[3 * v], m.verts[3 * v + 1], m.verts[3 * v + 2] };
                    double e = fabs(sdc_shape_eval(s, offs[o], p)) / h;
                    worst = fmax(worst, e);
                    sum += e;
                }
                /* The vertex is (about) the mass point projected on the mean tangent plane:
                 * off the surface by the sagitta r^2/2R of a half-cell chord, plus the error
                 * of the linear crossings. Bound: 0.4 / R, R the smallest curvature radius in
                 * cells (sphere 0.35, torus minor radius 0.12). */
                double rad = (s == SDC_SHAPE_SPHERE ? 0.35 : 0.12) / h;
                double lim = 0.4 / rad;
                printf("info: %s: worst |sdf| %.4f cells (bound %.4f), mean %.5f\n", what, worst,
                       lim, sum / m.nv);
                CHECKF(worst < lim, "%s: worst |sdf| %.4f cells, mean %.5f", what, worst,
                       sum / m.nv);
                if (s == SDC_SHAPE_SPHERE) {
                    const double pi = 3.14159265358979323846;
                    double vol = fixture_signed_volume(&m);
                    double ex = 4.0 / 3.0 * pi * 0.35 * 0.35 * 0.35;
                    CHECKF(fabs(vol / ex - 1) < (n < 30 ? 0.03 : 0.01), "%s: volume %g vs %g",
                           what, vol, ex);
                }
                sdc_mesh_free(&m);
                sdc_grid_free(&g);
            }
}

/* Distance from p to the nearest edge of the box [-h, h] (12 segments). */
static double box_edge_dist(const double p[3], const double half[3])
{
    double best = HUGE_VAL;
    for (int a = 0; a < 3; a++) /* edges along axis a */
        for (int sy = -1; sy <= 1; sy += 2)
            for (int sz = -1; sz <= 1; sz += 2) {
                int u = (a + 1) % 3, v = (a + 2) % 3;
                double du = p[u] - sy * half[u], dv = p[v] - sz * half[v];
                double t = fabs(p[a]) > half[a] ? fabs(p[a]) - half[a] : 0.0;
                best = fmin(best, sqrt(du * du + dv * dv + t * t));
            }
    return best;
}

/* Sharp features: on the box at 33^3, DC puts a vertex on every corner and keeps the vertices
 * of edge cells on the edges, far better than the mass point. */
static void test_box_sharp_features(void)
{
    const double half[3] = { 0.30, 0.25, 0.20 };
    const double offs[][3] = { { 0, 0, 0 }, { 0.0071, -0.0113, 0.0049 } };
    for (int o = 0; o < 2; o++) {
        sdc_grid g = shape_grid(SDC_SHAPE_BOX, 33, offs[o]);
        double h = g.spacing[0];
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK);
        float *dc = malloc(d.ncells * 3 * sizeof *dc), *mp = malloc(d.ncells * 3 * sizeof *mp);
        sdc_dc_options opt = { 0.0f, 0, 0.0, 2 };
        sdc_dc_stats st;
        CHECK(sdc_dc_solve(&g, &d, &opt, dc, &st) == SDC_OK && st.fallbacks == 0);
        CHECK(sdc_dc_mass_points(&g, &d, &opt, mp, &st) == SDC_OK && st.fallbacks == 0);
        double corner_dc = 0, corner_mp = 0, edge_dc = 0, edge_mp = 0, face_dc = 0, face_mp = 0;
        double edge_dc_sum = 0, edge_mp_sum = 0, face_dc_sum = 0, face_mp_sum = 0;
        for (int c = 0; c < 8; c++) {
            double P[3] = { (c & 4 ? 1 : -1) * half[0] + offs[o][0],
                            (c & 2 ? 1 : -1) * half[1] + offs[o][1],
                            (c & 1 ? 1 : -1) * half[2] + offs[o][2] };
            double bd = HUGE_VAL, bm = HUGE_VAL;
            for (size_t v = 0; v < d.ncells; v++) {
                double ed = 0, em = 0;
                for (int a = 0; a < 3; a++) {
                    ed += (dc[3 * v + a] - P[a]) * (dc[3 * v + a] - P[a]);
                    em += (mp[3 * v + a] - P[a]) * (mp[3 * v + a] - P[a]);
                }
                bd = fmin(bd, sqrt(ed));
                bm = fmin(bm, sqrt(em));
            }
            corner_dc = fmax(corner_dc, bd / h);
            corner_mp = fmax(corner_mp, bm / h);
        }
        /* Edge cells: cells the box's edge lines pass through (their closure contains an edge
         * point), away from the corners. */
        size_t nedge = 0;
        for (size_t v = 0; v < d.ncells; v++) {
            double lo[3], hi[3], mid[3], q[3], pd[3], pm[3];
            for (int a = 0; a < 3; a++) {
                lo[a] = g.origin[a] + h * d.cells[3 * v + a] - offs[o][a];
                hi[a] = lo[a] + h;
                mid[a] = 0.5 * (lo[a] + hi[a]);
                pd[a] = dc[3 * v + a] - offs[o][a];
                pm[a] = mp[3 * v + a] - offs[o][a];
                q[a] = pd[a];
            }
            double fd = fabs(sdc_shape_eval(SDC_SHAPE_BOX, NULL, q)) / h;
            double fm = fabs(sdc_shape_eval(SDC_SHAPE_BOX, NULL, pm)) / h;
            face_dc = fmax(face_dc, fd);
            face_mp = fmax(face_mp, fm);
            face_dc_sum += fd;
            face_mp_sum += fm;
            int on_edge = 0;
            for (int a = 0; a < 3; a++) {
                int u = (a + 1) % 3, w = (a + 2) % 3;
                int inu = 0, inw = 0;
                for (int s = -1; s <= 1; s += 2) {
                    inu |= lo[u] <= s * half[u] && s * half[u] <= hi[u];
                    inw |= lo[w] <= s * half[w] && s * half[w] <= hi[w];
                }
                if (inu && inw && fabs(mid[a]) < half[a] - 1.5 * h) on_edge = 1;
            }
            if (!on_edge) continue;
            nedge++;
            double ed = box_edge_dist(pd, half) / h, em = box_edge_dist(pm, half) / h;
            edge_dc = fmax(edge_dc, ed);
            edge_mp = fmax(edge_mp, em);
            edge_dc_sum += ed;
            edge_mp_sum += em;
        }
        double edge_dc_mean = edge_dc_sum / nedge, edge_mp_mean = edge_mp_sum / nedge;
        double face_dc_mean = face_dc_sum / d.ncells, face_mp_mean = face_mp_sum / d.ncells;
        printf("info: box 33^3 o=%d, in cells, dc vs mass point: corners max %.3f vs %.3f; "
               "edges (%zu cells) mean %.3f vs %.3f, max %.3f vs %.3f; |sdf| mean %.4f vs %.4f, "
               "max %.3f vs %.3f\n",
               o, corner_dc, corner_mp, nedge, edge_dc_mean, edge_mp_mean, edge_dc, edge_mp,
               face_dc_mean, face_mp_mean, face_dc, face_mp);
        CHECK(nedge > 100);
        /* Grid Hermite data are biased within a cell of a feature (the interior SDF is a max of
         * planes, so a linear crossing whose inside end is nearer another face is off, and
         * central differences straddle the medial axis): DC gains about 2x, not exactness. */
        CHECKF(corner_dc < 0.6 && corner_dc < 0.7 * corner_mp, "corners dc %g mp %g", corner_dc,
               corner_mp);
        CHECKF(edge_dc_mean < 0.35 && edge_dc_mean < 0.8 * edge_mp_mean, "edges dc %g mp %g",
               edge_dc_mean, edge_mp_mean);
        CHECKF(face_dc_mean < 0.8 * face_mp_mean && face_dc < 0.3, "|sdf| dc %g mp %g",
               face_dc_mean, face_mp_mean);
        sdc_mesh m = { 0 };
        CHECK(sdc_dual_to_mesh(&d, dc, &m) == SDC_OK);
        check_closed(&m, 2, "box");
        sdc_mesh_free(&m);
        free(dc);
        free(mp);
        sdc_dual_free(&d);
        sdc_grid_free(&g);
    }
}

/* clamp = 1 keeps every vertex in its cell; the count of cells that left is the same. */
static void test_clamp(void)
{
    const double off[3] = { 0.013, 0.007, -0.011 };
    size_t left_total = 0;
    for (int s = 0; s < SDC_SHAPE_COUNT; s++) {
        sdc_grid g = shape_grid((sdc_shape)s, 29, off);
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK);
        float *v0 = malloc(d.ncells * 3 * sizeof(float));
        float *v1 = malloc(d.ncells * 3 * sizeof(float));
        sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
        sdc_dc_stats s0, s1;
        CHECK(sdc_dc_solve(&g, &d, &o, v0, &s0) == SDC_OK);
        o.clamp = 1;
        CHECK(sdc_dc_solve(&g, &d, &o, v1, &s1) == SDC_OK);
        CHECK(s0.clamped == s1.clamped);
        size_t outside0 = 0, outside1 = 0, moved = 0;
        for (size_t c = 0; c < d.ncells; c++) {
            int out0 = 0, out1 = 0;
            for (int a = 0; a < 3; a++) {
                double lo = g.origin[a] + g.spacing[a] * d.cells[3 * c + a], hi = lo + g.spacing[a];
                double eps = 1e-6 * g.spacing[a];
                out0 |= v0[3 * c + a] < lo - eps || v0[3 * c + a] > hi + eps;
                out1 |= v1[3 * c + a] < lo - eps || v1[3 * c + a] > hi + eps;
                moved += v0[3 * c + a] != v1[3 * c + a];
            }
            outside0 += out0;
            outside1 += out1;
        }
        CHECK(outside1 == 0);
        CHECK(outside0 <= s0.clamped && (moved > 0) == (s0.clamped > 0));
        left_total += s0.clamped;
        printf("info: %s 29^3: %zu of %zu DC vertices leave their cell\n",
               sdc_shape_name((sdc_shape)s), s0.clamped, s0.cells);
        sdc_mesh m = { 0 };
        CHECK(sdc_dual_to_mesh(&d, v1, &m) == SDC_OK);
        sdc_mesh_topology t;
        CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
        CHECK(t.boundary_edges == 0 && t.misoriented_edges == 0);
        sdc_mesh_free(&m);
        free(v0);
        free(v1);
        sdc_dual_free(&d);
        sdc_grid_free(&g);
    }
    CHECK(left_total > 0); /* the clamp test actually clamped something */
}

/* A plane is a rank-1 QEF in every cell: the vertex is the mass point projected onto the plane,
 * so it lies on the plane; nothing falls back. */
static void test_plane(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 17, 19, 23) == SDC_OK);
    double n[3] = { 0.36, -0.48, 0.8 }; /* unit */
    for (size_t i = 0; i < g.nx; i++)
        for (size_t j = 0; j < g.ny; j++)
            for (size_t k = 0; k < g.nz; k++) {
                double p[3] = { g.origin[0] + g.spacing[0] * i, g.origin[1] + g.spacing[1] * j,
                                g.origin[2] + g.spacing[2] * k };
                g.values[sdc_grid_index(&g, i, j, k)] =
                    (float)(n[0] * p[0] + n[1] * p[1] + n[2] * p[2] - 0.0123);
            }
    sdc_dc_options o = { 0.0f, 0, 0.0, 2 };
    sdc_mesh m = { 0 };
    sdc_dc_stats st;
    CHECK(sdc_dc_extract(&g, &o, &m, &st) == SDC_OK);
    CHECK(st.cells > 100 && st.fallbacks == 0 && st.clamped == 0);
    double worst = 0;
    for (size_t v = 0; v < m.nv; v++) {
        const float *p = m.verts + 3 * v;
        worst = fmax(worst, fabs(n[0] * p[0] + n[1] * p[1] + n[2] * p[2] - 0.0123));
    }
    CHECKF(worst < 1e-5 * g.spacing[0], "worst plane distance %g", worst);
    sdc_mesh_topology t;
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
    CHECK(t.misoriented_edges == 0 && t.nonmanifold_edges == 0 && t.boundary_edges > 0);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

/* A checkerboard has zero central differences everywhere inside: every cell whose 8 corners
 * are interior nodes has only zero normals and falls back to its mass point; cells touching
 * the boundary get one-sided gradients. */
static void test_fallback(void)
{
    const size_t n = 9;
    sdc_grid g;
    CHECK(sdc_grid_init(&g, n, n, n) == SDC_OK);
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            for (size_t k = 0; k < n; k++)
                g.values[sdc_grid_index(&g, i, j, k)] = (i + j + k) % 2 ? 1.0f : -1.0f;
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0, 2, &d) == SDC_OK);
    CHECK(d.ncells == (n - 1) * (n - 1) * (n - 1));
    CHECK(d.nquads == 3 * (n - 1) * (n - 2) * (n - 2)); /* every interior edge */
    float *v = malloc(d.ncells * 3 * sizeof *v), *mp = malloc(d.ncells * 3 * sizeof *mp);
    sdc_dc_options o = { 0.0f, 0, 0.0, 2 };
    sdc_dc_stats st;
    CHECK(sdc_dc_solve(&g, &d, &o, v, &st) == SDC_OK);
    CHECK(sdc_dc_mass_points(&g, &d, &o, mp, NULL) == SDC_OK);
    CHECKF(st.fallbacks == (n - 3) * (n - 3) * (n - 3), "fallbacks %zu", st.fallbacks);
    size_t bad = 0;
    for (size_t c = 0; c < d.ncells; c++) {
        const uint32_t *p = d.cells + 3 * c;
        int interior = p[0] >= 1 && p[0] + 3 <= n && p[1] >= 1 && p[1] + 3 <= n && p[2] >= 1 &&
                       p[2] + 3 <= n;
        /* the mass point of 12 crossings at edge midpoints is the cell centre */
        if (interior && memcmp(v + 3 * c, mp + 3 * c, 3 * sizeof(float))) bad++;
        for (int a = 0; a < 3; a++)
            if (fabs(mp[3 * c + a] - (g.origin[a] + g.spacing[a] * (p[a] + 0.5))) > 1e-6) bad++;
    }
    CHECK(bad == 0);
    /* A cutoff above 1 drops every eigenvalue: all cells fall back. */
    o.cutoff = 1.5;
    CHECK(sdc_dc_solve(&g, &d, &o, v, &st) == SDC_OK && st.fallbacks == st.cells);
    free(v);
    free(mp);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

/* Exact zeros: a node on the level is outside. A box whose faces lie on grid planes (integer
 * SDF with whole faces of zeros) and a sphere with nodes snapped onto the surface give closed
 * meshes without degenerate, zero-area or duplicated triangles. */
static void test_exact_zeros(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 14, 14, 14) == SDC_OK);
    for (size_t i = 0; i < 14; i++)
        for (size_t j = 0; j < 14; j++)
            for (size_t k = 0; k < 14; k++) {
                double q[3] = { fabs(i - 6.0) - 4, fabs(j - 6.0) - 3, fabs(k - 6.0) - 2 }, m = q[0];
                m = fmax(m, fmax(q[1], q[2]));
                double o2 = 0;
                for (int a = 0; a < 3; a++) o2 += q[a] > 0 ? q[a] * q[a] : 0;
                g.values[sdc_grid_index(&g, i, j, k)] = (float)(m < 0 ? m : sqrt(o2));
            }
    sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
    sdc_mesh m = { 0 };
    sdc_dc_stats st;
    CHECK(sdc_dc_extract(&g, &o, &m, &st) == SDC_OK);
    check_closed(&m, 2, "integer box");
    CHECK(st.fallbacks == 0);
    size_t zero_area = 0;
    for (size_t t = 0; t < m.nt; t++) zero_area += !(tri_area2(&m, t) > 1e-12);
    CHECKF(zero_area == 0 && duplicate_triangles(&m) == 0, "zero area %zu", zero_area);
    /* Crossings sit on the zero nodes (t = 1): the box of half extents (4,3,2) nodes. */
    double worst = 0, h = g.spacing[0];
    const double half[3] = { 4, 3, 2 };
    for (size_t v = 0; v < m.nv; v++) {
        double p[3];
        for (int a = 0; a < 3; a++) p[a] = (m.verts[3 * v + a] - g.origin[a]) / h - 6.0;
        double q[3] = { fabs(p[0]) - half[0], fabs(p[1]) - half[1], fabs(p[2]) - half[2] };
        double mm = fmax(q[0], fmax(q[1], q[2]));
        worst = fmax(worst, fabs(mm));
    }
    CHECKF(worst < 1e-5, "vertex off the zero-node box by %g cells", worst);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);

    /* Sphere with every node within 0.2 cells of the surface snapped to exactly 0. */
    g = shape_grid(SDC_SHAPE_SPHERE, 31, NULL);
    size_t snapped = 0;
    for (size_t i = 0; i < 31 * 31 * 31; i++)
        if (fabs(g.values[i]) < 0.2 * g.spacing[0]) g.values[i] = 0, snapped++;
    CHECK(snapped > 50);
    CHECK(sdc_dc_extract(&g, &o, &m, &st) == SDC_OK);
    check_closed(&m, 2, "snapped sphere");
    zero_area = 0;
    for (size_t t = 0; t < m.nt; t++) zero_area += !(tri_area2(&m, t) > 1e-16);
    CHECKF(zero_area == 0 && duplicate_triangles(&m) == 0, "zero area %zu", zero_area);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

/* World coordinates: origin + spacing * index, anisotropic spacing included. */
static void test_world_coordinates(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 40, 30, 50) == SDC_OK);
    const double lo[3] = { 2.5, -3.0, 10.0 }, hi[3] = { 3.5, -1.8, 11.1 };
    CHECK(sdc_grid_set_bounds(&g, lo, hi) == SDC_OK);
    const double c[3] = { 3.0, -2.4, 10.55 };
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_SPHERE, c) == SDC_OK);
    sdc_dc_options o = { 0.0f, 0, 0.0, 2 };
    sdc_mesh m = { 0 };
    sdc_dc_stats st;
    CHECK(sdc_dc_extract(&g, &o, &m, &st) == SDC_OK);
    check_closed(&m, 2, "anisotropic sphere");
    double worst = 0;
    for (size_t v = 0; v < m.nv; v++) {
        double p[3] = { m.verts[3 * v], m.verts[3 * v + 1], m.verts[3 * v + 2] };
        worst = fmax(worst, fabs(sdc_shape_eval(SDC_SHAPE_SPHERE, c, p)));
    }
    /* The bound 0.4/R cells of test_smooth_accuracy, in the largest cells (1.2/29 along y,
     * where the radius 0.35 is 8.5 cells). */
    double hmax = 1.2 / 29;
    CHECKF(worst < 0.4 / (0.35 / hmax) * hmax, "worst |sdf| %g = %g cells", worst, worst / hmax);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

static void test_threads_identical(void)
{
    const double off[3] = { 0.0123, -0.0077, 0.0031 };
    for (int s = 0; s < SDC_SHAPE_COUNT; s++) {
        sdc_grid g;
        CHECK(sdc_grid_init(&g, 45, 38, 71) == SDC_OK);
        CHECK(sdc_grid_fill_shape(&g, (sdc_shape)s, off) == SDC_OK);
        sdc_mesh m[3] = { { 0 }, { 0 }, { 0 } };
        sdc_dc_stats st[3];
        const int threads[3] = { 1, 2, 5 };
        for (int t = 0; t < 3; t++) {
            sdc_dc_options o = { 0.0f, s & 1, 0.0, threads[t] };
            CHECK(sdc_dc_extract(&g, &o, &m[t], &st[t]) == SDC_OK);
        }
        for (int t = 1; t < 3; t++) {
            CHECK(m[t].nv == m[0].nv && m[t].nt == m[0].nt);
            CHECK(memcmp(m[t].verts, m[0].verts, m[0].nv * 3 * sizeof(float)) == 0);
            CHECK(memcmp(m[t].tris, m[0].tris, m[0].nt * 3 * sizeof(uint32_t)) == 0);
            CHECK(memcmp(&st[t], &st[0], sizeof st[0]) == 0);
        }
        for (int t = 0; t < 3; t++) sdc_mesh_free(&m[t]);
        sdc_grid_free(&g);
    }
}

/* CSG and box: closed and oriented; report non-manifold edges (NDC connectivity allows them). */
static void test_sharp_shapes_topology(void)
{
    const size_t res[] = { 16, 24, 33, 64 };
    const double off[3] = { 0.0093, 0.0041, -0.0137 };
    for (int s = SDC_SHAPE_BOX; s <= SDC_SHAPE_CSG; s++)
        for (size_t r = 0; r < 4; r++) {
            sdc_grid g = shape_grid((sdc_shape)s, res[r], off);
            sdc_dc_options o = { 0.0f, 0, 0.0, 2 };
            sdc_mesh m = { 0 };
            sdc_dc_stats st;
            CHECK(sdc_dc_extract(&g, &o, &m, &st) == SDC_OK);
            sdc_mesh_topology t;
            CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
            CHECKF(t.boundary_edges == 0 && t.misoriented_edges == 0, "%s n=%zu",
                   sdc_shape_name((sdc_shape)s), res[r]);
            CHECK(fixture_signed_volume(&m) > 0);
            if (t.nonmanifold_edges == 0)
                CHECKF(t.euler == (s == SDC_SHAPE_BOX ? 2 : 0), "%s n=%zu euler %lld",
                       sdc_shape_name((sdc_shape)s), res[r], t.euler);
            printf("info: %s n=%zu: %zu cells, %zu tris, %zu non-manifold edges, euler %lld, "
                   "%zu fallbacks, %zu left their cell\n",
                   sdc_shape_name((sdc_shape)s), res[r], st.cells, m.nt, t.nonmanifold_edges,
                   t.euler, st.fallbacks, st.clamped);
            sdc_mesh_free(&m);
            sdc_grid_free(&g);
        }
}

int main(void)
{
    RUN(test_sym3_eigen);
    RUN(test_qef_solve);
    RUN(test_bad_args);
    RUN(test_smooth_accuracy);
    RUN(test_box_sharp_features);
    RUN(test_clamp);
    RUN(test_plane);
    RUN(test_fallback);
    RUN(test_exact_zeros);
    RUN(test_world_coordinates);
    RUN(test_threads_identical);
    RUN(test_sharp_shapes_topology);
    return check_report();
}
