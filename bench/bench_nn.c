/* Benchmark of the neural core: NDC's 64-channel network at the sign-changing cells of an SDF
 * grid, sparse (this library) against dense PyTorch (bench/torch_ndc.py) on the same grid,
 * same weights, in the same run; then larger grids (time, memory) and one training step.
 *
 *   build/release/bench/bench_nn [--sizes 64,128,256] [--shape csg] [--grid FILE]
 *                                [--reps 5] [--threads 2] [--no-torch] [--no-train]
 * A size N means N cells per axis, (N+1)^3 nodes (NDC's convention). --grid FILE (any format
 * sdc_grid_read reads) replaces the analytic grid of the first size. Checks before timing:
 * the torch run reports the largest output difference. Times are medians after a warm-up.
 * "forward" includes sdc_nn_ws_init (fresh pages are first touched there), as a one-shot
 * caller sees it; the warm-workspace figure is the forward alone (the GMAC/s of the kernels). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include "sdc/nn.h"
#include "sdc/analytic.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}
static double median(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, cmp_d);
    return n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

static double maxrss_mb(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_maxrss / 1024.0;
}

static size_t plan_bytes(const sdc_nn_plan *p)
{
    size_t b = 0;
    for (int l = 0; l < p->nlevels; l++) {
        b += p->n[l] * 3 * sizeof(int32_t);
        if (p->nbr[l]) b += p->n[l] * 9 * sizeof(uint32_t);
        if (p->inv[l]) b += p->n[l] * 27 * sizeof(uint32_t);
    }
    return b;
}

static double macs(const sdc_nn_model *m, const sdc_nn_plan *p)
{
    double s = 0;
    int lev = 0;
    for (int i = 0; i < m->cfg.nlayers; i++) {
        lev += m->cfg.kernel[i] == 3;
        s += (double)p->n[lev] * (m->cfg.kernel[i] == 3 ? 27.0 : 1.0) * m->cfg.channels[i] *
             m->cfg.channels[i + 1];
    }
    return s;
}

static int write_raw(const char *path, const void *data, size_t bytes)
{
    FILE *f = fopen(path, "wb");
    if (!f) return 0;
    int ok = fwrite(data, 1, bytes, f) == bytes;
    return fclose(f) == 0 && ok;
}

int main(int argc, char **argv)
{
    int sizes[8] = { 64, 128, 256 }, nsizes = 3, reps = 5, threads = 2, do_torch = 1, do_train = 1;
    const char *shape_name = "csg", *grid_path = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--sizes") && i + 1 < argc) {
            nsizes = 0;
            for (char *s = strtok(argv[++i], ","); s && nsizes < 8; s = strtok(NULL, ","))
                sizes[nsizes++] = atoi(s);
        } else if (!strcmp(argv[i], "--shape") && i + 1 < argc) shape_name = argv[++i];
        else if (!strcmp(argv[i], "--grid") && i + 1 < argc) grid_path = argv[++i];
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc) reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc) threads = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--no-torch")) do_torch = 0;
        else if (!strcmp(argv[i], "--no-train")) do_train = 0;
        else { fprintf(stderr, "usage: see bench/bench_nn.c\n"); return 2; }
    }
    if (reps < 1 || reps > 100) reps = 5;
    sdc_shape shape;
    if (sdc_shape_parse(shape_name, &shape)) { fprintf(stderr, "unknown shape\n"); return 2; }
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, 64, SDC_NN_HEAD_SIGMOID);
    sdc_nn_model m;
    if (sdc_nn_model_init(&m, &cfg) || sdc_nn_model_alloc_train(&m)) return 1;
    sdc_nn_model_init_params(&m, 1);
    printf("bench_nn: NDC CNN_3d_rec7, 64 channels, %zu parameters, kernel %s, %d threads\n",
           m.nparams, sdc_nn_kernel_name(), threads);

    for (int si = 0; si < nsizes; si++) {
        int N = sizes[si];
        sdc_grid g;
        sdc_diag d;
        char gname[300];
        if (si == 0 && grid_path) {
            if (sdc_grid_read(&g, grid_path, &d)) { fprintf(stderr, "%s: %s\n", grid_path, d.msg); return 1; }
            snprintf(gname, sizeof gname, "%s", grid_path);
        } else {
            if (sdc_grid_init(&g, (size_t)N + 1, (size_t)N + 1, (size_t)N + 1)) return 1;
            sdc_grid_fill_shape(&g, shape, NULL);
            snprintf(gname, sizeof gname, "analytic %s", shape_name);
        }
        float scale = sdc_nn_grid_scale(&g);
        double rss0 = maxrss_mb();
        double t0 = now();
        uint32_t *cells;
        size_t nc;
        if (sdc_nn_surface_cells(&g, &cells, &nc)) return 1;
        double t_cells = now() - t0;
        sdc_nn_plan plan;
        sdc_nn_ws ws;
        double tp[100], tf[100], tw[100];
        float *out = NULL;
        for (int r = 0; r <= reps; r++) { /* r = 0 is the warm-up */
            t0 = now();
            if (sdc_nn_plan_build(&plan, 3, g.nx, g.ny, g.nz, cells, nc, 0, threads)) return 1;
            double t1 = now();
            if (sdc_nn_ws_init(&ws, &m, &plan, 0)) return 1;
            if (!out) out = malloc((plan.n[3] * 3 + 1) * sizeof(float));
            if (sdc_nn_forward(&m, &plan, &ws, &g, scale, out, threads)) return 1;
            double t2 = now();
            /* again on the same (now warm) workspace: the forward alone, without the first
             * touch of fresh workspace pages */
            if (sdc_nn_forward(&m, &plan, &ws, &g, scale, out, threads)) return 1;
            double t3 = now();
            if (r > 0) { tp[r - 1] = t1 - t0; tf[r - 1] = t2 - t1; tw[r - 1] = t3 - t2; }
            if (r < reps) { sdc_nn_ws_free(&ws); sdc_nn_plan_free(&plan); }
        }
        double mp = median(tp, reps), mf = median(tf, reps), mw = median(tw, reps);
        double gmac = macs(&m, &plan) * 1e-9;
        size_t netbytes = plan_bytes(&plan) + sdc_nn_ws_bytes(&m, &plan, 0);
        printf("\n[%s, %zux%zux%zu nodes] %zu sign-change cells; sites per level %zu %zu %zu %zu\n",
               gname, g.nx, g.ny, g.nz, nc, plan.n[0], plan.n[1], plan.n[2], plan.n[3]);
        printf("  sparse inference: cells %.4f s + plan %.4f s + forward %.4f s = %.4f s "
               "(median of %d; forward = workspace init + first forward); %.2f GMAC, "
               "%.1f GMAC/s in the forward\n",
               t_cells, mp, mf, t_cells + mp + mf, reps, gmac, gmac / mf);
        printf("  forward again on the warm workspace: %.4f s (median of %d), %.1f GMAC/s\n",
               mw, reps, gmac / mw);
        double dense_act = pow((double)g.nx + 4, 3) * 64 * 4 * 2 / 1048576.0;
        printf("  memory: plan + workspace %.1f MiB (dense activations would need >= %.0f MiB); "
               "grid %.1f MiB; process peak RSS %.1f MiB (was %.1f before this size)\n",
               (double)netbytes / 1048576.0, dense_act,
               (double)(g.nx * g.ny * g.nz * 4) / 1048576.0, maxrss_mb(), rss0);

        if (si == 0 && do_torch) {
            char dir[] = "/tmp/sdc-bench-nn-XXXXXX", path[512], cmd[1200];
            if (!mkdtemp(dir)) return 1;
            snprintf(path, sizeof path, "%s/model.sdcnn", dir);
            int ok = sdc_nn_model_write(&m, 0, path, &d) == SDC_OK;
            snprintf(path, sizeof path, "%s/grid.npy", dir);
            ok = ok && sdc_grid_write_npy(&g, path, &d) == SDC_OK;
            snprintf(path, sizeof path, "%s/meta.txt", dir);
            char meta[64];
            snprintf(meta, sizeof meta, "%.9g\n", (double)scale);
            ok = ok && write_raw(path, meta, strlen(meta));
            uint32_t *pc = malloc((plan.n[3] * 3 + 1) * sizeof(uint32_t));
            for (size_t i = 0; i < plan.n[3] * 3; i++) pc[i] = (uint32_t)plan.coords[3][i];
            snprintf(path, sizeof path, "%s/cells.u32", dir);
            ok = ok && write_raw(path, pc, plan.n[3] * 3 * sizeof(uint32_t));
            snprintf(path, sizeof path, "%s/ours.f32", dir);
            ok = ok && write_raw(path, out, plan.n[3] * 3 * sizeof(float));
            free(pc);
            if (!ok) { fprintf(stderr, "cannot export to %s\n", dir); return 1; }
            snprintf(cmd, sizeof cmd,
                     "/usr/bin/python3 bench/torch_ndc.py --dir %s --threads %d --reps 3 > %s/torch.txt",
                     dir, threads, dir);
            printf("  running: %s\n", cmd);
            fflush(stdout);
            if (system(cmd) != 0) {
                printf("  torch run failed (see %s)\n", dir);
            } else {
                snprintf(path, sizeof path, "%s/torch.txt", dir);
                FILE *f = fopen(path, "r");
                char line[512];
                double tt = 0, diff = -1;
                while (f && fgets(line, sizeof line, f)) {
                    if (sscanf(line, "TORCH_MEDIAN_S %lf", &tt) == 1) continue;
                    if (sscanf(line, "TORCH_MAXDIFF %lf", &diff) == 1) continue;
                    printf("  %s", line);
                }
                if (f) fclose(f);
                printf("  speed-up: torch dense %.3f s / sdc sparse %.4f s (cells+plan+forward) = "
                       "%.1fx; forward alone %.1fx; max |diff| %.3g (%s 1e-4)\n",
                       tt, t_cells + mp + mf, tt / (t_cells + mp + mf), tt / mf, diff,
                       diff >= 0 && diff <= 1e-4 ? "within" : "NOT within");
            }
        }
        sdc_nn_ws_free(&ws);
        sdc_nn_plan_free(&plan);

        if (si == 0 && do_train) {
            sdc_nn_plan tplan;
            sdc_nn_ws tws;
            double tb[100], tf2[100], tpl[100];
            float *dout = NULL, *dv = calloc(g.nx * g.ny * g.nz, sizeof(float));
            for (int r = 0; r <= reps; r++) {
                t0 = now();
                if (sdc_nn_plan_build(&tplan, 3, g.nx, g.ny, g.nz, cells, nc, 1, threads)) return 1;
                if (sdc_nn_ws_init(&tws, &m, &tplan, 1)) return 1;
                double t1 = now();
                if (!dout) {
                    dout = malloc((tplan.n[3] * 3 + 1) * sizeof(float));
                    for (size_t i = 0; i < tplan.n[3] * 3; i++) dout[i] = (float)sin(0.37 * (double)i);
                }
                sdc_nn_forward(&m, &tplan, &tws, &g, scale, NULL, threads);
                double t2 = now();
                sdc_nn_model_zero_grad(&m);
                if (sdc_nn_backward(&m, &tplan, &tws, &g, scale, dout, dv, threads)) return 1;
                double t3 = now();
                if (r > 0) { tpl[r - 1] = t1 - t0; tf2[r - 1] = t2 - t1; tb[r - 1] = t3 - t2; }
                if (r < reps) { sdc_nn_ws_free(&tws); sdc_nn_plan_free(&tplan); }
            }
            double a = median(tpl, reps), b = median(tf2, reps), c = median(tb, reps);
            printf("  training step (plan+ws %.4f s, forward %.4f s, backward incl. input "
                   "gradient %.4f s) = %.4f s (median of %d); memory %.1f MiB\n",
                   a, b, c, a + b + c, reps,
                   (double)(plan_bytes(&tplan) + sdc_nn_ws_bytes(&m, &tplan, 1)) / 1048576.0);
            sdc_nn_ws_free(&tws);
            sdc_nn_plan_free(&tplan);
            free(dout);
            free(dv);
        }
        free(out);
        free(cells);
        sdc_grid_free(&g);
    }
    sdc_nn_model_free(&m);
    return 0;
}
