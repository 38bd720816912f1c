/* The supervised NDC loss: masked mean squared error of the offsets (sdc/ndc.h).
 *
 * Legend: n cells, pred/target [n][3] offsets in cell units, mask [n], count = masked cells.
 * The forward pass sums fixed chunks of CHUNK cells in double and adds the chunk sums in
 * order, so the result does not depend on the thread count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/ndc.h"

#define CHUNK 4096

sdc_status sdc_ndc_loss_forward(sdc_ndc_loss_terms *out, const float *pred, const float *target,
                                const uint8_t *mask, size_t n, int threads)
{
    if (!out || (n && (!pred || !target || !mask))) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (n == 0) return SDC_OK;
    size_t nchunks = (n + CHUNK - 1) / CHUNK;
    double stack_sum[64], stack_max[64];
    size_t stack_cnt[64];
    double *sum = stack_sum, *mx = stack_max;
    size_t *cnt = stack_cnt;
    void *heap = NULL;
    if (nchunks > 64) {
        heap = malloc(nchunks * (2 * sizeof(double) + sizeof(size_t)));
        if (!heap) return SDC_ERR_NOMEM;
        sum = heap;
        mx = sum + nchunks;
        cnt = (size_t *)(mx + nchunks);
    }
    int bad = 0, nt = threads > 0 ? threads : 1;
    long long nc = (long long)nchunks;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(| : bad)
    for (long long ch = 0; ch < nc; ch++) {
        size_t s = (size_t)ch * CHUNK, e = s + CHUNK < n ? s + CHUNK : n, k = 0;
        double acc = 0, m = 0;
        for (size_t c = s; c < e; c++) {
            if (!mask[c]) continue;
            k++;
            for (int a = 0; a < 3; a++) {
                double diff = (double)pred[3 * c + a] - (double)target[3 * c + a];
                if (!isfinite(diff)) bad = 1;
                acc += diff * diff;
                if (fabs(diff) > m) m = fabs(diff);
            }
        }
        sum[ch] = acc;
        mx[ch] = m;
        cnt[ch] = k;
    }
    double total = 0, m = 0;
    size_t count = 0;
    for (size_t ch = 0; ch < nchunks; ch++) {
        total += sum[ch];
        count += cnt[ch];
        if (mx[ch] > m) m = mx[ch];
    }
    free(heap);
    if (bad) return SDC_ERR_NUMERIC;
    out->count = count;
    out->loss = count ? total / (3.0 * (double)count) : 0.0;
    out->max_err = m;
    return SDC_OK;
}

void sdc_ndc_loss_backward(float *dpred, double dloss, const float *pred, const float *target,
                           const uint8_t *mask, size_t n, size_t count, int threads)
{
    if (!dpred || !pred || !target || !mask || count == 0) return;
    /* in the forward pass L = sum (p - t)^2 / (3 count): dL/dp = 2 (p - t) / (3 count) */
    double k = dloss * 2.0 / (3.0 * (double)count);
    int nt = threads > 0 ? threads : 1;
    long long nn = (long long)n;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long c = 0; c < nn; c++) {
        if (!mask[c]) continue;
        for (int a = 0; a < 3; a++) {
            size_t i = 3 * (size_t)c + (size_t)a;
            dpred[i] += (float)(k * ((double)pred[i] - (double)target[i]));
        }
    }
}

double sdc_ndc_loss_ref(const float *pred, const float *target, const uint8_t *mask, size_t n,
                        float *grad)
{
    size_t count = 0;
    double s = 0;
    for (size_t c = 0; c < n; c++) {
        if (!mask[c]) continue;
        count++;
        for (int a = 0; a < 3; a++) {
            double e = (double)pred[3 * c + a] - (double)target[3 * c + a];
            s += e * e;
        }
    }
    if (grad) {
        for (size_t i = 0; i < 3 * n; i++) {
            size_t c = i / 3;
            grad[i] = mask[c] && count
                          ? (float)(2.0 * ((double)pred[i] - (double)target[i]) / (3.0 * (double)count))
                          : 0.0f;
        }
    }
    return count ? s / (3.0 * (double)count) : 0.0;
}
