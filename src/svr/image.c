/* A user's picture made into a view (sdc/svr.h: sdc_svr_luma, sdc_svr_image_fit). */
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"

void sdc_svr_luma(const uint8_t *rgb, size_t n, uint8_t *grey)
{
    for (size_t i = 0; i < n; i++)
        grey[i] = (uint8_t)((77u * rgb[3 * i] + 150u * rgb[3 * i + 1] + 29u * rgb[3 * i + 2] +
                             128u) >> 8);
}

/* The weight of source pixel index s (0..m-1, of the padded square of m) in output pixel o of
 * `size` when each output pixel covers m / size source pixels: the overlap of [s, s + 1) with
 * [o m / size, (o + 1) m / size), in units of 1 / size (integers: exact). */
static long overlap(long s, long o, long m, long size)
{
    long a = s * size, b = (s + 1) * size, c = o * m, d = (o + 1) * m;
    long lo = a > c ? a : c, hi = b < d ? b : d;
    return hi > lo ? hi - lo : 0;
}

sdc_status sdc_svr_image_fit(const uint8_t *grey, int w, int h, int size, uint8_t *out)
{
    if (!grey || !out || w < 1 || h < 1 || w > 16384 || h > 16384 || size < 8 ||
        size > SDC_SVR_MAX_SIDE)
        return SDC_ERR_INVALID;
    const long m = w > h ? w : h, ox = (m - w) / 2, oy = (m - h) / 2;
    /* separable: rows of the padded square resampled to `size` columns, then the columns */
    double *tmp = malloc((size_t)m * (size_t)size * sizeof *tmp);
    if (!tmp) return SDC_ERR_NOMEM;
    for (long y = 0; y < m; y++) {
        long sy = y - oy;
        for (long o = 0; o < size; o++) {
            long s0 = o * m / size, s1 = ((o + 1) * m + size - 1) / size;
            double acc = 0;
            for (long s = s0; s < s1 && s < m; s++) {
                long sx = s - ox;
                double v = (sy < 0 || sy >= h || sx < 0 || sx >= w)
                               ? 255.0
                               : (double)grey[(size_t)sy * (size_t)w + (size_t)sx];
                acc += v * (double)overlap(s, o, m, size);
            }
            tmp[(size_t)y * (size_t)size + (size_t)o] = acc / (double)m;
        }
    }
    for (long o = 0; o < size; o++)
        for (long x = 0; x < size; x++) {
            long s0 = o * m / size, s1 = ((o + 1) * m + size - 1) / size;
            double acc = 0;
            for (long s = s0; s < s1 && s < m; s++)
                acc += tmp[(size_t)s * (size_t)size + (size_t)x] * (double)overlap(s, o, m, size);
            double v = acc / (double)m + 0.5;
            out[(size_t)o * (size_t)size + (size_t)x] = (uint8_t)(v > 255.0 ? 255.0 : v);
        }
    free(tmp);
    return SDC_OK;
}
