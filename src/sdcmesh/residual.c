/* The residual head (sdc/sdcmesh.h): the network corrects the clamped QEF point of each cell
 * in logit space, offset = sigmoid(logit(base) + head_scale * x).
 *
 * Legend: n active cells, base/x/offsets [n][3] in cell units (row c = cell c of the dual),
 * s = head_scale. */
#include <math.h>
#include "sdc/sdcmesh.h"
#include "sdcmesh/sdcmesh_internal.h"

sdc_status sdc_sdc_base_offsets(const sdc_grid *g, const sdc_dual *d, int threads, float *base)
{
    return sdc__sdc_base_spread(g, d, threads, base, NULL, NULL);
}

sdc_status sdc__sdc_base_spread(const sdc_grid *g, const sdc_dual *d, int threads, float *base,
                                float *spread, float *defect)
{
    if (!g || !d || (d->ncells && !base)) return SDC_ERR_INVALID;
    if (d->ncells == 0) return SDC_OK;
    sdc_dc_options o = { 0.0f, 1, 0.0, threads };
    sdc_status st = spread ? sdc_dc_solve_spread(g, d, &o, base, spread, defect, NULL)
                           : sdc_dc_solve(g, d, &o, base, NULL);
    if (st) return st;
    const double lo = SDC_SDC_BASE_EPS, hi = 1.0 - SDC_SDC_BASE_EPS;
    for (size_t c = 0; c < d->ncells; c++)
        for (int a = 0; a < 3; a++) {
            double t = ((double)base[3 * c + a] - g->origin[a]) / g->spacing[a] -
                       (double)d->cells[3 * c + a];
            if (!(t >= lo)) t = lo; /* also a NaN, which a clamped solve never gives */
            if (t > hi) t = hi;
            base[3 * c + a] = (float)t;
        }
    return SDC_OK;
}

void sdc_sdc_residual_forward(const float *base, const float *x, float head_scale, size_t n,
                              float *offsets)
{
    for (size_t t = 0; t < 3 * n; t++) {
        double b = base[t];
        double z = log(b / (1.0 - b)) + (double)head_scale * (double)x[t];
        offsets[t] = (float)(1.0 / (1.0 + exp(-z)));
    }
}

void sdc_sdc_residual_backward(const float *offsets, const float *doffsets, float head_scale,
                               size_t n, float *dx)
{
    for (size_t t = 0; t < 3 * n; t++) {
        double o = offsets[t];
        dx[t] = (float)((double)doffsets[t] * (double)head_scale * o * (1.0 - o));
    }
}
