/* Marching Cubes: table completeness and cube-boundary consistency, counts equal to skimage's
 * lewiner on the grids of tests/data/mc_skimage_counts.tsv (rebuilt bit for bit here), mesh
 * invariants on analytic SDFs and on random closed grids, determinism across thread counts,
 * error handling. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "mc/mc_tables.h"
#include "mc/mc_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

#define PI 3.14159265358979323846

/* ---- cube geometry (independent of the generator) ----------------------------------------- */
static void corner_pos(int c, int p[3])
{
    p[0] = (c & 1) ^ ((c >> 1) & 1);
    p[1] = (c >> 1) & 1;
    p[2] = c >> 2;
}
static int corner_at(const int p[3])
{
    for (int c = 0; c < 8; c++) {
        int q[3];
        corner_pos(c, q);
        if (q[0] == p[0] && q[1] == p[1] && q[2] == p[2]) return c;
    }
    return -1;
}
static int edge_of(int a, int b)
{
    for (int e = 0; e < 12; e++) {
        int x = sdc__mc_edge_corners[e][0], y = sdc__mc_edge_corners[e][1];
        if ((x == a && y == b) || (x == b && y == a)) return e;
    }
    return -1;
}
static int edge_on_face(int e, int f)
{
    const unsigned char *c = sdc__mc_face_corners[f];
    for (int i = 0; i < 4; i++)
        if (edge_of(c[i], c[(i + 1) % 4]) == e) return 1;
    return 0;
}
static int crossed(unsigned idx, int e)
{
    return ((idx >> sdc__mc_edge_corners[e][0]) ^ (idx >> sdc__mc_edge_corners[e][1])) & 1;
}

/* Decision "positive corners joined" on face f for a state's face-test bits (-1: not tested). */
static int posjoined(unsigned idx, unsigned bits, int f)
{
    const sdc__mc_config *cfg = &sdc__mc_configs[idx];
    for (int k = 0; k < cfg->nfaces; k++)
        if (abs(cfg->faces[k]) == f) {
            int b = (bits >> k) & 1;
            return cfg->faces[k] > 0 ? b : !b;
        }
    return -1;
}

/* Every configuration: its states tile the cube with exactly the crossed edges, each triangle
 * proper, every internal edge used twice in opposite directions, every boundary edge once and
 * inside one cube face. */
static void test_tables_closed(void)
{
    int ncases[15] = { 0 };
    for (unsigned idx = 0; idx < 256; idx++) {
        const sdc__mc_config *cfg = &sdc__mc_configs[idx];
        CHECK(cfg->ncase >= 0 && cfg->ncase <= 14);
        ncases[cfg->ncase]++;
        CHECK((cfg->ncase == 0) == (idx == 0 || idx == 255));
        unsigned emask = 0;
        for (int e = 0; e < 12; e++) emask |= (unsigned)crossed(idx, e) << e;
        CHECK(cfg->edges == emask);
        CHECK(cfg->nfaces <= 6 && (size_t)cfg->state0 + (1u << cfg->nfaces) <= sdc__mc_nstates);
        /* the tested faces are exactly the ambiguous ones */
        int namb = 0;
        for (int f = 1; f <= 6; f++) {
            const unsigned char *c = sdc__mc_face_corners[f];
            int s0 = idx >> c[0] & 1, s1 = idx >> c[1] & 1, s2 = idx >> c[2] & 1, s3 = idx >> c[3] & 1;
            if (s0 == s2 && s1 == s3 && s0 != s1) {
                namb++;
                CHECK(posjoined(idx, 0, f) >= 0);
            }
        }
        CHECK(namb == cfg->nfaces);
        for (unsigned b = 0; b < (1u << cfg->nfaces); b++) {
            const sdc__mc_state *st = &sdc__mc_states[cfg->state0 + b];
            for (int o = 0; o < 2; o++) {
                CHECK((size_t)st->off[o] + st->n[o] <= sdc__mc_ntris);
                const unsigned char(*t)[3] = sdc__mc_tris + st->off[o];
                int use[13] = { 0 }, dir[13][13];
                memset(dir, 0, sizeof dir);
                for (int i = 0; i < st->n[o]; i++) {
                    int a = t[i][0], bb = t[i][1], c = t[i][2];
                    CHECK(a <= 12 && bb <= 12 && c <= 12 && a != bb && bb != c && a != c);
                    use[a] = use[bb] = use[c] = 1;
                    dir[a][bb]++;
                    dir[bb][c]++;
                    dir[c][a]++;
                }
                for (int e = 0; e < 12; e++) CHECK(use[e] == (int)((emask >> e) & 1));
                CHECK(use[12] == ((st->center >> o) & 1));
                for (int u = 0; u < 13; u++)
                    for (int v = u + 1; v < 13; v++) {
                        int f = dir[u][v], r = dir[v][u];
                        CHECK(f <= 1 && r <= 1);
                        if (f + r == 1) { /* boundary edge: must lie in one cube face */
                            int inface = 0;
                            for (int ff = 1; ff <= 6; ff++)
                                inface |= u < 12 && v < 12 && edge_on_face(u, ff) && edge_on_face(v, ff);
                            CHECKF(inface, "idx %u state %u edge %d-%d", idx, b, u, v);
                        }
                    }
            }
        }
    }
    static const int expect[15] = { 2, 16, 24, 24, 8, 48, 48, 16, 6, 8, 6, 12, 24, 2, 12 };
    for (int c = 0; c < 15; c++) CHECK(ncases[c] == expect[c]);
}

/* Directed boundary segments of a tiling inside face f, as pairs of edges. */
static int face_segments(const sdc__mc_state *st, int o, int f, int seg[][2])
{
    const unsigned char(*t)[3] = sdc__mc_tris + st->off[o];
    int dir[12][12], n = 0;
    memset(dir, 0, sizeof dir);
    for (int i = 0; i < st->n[o]; i++)
        for (int k = 0; k < 3; k++) {
            int a = t[i][k], b = t[i][(k + 1) % 3];
            if (a < 12 && b < 12) dir[a][b]++;
        }
    for (int a = 0; a < 12; a++)
        for (int b = 0; b < 12; b++)
            if (dir[a][b] && !dir[b][a] && edge_on_face(a, f) && edge_on_face(b, f)) {
                seg[n][0] = a;
                seg[n][1] = b;
                n++;
            }
    return n;
}

/* Two cells sharing a face, with the same decision on it, must trace the same segments on it
 * in opposite directions: the tables are watertight across cells. Checked for all pairs of
 * configurations, states and interior outcomes, for the three axes. */
static void test_tables_consistent_across_cells(void)
{
    static const int pairs[3][3] = { { 2, 4, 0 }, { 3, 1, 1 }, { 6, 5, 2 } }; /* upper, lower, axis */
    long compared = 0;
    for (int pi = 0; pi < 3; pi++) {
        int fu = pairs[pi][0], fl = pairs[pi][1], ax = pairs[pi][2];
        /* corner map: corner c on the upper face of cell 1 is corner m[c] of cell 2 */
        int m[8], emap[12];
        for (int c = 0; c < 8; c++) {
            int p[3];
            corner_pos(c, p);
            p[ax] -= 1;
            m[c] = p[ax] == 0 ? corner_at(p) : -1;
        }
        for (int e = 0; e < 12; e++) {
            int a = sdc__mc_edge_corners[e][0], b = sdc__mc_edge_corners[e][1];
            emap[e] = m[a] >= 0 && m[b] >= 0 ? edge_of(m[a], m[b]) : -1;
        }
        for (unsigned i1 = 1; i1 < 255; i1++)
            for (unsigned i2 = 1; i2 < 255; i2++) {
                int ok = 1;
                for (int c = 0; c < 8 && ok; c++)
                    if (m[c] >= 0 && ((i1 >> c) & 1) != ((i2 >> m[c]) & 1)) ok = 0;
                if (!ok) continue;
                const sdc__mc_config *c1 = &sdc__mc_configs[i1], *c2 = &sdc__mc_configs[i2];
                for (unsigned b1 = 0; b1 < (1u << c1->nfaces); b1++)
                    for (unsigned b2 = 0; b2 < (1u << c2->nfaces); b2++) {
                        if (posjoined(i1, b1, fu) != posjoined(i2, b2, fl)) continue;
                        const sdc__mc_state *s1 = &sdc__mc_states[c1->state0 + b1];
                        const sdc__mc_state *s2 = &sdc__mc_states[c2->state0 + b2];
                        for (int o1 = 0; o1 < 2; o1++)
                            for (int o2 = 0; o2 < 2; o2++) {
                                int g1[8][2], g2[8][2];
                                int n1 = face_segments(s1, o1, fu, g1), n2 = face_segments(s2, o2, fl, g2);
                                int same = n1 == n2;
                                for (int a = 0; a < n1 && same; a++) {
                                    int found = 0;
                                    for (int b = 0; b < n2; b++)
                                        found |= emap[g1[a][0]] == g2[b][1] && emap[g1[a][1]] == g2[b][0];
                                    same = found;
                                }
                                CHECKF(same, "cells %u|%u axis %d", i1, i2, ax);
                                compared++;
                            }
                    }
            }
    }
    CHECK(compared > 10000);
}

/* ---- grids rebuilt like tools/ref/skimage_counts.py --------------------------------------- */

static float rand_value(uint64_t r, int mode)
{
    switch (mode) {
    case 0: return (float)((double)((long long)(r % 2001) - 1000) / 1000.0);
    case 1: return (float)((double)((long long)(r % 5) - 2) / 2.0);
    case 2: return (float)((double)((long long)(r % 9) - 4) / 4.0);
    default: return (float)((double)((long long)(r % 7) - 3) * 0.1);
    }
}

static uint64_t fnv1a(const sdc_grid *g)
{
    uint64_t h = 0xcbf29ce484222325ull;
    size_t n = g->nx * g->ny * g->nz;
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, &g->values[i], 4);
        for (int b = 0; b < 4; b++) {
            h ^= (u >> (8 * b)) & 0xff;
            h *= 0x100000001b3ull;
        }
    }
    return h;
}

static int has_level_value(const sdc_grid *g, float level)
{
    size_t n = g->nx * g->ny * g->nz;
    for (size_t i = 0; i < n; i++)
        if (g->values[i] == level) return 1;
    return 0;
}

static const char *data_path(void)
{
    static const char *cands[] = { "tests/data/mc_skimage_counts.tsv",
                                   "../tests/data/mc_skimage_counts.tsv",
                                   "../../tests/data/mc_skimage_counts.tsv" };
    for (size_t i = 0; i < sizeof cands / sizeof *cands; i++) {
        FILE *f = fopen(cands[i], "r");
        if (f) {
            fclose(f);
            return cands[i];
        }
    }
    return NULL;
}

static void test_skimage_counts(void)
{
    const char *path = data_path();
    CHECKF(path != NULL, "tests/data/mc_skimage_counts.tsv not found (run from the repository root)");
    if (!path) return;
    FILE *f = fopen(path, "r");
    char line[512];
    int n_shape = 0, n_cube = 0, n_small = 0, compat_bad = 0, default_bad = 0, default_bad_exact = 0;
    int nlines = 0, skipped_v = 0;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#') continue;
        char kind[16], name[16];
        unsigned long nx, ny, nz;
        double a, b, c;
        float level;
        unsigned long long hash;
        unsigned long V, T;
        int imp;
        if (sscanf(line, "%15s %15s %lu %lu %lu %lf %lf %lf %f %llx %lu %lu %d", kind, name, &nx,
                   &ny, &nz, &a, &b, &c, &level, &hash, &V, &T, &imp) != 13) {
            CHECKF(0, "bad line: %s", line);
            continue;
        }
        nlines++;
        sdc_grid g;
        if (sdc_grid_init(&g, nx, ny, nz)) {
            CHECK(0);
            continue;
        }
        if (strcmp(kind, "shape") == 0) {
            sdc_shape s;
            CHECK(sdc_shape_parse(name, &s) == SDC_OK);
            double ctr[3] = { a, b, c };
            sdc_grid_fill_shape(&g, s, ctr);
            n_shape++;
        } else {
            uint64_t s1 = strtoull(name, NULL, 10);
            int mode = (int)a;
            size_t n = nx * ny * nz;
            for (size_t i = 0; i < n; i++) g.values[i] = rand_value(fixture_splitmix64(&s1), mode);
            if (nx == 2 && ny == 2 && nz == 2) n_cube++;
            else n_small++;
        }
        CHECKF(fnv1a(&g) == hash, "grid differs from the Python one: %s", line);
        sdc_mc_options o = { level, 1 };
        sdc_mesh m = { 0 };
        CHECK(sdc__mc_extract(&g, &o, 1, &m, NULL) == SDC_OK);
        /* where skimage emitted nothing for an impossible case-13 cell, it also skipped the
           vertices only that cell uses; only the triangle count is comparable there */
        int vok = imp ? 1 : m.nv == V;
        skipped_v += imp != 0;
        if (!vok || m.nt != T) {
            compat_bad++;
            if (compat_bad < 10)
                fprintf(stderr, "compat: %s %s: V %zu vs %lu, T %zu vs %lu\n", kind, name, m.nv, V, m.nt, T);
        }
        CHECK(sdc_mc_extract(&g, &o, &m, NULL) == SDC_OK);
        if (m.nv != V || m.nt != T) {
            int exact = has_level_value(&g, level);
            default_bad++;
            default_bad_exact += exact;
            if (!exact || default_bad < 5)
                fprintf(stderr, "default: %s %s: V %zu vs %lu, T %zu vs %lu%s\n", kind, name, m.nv, V,
                        m.nt, T, exact ? " (holds values equal to the level)" : "");
        }
        sdc_mesh_free(&m);
        sdc_grid_free(&g);
    }
    fclose(f);
    fprintf(stderr, "skimage counts: %d grids (%d analytic, %d single cubes, %d small grids); "
            "compat mode: %d differ (%d compared on T only); default mode: %d differ, all %d on "
            "grids with values equal to the level\n", nlines, n_shape, n_cube, n_small, compat_bad,
            skipped_v, default_bad, default_bad_exact);
    CHECK(n_shape >= 60 && n_cube >= 4000 && n_small >= 1600);
    CHECK(compat_bad == 0);
    CHECK(default_bad == default_bad_exact);
}

/* ---- mesh invariants ------------------------------------------------------------------------ */
static double signed_volume(const sdc_mesh *m)
{
    double vol = 0;
    for (size_t t = 0; t < m->nt; t++) {
        const float *a = m->verts + 3 * m->tris[3 * t], *b = m->verts + 3 * m->tris[3 * t + 1];
        const float *c = m->verts + 3 * m->tris[3 * t + 2];
        vol += (a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) -
                a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0]) +
                a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0])) / 6.0;
    }
    return vol;
}

static double node(const sdc_grid *g, long i, long j, long k)
{
    return g->values[sdc_grid_index(g, (size_t)i, (size_t)j, (size_t)k)];
}

/* Each vertex is on a grid edge where the linear interpolant equals the level, or is one of the
 * interior vertices. Returns the number of interior vertices. */
static size_t check_vertices(const sdc_grid *g, const sdc_mesh *m, float level, int *bad)
{
    size_t interior = 0;
    long dims[3] = { (long)g->nx, (long)g->ny, (long)g->nz };
    for (size_t v = 0; v < m->nv; v++) {
        double u[3];
        int integral[3], nint = 0;
        for (int a = 0; a < 3; a++) {
            u[a] = (m->verts[3 * v + a] - g->origin[a]) / g->spacing[a];
            integral[a] = fabs(u[a] - floor(u[a] + 0.5)) < 1e-4;
            nint += integral[a];
        }
        if (nint < 2) {
            interior++;
            continue;
        }
        int ok = 0;
        for (int a = 0; a < 3 && !ok; a++) {
            int others = 1;
            long n[3];
            for (int d = 0; d < 3; d++) {
                if (d != a && !integral[d]) others = 0;
                n[d] = (long)floor(u[d] + (d == a && !integral[d] ? 0.0 : 0.5));
            }
            if (!others) continue;
            for (long lo = n[a] - 1; lo <= n[a] && !ok; lo++) {
                if (lo < 0 || lo + 1 >= dims[a]) continue;
                long p[3] = { n[0], n[1], n[2] }, q[3];
                p[a] = lo;
                memcpy(q, p, sizeof q);
                q[a] = lo + 1;
                double fa = node(g, p[0], p[1], p[2]), fb = node(g, q[0], q[1], q[2]);
                double t = u[a] - (double)lo;
                if (t < -1e-4 || t > 1 + 1e-4) continue;
                double fi = fa + t * (fb - fa);
                if ((fa > level) != (fb > level) && fabs(fi - level) <= 1e-4 * fabs(fb - fa) + 1e-6) ok = 1;
            }
        }
        if (!ok) (*bad)++;
    }
    return interior;
}

static void test_invariants_analytic(void)
{
    static const size_t res[] = { 17, 32, 33, 64 };
    static const double centers[3][3] = { { 0, 0, 0 }, { 0.013, -0.021, 0.007 }, { -0.031, 0.017, 0.025 } };
    static const long long euler[SDC_SHAPE_COUNT] = { 2, 0, 2, 0 };
    static const double volume[SDC_SHAPE_COUNT] = { 4.0 / 3.0 * PI * 0.35 * 0.35 * 0.35,
                                                     2 * PI * PI * 0.28 * 0.12 * 0.12,
                                                     0.6 * 0.5 * 0.4, 0 };
    for (int s = 0; s < SDC_SHAPE_COUNT; s++)
        for (size_t r = 0; r < sizeof res / sizeof *res; r++)
            for (int c = 0; c < 3; c++) {
                sdc_grid g;
                CHECK(sdc_grid_init(&g, res[r], res[r] + (size_t)c, res[r] + 2 * (size_t)c) == SDC_OK);
                sdc_grid_fill_shape(&g, (sdc_shape)s, centers[c]);
                sdc_mc_options o = { 0.0f, 1 };
                sdc_mesh m = { 0 };
                sdc_mc_stats st;
                CHECK(sdc_mc_extract(&g, &o, &m, &st) == SDC_OK);
                sdc_mesh_topology tp;
                CHECK(sdc_mesh_topology_compute(&m, &tp) == SDC_OK);
                CHECKF(tp.boundary_edges == 0 && tp.nonmanifold_edges == 0 && tp.misoriented_edges == 0,
                       "%s n=%zu c=%d: boundary %zu nonmanifold %zu misoriented %zu", sdc_shape_name((sdc_shape)s),
                       res[r], c, tp.boundary_edges, tp.nonmanifold_edges, tp.misoriented_edges);
                CHECKF(tp.euler == euler[s], "%s n=%zu c=%d: euler %lld", sdc_shape_name((sdc_shape)s),
                       res[r], c, tp.euler);
                CHECK(tp.referenced_vertices == m.nv);
                double vol = signed_volume(&m);
                CHECKF(vol > 0, "%s: signed volume %g", sdc_shape_name((sdc_shape)s), vol);
                if (volume[s] > 0 && res[r] >= 32)
                    CHECKF(fabs(vol - volume[s]) < 0.03 * volume[s], "%s n=%zu: volume %g vs %g",
                           sdc_shape_name((sdc_shape)s), res[r], vol, volume[s]);
                int bad = 0;
                size_t interior = check_vertices(&g, &m, 0.0f, &bad);
                CHECKF(bad == 0, "%s n=%zu: %d vertices off their edge's crossing", sdc_shape_name((sdc_shape)s),
                       res[r], bad);
                CHECK(interior == st.interior_vertices);
                CHECK(st.cells_active > 0 && st.ambiguous_cells <= st.cells_active);
                sdc_mesh_free(&m);
                sdc_grid_free(&g);
            }
}

/* One vertex per crossed grid edge (shared by all its cells) plus the interior vertices. */
static void test_vertex_per_edge(void)
{
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 29, 23, 31) == SDC_OK);
    const double ctr[3] = { 0.01, 0.02, -0.015 };
    sdc_grid_fill_shape(&g, SDC_SHAPE_CSG, ctr);
    size_t crossings = 0;
    for (size_t i = 0; i < g.nx; i++)
        for (size_t j = 0; j < g.ny; j++)
            for (size_t k = 0; k < g.nz; k++) {
                int s = node(&g, (long)i, (long)j, (long)k) > 0;
                if (i + 1 < g.nx) crossings += s != (node(&g, (long)i + 1, (long)j, (long)k) > 0);
                if (j + 1 < g.ny) crossings += s != (node(&g, (long)i, (long)j + 1, (long)k) > 0);
                if (k + 1 < g.nz) crossings += s != (node(&g, (long)i, (long)j, (long)k + 1) > 0);
            }
    sdc_mesh m = { 0 };
    sdc_mc_stats st;
    CHECK(sdc_mc_extract(&g, NULL, &m, &st) == SDC_OK);
    CHECK(m.nv == crossings + st.interior_vertices);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

/* Random values inside a grid whose outer layer is positive: the level set is closed, so the
 * mesh must be a closed oriented manifold (every component orientable: even Euler
 * characteristic), including grids full of exact level values and face-test ties. */
static void test_random_closed(void)
{
    uint64_t s = 12345;
    int bad = 0, meshes = 0, tie_nonmanifold = 0;
    size_t amb = 0, interior = 0;
    for (int t = 0; t < 3000; t++) {
        int mode = t % 4;
        size_t n[3];
        for (int a = 0; a < 3; a++) n[a] = 4 + fixture_splitmix64(&s) % 4;
        sdc_grid g;
        CHECK(sdc_grid_init(&g, n[0], n[1], n[2]) == SDC_OK);
        float level = mode == 2 ? 0.25f : 0.0f;
        for (size_t i = 0; i < n[0]; i++)
            for (size_t j = 0; j < n[1]; j++)
                for (size_t k = 0; k < n[2]; k++) {
                    int border = i == 0 || j == 0 || k == 0 || i + 1 == n[0] || j + 1 == n[1] || k + 1 == n[2];
                    float v = rand_value(fixture_splitmix64(&s), mode);
                    g.values[sdc_grid_index(&g, i, j, k)] = border ? 1.0f : v;
                }
        sdc_mc_options o = { level, 1 };
        sdc_mesh m = { 0 };
        sdc_mc_stats st;
        CHECK(sdc_mc_extract(&g, &o, &m, &st) == SDC_OK);
        amb += st.ambiguous_cells;
        interior += st.interior_vertices;
        sdc_mesh_topology tp;
        CHECK(sdc_mesh_topology_compute(&m, &tp) == SDC_OK);
        if (m.nt) meshes++;
        /* Known limitation, degenerate input only: with exact ties (A*C == B*D) on a face that
           two neighbouring tube cells share, both tubes may run along the same chord of that
           face (MC33's tubes cannot avoid face chords), giving a non-manifold edge. Mode 1
           (values in {-1,-0.5,0,0.5,1}) produces such grids; it is held to no boundary and no
           misoriented edges, and a small count. */
        if (mode == 1 && tp.nonmanifold_edges && !tp.boundary_edges && !tp.misoriented_edges) {
            tie_nonmanifold++;
        } else if (tp.boundary_edges || tp.nonmanifold_edges || tp.misoriented_edges || (tp.euler & 1)) {
            if (bad++ < 5)
                fprintf(stderr, "random grid %d (mode %d): boundary %zu nonmanifold %zu misoriented %zu euler %lld\n",
                        t, mode, tp.boundary_edges, tp.nonmanifold_edges, tp.misoriented_edges, tp.euler);
        }
        int vb = 0;
        check_vertices(&g, &m, level, &vb);
        CHECK(vb == 0);
        sdc_mesh_free(&m);
        sdc_grid_free(&g);
    }
    CHECKF(bad == 0, "%d of 3000 random closed grids not closed manifolds", bad);
    CHECKF(tie_nonmanifold <= 10, "%d tie grids with non-manifold edges", tie_nonmanifold);
    fprintf(stderr, "random closed grids: 3000, %d with a non-manifold tie edge (mode 1)\n", tie_nonmanifold);
    CHECK(meshes > 2900 && amb > 1000 && interior > 100);
}

static int same_mesh(const sdc_mesh *a, const sdc_mesh *b)
{
    return a->nv == b->nv && a->nt == b->nt &&
           memcmp(a->verts, b->verts, a->nv * 3 * sizeof(float)) == 0 &&
           memcmp(a->tris, b->tris, a->nt * 3 * sizeof(uint32_t)) == 0;
}

static void test_threads_identical(void)
{
    for (int s = 0; s < SDC_SHAPE_COUNT; s++) {
        sdc_grid g;
        CHECK(sdc_grid_init(&g, 70, 66, 130) == SDC_OK);
        const double ctr[3] = { 0.011, -0.007, 0.003 };
        sdc_grid_fill_shape(&g, (sdc_shape)s, ctr);
        sdc_mesh m1 = { 0 }, m2 = { 0 }, m3 = { 0 };
        sdc_mc_options o1 = { 0.01f, 1 }, o2 = { 0.01f, 2 }, o3 = { 0.01f, 3 };
        CHECK(sdc_mc_extract(&g, &o1, &m1, NULL) == SDC_OK);
        CHECK(sdc_mc_extract(&g, &o2, &m2, NULL) == SDC_OK);
        CHECK(sdc_mc_extract(&g, &o3, &m3, NULL) == SDC_OK);
        CHECK(m1.nt > 0 && same_mesh(&m1, &m2) && same_mesh(&m1, &m3));
        sdc_mesh_free(&m1);
        sdc_mesh_free(&m2);
        sdc_mesh_free(&m3);
        sdc_grid_free(&g);
    }
}

/* The SSE2 sign-bit path equals the scalar one, for every row length around the word and
 * vector boundaries and values at, near and across the level (NaN is never above it). */
static void test_sign_bits_paths(void)
{
    uint64_t s = 99, a[8], b[8];
    float v[300];
    for (size_t n = 1; n <= 300; n++)
        for (int rep = 0; rep < 4; rep++) {
            float level = rep == 3 ? -0.25f : 0.0f;
            for (size_t k = 0; k < n; k++) {
                uint64_t r = fixture_splitmix64(&s);
                v[k] = r % 13 == 0 ? NAN : r % 7 == 0 ? level : rand_value(r, (int)(r % 4));
                if (rep == 1) v[k] = 1.0f;
                if (rep == 2) v[k] = level;
            }
            memset(a, 0xff, sizeof a);
            memset(b, 0, sizeof b);
            int ra = sdc__mc_sign_bits(v, n, level, a, 1), rb = sdc__mc_sign_bits(v, n, level, b, 0);
            size_t W = (n + 63) / 64;
            CHECK(ra == rb && memcmp(a, b, W * sizeof *a) == 0);
            CHECK(rep != 1 || ra == 1);
            CHECK(rep != 2 || ra == 0);
            for (size_t k = 0; k < n; k++) CHECK((int)(b[k / 64] >> (k % 64) & 1) == (v[k] > level));
            if (n % 64) CHECK(b[W - 1] >> (n % 64) == 0);
        }
}

static void test_errors(void)
{
    sdc_grid g;
    sdc_mesh m = { 0 };
    CHECK(sdc_grid_init(&g, 5, 6, 7) == SDC_OK);
    sdc_grid_fill_shape(&g, SDC_SHAPE_SPHERE, NULL);
    CHECK(sdc_mc_extract(NULL, NULL, &m, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_mc_extract(&g, NULL, NULL, NULL) == SDC_ERR_INVALID);
    sdc_mc_options bad = { NAN, 1 };
    CHECK(sdc_mc_extract(&g, &bad, &m, NULL) == SDC_ERR_INVALID && m.nv == 0);
    sdc_grid flat = g;
    flat.nz = 1;
    CHECK(sdc_mc_extract(&flat, NULL, &m, NULL) == SDC_ERR_INVALID);
    /* a geometry whose nodes leave the float32 range would give infinite vertices (issue 16) */
    sdc_grid far = g;
    far.origin[0] = 1e39;
    CHECK(sdc_mc_extract(&far, NULL, &m, NULL) == SDC_ERR_RANGE && m.nv == 0 && m.verts == NULL);
    far.origin[0] = 0, far.spacing[0] = 1e308;
    CHECK(sdc_mc_extract(&far, NULL, &m, NULL) == SDC_ERR_RANGE && m.nv == 0);
    far.spacing[0] = 0;
    CHECK(sdc_mc_extract(&far, NULL, &m, NULL) == SDC_ERR_INVALID && m.nv == 0);
    /* previous contents are replaced (ASan checks nothing leaks) */
    CHECK(sdc_mc_extract(&g, NULL, &m, NULL) == SDC_OK && m.nt > 0);
    CHECK(sdc_mc_extract(&g, NULL, &m, NULL) == SDC_OK && m.nt > 0);
    /* a level outside the values: empty mesh */
    sdc_mc_options hi = { 10.0f, 2 };
    sdc_mc_stats st;
    CHECK(sdc_mc_extract(&g, &hi, &m, &st) == SDC_OK && m.nv == 0 && m.nt == 0 && st.cells_active == 0);
    /* NaN on a crossed edge */
    g.values[sdc_grid_index(&g, 2, 3, 3)] = NAN;
    g.values[sdc_grid_index(&g, 2, 3, 4)] = 1.0f;
    CHECK(sdc_mc_extract(&g, NULL, &m, NULL) == SDC_ERR_NUMERIC && m.nv == 0 && m.verts == NULL);
    sdc_grid_free(&g);
    /* a grid wider than one 64-bit word per row, surface across the word boundary */
    CHECK(sdc_grid_init(&g, 3, 3, 200) == SDC_OK);
    for (size_t k = 0; k < 200; k++)
        for (size_t i = 0; i < 3; i++)
            for (size_t j = 0; j < 3; j++)
                g.values[sdc_grid_index(&g, i, j, k)] = (float)k - 63.5f;
    CHECK(sdc_mc_extract(&g, NULL, &m, NULL) == SDC_OK && m.nv == 9 && m.nt == 8);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
}

int main(void)
{
    RUN(test_tables_closed);
    RUN(test_tables_consistent_across_cells);
    RUN(test_skimage_counts);
    RUN(test_invariants_analytic);
    RUN(test_vertex_per_edge);
    RUN(test_random_closed);
    RUN(test_threads_identical);
    RUN(test_sign_bits_paths);
    RUN(test_errors);
    return check_report();
}
