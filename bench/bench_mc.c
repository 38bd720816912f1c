/* Benchmark: Marching Cubes 33 (sdc_mc_extract) on analytic grids.
 *
 *   build/release/bench/bench_mc [--runs R] [--sizes 64,128,256] [--threads 1,2]
 *                                [--shapes sphere,torus,csg] [--npy DIR] [--fresh]
 *
 * Grids: n nodes per axis on [-0.5, 0.5]^3 (sdc_grid_fill_shape, level 0). For each shape and
 * size it first checks the result (identical bytes for every thread count; at n <= 128 also a
 * closed oriented manifold with the shape's Euler characteristic), then times one warm-up and R
 * runs per thread count and prints the median and minimum milliseconds, Mvoxel/s (grid nodes per
 * second), vertices and triangles. --npy DIR also writes each grid as DIR/<shape>_<n>.npy, the
 * input of bench/compare_mc.py. By default the runs extract into the same sdc_mesh (its storage
 * is reused); --fresh starts each run from an empty mesh (allocation and first-touch page
 * faults included, as a one-shot caller sees it). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "sdc/sdc.h"
#include "bench_util.h"

static int parse_shapes(const char *s, sdc_shape *out, int max)
{
    int n = 0;
    char buf[64];
    while (*s && n < max) {
        size_t len = strcspn(s, ",");
        if (len == 0 || len >= sizeof buf) return -1;
        memcpy(buf, s, len);
        buf[len] = 0;
        if (sdc_shape_parse(buf, &out[n++])) return -1;
        s += len + (s[len] == ',');
    }
    return n;
}

static int same_mesh(const sdc_mesh *a, const sdc_mesh *b)
{
    return a->nv == b->nv && a->nt == b->nt &&
           !memcmp(a->verts, b->verts, a->nv * 3 * sizeof(float)) &&
           !memcmp(a->tris, b->tris, a->nt * 3 * sizeof(uint32_t));
}

int main(int argc, char **argv)
{
    int runs = 7, sizes[8] = { 64, 128, 256 }, nsizes = 3, threads[8] = { 1, 2 }, nthreads = 2;
    sdc_shape shapes[8] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_CSG };
    int nshapes = 3;
    const char *npy_dir = NULL;
    int fresh = 0;
    for (int a = 1; a < argc; a++) {
        if (!strcmp(argv[a], "--runs") && a + 1 < argc) runs = atoi(argv[++a]);
        else if (!strcmp(argv[a], "--sizes") && a + 1 < argc) nsizes = bench_parse_ints(argv[++a], sizes, 8);
        else if (!strcmp(argv[a], "--threads") && a + 1 < argc) nthreads = bench_parse_ints(argv[++a], threads, 8);
        else if (!strcmp(argv[a], "--shapes") && a + 1 < argc) nshapes = parse_shapes(argv[++a], shapes, 8);
        else if (!strcmp(argv[a], "--npy") && a + 1 < argc) npy_dir = argv[++a];
        else if (!strcmp(argv[a], "--fresh")) fresh = 1;
        else {
            fprintf(stderr, "usage: %s [--runs R] [--sizes 64,128,256] [--threads 1,2] "
                            "[--shapes sphere,torus,csg] [--npy DIR] [--fresh]\n", argv[0]);
            return 2;
        }
    }
    if (runs < 1 || nsizes < 1 || nthreads < 1 || nshapes < 1) {
        fprintf(stderr, "bench_mc: bad arguments\n");
        return 2;
    }
    static const long long euler[SDC_SHAPE_COUNT] = { 2, 0, 2, 0 };
    printf("%-7s %5s %7s %10s %10s %10s %10s %10s\n", "shape", "n", "threads", "median_ms",
           "min_ms", "Mvoxel/s", "vertices", "triangles");
    int failed = 0;
    for (int si = 0; si < nshapes; si++)
        for (int zi = 0; zi < nsizes; zi++) {
            size_t n = (size_t)sizes[zi];
            sdc_grid g;
            if (sdc_grid_init(&g, n, n, n) || sdc_grid_fill_shape(&g, shapes[si], NULL)) {
                fprintf(stderr, "bench_mc: cannot build a %zu^3 grid\n", n);
                return 1;
            }
            if (npy_dir) {
                char path[1024];
                snprintf(path, sizeof path, "%s/%s_%zu.npy", npy_dir, sdc_shape_name(shapes[si]), n);
                sdc_diag d;
                if (sdc_grid_write_npy(&g, path, &d)) {
                    fprintf(stderr, "bench_mc: %s: %s\n", path, d.msg);
                    return 1;
                }
            }
            /* check first: same bytes for every thread count, closed manifold */
            sdc_mesh ref = { 0 };
            sdc_mc_options o0 = { 0.0f, threads[0] };
            if (sdc_mc_extract(&g, &o0, &ref, NULL)) return 1;
            for (int ti = 1; ti < nthreads; ti++) {
                sdc_mesh m = { 0 };
                sdc_mc_options o = { 0.0f, threads[ti] };
                if (sdc_mc_extract(&g, &o, &m, NULL) || !same_mesh(&m, &ref)) {
                    fprintf(stderr, "bench_mc: %s %zu: output differs with %d threads\n",
                            sdc_shape_name(shapes[si]), n, threads[ti]);
                    failed = 1;
                }
                sdc_mesh_free(&m);
            }
            if (n <= 128) {
                sdc_mesh_topology tp;
                if (sdc_mesh_topology_compute(&ref, &tp) || tp.boundary_edges ||
                    tp.nonmanifold_edges || tp.misoriented_edges || tp.euler != euler[shapes[si]]) {
                    fprintf(stderr, "bench_mc: %s %zu: not a closed manifold of the right genus\n",
                            sdc_shape_name(shapes[si]), n);
                    failed = 1;
                }
            }
            for (int ti = 0; ti < nthreads; ti++) {
                sdc_mc_options o = { 0.0f, threads[ti] };
                sdc_mesh m = { 0 };
                double *t = malloc((size_t)runs * sizeof *t);
                if (!t) return 1;
                sdc_mc_extract(&g, &o, &m, NULL); /* warm-up */
                for (int r = 0; r < runs; r++) {
                    if (fresh) sdc_mesh_free(&m);
                    double t0 = bench_now_ms();
                    sdc_mc_extract(&g, &o, &m, NULL);
                    t[r] = bench_now_ms() - t0;
                }
                qsort(t, (size_t)runs, sizeof *t, bench_cmp_double);
                double med = runs % 2 ? t[runs / 2] : 0.5 * (t[runs / 2 - 1] + t[runs / 2]);
                printf("%-7s %5zu %7d %10.2f %10.2f %10.1f %10zu %10zu\n", sdc_shape_name(shapes[si]),
                       n, threads[ti], med, t[0], (double)(n * n * n) / (med * 1e3), m.nv, m.nt);
                fflush(stdout);
                free(t);
                sdc_mesh_free(&m);
            }
            sdc_mesh_free(&ref);
            sdc_grid_free(&g);
        }
    return failed;
}
