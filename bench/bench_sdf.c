/* bench_sdf: mesh to SDF timing, verified against a brute-force double-precision reference.
 *
 * usage: bench_sdf [--mesh PATH] [--subdiv K] [--res N]... [--runs R] [--threads T]
 *                  [--check M] [--margin F] [--write-mesh PATH] [--write-grid PATH]
 * Defaults: ../shared/data/meshes/occt-mal_ecrou.stl subdivided once (1 -> 4 midpoint
 * subdivision, same surface: 11,544 -> 46,176 triangles), --res 64 128 256, 5 runs (3 at 256),
 * 1 thread, M = 4000 check nodes (half uniformly random, half within 2 cells of the surface),
 * normalised with the default margin (1/32).
 * Verification (at the first resolution): at the M check nodes, the distance against the
 * minimum over all triangles and the sign against the exact winding number (sum of all
 * solid angles, inside iff >= 0.5); on the full grid, the propagated signs against the
 * hierarchical winding number evaluated at every node. Then each resolution is timed: one
 * warm-up, R runs, median / min / max wall time of sdc_sdf_from_mesh (BVH build included).
 * --write-grid writes the grid of the first resolution as .npy; --write-mesh writes the
 * subdivided mesh in grid coordinates (the normalising transform applied, rounded to float), by
 * extension (.ply, .obj, .stl, .off). Both are for bench/compare_sdf.py (OpenVDB side by side). */
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include "sdc/sdc.h"
#include "bench_util.h"
#include "sdc/geom.h"
#include "sdc/sdf.h"

#define PI 3.14159265358979323846

typedef struct edge_mid { uint64_t key; uint32_t mid; } edge_mid;

static int cmp_edge(const void *a, const void *b)
{
    uint64_t x = ((const edge_mid *)a)->key, y = ((const edge_mid *)b)->key;
    return x < y ? -1 : x > y;
}

/* 1 -> 4 midpoint subdivision; one new vertex per undirected edge, so a closed mesh stays
 * closed. The surface is unchanged (midpoints of float vertices, rounded to float). */
static int subdivide(sdc_mesh *m)
{
    size_t nt = m->nt, ne = 3 * nt;
    edge_mid *e = malloc(ne * sizeof *e);
    if (!e) return -1;
    for (size_t t = 0; t < nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t a = m->tris[3 * t + k], b = m->tris[3 * t + (k + 1) % 3];
            e[3 * t + k].key = a < b ? ((uint64_t)a << 32 | b) : ((uint64_t)b << 32 | a);
            e[3 * t + k].mid = (uint32_t)(3 * t + k);
        }
    qsort(e, ne, sizeof *e, cmp_edge);
    uint32_t *mid = malloc(ne * sizeof *mid);
    size_t nv0 = m->nv, nu = 0;
    for (size_t i = 0; i < ne; i++)
        if (i == 0 || e[i].key != e[i - 1].key) nu++;
    if (!mid || sdc_mesh_reserve(m, nv0 + nu, 4 * nt)) return -1;
    for (size_t i = 0; i < ne; i++) {
        if (i == 0 || e[i].key != e[i - 1].key) {
            uint32_t a = (uint32_t)(e[i].key >> 32), b = (uint32_t)e[i].key;
            const float *pa = m->verts + 3 * (size_t)a, *pb = m->verts + 3 * (size_t)b;
            sdc_mesh_push_vertex(m, 0.5f * (pa[0] + pb[0]), 0.5f * (pa[1] + pb[1]), 0.5f * (pa[2] + pb[2]));
        }
        mid[e[i].mid] = (uint32_t)(m->nv - 1);
    }
    uint32_t *old = malloc(3 * nt * sizeof *old);
    if (!old) return -1;
    memcpy(old, m->tris, 3 * nt * sizeof *old);
    m->nt = 0;
    for (size_t t = 0; t < nt; t++) {
        uint32_t a = old[3 * t], b = old[3 * t + 1], c = old[3 * t + 2];
        uint32_t ab = mid[3 * t], bc = mid[3 * t + 1], ca = mid[3 * t + 2];
        sdc_mesh_push_triangle(m, a, ab, ca);
        sdc_mesh_push_triangle(m, ab, b, bc);
        sdc_mesh_push_triangle(m, ca, bc, c);
        sdc_mesh_push_triangle(m, ab, bc, ca);
    }
    free(old);
    free(mid);
    free(e);
    return 0;
}

static uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static const char *default_mesh(void)
{
    static const char *cands[] = { "../shared/data/meshes/occt-mal_ecrou.stl",
                                   "../../shared/data/meshes/occt-mal_ecrou.stl",
                                   "/work/shared/data/meshes/occt-mal_ecrou.stl" };
    for (size_t i = 0; i < sizeof cands / sizeof cands[0]; i++)
        if (access(cands[i], R_OK) == 0) return cands[i];
    return cands[0];
}

int main(int argc, char **argv)
{
    const char *path = default_mesh();
    const char *write_mesh = NULL, *write_grid = NULL;
    int subdiv = 1, runs = -1, threads = 1, check = 4000;
    double margin = SDC_SDF_DEFAULT_MARGIN;
    size_t res[8];
    int nres = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--mesh") && i + 1 < argc) path = argv[++i];
        else if (!strcmp(argv[i], "--subdiv") && i + 1 < argc) subdiv = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--res") && i + 1 < argc && nres < 8) res[nres++] = (size_t)atol(argv[++i]);
        else if (!strcmp(argv[i], "--runs") && i + 1 < argc) runs = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc) threads = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--check") && i + 1 < argc) check = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--margin") && i + 1 < argc) margin = atof(argv[++i]);
        else if (!strcmp(argv[i], "--write-mesh") && i + 1 < argc) write_mesh = argv[++i];
        else if (!strcmp(argv[i], "--write-grid") && i + 1 < argc) write_grid = argv[++i];
        else {
            fprintf(stderr, "usage: bench_sdf [--mesh PATH] [--subdiv K] [--res N]... [--runs R] "
                            "[--threads T] [--check M] [--margin F] [--write-mesh PATH] "
                            "[--write-grid PATH]\n");
            return 2;
        }
    }
    if (nres == 0) {
        res[0] = 64;
        res[1] = 128;
        res[2] = 256;
        nres = 3;
    }
    sdc_mesh m = { 0 };
    sdc_diag d = { { 0 }, 0, 0 };
    if (sdc_mesh_read(&m, path, &d)) {
        fprintf(stderr, "bench_sdf: %s\n", d.msg);
        return 1;
    }
    size_t nt0 = m.nt;
    for (int k = 0; k < subdiv; k++)
        if (subdivide(&m)) {
            fprintf(stderr, "bench_sdf: out of memory\n");
            return 1;
        }
    sdc_sdf_transform xf;
    if (sdc_sdf_normalize(&m, margin, &xf, &d)) {
        fprintf(stderr, "bench_sdf: %s\n", d.msg);
        return 1;
    }
    printf("mesh %s: %zu triangles, subdivided %d time(s) -> %zu triangles, %zu vertices, closed %d\n",
           path, nt0, subdiv, m.nt, m.nv, sdc_sdf_mesh_is_closed(&m));
    printf("threads %d, normalised (margin %g, scale %.6g)\n", threads, margin, xf.scale);

    /* ---- verification at the first resolution ---- */
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, res[0]);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.threads = threads;
    sdc_grid g, gw;
    sdc_sdf_stats st;
    if (sdc_sdf_from_mesh(&m, &xf, &dom, &o, &g, &st, &d)) {
        fprintf(stderr, "bench_sdf: %s\n", d.msg);
        return 1;
    }
    sdc_sdf_options ow = o;
    ow.sign = SDC_SDF_SIGN_WINDING;
    ow.threads = omp_get_num_procs();
    sdc_sdf_from_mesh(&m, &xf, &dom, &ow, &gw, NULL, &d);
    size_t n = g.nx * g.ny * g.nz, full_mismatch = 0;
    for (size_t x = 0; x < n; x++)
        if ((g.values[x] < 0) != (gw.values[x] < 0)) full_mismatch++;
    /* Bounding-box diagonal of the normalised mesh: 2 * (0.5 - margin). */
    double diag = 2 * (0.5 - margin), h = g.spacing[0];
    sdc_bvh bvh;
    sdc_bvh_build_mesh(&bvh, &m, xf.scale, xf.translate, NULL, &d);
    size_t *near = malloc(n * sizeof *near), nnear = 0;
    for (size_t x = 0; x < n; x++)
        if (fabs(g.values[x]) < 2 * h) near[nnear++] = x;
    size_t *pick = malloc((size_t)check * sizeof *pick);
    uint64_t seed = 12345;
    for (int c = 0; c < check; c++)
        pick[c] = (c % 2 && nnear) ? near[rng_next(&seed) % nnear] : rng_next(&seed) % n;
    double maxerr = 0;
    size_t sign_err = 0, sign_amb = 0;
    double t0 = bench_now_s();
#pragma omp parallel for schedule(dynamic, 8) reduction(max : maxerr) reduction(+ : sign_err, sign_amb)
    for (int c = 0; c < check; c++) {
        size_t x = pick[c], i = x / (g.ny * g.nz), j = (x / g.nz) % g.ny, k = x % g.nz;
        double p[3] = { g.origin[0] + g.spacing[0] * (double)i, g.origin[1] + g.spacing[1] * (double)j,
                        g.origin[2] + g.spacing[2] * (double)k };
        double best = INFINITY, w = 0;
        for (size_t t = 0; t < bvh.n_tris; t++) {
            const double *v = bvh.tri_verts + 9 * t;
            double d2 = sdc_tri_closest_point(p, v, v + 3, v + 6, NULL);
            if (d2 < best) best = d2;
            w += sdc_tri_solid_angle(p, v, v + 3, v + 6);
        }
        w /= 4 * PI;
        double dref = sqrt(best), err = fabs(fabs((double)g.values[x]) - dref);
        if (err > maxerr) maxerr = err;
        int in_ref = w >= 0.5, in = g.values[x] < 0;
        if (dref < 1e-6 * diag) sign_amb += in != in_ref; /* on the surface: sign immaterial */
        else sign_err += in != in_ref;
    }
    double tref = bench_now_s() - t0;
    printf("verify %zu^3 cells: %d check nodes (%zu within 2 cells), brute force %.1f s: max |d - d_ref| = "
           "%.3g = %.3g of the bbox diagonal; sign errors %zu (plus %zu within 1e-6 diag of the surface); "
           "full grid: propagated vs per-node winding signs differ at %zu of %zu nodes; %zu components\n",
           res[0], check, nnear, tref, maxerr, maxerr / diag, sign_err, sign_amb, full_mismatch, n,
           st.components);
    sdc_bvh_free(&bvh);
    sdc_grid_free(&gw);
    free(near);
    free(pick);
    /* Determinism across thread counts. */
    sdc_sdf_options o2 = o;
    o2.threads = 2;
    sdc_grid g2;
    sdc_sdf_from_mesh(&m, &xf, &dom, &o2, &g2, NULL, &d);
    printf("1 vs 2 threads: %s\n", memcmp(g.values, g2.values, n * sizeof(float)) ? "DIFFERENT" : "identical bytes");
    sdc_grid_free(&g2);
    if (write_grid && sdc_grid_write_npy(&g, write_grid, &d)) {
        fprintf(stderr, "bench_sdf: %s\n", d.msg);
        return 1;
    }
    sdc_grid_free(&g);
    int ok = maxerr / diag < 1e-5 && sign_err == 0;

    /* ---- timing ---- */
    for (int r = 0; r < nres; r++) {
        sdc_sdf_domain_ndc(&dom, res[r]);
        int R = runs > 0 ? runs : (res[r] >= 256 ? 3 : 5);
        double *ts = malloc((size_t)R * sizeof *ts);
        sdc_grid gg;
        sdc_sdf_from_mesh(&m, &xf, &dom, &o, &gg, &st, &d); /* warm-up */
        sdc_grid_free(&gg);
        for (int k = 0; k < R; k++) {
            double a = bench_now_s();
            sdc_sdf_from_mesh(&m, &xf, &dom, &o, &gg, &st, &d);
            ts[k] = bench_now_s() - a;
            sdc_grid_free(&gg);
        }
        qsort(ts, (size_t)R, sizeof *ts, bench_cmp_double);
        size_t nodes = (res[r] + 1) * (res[r] + 1) * (res[r] + 1);
        printf("res %zu (%zu nodes), %d threads: median %.1f ms (min %.1f, max %.1f, %d runs), "
               "%.2f Mnodes/s, %zu sign components, %zu inside\n",
               res[r], nodes, threads, 1e3 * ts[R / 2], 1e3 * ts[0], 1e3 * ts[R - 1], R,
               nodes / ts[R / 2] * 1e-6, st.components, st.inside);
        free(ts);
    }
    if (write_mesh) {
        for (size_t v = 0; v < m.nv; v++)
            for (int c = 0; c < 3; c++)
                m.verts[3 * v + c] = (float)(xf.scale * m.verts[3 * v + c] + xf.translate[c]);
        if (sdc_mesh_write(&m, write_mesh, &d)) {
            fprintf(stderr, "bench_sdf: %s\n", d.msg);
            return 1;
        }
    }
    sdc_mesh_free(&m);
    printf("%s\n", ok ? "verification passed" : "VERIFICATION FAILED");
    return ok ? 0 : 1;
}
