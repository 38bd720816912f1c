/* Pooling (sdc/enc.h): max pooling over K x K windows, and the global average over each
 * image. Max pooling's windows overlap for stride < K, so its backward gives each image to one
 * thread (outputs in order): the input gradient's sums have a fixed order for any thread
 * count. */
#include <math.h>
#include <stddef.h>
#include "sdc/enc.h"

sdc_status sdc_enc_maxpool_shape(int K, int stride, int pad, int H, int W, int *oh, int *ow)
{
    if (K < 1 || stride < 1 || pad < 0 || pad >= K || H < 1 || W < 1) return SDC_ERR_INVALID;
    if (H + 2 * pad < K || W + 2 * pad < K) return SDC_ERR_INVALID;
    if (oh) *oh = (H + 2 * pad - K) / stride + 1;
    if (ow) *ow = (W + 2 * pad - K) / stride + 1;
    return SDC_OK;
}

static sdc_status pool_check(const float *x, int N, int H, int W, int C, int K, int stride,
                             int pad, int *OH, int *OW)
{
    if (!x || N < 1 || C < 1) return SDC_ERR_INVALID;
    sdc_status st = sdc_enc_maxpool_shape(K, stride, pad, H, W, OH, OW);
    if (st) return st;
    if ((double)N * H * W * C >= 2147483648.0) return SDC_ERR_RANGE;
    return SDC_OK;
}

/* The input index of output (n, oy, ox, c)'s maximum: the first in window order (rows, then
 * columns) of the largest value; a NaN wins (it propagates, as in PyTorch). pad < K, so every
 * window holds at least one pixel. */
static size_t window_max(const float *x, int H, int W, int C, int K, int stride, int pad,
                         size_t n, int oy, int ox, int c)
{
    int y0 = oy * stride - pad, x0 = ox * stride - pad;
    size_t best = (size_t)-1;
    float bv = 0.0f;
    for (int y = y0 < 0 ? 0 : y0; y < y0 + K && y < H; y++)
        for (int xx = x0 < 0 ? 0 : x0; xx < x0 + K && xx < W; xx++) {
            size_t i = ((n * (size_t)H + (size_t)y) * (size_t)W + (size_t)xx) * (size_t)C + (size_t)c;
            float v = x[i];
            if (best == (size_t)-1 || v > bv || (isnan(v) && !isnan(bv))) best = i, bv = v;
        }
    return best;
}

sdc_status sdc_enc_maxpool_forward(const float *x, int N, int H, int W, int C, int K, int stride,
                                   int pad, float *y, int threads)
{
    int OH, OW;
    sdc_status st = pool_check(x, N, H, W, C, K, stride, pad, &OH, &OW);
    if (st || !y) return st ? st : SDC_ERR_INVALID;
    if (threads < 1) threads = 1;
    long long rows = (long long)N * OH;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long r = 0; r < rows; r++) {
        size_t n = (size_t)(r / OH);
        int oy = (int)(r % OH);
        for (int ox = 0; ox < OW; ox++)
            for (int c = 0; c < C; c++)
                y[(((size_t)r * (size_t)OW) + (size_t)ox) * (size_t)C + (size_t)c] =
                    x[window_max(x, H, W, C, K, stride, pad, n, oy, ox, c)];
    }
    return SDC_OK;
}

sdc_status sdc_enc_maxpool_backward(const float *x, int N, int H, int W, int C, int K, int stride,
                                    int pad, const float *dy, float *dx, int threads)
{
    int OH, OW;
    sdc_status st = pool_check(x, N, H, W, C, K, stride, pad, &OH, &OW);
    if (st || !dy || !dx) return st ? st : SDC_ERR_INVALID;
    if (threads < 1) threads = 1;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int n = 0; n < N; n++)
        for (int oy = 0; oy < OH; oy++)
            for (int ox = 0; ox < OW; ox++)
                for (int c = 0; c < C; c++) {
                    size_t o = ((((size_t)n * (size_t)OH + (size_t)oy) * (size_t)OW) + (size_t)ox) *
                                   (size_t)C + (size_t)c;
                    dx[window_max(x, H, W, C, K, stride, pad, (size_t)n, oy, ox, c)] += dy[o];
                }
    return SDC_OK;
}

sdc_status sdc_enc_avgpool_forward(const float *x, int N, int H, int W, int C, float *y,
                                   int threads)
{
    if (!x || !y || N < 1 || H < 1 || W < 1 || C < 1) return SDC_ERR_INVALID;
    if ((double)N * H * W * C >= 2147483648.0) return SDC_ERR_RANGE;
    if (threads < 1) threads = 1;
    const size_t HW = (size_t)H * (size_t)W;
    long long jobs = (long long)N * C;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long j = 0; j < jobs; j++) {
        size_t n = (size_t)(j / C), c = (size_t)(j % C);
        double s = 0;
        for (size_t p = 0; p < HW; p++) s += (double)x[(n * HW + p) * (size_t)C + c];
        y[j] = (float)(s / (double)HW);
    }
    return SDC_OK;
}

sdc_status sdc_enc_avgpool_backward(int N, int H, int W, int C, const float *dy, float *dx,
                                    int threads)
{
    if (!dy || !dx || N < 1 || H < 1 || W < 1 || C < 1) return SDC_ERR_INVALID;
    if ((double)N * H * W * C >= 2147483648.0) return SDC_ERR_RANGE;
    if (threads < 1) threads = 1;
    const size_t HW = (size_t)H * (size_t)W;
    long long rows = (long long)N * (long long)HW;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long r = 0; r < rows; r++) {
        size_t n = (size_t)r / HW;
        for (size_t c = 0; c < (size_t)C; c++)
            dx[(size_t)r * (size_t)C + c] =
                (float)((double)dx[(size_t)r * (size_t)C + c] +
                        (double)dy[n * (size_t)C + c] / (double)HW);
    }
    return SDC_OK;
}
