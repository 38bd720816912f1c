/* Benchmark: dual connectivity alone and full Dual Contouring on analytic grids.
 *
 *   build/release/bench/bench_dc [--runs R] [--sizes 64,128,256] [--threads 1,2]
 *
 * For each shape and grid size (nodes per axis) it first checks the result (identical bytes
 * for every thread count tested, no boundary or misoriented edges), then times one warm-up
 * and R runs per thread count and prints the median and minimum milliseconds, Mvoxel/s
 * (grid nodes per second), triangles and QEF fallbacks. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "sdc/sdc.h"
#include "bench_util.h"

typedef struct timing {
    double median, min;
} timing;

static timing summarise(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, bench_cmp_double);
    timing r = { n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]), t[0] };
    return r;
}

int main(int argc, char **argv)
{
    int runs = 7, sizes[8] = { 64, 128, 256 }, nsizes = 3, threads[8] = { 1, 2 }, nthreads = 2;
    for (int a = 1; a < argc; a++) {
        if (!strcmp(argv[a], "--runs") && a + 1 < argc) {
            runs = atoi(argv[++a]);
        } else if (!strcmp(argv[a], "--sizes") && a + 1 < argc) {
            nsizes = bench_parse_ints(argv[++a], sizes, 8);
        } else if (!strcmp(argv[a], "--threads") && a + 1 < argc) {
            nthreads = bench_parse_ints(argv[++a], threads, 8);
        } else {
            fprintf(stderr, "usage: %s [--runs R] [--sizes 64,128,256] [--threads 1,2]\n", argv[0]);
            return 2;
        }
    }
    if (runs < 1 || runs > 100 || nsizes < 1 || nthreads < 1) {
        fprintf(stderr, "bench_dc: bad arguments\n");
        return 2;
    }
    double *t = malloc((size_t)runs * sizeof *t);
    const sdc_shape shapes[] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_CSG };
    printf("%-7s %5s %3s %-5s %10s %10s %9s %10s %9s %9s\n", "shape", "n", "thr", "stage",
           "median_ms", "min_ms", "Mvox/s", "triangles", "cells", "fallback");
    int failed = 0;
    for (int si = 0; si < nsizes; si++)
        for (size_t sh = 0; sh < sizeof shapes / sizeof shapes[0]; sh++) {
            size_t n = (size_t)sizes[si];
            sdc_grid g;
            if (sdc_grid_init(&g, n, n, n) || sdc_grid_fill_shape(&g, shapes[sh], NULL)) {
                fprintf(stderr, "bench_dc: cannot make a %zu^3 grid\n", n);
                return 1;
            }
            double mvox = (double)n * n * n * 1e-6;
            /* Check first: every thread count gives the same bytes, and the mesh is closed
             * and consistently oriented. */
            sdc_mesh ref = { 0 };
            sdc_dc_stats rs;
            sdc_dc_options o = { 0.0f, 0, 0.0, threads[0] };
            if (sdc_dc_extract(&g, &o, &ref, &rs)) {
                fprintf(stderr, "bench_dc: extraction failed\n");
                return 1;
            }
            sdc_mesh_topology topo;
            if (sdc_mesh_topology_compute(&ref, &topo) || topo.boundary_edges ||
                topo.misoriented_edges) {
                fprintf(stderr, "bench_dc: %s %zu: mesh not closed/oriented\n",
                        sdc_shape_name(shapes[sh]), n);
                failed = 1;
            }
            for (int ti = 0; ti < nthreads; ti++) {
                sdc_mesh m = { 0 };
                sdc_dc_stats st;
                o.threads = threads[ti];
                if (sdc_dc_extract(&g, &o, &m, &st) || m.nv != ref.nv || m.nt != ref.nt ||
                    memcmp(m.verts, ref.verts, m.nv * 3 * sizeof(float)) ||
                    memcmp(m.tris, ref.tris, m.nt * 3 * sizeof(uint32_t))) {
                    fprintf(stderr, "bench_dc: %d threads differ from %d\n", threads[ti],
                            threads[0]);
                    failed = 1;
                }
                /* connectivity alone */
                for (int r = -1; r < runs; r++) {
                    sdc_dual d;
                    double t0 = bench_now_ms();
                    sdc_dual_build(&g, 0.0f, threads[ti], &d);
                    double t1 = bench_now_ms();
                    sdc_dual_free(&d);
                    if (r >= 0) t[r] = t1 - t0;
                }
                timing tc = summarise(t, runs);
                printf("%-7s %5zu %3d %-5s %10.2f %10.2f %9.1f %10zu %9zu %9s\n",
                       sdc_shape_name(shapes[sh]), n, threads[ti], "conn", tc.median, tc.min,
                       mvox / (tc.median * 1e-3), 2 * st.quads, st.cells, "-");
                /* full DC: connectivity + QEF solve + mesh */
                for (int r = -1; r < runs; r++) {
                    double t0 = bench_now_ms();
                    sdc_dc_extract(&g, &o, &m, &st);
                    double t1 = bench_now_ms();
                    if (r >= 0) t[r] = t1 - t0;
                }
                timing td = summarise(t, runs);
                printf("%-7s %5zu %3d %-5s %10.2f %10.2f %9.1f %10zu %9zu %9zu\n",
                       sdc_shape_name(shapes[sh]), n, threads[ti], "dc", td.median, td.min,
                       mvox / (td.median * 1e-3), m.nt, st.cells, st.fallbacks);
                fflush(stdout);
                sdc_mesh_free(&m);
            }
            sdc_mesh_free(&ref);
            sdc_grid_free(&g);
        }
    free(t);
    return failed;
}
