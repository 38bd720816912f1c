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
#include "sdcmesh/sdcmesh_internal.h"

double sdc_sdc_gate_weight(double spread_deg, double lo_deg, double hi_deg)
{
    if (!(spread_deg > lo_deg)) return 0.0;
    if (!(spread_deg < hi_deg)) return 1.0;
    double t = (spread_deg - lo_deg) / (hi_deg - lo_deg);
    return t * t * (3.0 - 2.0 * t);
}

sdc_status sdc_sdc_gate_weights(const sdc_grid *g, const sdc_dual *d, double lo_deg,
                                double hi_deg, double defect_lo, double defect_hi, int threads,
                                double *w, float *base)
{
    if (!g || !d || (d->ncells && (!w || !base))) return SDC_ERR_INVALID;
    if (!isfinite(lo_deg) || !isfinite(hi_deg) || lo_deg < 0.0 || !(hi_deg > lo_deg))
        return SDC_ERR_INVALID;
    const int use_defect = defect_hi > 0.0;
    if (!isfinite(defect_lo) || !isfinite(defect_hi) ||
        (use_defect && (defect_lo < 0.0 || !(defect_hi > defect_lo))))
        return SDC_ERR_INVALID;
    size_t n = d->ncells;
    if (n == 0) return SDC_OK;
    float *spread = malloc(n * sizeof(float)), *defect = malloc(n * sizeof(float));
    sdc_status st = SDC_ERR_NOMEM;
    if (!spread || !defect) goto done;
    st = sdc__sdc_base_spread(g, d, threads, base, spread, defect);
    if (st) goto done;
    const double deg = 180.0 / 3.14159265358979323846;
    for (size_t c = 0; c < n; c++) {
        double wc = sdc_sdc_gate_weight((double)spread[c] * deg, lo_deg, hi_deg);
        if (use_defect) {
            double wd = sdc_sdc_gate_weight((double)defect[c], defect_lo, defect_hi);
            if (wd > wc) wc = wd;
        }
        w[c] = wc;
    }
done:
    free(spread);
    free(defect);
    return st;
}

void sdc_sdc_gate_apply(const double *w, const float *base, size_t n, float *offsets)
{
    for (size_t c = 0; c < n; c++) {
        double wc = w[c];
        if (wc >= 1.0) continue;
        for (int a = 0; a < 3; a++) {
            size_t t = 3 * c + a;
            offsets[t] = (float)(wc * (double)offsets[t] + (1.0 - wc) * (double)base[t]);
        }
    }
}

/* The blend with every weight first moved toward the network by the fade t in [0, 1)
 * (w + (1 - w) t; t = 0: the gate as it is). */
sdc_status sdc__sdc_gate_blend(const sdc_grid *g, const sdc_dual *d, double lo_deg,
                               double hi_deg, double defect_lo, double defect_hi, double fade,
                               int threads, float *offsets, size_t *gated)
{
    if (gated) *gated = 0;
    if (!g || !d || (d->ncells && !offsets)) return SDC_ERR_INVALID;
    size_t n = d->ncells;
    double *w = malloc((n ? n : 1) * sizeof(double));
    float *base = malloc((n ? n : 1) * 3 * sizeof(float));
    sdc_status st = SDC_ERR_NOMEM;
    if (w && base)
        st = sdc_sdc_gate_weights(g, d, lo_deg, hi_deg, defect_lo, defect_hi, threads, w, base);
    if (!st) {
        size_t count = 0;
        for (size_t c = 0; c < n; c++) {
            if (fade > 0.0) w[c] += (1.0 - w[c]) * fade;
            count += w[c] < 1.0;
        }
        sdc_sdc_gate_apply(w, base, n, offsets);
        if (gated) *gated = count;
    }
    free(w);
    free(base);
    return st;
}

sdc_status sdc_sdc_smooth_blend(const sdc_grid *g, const sdc_dual *d, double lo_deg,
                                double hi_deg, double defect_lo, double defect_hi, int threads,
                                float *offsets, size_t *gated)
{
    return sdc__sdc_gate_blend(g, d, lo_deg, hi_deg, defect_lo, defect_hi, 0.0, threads, offsets,
                               gated);
}
