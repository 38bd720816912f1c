/* Triangle corner angles. */
#include <math.h>
#include <string.h>
#include "sdc/metrics.h"

sdc_status sdc_angle_stats_compute(const sdc_mesh *m, int threads, sdc_angle_stats *out)
{
    if (!m || !out || (m->nt && (!m->tris || !m->verts))) return SDC_ERR_INVALID;
    for (size_t i = 0; i < 3 * m->nt; i++)
        if (m->tris[i] >= m->nv) return SDC_ERR_INVALID;
    if (threads <= 0) threads = 1;
    const double lim[3] = { 10.0, 20.0, 30.0 };
    long long measured = 0, skipped = 0, b0 = 0, b1 = 0, b2 = 0;
    double mn = INFINITY;
#pragma omp parallel for num_threads(threads) schedule(static) \
    reduction(+ : measured, skipped, b0, b1, b2) reduction(min : mn)
    for (long long t = 0; t < (long long)m->nt; t++) {
        double v[3][3];
        for (int k = 0; k < 3; k++)
            for (int a = 0; a < 3; a++) v[k][a] = m->verts[3 * (size_t)m->tris[3 * t + k] + a];
        for (int k = 0; k < 3; k++) {
            double u[3], w[3];
            for (int a = 0; a < 3; a++) {
                u[a] = v[(k + 1) % 3][a] - v[k][a];
                w[a] = v[(k + 2) % 3][a] - v[k][a];
            }
            double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
            double ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
            if (!(uu > 0) || !(ww > 0)) {
                skipped++;
                continue;
            }
            double c[3] = { u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                            u[0] * w[1] - u[1] * w[0] };
            double deg = atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]),
                               u[0] * w[0] + u[1] * w[1] + u[2] * w[2]) * (180.0 / 3.14159265358979323846);
            measured++;
            b0 += deg < lim[0];
            b1 += deg < lim[1];
            b2 += deg < lim[2];
            if (deg < mn) mn = deg;
        }
    }
    memset(out, 0, sizeof *out);
    out->angles = (size_t)measured;
    out->skipped = (size_t)skipped;
    out->below[0] = (size_t)b0;
    out->below[1] = (size_t)b1;
    out->below[2] = (size_t)b2;
    out->min_deg = measured ? mn : NAN;
    return SDC_OK;
}
