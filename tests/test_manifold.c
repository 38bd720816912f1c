/* Manifold dual connectivity (sdc/dual.h, docs/manifold.md): closed oriented 2-manifolds with
 * no non-manifold edge or vertex on random, noisy, analytic and real grids; bytes of the
 * per-cell connectivity where every cell has one patch; thread determinism; DC and SDC. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/sdcmesh.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng_state = 0x5DEECE66Dull;
static double rnd(void) { return fixture_unit(&rng_state); } /* uniform [0,1) */

/* Vertices whose triangles do not form one closed fan: the link edges (b, c) of the triangles
 * (v, b, c) around v must form a single cycle, each link vertex once as a tail and once as a
 * head. Counts only referenced vertices. */
static size_t nonmanifold_vertices(const sdc_mesh *m)
{
    size_t nv = m->nv, nt = m->nt, bad = 0;
    size_t *first = calloc(nv + 1, sizeof *first), *fill = malloc((nv + 1) * sizeof *fill);
    uint32_t *lk = malloc((3 * nt + 1) * 2 * sizeof *lk);
    for (size_t t = 0; t < 3 * nt; t++) first[m->tris[t] + 1]++;
    for (size_t v = 0; v < nv; v++) first[v + 1] += first[v];
    memcpy(fill, first, (nv + 1) * sizeof *fill);
    for (size_t t = 0; t < nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t v = m->tris[3 * t + k];
            size_t at = fill[v]++;
            lk[2 * at] = m->tris[3 * t + (k + 1) % 3];
            lk[2 * at + 1] = m->tris[3 * t + (k + 2) % 3];
        }
    for (size_t v = 0; v < nv; v++) {
        size_t a = first[v], n = first[v + 1] - a;
        if (n == 0) continue;
        int ok = n >= 3;
        /* each tail and each head distinct */
        for (size_t i = 0; ok && i < n; i++)
            for (size_t j = i + 1; j < n; j++)
                if (lk[2 * (a + i)] == lk[2 * (a + j)] || lk[2 * (a + i) + 1] == lk[2 * (a + j) + 1]) {
                    ok = 0;
                    break;
                }
        /* follow tail -> head from the first link edge: one cycle through all n */
        if (ok) {
            uint32_t start = lk[2 * a], cur = start;
            size_t steps = 0;
            do {
                size_t i = 0;
                while (i < n && lk[2 * (a + i)] != cur) i++;
                if (i == n) {
                    ok = 0;
                    break;
                }
                cur = lk[2 * (a + i) + 1];
                steps++;
            } while (cur != start && steps <= n);
            ok = ok && cur == start && steps == n;
        }
        bad += !ok;
    }
    free(first);
    free(fill);
    free(lk);
    return bad;
}

typedef struct counts {
    size_t boundary, nm_edges, nm_verts, misoriented, degenerate;
} counts;

static void mesh_counts(const sdc_mesh *m, counts *c, long long *euler)
{
    sdc_mesh_topology tp;
    CHECK(sdc_mesh_topology_compute(m, &tp) == SDC_OK);
    c->boundary += tp.boundary_edges;
    c->nm_edges += tp.nonmanifold_edges;
    c->misoriented += tp.misoriented_edges;
    c->degenerate += tp.degenerate_triangles;
    c->nm_verts += nonmanifold_vertices(m);
    if (euler) *euler = tp.euler;
}

static int closed_manifold(const counts *c)
{
    return c->boundary == 0 && c->nm_edges == 0 && c->nm_verts == 0 && c->misoriented == 0 &&
           c->degenerate == 0;
}

static int same_mesh(const sdc_mesh *a, const sdc_mesh *b)
{
    return a->nv == b->nv && a->nt == b->nt &&
           (a->nv == 0 || memcmp(a->verts, b->verts, a->nv * 3 * sizeof(float)) == 0) &&
           (a->nt == 0 || memcmp(a->tris, b->tris, a->nt * 3 * sizeof(uint32_t)) == 0);
}

static void grid_alloc(sdc_grid *g, size_t nx, size_t ny, size_t nz)
{
    memset(g, 0, sizeof *g);
    CHECK(sdc_grid_init(g, nx, ny, nz) == SDC_OK);
    fixture_cubic_bounds(g);
}

static int on_boundary(const sdc_grid *g, size_t i, size_t j, size_t k)
{
    return i == 0 || j == 0 || k == 0 || i + 1 == g->nx || j + 1 == g->ny || k + 1 == g->nz;
}

/* Random grid: values uniform in [-1,1] (quantised to 5 levels, exact zeros included, when
 * `quant`), boundary nodes positive so every surface is closed inside the grid. */
static void random_grid(sdc_grid *g, int quant)
{
    for (size_t i = 0; i < g->nx; i++)
        for (size_t j = 0; j < g->ny; j++)
            for (size_t k = 0; k < g->nz; k++) {
                double x = 2.0 * rnd() - 1.0;
                if (quant) x = floor(x * 2.0 + 0.5) / 2.0;
                if (on_boundary(g, i, j, k)) x = 0.05 + fabs(x);
                g->values[sdc_grid_index(g, i, j, k)] = (float)x;
            }
}

/* Noisy sphere of radius r cells about a random centre, Gaussian-ish noise of `sigma` cells. */
static void noisy_sphere(sdc_grid *g, double r, double sigma)
{
    double c[3];
    for (int a = 0; a < 3; a++) c[a] = 0.5 * (double)((a == 0 ? g->nx : a == 1 ? g->ny : g->nz) - 1) + rnd() - 0.5;
    for (size_t i = 0; i < g->nx; i++)
        for (size_t j = 0; j < g->ny; j++)
            for (size_t k = 0; k < g->nz; k++) {
                double dx = (double)i - c[0], dy = (double)j - c[1], dz = (double)k - c[2];
                double n = (rnd() + rnd() + rnd() - 1.5) * 2.0 * sigma;
                double x = sqrt(dx * dx + dy * dy + dz * dz) - r + n;
                if (on_boundary(g, i, j, k)) x = fabs(x) + 0.05;
                g->values[sdc_grid_index(g, i, j, k)] = (float)x;
            }
}

/* DC meshes of g with the per-cell and the manifold connectivity; counts each. */
static void dc_both(const sdc_grid *g, int threads, counts *before, counts *after,
                    sdc_mesh *mm, size_t *face_vertices)
{
    sdc_dc_options o = { 0.0f, 0, 0.0, threads };
    sdc_mesh m0 = { 0 };
    sdc_dual_manifold_stats ms;
    CHECK(sdc_dc_extract(g, &o, &m0, NULL) == SDC_OK);
    CHECK(sdc_dc_extract_manifold(g, &o, mm, NULL, &ms) == SDC_OK);
    if (before) mesh_counts(&m0, before, NULL);
    if (after) mesh_counts(mm, after, NULL);
    if (face_vertices) *face_vertices += ms.face_vertices;
    /* one patch everywhere and no face vertex: the same bytes */
    if (ms.patches == ms.cells && ms.face_vertices == 0) CHECK(same_mesh(&m0, mm));
    sdc_mesh_free(&m0);
}

static void test_random_grids(void)
{
    counts before = { 0 }, after = { 0 };
    size_t faces = 0, grids = 0, bad_grids = 0, multi_grids = 0;
    sdc_grid g;
    for (int it = 0; it < 8000; it++) {
        size_t nx = 4 + (size_t)(rnd() * 4), ny = 4 + (size_t)(rnd() * 4), nz = 4 + (size_t)(rnd() * 4);
        grid_alloc(&g, nx, ny, nz);
        random_grid(&g, it % 4 == 3);
        sdc_mesh mm = { 0 };
        counts a = { 0 };
        size_t f0 = faces;
        dc_both(&g, 1, &before, &a, &mm, &faces);
        if (!closed_manifold(&a) && bad_grids++ < 3)
            fprintf(stderr, "  random grid %d (%zux%zux%zu): %zu boundary, %zu nm edges, %zu nm "
                            "vertices, %zu misoriented, %zu degenerate\n", it, nx, ny, nz,
                    a.boundary, a.nm_edges, a.nm_verts, a.misoriented, a.degenerate);
        multi_grids += faces > f0;

        after.boundary += a.boundary, after.nm_edges += a.nm_edges, after.nm_verts += a.nm_verts;
        after.misoriented += a.misoriented, after.degenerate += a.degenerate;
        grids++;
        sdc_mesh_free(&mm);
        sdc_grid_free(&g);
    }
    fprintf(stderr, "  %zu random grids: per-cell connectivity %zu non-manifold edges, %zu "
                    "non-manifold vertices; manifold %zu / %zu (%zu face vertices in %zu grids)\n", grids, before.nm_edges, before.nm_verts, after.nm_edges,
            after.nm_verts, faces, multi_grids);
    CHECKF(closed_manifold(&after), "%zu grids not closed manifolds", bad_grids);
    CHECK(faces > 0); /* the face-vertex rule is exercised */
}

static void test_noisy_spheres(void)
{
    counts before = { 0 }, after = { 0 };
    sdc_grid g;
    for (int it = 0; it < 2000; it++) {
        size_t n = 6 + (size_t)(rnd() * 7);
        grid_alloc(&g, n, n, n);
        double r = 1.0 + rnd() * (0.5 * (double)n - 2.0);
        noisy_sphere(&g, r, 0.1 + rnd() * 0.8);
        sdc_mesh mm = { 0 };
        dc_both(&g, 1, &before, &after, &mm, NULL);
        sdc_mesh_free(&mm);
        sdc_grid_free(&g);
    }
    fprintf(stderr, "  2000 noisy spheres: per-cell %zu non-manifold edges, %zu vertices; "
                    "manifold %zu / %zu\n", before.nm_edges, before.nm_verts, after.nm_edges,
            after.nm_verts);
    CHECK(closed_manifold(&after));
}

/* Real grids (data/dataset/grids/64), if present. */
static const char *real_grids[] = {
    "blob-00008", "blob-00017", "csg-00153", "kicad-Package_DirectFET-DirectFET_ME",
    "sh3d-Scopia-scopia_wall-hanger_wall-hanger", /* 8 face vertices */
};

static int read_real(const char *name, sdc_grid *g)
{
    char path[256];
    snprintf(path, sizeof path, "data/dataset/grids/64/%s.npy", name);
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    fclose(f);
    memset(g, 0, sizeof *g);
    return sdc_grid_read(g, path, NULL) == SDC_OK;
}

/* 1 and 2 threads give the same bytes: DC on random grids (face vertices included), an
 * analytic and a real grid; SDC on a real and random grids. (Run last: after a 2-thread call an
 * idle OpenMP worker spins between the tiny single-threaded calls and slows them severalfold on
 * a loaded machine.) */
static void test_threads(void)
{
    size_t faces = 0;
    for (int it = 0; it < 200; it++) {
        sdc_grid g;
        grid_alloc(&g, 5 + (size_t)(it % 3), 6, 7 - (size_t)(it % 2));
        random_grid(&g, it % 4 == 3);
        sdc_mesh m1 = { 0 }, m2 = { 0 };
        sdc_dc_options o1 = { 0.0f, 0, 0.0, 1 }, o2 = { 0.0f, 0, 0.0, 2 };
        sdc_dual_manifold_stats ms;
        CHECK(sdc_dc_extract_manifold(&g, &o1, &m1, NULL, &ms) == SDC_OK);
        CHECK(sdc_dc_extract_manifold(&g, &o2, &m2, NULL, NULL) == SDC_OK);
        CHECK(same_mesh(&m1, &m2));
        faces += ms.face_vertices;
        sdc_mesh_free(&m1);
        sdc_mesh_free(&m2);
        sdc_grid_free(&g);
    }
    CHECK(faces > 0);
    for (int k = 0; k < 2; k++) {
        sdc_grid g;
        if (k == 0) {
            grid_alloc(&g, 48, 48, 48);
            CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_CSG, NULL) == SDC_OK);
        } else if (!read_real(real_grids[1], &g)) {
            continue;
        }
        sdc_mesh m1 = { 0 }, m2 = { 0 };
        sdc_dc_options o1 = { 0.0f, 0, 0.0, 1 }, o2 = { 0.0f, 0, 0.0, 2 };
        CHECK(sdc_dc_extract_manifold(&g, &o1, &m1, NULL, NULL) == SDC_OK);
        CHECK(sdc_dc_extract_manifold(&g, &o2, &m2, NULL, NULL) == SDC_OK);
        CHECK(same_mesh(&m1, &m2));
        sdc_mesh_free(&m1);
        sdc_mesh_free(&m2);
        sdc_grid_free(&g);
    }
    sdc_nn_model model = { 0 };
    if (sdc_nn_model_builtin(&model, "sdc-default", NULL) != SDC_OK) return;
    sdc_sdc_options o;
    sdc_sdc_options_default(&o);
    for (int it = 0; it < 6; it++) {
        sdc_grid g;
        if (it == 0) {
            if (!read_real(real_grids[1], &g)) continue;
        } else {
            grid_alloc(&g, 8, 8, 8);
            random_grid(&g, 0);
        }
        sdc_mesh a = { 0 }, b = { 0 };
        o.threads = 1;
        CHECK(sdc_sdc_extract_manifold(&g, &model, &o, &a, NULL, NULL) == SDC_OK);
        o.threads = 2;
        CHECK(sdc_sdc_extract_manifold(&g, &model, &o, &b, NULL, NULL) == SDC_OK);
        CHECK(same_mesh(&a, &b));
        sdc_mesh_free(&a);
        sdc_mesh_free(&b);
        sdc_grid_free(&g);
    }
    sdc_nn_model_free(&model);
}

/* Analytic shapes at several resolutions and centre offsets: closed manifolds with the right
 * Euler characteristic. */
static void test_analytic(void)
{
    const int res[] = { 16, 24, 33, 48, 64 };
    const long long euler[SDC_SHAPE_COUNT] = { 2, 0, 2, 0 };
    for (int s = 0; s < SDC_SHAPE_COUNT; s++)
        for (int r = 0; r < 5; r++)
            for (int off = 0; off < 2; off++) {
                if (s == SDC_SHAPE_TORUS && res[r] < 24) continue; /* minor radius < 2 cells */
                sdc_grid g;
                grid_alloc(&g, (size_t)res[r], (size_t)res[r], (size_t)res[r]);
                double c[3] = { 0.013 * off, -0.021 * off, 0.007 * off };
                CHECK(sdc_grid_fill_shape(&g, (sdc_shape)s, c) == SDC_OK);
                sdc_mesh m1 = { 0 };
                counts a = { 0 };
                long long e = 0;
                dc_both(&g, 1, NULL, NULL, &m1, NULL);
                mesh_counts(&m1, &a, &e);
                CHECKF(closed_manifold(&a) && e == euler[s], "%s %d off %d: euler %lld",
                       sdc_shape_name((sdc_shape)s), res[r], off, e);
                sdc_mesh_free(&m1);
                sdc_grid_free(&g);
            }
}

/* A thin rod along a face diagonal: the case that needs face vertices; closed, genus 0. */
static void test_face_vertices(void)
{
    sdc_grid g;
    grid_alloc(&g, 4, 4, 5);
    for (size_t t = 0; t < 4 * 4 * 5; t++) g.values[t] = 1.0f;
    /* inside nodes (1,1,2) and (2,2,2): diagonal corners of the z = 2 face between cells
     * (1,1,1) and (1,1,2), joined through the face (saddle inside) */
    g.values[sdc_grid_index(&g, 1, 1, 2)] = -1.0f;
    g.values[sdc_grid_index(&g, 2, 2, 2)] = -1.0f;
    g.values[sdc_grid_index(&g, 1, 2, 2)] = 0.5f;
    g.values[sdc_grid_index(&g, 2, 1, 2)] = 0.5f;
    sdc_dual_manifold m;
    CHECK(sdc_dual_manifold_build(&g, 0.0f, 1, &m) == SDC_OK);
    CHECK(m.nface == 2);
    sdc_mesh mm = { 0 }, m0 = { 0 };
    counts a = { 0 }, b = { 0 };
    long long e = 0;
    dc_both(&g, 1, NULL, NULL, &mm, NULL);
    mesh_counts(&mm, &a, &e);
    CHECK(closed_manifold(&a) && e == 2);
    sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
    CHECK(sdc_dc_extract(&g, &o, &m0, NULL) == SDC_OK);
    mesh_counts(&m0, &b, NULL);
    CHECK(b.nm_edges > 0); /* the per-cell connectivity is not manifold here */
    sdc_mesh_free(&mm);
    sdc_mesh_free(&m0);
    sdc_dual_manifold_free(&m);
    sdc_grid_free(&g);
}

static void test_real_grids(void)
{
    int seen = 0;
    for (size_t r = 0; r < sizeof real_grids / sizeof *real_grids; r++) {
        sdc_grid g;
        if (!read_real(real_grids[r], &g)) continue;
        seen++;
        counts before = { 0 }, after = { 0 };
        sdc_mesh mm = { 0 };
        dc_both(&g, 1, &before, &after, &mm, NULL);
        fprintf(stderr, "  %s: per-cell %zu nm edges, %zu nm vertices; manifold %zu / %zu\n",
                real_grids[r], before.nm_edges, before.nm_verts, after.nm_edges, after.nm_verts);
        CHECK(closed_manifold(&after));
        sdc_mesh_free(&mm);
        sdc_grid_free(&g);
    }
    if (!seen) fprintf(stderr, "  skipped: no grid of data/dataset/grids/64 found\n");
}

/* SDC with the built-in model: sphere bytes equal to sdc_sdc_extract; a real grid and random
 * ones closed manifolds, patch vertices strictly inside their cells. */
static void test_sdc(void)
{
    sdc_nn_model model = { 0 };
    if (sdc_nn_model_builtin(&model, "sdc-default", NULL) != SDC_OK) {
        fprintf(stderr, "  skipped: no built-in model\n");
        return;
    }
    sdc_grid g;
    grid_alloc(&g, 32, 32, 32);
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_SPHERE, NULL) == SDC_OK);
    sdc_sdc_options o;
    sdc_sdc_options_default(&o);
    sdc_mesh a = { 0 }, b = { 0 };
    sdc_dual_manifold_stats ms;
    CHECK(sdc_sdc_extract(&g, &model, &o, &a, NULL) == SDC_OK);
    CHECK(sdc_sdc_extract_manifold(&g, &model, &o, &b, NULL, &ms) == SDC_OK);
    CHECK(ms.patches == ms.cells && same_mesh(&a, &b));
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
    sdc_grid_free(&g);
    int real = read_real(real_grids[0], &g);
    for (int it = 0; it < 31; it++) {
        if (it == 0 && !real) continue;
        if (it > 0) {
            grid_alloc(&g, 8, 8, 8);
            random_grid(&g, 0);
        }
        o.threads = 1;
        CHECK(sdc_sdc_extract_manifold(&g, &model, &o, &a, NULL, &ms) == SDC_OK);
        counts c = { 0 };
        mesh_counts(&a, &c, NULL);
        CHECK(closed_manifold(&c));
        /* patch vertices strictly inside their cells */
        sdc_dual_manifold m;
        CHECK(sdc_dual_manifold_build(&g, 0.0f, 1, &m) == SDC_OK);
        CHECK(m.npatches == ms.patches && a.nv == sdc_dual_manifold_nverts(&m));
        size_t outside = 0;
        for (size_t p = 0; p < m.npatches && a.nv == sdc_dual_manifold_nverts(&m); p++)
            for (int ax = 0; ax < 3; ax++) {
                double lo = g.origin[ax] + g.spacing[ax] * m.dual.cells[3 * m.patch_cell[p] + ax];
                double x = a.verts[3 * p + ax];
                outside += !(x > lo && x < lo + g.spacing[ax]);
            }
        CHECK(outside == 0);
        sdc_dual_manifold_free(&m);
        sdc_mesh_free(&a);
        sdc_mesh_free(&b);
        sdc_grid_free(&g);
    }
    sdc_nn_model_free(&model);
}

/* The helper itself: two closed boxes sharing one corner (a bowtie vertex) give 1. */
static void test_helper(void)
{
    sdc_mesh a = { 0 }, b = { 0 };
    double lo0[3] = { 0, 0, 0 }, hi0[3] = { 1, 1, 1 }, lo1[3] = { 1, 1, 1 }, hi1[3] = { 2, 2, 2 };
    fixture_box_mesh(&a, lo0, hi0);
    fixture_box_mesh(&b, lo1, hi1);
    CHECK(nonmanifold_vertices(&a) == 0);
    /* b's vertex 0 (its lo corner) is a's vertex 7 (its hi corner) */
    sdc_mesh m = { 0 };
    CHECK(sdc_mesh_reserve(&m, a.nv + b.nv, a.nt + b.nt) == SDC_OK);
    memcpy(m.verts, a.verts, a.nv * 3 * sizeof(float));
    memcpy(m.verts + 3 * a.nv, b.verts, b.nv * 3 * sizeof(float));
    memcpy(m.tris, a.tris, a.nt * 3 * sizeof(uint32_t));
    for (size_t t = 0; t < 3 * b.nt; t++)
        m.tris[3 * a.nt + t] = b.tris[t] == 0 ? 7 : b.tris[t] + (uint32_t)a.nv;
    m.nv = a.nv + b.nv;
    m.nt = a.nt + b.nt;
    CHECK(nonmanifold_vertices(&m) == 1);
    sdc_mesh_free(&m);
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
}

/* DMC: the same connectivity as DC's manifold mesh (same triangles), a closed 2-manifold, every
 * patch vertex the mean of its crossings, hence inside its closed cell. */
static void test_dmc(void)
{
    counts c = { 0 };
    size_t outside = 0, diff_tris = 0;
    for (int it = 0; it < 500; it++) {
        sdc_grid g;
        grid_alloc(&g, 4 + (size_t)(rnd() * 4), 4 + (size_t)(rnd() * 4), 4 + (size_t)(rnd() * 4));
        random_grid(&g, it % 4 == 3);
        sdc_dc_options o = { 0.0f, 0, 0.0, 1 };
        sdc_mesh a = { 0 }, b = { 0 };
        sdc_dual_manifold_stats ms;
        CHECK(sdc_dmc_extract(&g, &o, &a, NULL, &ms) == SDC_OK);
        CHECK(sdc_dc_extract_manifold(&g, &o, &b, NULL, NULL) == SDC_OK);
        diff_tris += a.nt != b.nt || (a.nt && memcmp(a.tris, b.tris, a.nt * 3 * sizeof(uint32_t)));
        mesh_counts(&a, &c, NULL);
        sdc_dual_manifold m;
        CHECK(sdc_dual_manifold_build(&g, 0.0f, 1, &m) == SDC_OK);
        for (size_t p = 0; p < m.npatches && p < a.nv; p++) {
            const uint32_t *cell = m.dual.cells + 3 * (size_t)m.patch_cell[p];
            for (int ax = 0; ax < 3; ax++) {
                double lo = g.origin[ax] + g.spacing[ax] * (double)cell[ax];
                double x = a.verts[3 * p + ax];
                outside += x < lo - 1e-6 || x > lo + g.spacing[ax] + 1e-6;
            }
        }
        sdc_dual_manifold_free(&m);
        sdc_mesh_free(&a);
        sdc_mesh_free(&b);
        sdc_grid_free(&g);
    }
    CHECKF(closed_manifold(&c) && outside == 0 && diff_tris == 0,
           "dmc: %zu boundary, %zu nm edges, %zu nm vertices, %zu outside, %zu differ", c.boundary,
           c.nm_edges, c.nm_verts, outside, diff_tris);
}

static void test_bad_args(void)
{
    sdc_dual_manifold m;
    CHECK(sdc_dual_manifold_build(NULL, 0.0f, 1, &m) == SDC_ERR_INVALID);
    CHECK(sdc_dual_manifold_build(NULL, 0.0f, 1, NULL) == SDC_ERR_INVALID);
    sdc_dual_manifold_free(NULL);
    sdc_dual_manifold_free(&m);
    sdc_mesh out = { 0 };
    CHECK(sdc_dual_manifold_to_mesh(NULL, NULL, &out) == SDC_ERR_INVALID);
    CHECK(sdc_dc_extract_manifold(NULL, NULL, &out, NULL, NULL) == SDC_ERR_INVALID);
    sdc_grid g;
    grid_alloc(&g, 3, 3, 3);
    for (size_t t = 0; t < 27; t++) g.values[t] = 1.0f;
    g.values[13] = NAN;
    CHECK(sdc_dual_manifold_build(&g, 0.0f, 1, &m) == SDC_ERR_NUMERIC);
    sdc_grid_free(&g);
}

int main(void)
{
    RUN(test_helper);
    RUN(test_bad_args);
    RUN(test_face_vertices);
    RUN(test_random_grids);
    RUN(test_noisy_spheres);
    RUN(test_analytic);
    RUN(test_real_grids);
    RUN(test_sdc);
    RUN(test_dmc);
    RUN(test_threads);
    return check_report();
}
