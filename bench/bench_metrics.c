/* bench_metrics: times sdc_eval on a pair of ~10k-triangle meshes (the default options:
 * 100k samples per mesh, LSD-P on 64^3 cells, IoU on 64^3 voxels, SI of both meshes), and
 * the self-intersection count alone. The pair: Dual Contouring of the analytic CSG shape at
 * two resolutions (prediction unclamped, ground truth clamped and finer).
 *
 * usage: bench_metrics [THREADS] [RUNS]   (defaults 1 and 5; median of RUNS after a warm-up)
 *        bench_metrics THREADS RUNS MESH...  the self-intersection count alone of each mesh file
 *                                            (best and median of RUNS) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "sdc/sdc.h"
#include "bench_util.h"
#include "sdc/metrics.h"

static int dc_mesh(int res, int clamp, sdc_mesh *m)
{
    sdc_grid g;
    double lo[3] = { -0.5, -0.5, -0.5 }, hi[3] = { 0.5, 0.5, 0.5 };
    if (sdc_grid_init(&g, (size_t)res + 1, (size_t)res + 1, (size_t)res + 1) ||
        sdc_grid_set_bounds(&g, lo, hi) || sdc_grid_fill_shape(&g, SDC_SHAPE_CSG, NULL))
        return -1;
    sdc_dc_options o;
    memset(&o, 0, sizeof o);
    o.clamp = clamp;
    o.threads = 1;
    sdc_status st = sdc_dc_extract(&g, &o, m, NULL);
    sdc_grid_free(&g);
    return st ? -1 : 0;
}

/* sdc_si_count alone on each of the n mesh files. */
static int si_files(int n, char **paths, int threads, int runs)
{
    double *t = malloc((size_t)runs * sizeof *t);
    if (!t) return 1;
    for (int f = 0; f < n; f++) {
        sdc_mesh m = { 0 };
        if (sdc_mesh_read(&m, paths[f], NULL)) {
            fprintf(stderr, "bench_metrics: cannot read %s\n", paths[f]);
            free(t);
            return 1;
        }
        sdc_si_result s;
        sdc_si_count(&m, threads, &s, NULL, NULL); /* warm-up */
        for (int i = 0; i < runs; i++) {
            double t0 = bench_now_s();
            sdc_si_count(&m, threads, &s, NULL, NULL);
            t[i] = bench_now_s() - t0;
        }
        qsort(t, (size_t)runs, sizeof *t, bench_cmp_double);
        printf("sdc_si_count %s: best %.2f ms, median %.2f ms (%zu triangles, %zu pairs tested, "
               "si %zu)\n", paths[f], 1e3 * t[0], 1e3 * t[runs / 2], m.nt, s.tested, s.si);
        sdc_mesh_free(&m);
    }
    free(t);
    return 0;
}

int main(int argc, char **argv)
{
    int threads = argc > 1 ? atoi(argv[1]) : 1, runs = argc > 2 ? atoi(argv[2]) : 5;
    if (threads < 1) threads = 1;
    if (runs < 1) runs = 1;
    if (argc > 3) return si_files(argc - 3, argv + 3, threads, runs);
    sdc_mesh pred = { 0 }, gt = { 0 };
    if (dc_mesh(44, 0, &pred) || dc_mesh(48, 1, &gt)) {
        fprintf(stderr, "bench_metrics: cannot build the meshes\n");
        return 1;
    }
    printf("pred: DC of csg at 44^3, %zu triangles; gt: clamped DC at 48^3, %zu triangles; "
           "%d thread(s), median of %d\n", pred.nt, gt.nt, threads, runs);
    struct { const char *name; unsigned skip; } cfg[] = {
        { "sdc_eval (all metrics)", 0 },
        { "  without IoU", SDC_EVAL_SKIP_IOU },
        { "  without LSD-P", SDC_EVAL_SKIP_LSDP },
        { "  without SI", SDC_EVAL_SKIP_SI },
        { "  samples only (no IoU, LSD-P, SI)", SDC_EVAL_SKIP_IOU | SDC_EVAL_SKIP_LSDP | SDC_EVAL_SKIP_SI },
    };
    double *t = malloc((size_t)runs * sizeof *t);
    sdc_eval_result ref, r;
    for (size_t c = 0; c < sizeof cfg / sizeof cfg[0]; c++) {
        sdc_eval_options o;
        memset(&o, 0, sizeof o);
        o.threads = threads;
        o.skip = cfg[c].skip;
        sdc_diag d = { { 0 }, 0, 0 };
        if (sdc_eval(&pred, &gt, &o, &r, &d)) { /* warm-up, and the reference numbers */
            fprintf(stderr, "bench_metrics: sdc_eval failed: %s\n", d.msg);
            return 1;
        }
        if (c == 0) ref = r;
        for (int i = 0; i < runs; i++) {
            double t0 = bench_now_s();
            sdc_eval(&pred, &gt, &o, &r, NULL);
            t[i] = bench_now_s() - t0;
            /* The result must not change between runs. */
            if (r.cd != ref.cd || r.nc != ref.nc) {
                fprintf(stderr, "bench_metrics: results differ between runs\n");
                return 1;
            }
        }
        qsort(t, (size_t)runs, sizeof *t, bench_cmp_double);
        printf("%-40s %9.1f ms\n", cfg[c].name, 1e3 * t[runs / 2]);
    }
    for (int i = 0; i < runs; i++) {
        sdc_si_result s;
        double t0 = bench_now_s();
        sdc_si_count(&pred, threads, &s, NULL, NULL);
        t[i] = bench_now_s() - t0;
        r.si_pred = s;
    }
    qsort(t, (size_t)runs, sizeof *t, bench_cmp_double);
    printf("%-40s %9.2f ms  (%zu triangles, %zu pairs tested, si %zu)\n", "sdc_si_count (pred)",
           1e3 * t[runs / 2], pred.nt, r.si_pred.tested, r.si_pred.si);
    printf("reference: cd %.4f nc %.2f f1 %.2f ecd %.4f p2s %.4f lsd-a %.4f lsd-p %.4f iou %.2f "
           "si %zu (x1e3 / %%)\n", 1e3 * ref.cd, 100 * ref.nc, 100 * ref.f1, 1e3 * ref.ecd,
           1e3 * ref.p2s, 1e3 * ref.lsd_a, 1e3 * ref.lsd_p, 100 * ref.iou, ref.si_pred.si);
    free(t);
    sdc_mesh_free(&pred);
    sdc_mesh_free(&gt);
    return 0;
}
