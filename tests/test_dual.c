/* Dual connectivity: the fast build against a naive reference, orientation per axis, mesh
 * invariants on analytic shapes, the exact-zero rule, thread determinism, bad arguments. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "support/check.h"
#include "support/fixtures.h"

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void) { return fixture_unit(&rng_state); } /* uniform [0,1) */

/* ---- naive reference: every cell, every node and axis, a dense cell map ---- */
static int node_in(const sdc_grid *g, size_t i, size_t j, size_t k, float level)
{
    return g->values[sdc_grid_index(g, i, j, k)] < level;
}

static int reference_dual(const sdc_grid *g, float level, sdc_dual *d)
{
    size_t cx = g->nx - 1, cy = g->ny - 1, cz = g->nz - 1;
    long long *map = malloc(cx * cy * cz * sizeof *map);
    d->ncells = 0;
    d->cells = malloc(cx * cy * cz * 3 * sizeof(uint32_t));
    for (size_t i = 0; i < cx; i++)
        for (size_t j = 0; j < cy; j++)
            for (size_t k = 0; k < cz; k++) {
                int n_in = 0;
                for (int c = 0; c < 8; c++)
                    n_in += node_in(g, i + (c >> 2 & 1), j + (c >> 1 & 1), k + (c & 1), level);
                long long id = -1;
                if (n_in != 0 && n_in != 8) {
                    id = (long long)d->ncells++;
                    d->cells[3 * id] = (uint32_t)i;
                    d->cells[3 * id + 1] = (uint32_t)j;
                    d->cells[3 * id + 2] = (uint32_t)k;
                }
                map[(i * cy + j) * cz + k] = id;
            }
    d->nquads = 0;
    d->quads = malloc(3 * g->nx * g->ny * g->nz * sizeof(sdc_dual_quad) + 1);
    size_t dim[3] = { g->nx, g->ny, g->nz };
    for (size_t i = 0; i < g->nx; i++)
        for (size_t j = 0; j < g->ny; j++)
            for (size_t k = 0; k < g->nz; k++)
                for (int a = 0; a < 3; a++) {
                    size_t n[3] = { i, j, k };
                    int u = (a + 1) % 3, v = (a + 2) % 3;
                    if (n[a] + 1 >= dim[a] || n[u] < 1 || n[u] + 1 >= dim[u] || n[v] < 1 ||
                        n[v] + 1 >= dim[v])
                        continue;
                    size_t m[3] = { i, j, k };
                    m[a]++;
                    int lo = node_in(g, i, j, k, level), hi = node_in(g, m[0], m[1], m[2], level);
                    if (lo == hi) continue;
                    /* A = n-e_u-e_v, B = n-e_u, C = n, D = n-e_v */
                    long long id[4];
                    for (int c = 0; c < 4; c++) {
                        size_t p[3] = { i, j, k };
                        if (c == 0 || c == 1) p[u]--;
                        if (c == 0 || c == 3) p[v]--;
                        id[c] = map[(p[0] * cy + p[1]) * cz + p[2]];
                    }
                    sdc_dual_quad *q = &d->quads[d->nquads++];
                    memset(q, 0, sizeof *q);
                    q->q[0] = (uint32_t)id[0];
                    q->q[1] = (uint32_t)(lo ? id[3] : id[1]);
                    q->q[2] = (uint32_t)id[2];
                    q->q[3] = (uint32_t)(lo ? id[1] : id[3]);
                    q->node[0] = (uint32_t)i;
                    q->node[1] = (uint32_t)j;
                    q->node[2] = (uint32_t)k;
                    q->axis = (uint8_t)a;
                    q->lower_inside = (uint8_t)lo;
                    for (int c = 0; c < 4; c++)
                        if (id[c] < 0) return 0; /* an incident cell not active: impossible */
                }
    free(map);
    return 1;
}

static int same_dual(const sdc_dual *a, const sdc_dual *b)
{
    if (a->ncells != b->ncells || a->nquads != b->nquads) return 0;
    if (a->ncells && memcmp(a->cells, b->cells, a->ncells * 3 * sizeof(uint32_t))) return 0;
    for (size_t q = 0; q < a->nquads; q++) {
        const sdc_dual_quad *x = &a->quads[q], *y = &b->quads[q];
        if (memcmp(x->q, y->q, sizeof x->q) || memcmp(x->node, y->node, sizeof x->node) ||
            x->axis != y->axis || x->lower_inside != y->lower_inside)
            return 0;
    }
    return 1;
}

static void check_against_reference(const sdc_grid *g, float level, const char *what)
{
    sdc_dual fast, ref;
    CHECK(sdc_dual_build(g, level, 2, &fast) == SDC_OK);
    memset(&ref, 0, sizeof ref);
    CHECKF(reference_dual(g, level, &ref), "%s: reference found an inactive quad cell", what);
    CHECKF(same_dual(&fast, &ref), "%s: %zu/%zu cells, %zu/%zu quads", what, fast.ncells,
           ref.ncells, fast.nquads, ref.nquads);
    CHECK(fast.dims[0] == g->nx && fast.dims[1] == g->ny && fast.dims[2] == g->nz);
    CHECK(fast.level == level);
    free(ref.cells);
    free(ref.quads);
    sdc_dual_free(&fast);
}

/* ---- mesh helpers ---- */
static void cell_centres(const sdc_grid *g, const sdc_dual *d, float *v)
{
    for (size_t c = 0; c < d->ncells; c++)
        for (int a = 0; a < 3; a++)
            v[3 * c + a] = (float)(g->origin[a] + g->spacing[a] * (d->cells[3 * c + a] + 0.5));
}

static void centre_mesh(const sdc_grid *g, const sdc_dual *d, sdc_mesh *m)
{
    float *v = malloc((d->ncells + 1) * 3 * sizeof(float));
    cell_centres(g, d, v);
    CHECK(sdc_dual_to_mesh(d, v, m) == SDC_OK);
    free(v);
}

/* ---- tests ---- */
static void test_bad_args(void)
{
    sdc_grid g;
    sdc_dual d;
    CHECK(sdc_grid_init(&g, 4, 4, 4) == SDC_OK);
    CHECK(sdc_dual_build(NULL, 0, 1, &d) == SDC_ERR_INVALID && d.ncells == 0 && !d.cells);
    CHECK(sdc_dual_build(&g, 0, 1, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_dual_build(&g, NAN, 1, &d) == SDC_ERR_INVALID);
    CHECK(sdc_dual_build(&g, INFINITY, 1, &d) == SDC_ERR_INVALID);
    sdc_grid bad = g;
    bad.nz = 1;
    CHECK(sdc_dual_build(&bad, 0, 1, &d) == SDC_ERR_INVALID);
    bad = g;
    bad.values = NULL;
    CHECK(sdc_dual_build(&bad, 0, 1, &d) == SDC_ERR_INVALID);
    g.values[37] = NAN;
    CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_ERR_NUMERIC && d.cells == NULL);
    g.values[37] = -INFINITY;
    CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_ERR_NUMERIC);
    g.values[37] = 0;
    CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK && d.ncells == 0 && d.nquads == 0);
    CHECK(sdc_dual_find_cell(&d, 0, 0, 0) == -1);
    CHECK(sdc_dual_find_cell(NULL, 0, 0, 0) == -1);
    sdc_mesh m = { 0 };
    CHECK(sdc_dual_to_mesh(&d, NULL, &m) == SDC_OK && m.nv == 0 && m.nt == 0);
    CHECK(sdc_dual_to_mesh(NULL, NULL, &m) == SDC_ERR_INVALID);
    CHECK(sdc_dual_to_mesh(&d, NULL, NULL) == SDC_ERR_INVALID);
    sdc_dual_free(&d);
    sdc_dual_free(&d); /* safe twice */
    sdc_dual_free(NULL);
    /* A dual with cells needs their positions. */
    g.values[sdc_grid_index(&g, 1, 1, 1)] = -1;
    CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK && d.ncells == 8);
    CHECK(sdc_dual_to_mesh(&d, NULL, &m) == SDC_ERR_INVALID);
    sdc_dual_free(&d);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

/* One inside node: 8 cells around it, 6 quads forming a closed cube; inverting the signs
 * turns the orientation around. */
static void test_single_node(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 3, 3, 3) == SDC_OK);
    for (size_t n = 0; n < 27; n++) g.values[n] = 1;
    g.values[sdc_grid_index(&g, 1, 1, 1)] = -1;
    for (int flip = 0; flip < 2; flip++) {
        sdc_dual d;
        CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK);
        CHECK(d.ncells == 8 && d.nquads == 6);
        for (size_t q = 0; q < d.nquads; q++) {
            CHECK(d.quads[q].axis == q % 3); /* (0,1,1)x, (1,0,1)y, (1,1,0)z, then (1,1,1) xyz */
            CHECK(d.quads[q].lower_inside == (uint8_t)((q >= 3) ^ flip));
        }
        sdc_mesh m = { 0 };
        centre_mesh(&g, &d, &m);
        sdc_mesh_topology t;
        CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
        CHECK(m.nt == 12 && t.boundary_edges == 0 && t.misoriented_edges == 0 &&
              t.nonmanifold_edges == 0 && t.euler == 2);
        double vol = fixture_signed_volume(&m), cube = g.spacing[0] * g.spacing[1] * g.spacing[2];
        CHECKF(fabs(vol - (flip ? -cube : cube)) < 1e-6, "flip %d: volume %g, cube %g", flip, vol,
               cube);
        sdc_mesh_free(&m);
        sdc_dual_free(&d);
        for (size_t n = 0; n < 27; n++) g.values[n] = -g.values[n];
    }
    sdc_grid_free(&g);
}

/* Planes along each axis, both orientations: every triangle's normal (on cell centres) must
 * point from inside to outside, i.e. along the SDF gradient. */
static void test_orientation_per_axis(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 7, 8, 9) == SDC_OK);
    for (int axis = 0; axis < 3; axis++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            for (size_t i = 0; i < g.nx; i++)
                for (size_t j = 0; j < g.ny; j++)
                    for (size_t k = 0; k < g.nz; k++) {
                        double p[3] = { g.origin[0] + g.spacing[0] * i,
                                        g.origin[1] + g.spacing[1] * j,
                                        g.origin[2] + g.spacing[2] * k };
                        g.values[sdc_grid_index(&g, i, j, k)] = (float)(sgn * (p[axis] - 0.04));
                    }
            sdc_dual d;
            CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK);
            CHECK(d.nquads > 0);
            sdc_mesh m = { 0 };
            centre_mesh(&g, &d, &m);
            size_t wrong = 0;
            for (size_t t = 0; t < m.nt; t++) {
                const float *a = m.verts + 3 * m.tris[3 * t], *b = m.verts + 3 * m.tris[3 * t + 1],
                            *c = m.verts + 3 * m.tris[3 * t + 2];
                double e1[3], e2[3];
                for (int x = 0; x < 3; x++) {
                    e1[x] = b[x] - a[x];
                    e2[x] = c[x] - a[x];
                }
                double nn[3] = { e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                                 e1[0] * e2[1] - e1[1] * e2[0] };
                if (!(sgn * nn[axis] > 0)) wrong++;
            }
            for (size_t q = 0; q < d.nquads; q++)
                CHECK(d.quads[q].axis == axis && d.quads[q].lower_inside == (sgn > 0));
            CHECKF(wrong == 0, "axis %d sign %d: %zu of %zu triangles face inward", axis, sgn,
                   wrong, m.nt);
            sdc_mesh_free(&m);
            sdc_dual_free(&d);
        }
    sdc_grid_free(&g);
}

static void test_reference_random(void)
{
    /* Sizes straddle the 64-bit word boundaries of the row bit sets. */
    const size_t dims[][3] = { { 2, 2, 2 }, { 3, 4, 5 }, { 5, 3, 64 }, { 4, 5, 65 },
                               { 3, 3, 66 }, { 6, 4, 129 }, { 9, 8, 7 }, { 2, 9, 130 } };
    for (size_t s = 0; s < sizeof dims / sizeof dims[0]; s++)
        for (int density = 0; density < 3; density++) {
            sdc_grid g;
            CHECK(sdc_grid_init(&g, dims[s][0], dims[s][1], dims[s][2]) == SDC_OK);
            double p_in = density == 0 ? 0.5 : density == 1 ? 0.1 : 0.97;
            size_t n = g.nx * g.ny * g.nz;
            for (size_t i = 0; i < n; i++) {
                double r = rnd();
                /* integers so some nodes sit exactly on the levels tested below */
                g.values[i] = r < p_in ? -(float)(int)(3 * rnd()) - 1 : (float)(int)(3 * rnd());
            }
            check_against_reference(&g, 0.0f, "random level 0");
            check_against_reference(&g, 1.0f, "random level 1");
            check_against_reference(&g, -1.0f, "random level -1");
            sdc_grid_free(&g);
        }
}

static void test_reference_shapes(void)
{
    const double c[3] = { 0.011, -0.023, 0.017 };
    for (int s = 0; s < SDC_SHAPE_COUNT; s++) {
        sdc_grid g;
        CHECK(sdc_grid_init(&g, 21, 30, 67) == SDC_OK);
        CHECK(sdc_grid_fill_shape(&g, (sdc_shape)s, c) == SDC_OK);
        check_against_reference(&g, 0.0f, sdc_shape_name((sdc_shape)s));
        check_against_reference(&g, 0.05f, sdc_shape_name((sdc_shape)s));
        sdc_grid_free(&g);
    }
}

/* Building at level L equals building (values - L) at level 0 (exact on integer values). */
static void test_level_shift(void)
{
    sdc_grid g, h;
    CHECK(sdc_grid_init(&g, 9, 10, 11) == SDC_OK);
    CHECK(sdc_grid_init(&h, 9, 10, 11) == SDC_OK);
    for (size_t i = 0; i < 990; i++) {
        g.values[i] = (float)(int)(7 * rnd()) - 3;
        h.values[i] = g.values[i] - 2;
    }
    sdc_dual a, b;
    CHECK(sdc_dual_build(&g, 2.0f, 1, &a) == SDC_OK);
    CHECK(sdc_dual_build(&h, 0.0f, 1, &b) == SDC_OK);
    CHECK(a.ncells > 0 && same_dual(&a, &b));
    sdc_dual_free(&a);
    sdc_dual_free(&b);
    sdc_grid_free(&g);
    sdc_grid_free(&h);
}

static void test_find_cell(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 24, 17, 70) == SDC_OK);
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_TORUS, NULL) == SDC_OK);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0, 2, &d) == SDC_OK);
    size_t bad = 0, found = 0;
    for (size_t c = 0; c < d.ncells; c++) {
        const uint32_t *p = d.cells + 3 * c;
        if (sdc_dual_find_cell(&d, p[0], p[1], p[2]) != (long long)c) bad++;
    }
    for (uint32_t i = 0; i < 23; i++)
        for (uint32_t j = 0; j < 16; j++)
            for (uint32_t k = 0; k < 69; k++) found += sdc_dual_find_cell(&d, i, j, k) >= 0;
    CHECK(bad == 0 && found == d.ncells);
    CHECK(sdc_dual_find_cell(&d, 23, 0, 0) == -1 && sdc_dual_find_cell(&d, 0, 0, 1000) == -1);
    /* Every quad's cells are the four cells around its edge, and its edge changes sign. */
    size_t wrong = 0;
    for (size_t q = 0; q < d.nquads; q++) {
        const sdc_dual_quad *Q = &d.quads[q];
        int a = Q->axis;
        for (int c = 0; c < 4; c++) {
            const uint32_t *p = d.cells + 3 * Q->q[c];
            if (p[a] != Q->node[a]) wrong++;
            for (int b = 0; b < 3; b++)
                if (b != a && !(p[b] == Q->node[b] || p[b] + 1 == Q->node[b])) wrong++;
        }
        size_t hi[3] = { Q->node[0], Q->node[1], Q->node[2] };
        hi[a]++;
        int lo_in = g.values[sdc_grid_index(&g, Q->node[0], Q->node[1], Q->node[2])] < 0;
        int hi_in = g.values[sdc_grid_index(&g, hi[0], hi[1], hi[2])] < 0;
        if (lo_in == hi_in || lo_in != Q->lower_inside) wrong++;
        if (q > 0) { /* order: lower node x-slowest, then axis */
            const sdc_dual_quad *P = &d.quads[q - 1];
            size_t kp = ((size_t)P->node[0] * 17 + P->node[1]) * 70 + P->node[2];
            size_t kq = ((size_t)Q->node[0] * 17 + Q->node[1]) * 70 + Q->node[2];
            if (!(kp < kq || (kp == kq && P->axis < Q->axis))) wrong++;
        }
    }
    CHECK(wrong == 0);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

/* Closed oriented surfaces on analytic shapes strictly inside the grid. */
static void test_shape_invariants(void)
{
    const size_t res[] = { 16, 24, 33, 64 };
    const double offsets[][3] = { { 0, 0, 0 }, { 0.013, -0.021, 0.007 }, { -0.031, 0.004, 0.029 } };
    for (int s = 0; s < SDC_SHAPE_COUNT; s++)
        for (size_t r = 0; r < 4; r++)
            for (size_t o = 0; o < 3; o++) {
                sdc_grid g;
                size_t n = res[r];
                CHECK(sdc_grid_init(&g, n, n, n) == SDC_OK);
                CHECK(sdc_grid_fill_shape(&g, (sdc_shape)s, offsets[o]) == SDC_OK);
                sdc_dual d;
                CHECK(sdc_dual_build(&g, 0, 2, &d) == SDC_OK);
                sdc_mesh m = { 0 };
                centre_mesh(&g, &d, &m);
                sdc_mesh_topology t;
                CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
                const char *name = sdc_shape_name((sdc_shape)s);
                CHECKF(m.nt == 2 * d.nquads && m.nv == d.ncells, "%s", name);
                CHECKF(t.boundary_edges == 0 && t.misoriented_edges == 0 &&
                           t.degenerate_triangles == 0,
                       "%s n=%zu o=%zu: boundary %zu misoriented %zu degenerate %zu", name, n, o,
                       t.boundary_edges, t.misoriented_edges, t.degenerate_triangles);
                CHECKF(t.referenced_vertices == d.ncells, "%s n=%zu: %zu of %zu cells used",
                       name, n, t.referenced_vertices, d.ncells);
                CHECKF(fixture_signed_volume(&m) > 0, "%s n=%zu o=%zu", name, n, o);
                if (s == SDC_SHAPE_SPHERE || (s == SDC_SHAPE_TORUS && n >= 24)) {
                    long long chi = s == SDC_SHAPE_SPHERE ? 2 : 0;
                    CHECKF(t.nonmanifold_edges == 0 && t.euler == chi && t.components == 1,
                           "%s n=%zu o=%zu: nonmanifold %zu euler %lld components %zu", name, n,
                           o, t.nonmanifold_edges, t.euler, t.components);
                    if (s == SDC_SHAPE_SPHERE) CHECK(m.nt == 2 * m.nv - 4);
                } else if (o == 0 && (n == 33 || n == 64)) {
                    printf("info: %s n=%zu: %zu non-manifold edges, euler %lld, %zu cells\n",
                           name, n, t.nonmanifold_edges, t.euler, d.ncells);
                }
                sdc_mesh_free(&m);
                sdc_dual_free(&d);
                sdc_grid_free(&g);
            }
}

/* Nodes exactly on the level are outside; an integer "box" SDF with whole faces of zeros
 * gives one closed layer of cells just inside the faces, with no duplicated quads. */
static void test_exact_zeros(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 12, 12, 12) == SDC_OK);
    for (size_t i = 0; i < 12; i++)
        for (size_t j = 0; j < 12; j++)
            for (size_t k = 0; k < 12; k++) {
                double di = fabs(i - 5.0), dj = fabs(j - 5.0), dk = fabs(k - 5.0);
                double m = di > dj ? di : dj;
                m = m > dk ? m : dk;
                g.values[sdc_grid_index(&g, i, j, k)] = (float)(m - 3.0); /* 0 on the faces */
            }
    check_against_reference(&g, 0.0f, "integer box");
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK);
    /* Inside = the 5^3 nodes with max|.| <= 2: the active cells are the 6^3 cells touching them
     * minus the 4^3 cells among them: 216 - 64 = 152; quads = the 6*25 faces of the 5^3 block. */
    CHECK(d.ncells == 152 && d.nquads == 150);
    sdc_mesh m = { 0 };
    centre_mesh(&g, &d, &m);
    sdc_mesh_topology t;
    CHECK(sdc_mesh_topology_compute(&m, &t) == SDC_OK);
    CHECK(t.boundary_edges == 0 && t.misoriented_edges == 0 && t.nonmanifold_edges == 0 &&
          t.euler == 2 && t.degenerate_triangles == 0);
    sdc_mesh_free(&m);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

static void test_threads_identical(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 70, 41, 133) == SDC_OK);
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_CSG, NULL) == SDC_OK);
    sdc_dual a, b, c;
    CHECK(sdc_dual_build(&g, 0, 1, &a) == SDC_OK);
    CHECK(sdc_dual_build(&g, 0, 2, &b) == SDC_OK);
    CHECK(sdc_dual_build(&g, 0, 7, &c) == SDC_OK);
    CHECK(a.nquads > 1000 && same_dual(&a, &b) && same_dual(&a, &c));
    sdc_dual_free(&a);
    sdc_dual_free(&b);
    sdc_dual_free(&c);
    sdc_grid_free(&g);
}

/* The documented behaviour on a grid with 2 nodes along an axis (issue 16): only edges along
 * that axis can have their 4 incident cells inside the grid, so a surface crossing the other
 * axes' edges activates cells but emits no quad; with 2 nodes along two axes nothing can. */
static void test_thin_grids(void)
{
    static const size_t dims[4][3] = { { 2, 2, 2 }, { 2, 3, 3 }, { 3, 2, 3 }, { 2, 3, 2 } };
    for (int t = 0; t < 4; t++)
        for (int a = 0; a < 3; a++) { /* the surface crosses the edges along axis a */
            sdc_grid g;
            CHECK(sdc_grid_init(&g, dims[t][0], dims[t][1], dims[t][2]) == SDC_OK);
            for (size_t i = 0; i < g.nx; i++)
                for (size_t j = 0; j < g.ny; j++)
                    for (size_t k = 0; k < g.nz; k++) {
                        size_t n[3] = { i, j, k };
                        g.values[sdc_grid_index(&g, i, j, k)] = n[a] == 0 ? -1.0f : 1.0f;
                    }
            sdc_dual d, r;
            CHECK(sdc_dual_build(&g, 0, 1, &d) == SDC_OK);
            CHECK(reference_dual(&g, 0, &r) == 1 && same_dual(&d, &r));
            int u = (a + 1) % 3, v = (a + 2) % 3;
            size_t want = (dims[t][u] - 2) * (dims[t][v] - 2); /* interior edges along a */
            size_t cells = (dims[t][u] - 1) * (dims[t][v] - 1);
            CHECKF(d.ncells == cells && d.nquads == want,
                   "%zux%zux%zu axis %d: %zu cells %zu quads", dims[t][0], dims[t][1],
                   dims[t][2], a, d.ncells, d.nquads);
            sdc_dual_free(&d);
            free(r.cells);
            free(r.quads);
            sdc_grid_free(&g);
        }
}

int main(void)
{
    RUN(test_bad_args);
    RUN(test_single_node);
    RUN(test_orientation_per_axis);
    RUN(test_reference_random);
    RUN(test_reference_shapes);
    RUN(test_level_shift);
    RUN(test_find_cell);
    RUN(test_shape_invariants);
    RUN(test_exact_zeros);
    RUN(test_threads_identical);
    RUN(test_thin_grids);
    return check_report();
}
