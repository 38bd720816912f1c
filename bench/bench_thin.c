/* bench_thin: the cost of `sdc mesh`'s thin-feature pass on a grid file: the checks that decide
 * it (sdc_grid_noise_estimate, sdc_grid_gradient_scale) and sdc_grid_thin_close itself on a
 * fresh copy of the values, each the median of RUNS after a warm-up, one thread.
 *
 *   build/release/bench/bench_thin GRID.npy [RUNS]   (default 11) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "bench_util.h"

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s GRID.npy [RUNS]\n", argv[0]);
        return 2;
    }
    int runs = argc > 2 ? atoi(argv[2]) : 11;
    if (runs < 1 || runs > 1000) runs = 11;
    sdc_grid g;
    sdc_diag d;
    if (sdc_grid_read(&g, argv[1], &d)) {
        fprintf(stderr, "%s: %s\n", argv[1], d.msg);
        return 1;
    }
    size_t nn = g.nx * g.ny * g.nz;
    float *orig = malloc(nn * sizeof *orig);
    double *t[3];
    for (int k = 0; k < 3; k++) t[k] = malloc((size_t)(runs + 1) * sizeof **t);
    if (!orig || !t[0] || !t[1] || !t[2]) return 1;
    memcpy(orig, g.values, nn * sizeof *orig);
    size_t closed = 0;
    sdc_grid_noise ne;
    sdc_grid_gradient gs;
    for (int r = 0; r <= runs; r++) {
        double a = bench_now_ms();
        sdc_grid_noise_estimate(&g, 0.0, 1, &ne);
        double b = bench_now_ms();
        sdc_grid_gradient_scale(&g, 0.0, 1, &gs);
        double c = bench_now_ms();
        memcpy(g.values, orig, nn * sizeof *orig);
        double e = bench_now_ms();
        if (sdc_grid_thin_close(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 1, &closed)) return 1;
        double f = bench_now_ms();
        if (r) t[0][r - 1] = b - a, t[1][r - 1] = c - b, t[2][r - 1] = f - e;
    }
    for (int k = 0; k < 3; k++) qsort(t[k], (size_t)runs, sizeof **t, bench_cmp_double);
    printf("%s: %zu x %zu x %zu nodes; noise estimate %.3f ms (%.4f cell), gradient scale %.3f "
           "ms (%.3f), thin close %.3f ms (%zu nodes closed); median of %d, 1 thread\n",
           argv[1], g.nx, g.ny, g.nz, t[0][runs / 2], ne.sigma, t[1][runs / 2], gs.median,
           t[2][runs / 2], closed, runs);
    free(orig);
    for (int k = 0; k < 3; k++) free(t[k]);
    sdc_grid_free(&g);
    return 0;
}
