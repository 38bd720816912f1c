/* The smooth-region gate (sdc/sdcmesh.h): where a cell's Hermite normals agree and its
 * gradients have unit length, the network's vertex is blended toward the cell's clamped QEF
 * point, which is exact on a plane and second-order accurate on a smooth sheet; at sharp
 * features, near the medial axis (thin parts, concave edges) and under noise the test fails and
 * the network's vertex is kept.
 *
 * Legend: n active cells, offsets/base [n][3] in cell units, spread [n] radians, defect [n]
 * (| |grad| - 1 |), w the weight of the network's vertex (0 = the QEF point, 1 = the
 * network). */
#include <math.h>
#include <stdlib.h>
#include "sdc/sdcmesh.h"

double sdc_sdc_gate_weight(double spread_deg, double lo_deg, double hi_deg)
{
    if (!(spread_deg > lo_deg)) return 0.0;
    if (!(spread_deg < hi_deg)) return 1.0;
    double t = (spread_deg - lo_deg) / (hi_deg - lo_deg);
    return t * t * (3.0 - 2.0 * t);
}

sdc_status sdc_sdc_smooth_blend(const sdc_grid *g, const sdc_dual *d, double lo_deg,
                                double hi_deg, double defect_lo, double defect_hi, int threads,
                                float *offsets, size_t *gated)
{
    if (gated) *gated = 0;
    if (!g || !d || (d->ncells && !offsets)) return SDC_ERR_INVALID;
    if (!isfinite(lo_deg) || !isfinite(hi_deg) || lo_deg < 0.0 || !(hi_deg > lo_deg))
        return SDC_ERR_INVALID;
    const int use_defect = defect_hi > 0.0;
    if (!isfinite(defect_lo) || !isfinite(defect_hi) ||
        (use_defect && (defect_lo < 0.0 || !(defect_hi > defect_lo))))
        return SDC_ERR_INVALID;
    size_t n = d->ncells;
    if (n == 0) return SDC_OK;
    float *spread = malloc(n * sizeof(float)), *base = malloc(3 * n * sizeof(float));
    float *defect = malloc(n * sizeof(float));
    sdc_status st = SDC_ERR_NOMEM;
    if (!spread || !base || !defect) goto done;
    st = sdc_dc_normal_spread(g, d, 0.0f, threads, spread, defect);
    if (st) goto done;
    st = sdc_sdc_base_offsets(g, d, threads, base);
    if (st) goto done;
    const double deg = 180.0 / 3.14159265358979323846;
    size_t count = 0;
    for (size_t c = 0; c < n; c++) {
        double w = sdc_sdc_gate_weight((double)spread[c] * deg, lo_deg, hi_deg);
        if (use_defect) {
            double wd = sdc_sdc_gate_weight((double)defect[c], defect_lo, defect_hi);
            if (wd > w) w = wd;
        }
        if (w >= 1.0) continue;
        count++;
        for (int a = 0; a < 3; a++) {
            size_t t = 3 * c + a;
            offsets[t] = (float)(w * (double)offsets[t] + (1.0 - w) * (double)base[t]);
        }
    }
    if (gated) *gated = count;
done:
    free(spread);
    free(base);
    free(defect);
    return st;
}
