/* The smooth-region gate of the SDC mesher: the normal spread and gradient defect of
 * sdc_dc_normal_spread (0 on a plane, large at a box's edges; defect 1 for a scaled field,
 * which is then not gated), the smoothstep weight, the blend (the QEF point where the
 * normals agree, the network's vertex where they spread), the default options, thread
 * determinism, that on a sphere the gated mesh lies much closer to the surface than the
 * network's alone, and the gate's fade with the grid's noise estimate. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/sdcmesh.h"
#include "support/check.h"
#include "support/fixtures.h"

static const double deg = 180.0 / 3.14159265358979323846;

static int make_model(sdc_nn_model *m, int width, uint64_t seed)
{
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, width, SDC_NN_HEAD_SIGMOID);
    if (sdc_nn_model_init(m, &cfg)) return 1;
    sdc_nn_model_init_params(m, seed);
    return 0;
}

/* A tilted plane n.x = d through the grid (cubic cells, centred). */
static int make_plane(sdc_grid *g, size_t n)
{
    if (sdc_grid_init(g, n, n, n)) return 1;
    fixture_cubic_bounds(g);
    double nrm[3] = { 0.3, -0.5, 0.81 }, len = sqrt(0.09 + 0.25 + 0.6561);
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            for (size_t k = 0; k < n; k++) {
                double p[3] = { g->origin[0] + g->spacing[0] * (double)i,
                                g->origin[1] + g->spacing[1] * (double)j,
                                g->origin[2] + g->spacing[2] * (double)k };
                double v = (nrm[0] * p[0] + nrm[1] * p[1] + nrm[2] * p[2]) / len - 0.031;
                g->values[sdc_grid_index(g, i, j, k)] = (float)v;
            }
    return 0;
}

static int make_shape(sdc_grid *g, sdc_shape s, size_t n)
{
    if (sdc_grid_init(g, n, n, n)) return 1;
    fixture_cubic_bounds(g);
    double c[3] = { 0.013, 0.007, 0.003 };
    return sdc_grid_fill_shape(g, s, c) != SDC_OK;
}

static void test_weight(void)
{
    CHECK(sdc_sdc_gate_weight(0.0, 3.0, 10.0) == 0.0);
    CHECK(sdc_sdc_gate_weight(3.0, 3.0, 10.0) == 0.0);
    CHECK(sdc_sdc_gate_weight(10.0, 3.0, 10.0) == 1.0);
    CHECK(sdc_sdc_gate_weight(90.0, 3.0, 10.0) == 1.0);
    CHECK(fabs(sdc_sdc_gate_weight(6.5, 3.0, 10.0) - 0.5) < 1e-12);
    double prev = 0.0;
    for (int i = 0; i <= 100; i++) {
        double w = sdc_sdc_gate_weight(2.0 + 0.1 * i, 3.0, 10.0);
        CHECK(w >= prev && w >= 0.0 && w <= 1.0);
        prev = w;
    }
}

static void test_spread(void)
{
    sdc_grid g;
    CHECK(make_plane(&g, 20) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK && d.ncells > 100);
    float *s = malloc(d.ncells * sizeof(float)), *df = malloc(d.ncells * sizeof(float));
    CHECK(sdc_dc_normal_spread(&g, &d, 0.0f, 1, s, df) == SDC_OK);
    double mx = 0.0, dmx = 0.0;
    for (size_t c = 0; c < d.ncells; c++) mx = fmax(mx, (double)s[c]), dmx = fmax(dmx, (double)df[c]);
    CHECKF(mx * deg < 1e-3, "plane: largest spread %g degrees", mx * deg);
    CHECKF(dmx < 1e-4, "plane: largest gradient defect %g", dmx);
    /* The same plane scaled by 2 is not a distance: defect 1 everywhere, spread unchanged. */
    for (size_t i = 0; i < g.nx * g.ny * g.nz; i++) g.values[i] *= 2.0f;
    CHECK(sdc_dc_normal_spread(&g, &d, 0.0f, 1, s, df) == SDC_OK);
    mx = 0.0, dmx = 2.0;
    for (size_t c = 0; c < d.ncells; c++) mx = fmax(mx, (double)s[c]), dmx = fmin(dmx, (double)df[c]);
    CHECKF(mx * deg < 1e-3 && fabs(dmx - 1.0) < 1e-4, "scaled plane: spread %g, defect %g",
           mx * deg, dmx);
    free(df);
    CHECK(sdc_dc_normal_spread(&g, &d, 0.5f, 1, s, NULL) == SDC_ERR_INVALID); /* d is at level 0 */
    CHECK(sdc_dc_normal_spread(NULL, &d, 0.0f, 1, s, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_dc_normal_spread(&g, &d, 0.0f, 1, NULL, NULL) == SDC_ERR_INVALID);
    free(s);
    sdc_dual_free(&d);
    sdc_grid_free(&g);

    /* A box: its edge cells see two faces (the central-difference normals turn around the
     * edge: 10-45 degrees of spread); the faces' cells see one plane. */
    CHECK(make_shape(&g, SDC_SHAPE_BOX, 33) == 0);
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    s = malloc(d.ncells * sizeof(float));
    float *s2 = malloc(d.ncells * sizeof(float));
    CHECK(sdc_dc_normal_spread(&g, &d, 0.0f, 1, s, NULL) == SDC_OK);
    CHECK(sdc_dc_normal_spread(&g, &d, 0.0f, 2, s2, NULL) == SDC_OK);
    CHECK(memcmp(s, s2, d.ncells * sizeof(float)) == 0);
    size_t flat = 0, sharp = 0;
    for (size_t c = 0; c < d.ncells; c++) {
        double a = (double)s[c] * deg;
        CHECK(a >= 0.0 && a <= 180.0);
        flat += a < 5.0;
        sharp += a > 10.0;
    }
    CHECKF(flat > d.ncells / 2 && sharp > 250, "box: %zu flat, %zu sharp of %zu", flat,
           sharp, d.ncells);
    free(s);
    free(s2);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

/* Where the spread is below lo the blend gives exactly the base point; above hi it keeps the
 * offsets; in between a convex combination. */
static void test_blend(void)
{
    sdc_grid g;
    CHECK(make_shape(&g, SDC_SHAPE_BOX, 25) == 0);
    sdc_dual d;
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    size_t n = d.ncells;
    float *net = malloc(3 * n * sizeof(float)), *out = malloc(3 * n * sizeof(float));
    float *base = malloc(3 * n * sizeof(float)), *s = malloc(n * sizeof(float));
    uint64_t rng = 5;
    for (size_t t = 0; t < 3 * n; t++) net[t] = (float)fixture_unit(&rng);
    memcpy(out, net, 3 * n * sizeof(float));
    size_t gated = 0;
    CHECK(sdc_sdc_smooth_blend(&g, &d, 3.0, 10.0, 0.0, 0.0, 1, out, &gated) == SDC_OK);
    CHECK(sdc_sdc_base_offsets(&g, &d, 1, base) == SDC_OK);
    CHECK(sdc_dc_normal_spread(&g, &d, 0.0f, 1, s, NULL) == SDC_OK);
    size_t bad = 0, below = 0, above = 0;
    for (size_t c = 0; c < n; c++) {
        double w = sdc_sdc_gate_weight((double)s[c] * deg, 3.0, 10.0);
        below += w == 0.0;
        above += w == 1.0;
        for (int a = 0; a < 3; a++) {
            size_t t = 3 * c + a;
            double want = w * (double)net[t] + (1.0 - w) * (double)base[t];
            bad += fabs((double)out[t] - want) > 1e-6;
            bad += !(out[t] > 0.0f && out[t] < 1.0f);
        }
    }
    CHECKF(bad == 0, "%zu wrong components", bad);
    CHECK(below > 0 && above > 0 && gated == n - above);
    /* Threads: the same bytes. */
    float *out2 = malloc(3 * n * sizeof(float));
    memcpy(out2, net, 3 * n * sizeof(float));
    CHECK(sdc_sdc_smooth_blend(&g, &d, 3.0, 10.0, 0.0, 0.0, 2, out2, NULL) == SDC_OK);
    CHECK(memcmp(out, out2, 3 * n * sizeof(float)) == 0);
    /* Bad thresholds. */
    CHECK(sdc_sdc_smooth_blend(&g, &d, 10.0, 3.0, 0.0, 0.0, 1, out2, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdc_smooth_blend(&g, &d, -1.0, 3.0, 0.0, 0.0, 1, out2, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdc_smooth_blend(&g, &d, 0.0, NAN, 0.0, 0.0, 1, out2, NULL) == SDC_ERR_INVALID);
    CHECK(sdc_sdc_smooth_blend(&g, &d, 3.0, 10.0, 0.0, 0.0, 1, NULL, NULL) == SDC_ERR_INVALID);
    free(net);
    free(out);
    free(out2);
    free(base);
    free(s);
    sdc_dual_free(&d);
    sdc_grid_free(&g);
}

/* Mean | |v - c| - r | of the mesh's vertices, in cells. */
static double sphere_error(const sdc_mesh *m, const sdc_grid *g, const double c[3], double r)
{
    double sum = 0.0;
    for (size_t v = 0; v < m->nv; v++) {
        double q = 0.0;
        for (int a = 0; a < 3; a++) {
            double e = (double)m->verts[3 * v + a] - c[a];
            q += e * e;
        }
        sum += fabs(sqrt(q) - r);
    }
    return m->nv ? sum / (double)m->nv / g->spacing[0] : 1e9;
}

static void test_sphere_and_defaults(void)
{
    sdc_sdc_options o;
    memset(&o, 0xff, sizeof o);
    sdc_sdc_options_default(&o);
    CHECK(o.level == 0.0f && o.threads == 1 && o.refine == 0 && o.refine_lr == 0.0);
    CHECK(o.gate_lo == SDC_SDC_GATE_LO && o.gate_hi == SDC_SDC_GATE_HI);
    CHECK(o.gate_defect_lo == SDC_SDC_GATE_DEFECT_LO && o.gate_defect_hi == SDC_SDC_GATE_DEFECT_HI);

    sdc_nn_model m;
    CHECK(make_model(&m, 8, 11) == 0); /* an untrained network: vertices anywhere in the cell */
    sdc_grid g;
    CHECK(make_shape(&g, SDC_SHAPE_SPHERE, 41) == 0);
    double c[3] = { 0.013, 0.007, 0.003 }, r = 0.35; /* sdc/analytic.h: radius 0.35 */
    sdc_mesh off = { 0 }, on = { 0 }, on2 = { 0 }, dflt = { 0 };
    sdc_sdc_options none = o;
    none.gate_hi = 0.0;
    sdc_sdc_stats st;
    CHECK(sdc_sdc_extract(&g, &m, &none, &off, &st) == SDC_OK && st.gated == 0);
    CHECK(sdc_sdc_extract(&g, &m, &o, &on, &st) == SDC_OK);
    CHECKF(st.gated > st.cells * 9 / 10, "%zu of %zu cells gated", st.gated, st.cells);
    CHECK(sdc_sdc_extract(&g, &m, NULL, &dflt, NULL) == SDC_OK);
    o.threads = 2;
    CHECK(sdc_sdc_extract(&g, &m, &o, &on2, NULL) == SDC_OK);
    CHECK(on.nv == off.nv && on.nt == off.nt && memcmp(on.tris, off.tris, on.nt * 3 * 4) == 0);
    CHECK(on2.nv == on.nv && memcmp(on.verts, on2.verts, on.nv * 3 * sizeof(float)) == 0);
    CHECK(dflt.nv == on.nv && memcmp(on.verts, dflt.verts, on.nv * 3 * sizeof(float)) == 0);
    double e_off = sphere_error(&off, &g, c, r), e_on = sphere_error(&on, &g, c, r);
    CHECKF(e_on < 0.02 && e_on < 0.2 * e_off, "sphere: %g cells gated, %g not", e_on, e_off);
    /* A field that is not a distance (the SDF scaled by 3) fails the defect test: no cell is
     * gated and the mesh is the network's; without the defect test the spread gates it. */
    sdc_grid g3;
    CHECK(make_shape(&g3, SDC_SHAPE_SPHERE, 41) == 0);
    for (size_t i = 0; i < g3.nx * g3.ny * g3.nz; i++) g3.values[i] *= 3.0f;
    sdc_mesh s3 = { 0 }, s3off = { 0 };
    CHECK(sdc_sdc_extract(&g3, &m, NULL, &s3, &st) == SDC_OK && st.gated == 0);
    CHECK(sdc_sdc_extract(&g3, &m, &none, &s3off, NULL) == SDC_OK);
    CHECK(s3.nv == s3off.nv && memcmp(s3.verts, s3off.verts, s3.nv * 3 * sizeof(float)) == 0);
    sdc_sdc_options spread_only = o;
    spread_only.gate_defect_hi = 0.0;
    CHECK(sdc_sdc_extract(&g3, &m, &spread_only, &s3, &st) == SDC_OK && st.gated > st.cells / 2);
    sdc_mesh_free(&s3);
    sdc_mesh_free(&s3off);
    sdc_grid_free(&g3);
    /* Bad defect thresholds. */
    sdc_sdc_options bd = o;
    bd.gate_defect_lo = 0.5, bd.gate_defect_hi = 0.2;
    CHECK(sdc_sdc_extract(&g, &m, &bd, &s3, NULL) == SDC_ERR_INVALID && s3.nt == 0);
    /* A linear head (NDC) is not gated. */
    sdc_nn_model lin;
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, 8, SDC_NN_HEAD_LINEAR);
    CHECK(sdc_nn_model_init(&lin, &cfg) == SDC_OK);
    sdc_nn_model_init_params(&lin, 11);
    CHECK(sdc_sdc_extract(&g, &lin, NULL, &dflt, &st) == SDC_OK && st.gated == 0);
    sdc_nn_model_free(&lin);
    sdc_mesh_free(&off);
    sdc_mesh_free(&on);
    sdc_mesh_free(&on2);
    sdc_mesh_free(&dflt);
    sdc_grid_free(&g);
    sdc_nn_model_free(&m);
}

/* Gaussian noise of std `cells` cells on every node (a fixed LCG and Box-Muller). */
static void add_noise(sdc_grid *g, double cells, uint64_t seed)
{
    uint64_t x = seed * 6364136223846793005ull + 1442695040888963407ull;
    size_t n = g->nx * g->ny * g->nz;
    for (size_t i = 0; i < n; i++) {
        double u[2];
        for (int t = 0; t < 2; t++) {
            x = x * 6364136223846793005ull + 1442695040888963407ull;
            u[t] = ((double)(x >> 11) + 0.5) / 9007199254740992.0;
        }
        double z = sqrt(-2.0 * log(u[0])) * cos(6.283185307179586 * u[1]);
        g->values[i] += (float)(z * cells * g->spacing[0]);
    }
}

static int same_verts(const sdc_mesh *a, const sdc_mesh *b)
{
    return a->nv == b->nv && memcmp(a->verts, b->verts, a->nv * 3 * sizeof(float)) == 0;
}

static void test_noise_fade(void)
{
    sdc_sdc_options o, nofade, off;
    sdc_sdc_options_default(&o);
    CHECK(o.gate_noise_lo == SDC_SDC_GATE_NOISE_LO && o.gate_noise_hi == SDC_SDC_GATE_NOISE_HI);
    CHECK(SDC_SDC_GATE_NOISE_LO >= 0.0 && SDC_SDC_GATE_NOISE_HI > SDC_SDC_GATE_NOISE_LO);
    nofade = o, nofade.gate_noise_hi = 0.0;
    off = o, off.gate_hi = 0.0;
    sdc_nn_model m;
    CHECK(make_model(&m, 8, 11) == 0);
    sdc_mesh a = { 0 }, b = { 0 }, c = { 0 };
    sdc_sdc_stats st;
    /* Clean: the estimate is far below LO, no fade, the mesh of the gate without the fade. */
    sdc_grid g;
    CHECK(make_shape(&g, SDC_SHAPE_SPHERE, 41) == 0);
    CHECK(sdc_sdc_extract(&g, &m, &o, &a, &st) == SDC_OK);
    CHECKF(st.noise < 0.05 && st.gate_fade == 0.0 && st.gated > st.cells / 2,
           "clean: noise %g, fade %g, %zu of %zu gated", st.noise, st.gate_fade, st.gated,
           st.cells);
    CHECK(sdc_sdc_extract(&g, &m, &nofade, &b, &st) == SDC_OK && same_verts(&a, &b));
    CHECK(st.noise == 0.0 && st.gate_fade == 0.0);
    sdc_grid_free(&g);
    /* 1/3-cell noise: the estimate is above HI, the gate is off, the mesh is the network's. */
    CHECK(make_shape(&g, SDC_SHAPE_SPHERE, 41) == 0);
    add_noise(&g, 1.0 / 3.0, 5);
    CHECK(sdc_sdc_extract(&g, &m, &o, &a, &st) == SDC_OK);
    CHECKF(st.noise > SDC_SDC_GATE_NOISE_HI && st.gate_fade == 1.0 && st.gated == 0,
           "noisy: noise %g, fade %g, %zu gated", st.noise, st.gate_fade, st.gated);
    CHECK(sdc_sdc_extract(&g, &m, &off, &b, NULL) == SDC_OK && same_verts(&a, &b));
    CHECK(sdc_sdc_extract(&g, &m, &nofade, &c, &st) == SDC_OK && !same_verts(&a, &c));
    sdc_grid_free(&g);
    /* Between LO and HI: a partial fade, neither the gate in full nor the network alone. */
    CHECK(make_shape(&g, SDC_SHAPE_SPHERE, 41) == 0);
    add_noise(&g, 0.5 * (SDC_SDC_GATE_NOISE_LO + SDC_SDC_GATE_NOISE_HI), 6);
    CHECK(sdc_sdc_extract(&g, &m, &o, &a, &st) == SDC_OK);
    CHECKF(st.gate_fade > 0.05 && st.gate_fade < 0.95, "partial: noise %g, fade %g", st.noise,
           st.gate_fade);
    CHECK(sdc_sdc_extract(&g, &m, &off, &b, NULL) == SDC_OK && !same_verts(&a, &b));
    CHECK(sdc_sdc_extract(&g, &m, &nofade, &c, NULL) == SDC_OK && !same_verts(&a, &c));
    /* Every vertex still strictly inside its cell: between the two inside points. */
    for (size_t v = 0; v < a.nv; v++)
        for (int t = 0; t < 3; t++) {
            double lo = fmin(b.verts[3 * v + t], c.verts[3 * v + t]);
            double hi = fmax(b.verts[3 * v + t], c.verts[3 * v + t]);
            double x = a.verts[3 * v + t], e = 1e-6 * g.spacing[0];
            if (!(x >= lo - e && x <= hi + e)) {
                CHECKF(0, "vertex %zu axis %d: %g outside [%g, %g]", v, t, x, lo, hi);
                v = a.nv;
                break;
            }
        }
    /* Threads: identical. */
    sdc_sdc_options o2 = o;
    o2.threads = 2;
    CHECK(sdc_sdc_extract(&g, &m, &o2, &b, NULL) == SDC_OK && same_verts(&a, &b));
    /* Bad fade thresholds. */
    sdc_sdc_options bad = o;
    bad.gate_noise_lo = 0.3, bad.gate_noise_hi = 0.2;
    CHECK(sdc_sdc_extract(&g, &m, &bad, &a, NULL) == SDC_ERR_INVALID && a.nt == 0);
    bad.gate_noise_lo = NAN, bad.gate_noise_hi = 0.2;
    CHECK(sdc_sdc_extract(&g, &m, &bad, &a, NULL) == SDC_ERR_INVALID);
    sdc_grid_free(&g);
    sdc_mesh_free(&a);
    sdc_mesh_free(&b);
    sdc_mesh_free(&c);
    sdc_nn_model_free(&m);
}

int main(void)
{
    RUN(test_weight);
    RUN(test_spread);
    RUN(test_blend);
    RUN(test_sphere_and_defaults);
    RUN(test_noise_fade);
    return check_report();
}
