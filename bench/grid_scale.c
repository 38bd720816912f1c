/* The evidence behind sdc mesh's warning on fields that are not distances (sdc/grid.h,
 * sdc_grid_gradient_scale): each grid file's median gradient steepness at its level set, then
 * the smallest and largest over the files given.
 *
 *   build/release/bench/grid_scale [--level L] GRID...
 *
 * The figures of include/sdc/grid.h and docs/RESULTS.md: `bench/grid_scale
 * data/dataset/grids/64/NAME.npy` for every NAME (and at 32, 128) for exact SDFs, the same after `sdc noise --std
 * 0.3333333` for noisy ones, and `bench/grid_scale out/svr/capacitor/pred/K.npy` for every K, for a
 * decoder's predictions (bench/svr/stage1). Files that cannot be read are reported and
 * skipped; the exit status is 1 if none could be measured. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"

int main(int argc, char **argv)
{
    double level = 0.0, lo = 1e300, hi = -1e300;
    const char *wlo = NULL, *whi = NULL;
    int measured = 0, verbose = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--level") && i + 1 < argc) {
            level = atof(argv[++i]);
            continue;
        }
        if (!strcmp(argv[i], "-v")) {
            verbose = 1;
            continue;
        }
        sdc_grid g;
        sdc_diag d;
        if (sdc_grid_read_mapped(&g, argv[i], &d)) {
            fprintf(stderr, "grid_scale: %s\n", d.msg);
            continue;
        }
        sdc_grid_gradient s;
        if (sdc_grid_gradient_scale(&g, level, 2, &s) == SDC_OK && s.samples >= 64) {
            measured++;
            if (verbose) printf("%.3f %zu %s\n", s.median, s.samples, argv[i]);
            if (s.median < lo) lo = s.median, wlo = argv[i];
            if (s.median > hi) hi = s.median, whi = argv[i];
        }
        sdc_grid_free(&g);
    }
    if (!measured) {
        fprintf(stderr, "usage: grid_scale [--level L] [-v] GRID... (no grid measured)\n");
        return 1;
    }
    printf("%d grids: median steepness %.3f (%s) .. %.3f (%s)\n", measured, lo, wlo, hi, whi);
    return 0;
}
