/* Group normalisation (sdc/enc.h): the statistics of each (image, group) in double in value
 * order, one (image, group) per thread; the parameter gradients summed over images in order,
 * a channel per thread. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/enc.h"

static sdc_status gn_check(const float *x, int N, int H, int W, int C, int G, const float *gamma,
                           float eps)
{
    if (!x || !gamma || N < 1 || H < 1 || W < 1 || C < 1 || G < 1 || C % G || !(eps > 0) ||
        !isfinite(eps))
        return SDC_ERR_INVALID;
    if ((double)N * H * W * C >= 2147483648.0) return SDC_ERR_RANGE;
    return SDC_OK;
}

/* mean and 1 / sqrt(var + eps) of image n, group g (cg channels from c0) */
static void gn_stats(const float *x, size_t HW, int C, int c0, int cg, size_t n, float eps,
                     double *mu, double *rstd)
{
    const float *b = x + n * HW * (size_t)C + (size_t)c0;
    double s = 0, s2 = 0, M = (double)HW * cg;
    for (size_t p = 0; p < HW; p++)
        for (int k = 0; k < cg; k++) s += b[p * (size_t)C + (size_t)k];
    double m = s / M;
    for (size_t p = 0; p < HW; p++)
        for (int k = 0; k < cg; k++) {
            double d = (double)b[p * (size_t)C + (size_t)k] - m;
            s2 += d * d;
        }
    *mu = m;
    *rstd = 1.0 / sqrt(s2 / M + (double)eps);
}

sdc_status sdc_enc_groupnorm_forward(const float *x, int N, int H, int W, int C, int G,
                                     const float *gamma, const float *beta, float eps, float *y,
                                     int threads)
{
    sdc_status st = gn_check(x, N, H, W, C, G, gamma, eps);
    if (st || !beta || !y) return st ? st : SDC_ERR_INVALID;
    if (threads < 1) threads = 1;
    const size_t HW = (size_t)H * (size_t)W;
    const int cg = C / G;
    long long jobs = (long long)N * G;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long j = 0; j < jobs; j++) {
        size_t n = (size_t)(j / G);
        int c0 = (int)(j % G) * cg;
        double mu, rstd;
        gn_stats(x, HW, C, c0, cg, n, eps, &mu, &rstd);
        for (size_t p = 0; p < HW; p++) {
            size_t i = (n * HW + p) * (size_t)C + (size_t)c0;
            for (int k = 0; k < cg; k++)
                y[i + (size_t)k] = (float)(((double)x[i + (size_t)k] - mu) * rstd *
                                               gamma[c0 + k] + beta[c0 + k]);
        }
    }
    return SDC_OK;
}

sdc_status sdc_enc_groupnorm_backward(const float *x, int N, int H, int W, int C, int G,
                                      const float *gamma, float eps, const float *dy, float *dx,
                                      float *dgamma, float *dbeta, int threads)
{
    sdc_status st = gn_check(x, N, H, W, C, G, gamma, eps);
    if (st || !dy) return st ? st : SDC_ERR_INVALID;
    if (threads < 1) threads = 1;
    const size_t HW = (size_t)H * (size_t)W;
    const int cg = C / G;
    const long long jobs = (long long)N * G;
    double *stat = malloc((size_t)jobs * 2 * sizeof *stat);
    if (!stat) return SDC_ERR_NOMEM;
    /* the statistics, then dx per (image, group) */
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long j = 0; j < jobs; j++) {
        size_t n = (size_t)(j / G);
        int c0 = (int)(j % G) * cg;
        double mu, rstd;
        gn_stats(x, HW, C, c0, cg, n, eps, &mu, &rstd);
        stat[2 * j] = mu;
        stat[2 * j + 1] = rstd;
        if (!dx) continue;
        double sd = 0, sdx = 0, M = (double)HW * cg;
        for (size_t p = 0; p < HW; p++) {
            size_t i = (n * HW + p) * (size_t)C + (size_t)c0;
            for (int k = 0; k < cg; k++) {
                double d = (double)dy[i + (size_t)k] * gamma[c0 + k];
                sd += d;
                sdx += d * ((double)x[i + (size_t)k] - mu) * rstd;
            }
        }
        for (size_t p = 0; p < HW; p++) {
            size_t i = (n * HW + p) * (size_t)C + (size_t)c0;
            for (int k = 0; k < cg; k++) {
                double xh = ((double)x[i + (size_t)k] - mu) * rstd;
                double d = (double)dy[i + (size_t)k] * gamma[c0 + k];
                dx[i + (size_t)k] = (float)((double)dx[i + (size_t)k] +
                                            rstd / M * (M * d - sd - xh * sdx));
            }
        }
    }
    /* dgamma, dbeta: a channel per thread, images and pixels in order */
    if (dgamma || dbeta) {
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int c = 0; c < C; c++) {
            double sg = 0, sb = 0;
            for (size_t n = 0; n < (size_t)N; n++) {
                size_t j = n * (size_t)G + (size_t)(c / cg);
                double mu = stat[2 * j], rstd = stat[2 * j + 1];
                for (size_t p = 0; p < HW; p++) {
                    size_t i = (n * HW + p) * (size_t)C + (size_t)c;
                    sg += (double)dy[i] * ((double)x[i] - mu) * rstd;
                    sb += (double)dy[i];
                }
            }
            if (dgamma) dgamma[c] = (float)((double)dgamma[c] + sg);
            if (dbeta) dbeta[c] = (float)((double)dbeta[c] + sb);
        }
    }
    free(stat);
    return SDC_OK;
}
