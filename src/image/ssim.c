/* SSIM (sdc/image.h): the five Gaussian-filtered maps by separable filtering, then the index at
 * every valid window position, summed in double in row order. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/image.h"
#include "image/image_internal.h"

#define R (SDC_SSIM_WINDOW / 2)

/* the 1-D normalised Gaussian taps; the 2-D window is their outer product */
static void taps(double *g)
{
    double s = 0;
    for (int i = -R; i <= R; i++) {
        g[i + R] = exp(-(double)(i * i) / (2.0 * SDC_SSIM_SIGMA * SDC_SSIM_SIGMA));
        s += g[i + R];
    }
    for (int i = 0; i < SDC_SSIM_WINDOW; i++) g[i] /= s;
}

void sdc__ssim_weights(double *w)
{
    double g[SDC_SSIM_WINDOW];
    taps(g);
    for (int y = 0; y < SDC_SSIM_WINDOW; y++)
        for (int x = 0; x < SDC_SSIM_WINDOW; x++) w[y * SDC_SSIM_WINDOW + x] = g[y] * g[x];
}

static sdc_status check(const float *a, const float *b, int w, int h, double L, double *out)
{
    if (!a || !b || !out || w < SDC_SSIM_WINDOW || h < SDC_SSIM_WINDOW || !(L > 0) || !isfinite(L))
        return SDC_ERR_INVALID;
    if ((long long)w * (long long)h > (1LL << 31)) return SDC_ERR_RANGE;
    size_t n = (size_t)w * (size_t)h;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(a[i]) || !isfinite(b[i])) return SDC_ERR_INVALID;
    return SDC_OK;
}

static double index_of(double mx, double my, double xx, double yy, double xy, double c1, double c2)
{
    double vx = xx - mx * mx, vy = yy - my * my, cxy = xy - mx * my;
    return ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
}

sdc_status sdc_ssim(const float *a, const float *b, int w, int h, double L, int threads,
                    double *out)
{
    sdc_status st = check(a, b, w, h, L, out);
    if (st) return st;
    if (threads < 1) threads = 1;
    const int ow = w - 2 * R, oh = h - 2 * R;
    double g[SDC_SSIM_WINDOW];
    taps(g);
    /* row pass: five maps of ow x h */
    double *rows = malloc((size_t)ow * (size_t)h * 5 * sizeof *rows);
    double *rowsum = malloc((size_t)oh * sizeof *rowsum);
    if (!rows || !rowsum) {
        free(rows);
        free(rowsum);
        return SDC_ERR_NOMEM;
    }
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int y = 0; y < h; y++) {
        const float *ra = a + (size_t)y * (size_t)w, *rb = b + (size_t)y * (size_t)w;
        for (int x = 0; x < ow; x++) {
            double s[5] = { 0, 0, 0, 0, 0 };
            for (int k = 0; k < SDC_SSIM_WINDOW; k++) {
                double va = ra[x + k], vb = rb[x + k], gk = g[k];
                s[0] += gk * va;
                s[1] += gk * vb;
                s[2] += gk * va * va;
                s[3] += gk * vb * vb;
                s[4] += gk * va * vb;
            }
            memcpy(rows + ((size_t)y * (size_t)ow + (size_t)x) * 5, s, sizeof s);
        }
    }
    const double c1 = (0.01 * L) * (0.01 * L), c2 = (0.03 * L) * (0.03 * L);
    /* column pass and the index, one output row per iteration */
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int y = 0; y < oh; y++) {
        double acc = 0;
        for (int x = 0; x < ow; x++) {
            double s[5] = { 0, 0, 0, 0, 0 };
            for (int k = 0; k < SDC_SSIM_WINDOW; k++) {
                const double *p = rows + ((size_t)(y + k) * (size_t)ow + (size_t)x) * 5;
                for (int m = 0; m < 5; m++) s[m] += g[k] * p[m];
            }
            acc += index_of(s[0], s[1], s[2], s[3], s[4], c1, c2);
        }
        rowsum[y] = acc;
    }
    double total = 0;
    for (int y = 0; y < oh; y++) total += rowsum[y];
    *out = total / ((double)ow * (double)oh);
    free(rows);
    free(rowsum);
    return SDC_OK;
}

sdc_status sdc__ssim_ref(const float *a, const float *b, int w, int h, double L, double *out)
{
    sdc_status st = check(a, b, w, h, L, out);
    if (st) return st;
    double wt[SDC_SSIM_WINDOW * SDC_SSIM_WINDOW];
    sdc__ssim_weights(wt);
    const double c1 = (0.01 * L) * (0.01 * L), c2 = (0.03 * L) * (0.03 * L);
    double total = 0;
    for (int y = 0; y + SDC_SSIM_WINDOW <= h; y++)
        for (int x = 0; x + SDC_SSIM_WINDOW <= w; x++) {
            double mx = 0, my = 0, xx = 0, yy = 0, xy = 0;
            for (int dy = 0; dy < SDC_SSIM_WINDOW; dy++)
                for (int dx = 0; dx < SDC_SSIM_WINDOW; dx++) {
                    double k = wt[dy * SDC_SSIM_WINDOW + dx];
                    double va = a[(size_t)(y + dy) * (size_t)w + (size_t)(x + dx)];
                    double vb = b[(size_t)(y + dy) * (size_t)w + (size_t)(x + dx)];
                    mx += k * va;
                    my += k * vb;
                    xx += k * va * va;
                    yy += k * vb * vb;
                    xy += k * va * vb;
                }
            total += index_of(mx, my, xx, yy, xy, c1, c2);
        }
    *out = total / ((double)(w - 2 * R) * (double)(h - 2 * R));
    return SDC_OK;
}

void sdc_image_luma(const unsigned char *rgb, int w, int h, float *gray)
{
    size_t n = (size_t)w * (size_t)h;
    for (size_t i = 0; i < n; i++)
        gray[i] = (float)(0.299 * rgb[3 * i] + 0.587 * rgb[3 * i + 1] + 0.114 * rgb[3 * i + 2]);
}

sdc_status sdc_ssim_rgb(const unsigned char *a, const unsigned char *b, int w, int h, int threads,
                        double *out)
{
    if (!a || !b || !out || w < SDC_SSIM_WINDOW || h < SDC_SSIM_WINDOW) return SDC_ERR_INVALID;
    if ((long long)w * (long long)h > (1LL << 31)) return SDC_ERR_RANGE;
    size_t n = (size_t)w * (size_t)h;
    float *ga = malloc(n * sizeof *ga), *gb = malloc(n * sizeof *gb);
    sdc_status st = SDC_ERR_NOMEM;
    if (ga && gb) {
        sdc_image_luma(a, w, h, ga);
        sdc_image_luma(b, w, h, gb);
        st = sdc_ssim(ga, gb, w, h, 255.0, threads, out);
    }
    free(ga);
    free(gb);
    return st;
}
