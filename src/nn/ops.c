/* Sparse ops of the neural core: forward/backward pairs on channels-last site features.
 *
 * Legend: n sites, C input channels, OC output channels, o kernel offset (a*3+b)*3+e, p the
 * 9 (a,b) pairs of a 3^3 kernel (the 3 z-offsets of a pair are consecutive sites, see
 * sdc_nn_plan.nbr), BLK sites per GEMM block, SB sites per weight-gradient panel.
 * Parallel loops split fixed blocks of sites (or weight rows) among threads; each output
 * element is written by one thread in a fixed order: results do not depend on the thread count
 * nor on which thread runs a block, so the GEMM loops use dynamic scheduling (on a shared
 * machine a descheduled thread then does not hold the other one up). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/nn.h"
#include "nn/nn_internal.h"

#define BLK 96
#define SB 128

static int nthreads(int t) { return t > 0 ? t : 1; }

/* ---- input preprocessing ---------------------------------------------------------------- */

static float clipf(float x, float c) { return x < -c ? -c : (x > c ? c : x); }

void sdc_nn_input_forward(float *x, const sdc_grid *g, const sdc_nn_plan *plan, float scale,
                          float clip, float pad, int threads)
{
    /* x = clip(scale * sdf) inside the grid, clip(+-pad) in the padding (sign of node 0). */
    const int32_t *c = plan->coords[0];
    long n = (long)plan->n[0];
    float padv = clipf(g->values[0] < 0.0f ? -pad : pad, clip);
    long nx = (long)g->nx, ny = (long)g->ny, nz = (long)g->nz;
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long t = 0; t < n; t++) {
        long i = c[3 * t], j = c[3 * t + 1], k = c[3 * t + 2];
        if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) x[t] = padv;
        else x[t] = clipf(scale * g->values[(i * ny + j) * nz + k], clip);
    }
}

void sdc_nn_input_backward(float *dvalues, const float *dx, const sdc_grid *g,
                           const sdc_nn_plan *plan, float scale, float clip, int threads)
{
    /* In the forward pass x = clip(scale*v): dx/dv = scale where |scale*v| <= clip, else 0
     * (PyTorch's clamp passes the gradient at the bounds too). Each node is one site. */
    const int32_t *c = plan->coords[0];
    long n = (long)plan->n[0];
    long nx = (long)g->nx, ny = (long)g->ny, nz = (long)g->nz;
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long t = 0; t < n; t++) {
        long i = c[3 * t], j = c[3 * t + 1], k = c[3 * t + 2];
        if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) continue;
        size_t p = (size_t)((i * ny + j) * nz + k);
        float sv = scale * g->values[p];
        if (sv >= -clip && sv <= clip) dvalues[p] += dx[t] * scale;
    }
}

/* ---- conv 3^3 ------------------------------------------------------------------------- */

void sdc_nn_conv3_forward(float *out, const float *in, const float *w, const sdc_nn_plan *plan,
                          int l, int C, int OC, int threads)
{
    sdc__conv3_forward_fused(out, in, w, NULL, plan, l, C, OC, threads);
}

void sdc__conv3_forward_fused(float *out, const float *in, const float *w, const sdc__epi *epi,
                              const sdc_nn_plan *plan, int l, int C, int OC, int threads)
{
    /* out[s][oc] = sum_{p<9} sum_{t<3C} in[nbr[s][p]*C + t] * w[p*3C + t][oc] */
    size_t n = plan->n[l];
    const uint32_t *nbr = plan->nbr[l];
    long nblk = (long)((n + BLK - 1) / BLK);
#pragma omp parallel for schedule(dynamic, 1) num_threads(nthreads(threads))
    for (long bi = 0; bi < nblk; bi++) {
        const float *rows[BLK * 9];
        size_t s0 = (size_t)bi * BLK, s1 = s0 + BLK < n ? s0 + BLK : n;
        for (size_t s = s0; s < s1; s++)
            for (int p = 0; p < 9; p++)
                rows[(s - s0) * 9 + (size_t)p] = in + (size_t)nbr[s * 9 + (size_t)p] * (size_t)C;
        sdc__gemm_gather_epi(s1 - s0, (size_t)OC, 9, 3 * (size_t)C, rows, w, (size_t)OC,
                             out + s0 * (size_t)OC, (size_t)OC, 0, SDC__GEMM_AUTO, epi);
    }
}

/* dw[o][c][oc] += sum_s in[idx_o(s)][c] * dout[s][oc] with idx_o(s) = nbr[s*9 + o/3] + o%3
 * (nbr == NULL: identity, one offset). Tasks are (o, c-block) pairs: each owns its rows of dw
 * and sums the sites in order, panel by panel (At [cb][SB] = the gathered inputs, transposed). */
static sdc_status wgrad(float *dw, const float *dout, const float *in, const uint32_t *nbr,
                        size_t n, int noff, int C, int OC, int CB, int threads)
{
    int ncb = (C + CB - 1) / CB;
    long ntask = (long)noff * ncb;
    int fail = 0;
#pragma omp parallel num_threads(nthreads(threads)) reduction(|| : fail)
    {
        float *At = malloc((size_t)CB * SB * sizeof(float));
        const float *rows[64];
        if (!At) fail = 1;
#pragma omp for schedule(dynamic, 1)
        for (long task = 0; task < ntask; task++) {
            if (!At) continue;
            int o = (int)(task / ncb), c0 = (int)(task % ncb) * CB;
            int cb = C - c0 < CB ? C - c0 : CB;
            for (int r = 0; r < cb; r++) rows[r] = At + (size_t)r * SB;
            for (size_t s0 = 0; s0 < n; s0 += SB) {
                size_t sb = n - s0 < SB ? n - s0 : SB;
                for (size_t s = 0; s < sb; s++) {
                    size_t idx = nbr ? (size_t)nbr[(s0 + s) * 9 + (size_t)(o / 3)] + (size_t)(o % 3)
                                     : s0 + s;
                    const float *src = in + idx * (size_t)C + c0;
                    for (int r = 0; r < cb; r++) At[(size_t)r * SB + s] = src[r];
                }
                sdc__gemm_gather((size_t)cb, (size_t)OC, 1, sb, rows, dout + s0 * (size_t)OC,
                                 (size_t)OC, dw + ((size_t)o * (size_t)C + (size_t)c0) * (size_t)OC,
                                 (size_t)OC, 1, SDC__GEMM_AUTO);
            }
        }
        free(At);
    }
    return fail ? SDC_ERR_NOMEM : SDC_OK;
}

/* wt[o][oc][c] = w[o][c][oc] */
static float *transpose_w(const float *w, int noff, int C, int OC)
{
    float *wt = malloc((size_t)noff * (size_t)C * (size_t)OC * sizeof(float));
    if (!wt) return NULL;
    for (int o = 0; o < noff; o++)
        for (int c = 0; c < C; c++)
            for (int oc = 0; oc < OC; oc++)
                wt[((size_t)o * OC + oc) * C + c] = w[((size_t)o * C + c) * OC + oc];
    return wt;
}

sdc_status sdc_nn_conv3_backward(float *din, float *dw, const float *dout, const float *in,
                                 const float *w, const sdc_nn_plan *plan, int l, int C, int OC,
                                 int threads)
{
    size_t n = plan->n[l];
    if (dw) {
        sdc_status st = wgrad(dw, dout, in, plan->nbr[l], n, 27, C, OC, C > 64 ? 64 : C, threads);
        if (st) return st;
    }
    if (din) {
        /* In the forward pass out[s] += in[t] W[o] for t = s + d(o); so
         * din[t][c] += sum_o sum_oc dout[t - d(o)][oc] * W[o][c][oc], missing sites give 0. */
        const uint32_t *inv = plan->inv[l - 1];
        size_t nt = plan->n[l - 1];
        if (!inv) return SDC_ERR_INVALID;
        float *wt = transpose_w(w, 27, C, OC);
        float *zero = calloc((size_t)OC, sizeof(float));
        if (!wt || !zero) { free(wt); free(zero); return SDC_ERR_NOMEM; }
        long nblk = (long)((nt + BLK - 1) / BLK);
#pragma omp parallel for schedule(dynamic, 1) num_threads(nthreads(threads))
        for (long bi = 0; bi < nblk; bi++) {
            const float *rows[BLK * 27];
            size_t t0 = (size_t)bi * BLK, t1 = t0 + BLK < nt ? t0 + BLK : nt;
            for (size_t t = t0; t < t1; t++)
                for (int o = 0; o < 27; o++) {
                    uint32_t s = inv[t * 27 + (size_t)o];
                    rows[(t - t0) * 27 + (size_t)o] =
                        s == UINT32_MAX ? zero : dout + (size_t)s * (size_t)OC;
                }
            sdc__gemm_gather(t1 - t0, (size_t)C, 27, (size_t)OC, rows, wt, (size_t)C,
                             din + t0 * (size_t)C, (size_t)C, 1, SDC__GEMM_AUTO);
        }
        free(wt);
        free(zero);
    }
    return SDC_OK;
}

/* ---- conv 1^3 ------------------------------------------------------------------------- */

void sdc_nn_conv1_forward(float *out, const float *in, const float *w, size_t n, int C, int OC,
                          int threads)
{
    sdc__conv1_forward_fused(out, in, w, NULL, n, C, OC, threads);
}

void sdc__conv1_forward_fused(float *out, const float *in, const float *w, const sdc__epi *epi,
                              size_t n, int C, int OC, int threads)
{
    /* out[s][oc] = sum_c in[s][c] * w[c][oc] */
    long nblk = (long)((n + BLK - 1) / BLK);
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long bi = 0; bi < nblk; bi++) {
        const float *rows[BLK];
        size_t s0 = (size_t)bi * BLK, s1 = s0 + BLK < n ? s0 + BLK : n;
        for (size_t s = s0; s < s1; s++) rows[s - s0] = in + s * (size_t)C;
        sdc__gemm_gather_epi(s1 - s0, (size_t)OC, 1, (size_t)C, rows, w, (size_t)OC,
                             out + s0 * (size_t)OC, (size_t)OC, 0, SDC__GEMM_AUTO, epi);
    }
}

sdc_status sdc__conv1_chain_forward(float *const *outs, const float *in, const float *const *w,
                                   const sdc__epi *epi, const int *ch, int nl, size_t n,
                                   int threads)
{
    /* Each block of BLK sites runs all nl layers while its features are in cache; every layer
     * is the same GEMM call (same rows, same order) as sdc__conv1_forward_fused would make on
     * that block, so the bits are the same. Intermediate layers with outs[i] == NULL go to a
     * per-thread scratch of two BLK x max(ch) panels. */
    int maxc = 1;
    for (int i = 1; i < nl; i++) if (ch[i] > maxc) maxc = ch[i];
    long nblk = (long)((n + BLK - 1) / BLK);
    int fail = 0;
#pragma omp parallel num_threads(nthreads(threads)) reduction(|| : fail)
    {
        float *scr = malloc(2 * (size_t)BLK * (size_t)maxc * sizeof(float));
        if (!scr) fail = 1;
#pragma omp for schedule(dynamic, 1)
        for (long bi = 0; bi < nblk; bi++) {
            if (!scr) continue;
            const float *rows[BLK];
            size_t s0 = (size_t)bi * BLK, s1 = s0 + BLK < n ? s0 + BLK : n, sb = s1 - s0;
            const float *src = in + s0 * (size_t)ch[0];
            for (int i = 0; i < nl; i++) {
                float *dst = outs[i] ? outs[i] + s0 * (size_t)ch[i + 1]
                                     : scr + (size_t)(i & 1) * BLK * (size_t)maxc;
                for (size_t s = 0; s < sb; s++) rows[s] = src + s * (size_t)ch[i];
                sdc__gemm_gather_epi(sb, (size_t)ch[i + 1], 1, (size_t)ch[i], rows, w[i],
                                     (size_t)ch[i + 1], dst, (size_t)ch[i + 1], 0,
                                     SDC__GEMM_AUTO, &epi[i]);
                src = dst;
            }
        }
        free(scr);
    }
    return fail ? SDC_ERR_NOMEM : SDC_OK;
}

sdc_status sdc_nn_conv1_backward(float *din, float *dw, const float *dout, const float *in,
                                 const float *w, size_t n, int C, int OC, int threads)
{
    if (dw) {
        sdc_status st = wgrad(dw, dout, in, NULL, n, 1, C, OC, 12, threads);
        if (st) return st;
    }
    if (din) {
        /* din[s][c] += sum_oc dout[s][oc] * w[c][oc] */
        float *wt = transpose_w(w, 1, C, OC);
        if (!wt) return SDC_ERR_NOMEM;
        long nblk = (long)((n + BLK - 1) / BLK);
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
        for (long bi = 0; bi < nblk; bi++) {
            const float *rows[BLK];
            size_t s0 = (size_t)bi * BLK, s1 = s0 + BLK < n ? s0 + BLK : n;
            for (size_t s = s0; s < s1; s++) rows[s - s0] = dout + s * (size_t)OC;
            sdc__gemm_gather(s1 - s0, (size_t)C, 1, (size_t)OC, rows, wt, (size_t)C,
                             din + s0 * (size_t)C, (size_t)C, 1, SDC__GEMM_AUTO);
        }
        free(wt);
    }
    return SDC_OK;
}

/* ---- bias, LeakyReLU, sigmoid head ----------------------------------------------------- */

void sdc_nn_bias_forward(float *x, const float *b, size_t n, int C, int threads)
{
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long s = 0; s < (long)n; s++)
        for (int c = 0; c < C; c++) x[(size_t)s * (size_t)C + (size_t)c] += b[c];
}

void sdc_nn_bias_backward(float *db, const float *dout, size_t n, int C, int threads)
{
    /* db[c] += sum_s dout[s][c]: each task owns 16 channels, sums the sites in order in double. */
    long ntask = (C + 15) / 16;
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long task = 0; task < ntask; task++) {
        int c0 = (int)task * 16, cb = C - c0 < 16 ? C - c0 : 16;
        double acc[16] = { 0 };
        for (size_t s = 0; s < n; s++)
            for (int r = 0; r < cb; r++) acc[r] += dout[s * (size_t)C + (size_t)(c0 + r)];
        for (int r = 0; r < cb; r++) db[c0 + r] += (float)acc[r];
    }
}

void sdc_nn_leaky_forward(float *out, const float *in, size_t m, float slope, int threads)
{
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long i = 0; i < (long)m; i++) {
        float x = in[i];
        out[i] = x > 0.0f ? x : slope * x;
    }
}

void sdc_nn_leaky_backward(float *dx, const float *dy, const float *y, size_t m, float slope,
                           int threads)
{
    /* y > 0 exactly when x > 0 (slope > 0): dx += dy * (y > 0 ? 1 : slope). */
    if (dx == dy) {
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
        for (long i = 0; i < (long)m; i++)
            if (!(y[i] > 0.0f)) dx[i] = dy[i] * slope;
        return;
    }
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long i = 0; i < (long)m; i++) dx[i] += y[i] > 0.0f ? dy[i] : dy[i] * slope;
}

void sdc_nn_sigmoid_forward(float *y, const float *x, size_t m, float scale, int threads)
{
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long i = 0; i < (long)m; i++) y[i] = sdc__sigmoidf(scale * x[i]);
}

void sdc_nn_sigmoid_backward(float *dx, const float *dy, const float *y, size_t m, float scale,
                             int threads)
{
    /* d sigmoid(s x)/dx = s y (1 - y) */
#pragma omp parallel for schedule(static) num_threads(nthreads(threads))
    for (long i = 0; i < (long)m; i++) dx[i] += dy[i] * scale * y[i] * (1.0f - y[i]);
}
