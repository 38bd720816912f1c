/* The DIN losses (sdc/din.h): L_SDF with DeepSDF's clamp and CSDF's hard-sample weight, and the
 * Gaussian code prior. Legend: n points, k codes of L floats. Sums run in double, in index
 * order, on the calling thread. */
#include <math.h>
#include "sdc/din.h"

static inline double clampd(double v, double d)
{
    return d > 0 ? (v < -d ? -d : v > d ? d : v) : v;
}

static inline double sgnd(double v) { return v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0; }

/* CSDF's weight: 1 + eps when f lies on the surface side of t (|f| < |t| with the same sign,
 * or across it), 1 - eps when it overshoots away from the surface. */
static inline double weight(double f, double t, double eps)
{
    return 1.0 + eps * sgnd(t) * sgnd(t - f);
}

double sdc_din_sdf_loss_forward(const float *pred, const float *target, size_t n, float delta,
                                float eps)
{
    if (n == 0) return 0.0;
    double s = 0;
    for (size_t i = 0; i < n; i++)
        s += weight(pred[i], target[i], eps) *
             fabs(clampd(pred[i], delta) - clampd(target[i], delta));
    return s / (double)n;
}

void sdc_din_sdf_loss_backward(float *dpred, const float *pred, const float *target, size_t n,
                               float delta, float eps, float scale)
{
    if (n == 0) return;
    double g = (double)scale / (double)n;
    for (size_t i = 0; i < n; i++) {
        if (delta > 0 && !(fabsf(pred[i]) < delta)) continue; /* the clamp is flat there */
        double r = clampd(pred[i], delta) - clampd(target[i], delta);
        if (r == 0) continue;
        dpred[i] += (float)(g * weight(pred[i], target[i], eps) * sgnd(r));
    }
}

double sdc_din_prior_forward(const float *codes, size_t k, int L, float lambda)
{
    if (k == 0 || L <= 0) return 0.0;
    double s = 0;
    for (size_t j = 0; j < k * (size_t)L; j++) s += (double)codes[j] * codes[j];
    return (double)lambda * s / (double)k;
}

void sdc_din_prior_backward(float *dcodes, const float *codes, size_t k, int L, float lambda,
                            float scale)
{
    if (k == 0 || L <= 0) return;
    double g = 2.0 * (double)lambda * (double)scale / (double)k;
    for (size_t j = 0; j < k * (size_t)L; j++) dcodes[j] += (float)(g * codes[j]);
}
