/* Benchmark: the DIN decoder (sdc/din.h), a training step's forward + backward and a
 * forward-only pass (grid prediction), for the default 5 x 256 decoder (latent 64) and
 * DeepSDF's 8 x 512 (latent 256).
 *
 *   build/release/bench/bench_din [--runs R] [--points N] [--threads 1,2]
 *
 * For each decoder it first checks the result: 4 points against the double reference (outputs
 * and gradients) and identical bytes for every thread count, then times one warm-up and R runs
 * per thread count of a batch of N points (one shape's code per 512 points) and prints the
 * median and minimum milliseconds and points per second. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "din/din_internal.h"
#include "bench_util.h"

static double median(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, bench_cmp_double);
    return n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

/* 4 points: float decoder vs the double reference, relative error of outputs and gradients */
static double check_ref(const sdc_din_model *m, const float *pts, const uint32_t *shape)
{
    size_t n = 4, P = m->nparams, NC = m->nshapes * (size_t)m->cfg.latent;
    sdc_din_ws *ws = NULL;
    if (sdc_din_ws_create(&ws, m, n, 1)) return INFINITY;
    float out[4], dout[4] = { 1, -0.5f, 0.25f, 2 };
    float *gp = calloc(P, 4), *gc = calloc(NC, 4);
    double *pd = malloc(P * 8), *cd = malloc(NC * 8), xd[12], od[4], dd[4] = { 1, -0.5, 0.25, 2 };
    double *gpr = calloc(P, 8), *gcr = calloc(NC, 8);
    for (size_t k = 0; k < P; k++) pd[k] = m->params[k];
    for (size_t k = 0; k < NC; k++) cd[k] = m->codes[k];
    for (int k = 0; k < 12; k++) xd[k] = pts[k];
    sdc_din_forward(m, ws, m->codes, shape, pts, n, out, 1);
    sdc_din_backward(m, ws, dout, gp, gc, NULL, n, 1);
    sdc__din_ref_forward(od, m, pd, cd, shape, xd, n);
    sdc__din_ref_backward(m, pd, cd, shape, xd, n, dd, gpr, gcr, NULL);
    double e = 0, mo = 1e-2, mp = 1e-2;
    for (int s = 0; s < 4; s++) {
        e = fmax(e, fabs(out[s] - od[s]));
        mo = fmax(mo, fabs(od[s]));
    }
    e /= mo;
    double eg = 0;
    for (size_t k = 0; k < P; k++) {
        eg = fmax(eg, fabs(gp[k] - gpr[k]));
        mp = fmax(mp, fabs(gpr[k]));
    }
    e = fmax(e, eg / mp);
    sdc_din_ws_free(ws);
    free(gp); free(gc); free(pd); free(cd); free(gpr); free(gcr);
    return e;
}

int main(int argc, char **argv)
{
    int runs = 5, threads[8] = { 1, 2 }, nthreads = 2;
    long npts = 8192;
    for (int a = 1; a < argc; a++) {
        if (!strcmp(argv[a], "--runs") && a + 1 < argc) runs = atoi(argv[++a]);
        else if (!strcmp(argv[a], "--points") && a + 1 < argc) npts = atol(argv[++a]);
        else if (!strcmp(argv[a], "--threads") && a + 1 < argc)
            nthreads = bench_parse_ints(argv[++a], threads, 8);
        else {
            fprintf(stderr, "usage: %s [--runs R] [--points N] [--threads 1,2]\n", argv[0]);
            return 2;
        }
    }
    if (runs < 1 || runs > 100 || npts < 4 || npts > (1L << 22) || nthreads < 1) {
        fprintf(stderr, "bench_din: bad arguments\n");
        return 2;
    }
    const sdc_din_config cfgs[2] = { { 64, 256, 5, 3, 1, 1 }, { 256, 512, 8, 4, 1, 1 } };
    const char *names[2] = { "5x256", "8x512" };
    size_t n = (size_t)npts, S = (n + 511) / 512;
    float *pts = malloc(n * 12), *out = malloc(n * 4), *dout = malloc(n * 4);
    uint32_t *shape = malloc(n * 4);
    uint64_t r = 1;
    for (size_t k = 0; k < 3 * n; k++) {
        r = r * 6364136223846793005ull + 1442695040888963407ull;
        pts[k] = (float)((double)(r >> 11) / 9007199254740992.0 - 0.5);
    }
    for (size_t s = 0; s < n; s++) {
        shape[s] = (uint32_t)(s / 512);
        dout[s] = (float)(((s * 2654435761u) % 1000) / 1000.0 - 0.5) / (float)n;
    }
    double *t = malloc((size_t)runs * sizeof *t);
    printf("%-6s %9s %7s %3s %-9s %10s %10s %12s\n", "net", "params", "points", "thr", "pass",
           "median_ms", "min_ms", "points/s");
    int failed = 0;
    for (int c = 0; c < 2; c++) {
        sdc_din_model m;
        if (sdc_din_init(&m, &cfgs[c], S)) return 1;
        sdc_din_init_params(&m, 1, 0);
        double e = check_ref(&m, pts, shape);
        if (!(e < 1e-3)) {
            fprintf(stderr, "bench_din: %s differs from the reference (%g)\n", names[c], e);
            failed = 1;
        }
        size_t P = m.nparams, NC = S * (size_t)cfgs[c].latent;
        float *gp = calloc(P, 4), *gc = calloc(NC, 4), *out0 = malloc(n * 4), *gp0 = malloc(P * 4);
        sdc_din_ws *ws = NULL;
        if (sdc_din_ws_create(&ws, &m, n, 1)) return 1;
        for (int ti = 0; ti < nthreads; ti++) {
            int th = threads[ti];
            /* check: same bytes as the first thread count */
            memset(gp, 0, P * 4);
            sdc_din_forward(&m, ws, m.codes, shape, pts, n, out, th);
            sdc_din_backward(&m, ws, dout, gp, gc, NULL, n, th);
            if (ti == 0) {
                memcpy(out0, out, n * 4);
                memcpy(gp0, gp, P * 4);
            } else if (memcmp(out0, out, n * 4) || memcmp(gp0, gp, P * 4)) {
                fprintf(stderr, "bench_din: %s differs on %d threads\n", names[c], th);
                failed = 1;
            }
            for (int pass = 0; pass < 2; pass++) {
                for (int k = -1; k < runs; k++) {
                    double t0 = bench_now_ms();
                    sdc_din_forward(&m, ws, m.codes, shape, pts, n, out, th);
                    if (pass == 0) {
                        memset(gp, 0, P * 4);
                        sdc_din_backward(&m, ws, dout, gp, gc, NULL, n, th);
                    }
                    if (k >= 0) t[k] = bench_now_ms() - t0;
                }
                double med = median(t, runs);
                printf("%-6s %9zu %7zu %3d %-9s %10.1f %10.1f %12.0f\n", names[c], P, n, th,
                       pass == 0 ? "fwd+bwd" : "forward", med, t[0], (double)n / (med * 1e-3));
                fflush(stdout);
            }
        }
        sdc_din_ws_free(ws);
        free(gp); free(gc); free(out0); free(gp0);
        sdc_din_free(&m);
    }
    free(pts); free(out); free(dout); free(shape); free(t);
    return failed;
}
