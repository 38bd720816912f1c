/* Area-uniform surface sampling with a counter-based random stream. */
#include <math.h>
#include <stdlib.h>
#include "sdc/metrics.h"
#include "metrics/metrics_internal.h"
#include "core/rng.h"


uint64_t sdc__stream_key(uint64_t seed, uint64_t stream)
{
    return sdc__splitmix64_mix(seed + sdc__splitmix64_mix(stream + SDC__GOLDEN64));
}

double sdc__uniform(uint64_t key, uint64_t counter)
{
    return (double)(sdc__splitmix64_mix(key + (counter + 1) * SDC__GOLDEN64) >> 11) * 0x1.0p-53;
}

static void tri_points(const sdc_mesh *m, size_t t, double scale, const double tr[3],
                       double v[3][3])
{
    for (int k = 0; k < 3; k++) {
        const float *p = m->verts + 3 * (size_t)m->tris[3 * t + k];
        for (int a = 0; a < 3; a++) v[k][a] = scale * (double)p[a] + (tr ? tr[a] : 0.0);
    }
}

static void cross_sub(const double v[3][3], double n[3])
{
    double e1[3], e2[3];
    for (int a = 0; a < 3; a++) {
        e1[a] = v[1][a] - v[0][a];
        e2[a] = v[2][a] - v[0][a];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
}

sdc_status sdc_surface_sample(const sdc_mesh *m, size_t n, uint64_t seed, uint64_t stream,
                              double scale, const double translate[3], int threads, double *pts,
                              double *normals, uint32_t *tri)
{
    if (!m || !pts || n == 0 || m->nt == 0 || !m->tris || !m->verts || !(scale > 0) ||
        !isfinite(scale))
        return SDC_ERR_INVALID;
    if (m->nt >= UINT32_MAX) return SDC_ERR_RANGE;
    for (size_t i = 0; i < 3 * m->nt; i++)
        if (m->tris[i] >= m->nv) return SDC_ERR_INVALID;
    for (size_t i = 0; i < 3 * m->nv; i++)
        if (!isfinite(m->verts[i])) return SDC_ERR_NUMERIC;
    if (threads <= 0) threads = 1;
    const size_t nt = m->nt;
    double *cdf = malloc(nt * sizeof *cdf);
    if (!cdf) return SDC_ERR_NOMEM;
    /* Cumulative areas, sequentially (the order is part of the definition). */
    double total = 0;
    size_t last = SIZE_MAX;
    for (size_t t = 0; t < nt; t++) {
        double v[3][3], c[3];
        tri_points(m, t, scale, translate, v);
        cross_sub(v, c);
        double area = 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        if (area > 0) last = t;
        total += area;
        cdf[t] = total;
    }
    if (!(total > 0) || !isfinite(total) || last == SIZE_MAX) {
        free(cdf);
        return SDC_ERR_INVALID;
    }
    const uint64_t key = sdc__stream_key(seed, stream);
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long i = 0; i < (long long)n; i++) {
        double u0 = sdc__uniform(key, 3 * (uint64_t)i), u1 = sdc__uniform(key, 3 * (uint64_t)i + 1),
               u2 = sdc__uniform(key, 3 * (uint64_t)i + 2);
        /* The first triangle whose cumulative area exceeds u0 * total (zero-area triangles
         * never qualify: their cumulative area equals their predecessor's). */
        double x = u0 * total;
        size_t lo = 0, hi = nt;
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (cdf[mid] > x) hi = mid;
            else lo = mid + 1;
        }
        size_t t = lo < nt ? lo : last;
        double v[3][3], c[3];
        tri_points(m, t, scale, translate, v);
        double r1 = sqrt(u1);
        double w0 = 1.0 - r1, w1 = r1 * (1.0 - u2), w2 = r1 * u2;
        for (int a = 0; a < 3; a++) pts[3 * i + a] = w0 * v[0][a] + w1 * v[1][a] + w2 * v[2][a];
        if (normals) {
            cross_sub(v, c);
            double l = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
            for (int a = 0; a < 3; a++) normals[3 * i + a] = l > 0 ? c[a] / l : 0.0;
        }
        if (tri) tri[i] = (uint32_t)t;
    }
    free(cdf);
    return SDC_OK;
}
