/* Edge points of a sample set (NDC's rule), with a hashed uniform grid for the radius query.
 *
 * Cells have side h >= r, so every sample within r of a point lies in the 3^3 cells around
 * the point's cell. Cell coordinates (21 bits per axis, h enlarged if the extent needs more)
 * are packed into a 64-bit key; the samples are sorted by (key, index) and a cell's samples
 * are found by binary search. */
#include <math.h>
#include <stdlib.h>
#include "metrics/metrics_internal.h"

typedef struct keyed {
    uint64_t key;
    uint32_t idx;
} keyed;

static int cmp_keyed(const void *x, const void *y)
{
    const keyed *a = x, *b = y;
    if (a->key != b->key) return a->key < b->key ? -1 : 1;
    return a->idx < b->idx ? -1 : a->idx > b->idx;
}

#define AXIS_BITS 21
#define AXIS_MAX ((1u << AXIS_BITS) - 1)

static uint64_t pack(uint64_t i, uint64_t j, uint64_t k)
{
    return (i << (2 * AXIS_BITS)) | (j << AXIS_BITS) | k;
}

sdc_status sdc__edge_points(const double *pts, const double *nrm, size_t n, double r,
                            double cos_thr, int threads, uint8_t *flag, size_t *count)
{
    if (!pts || !nrm || !flag || !(r > 0) || n >= UINT32_MAX) return SDC_ERR_INVALID;
    if (threads <= 0) threads = 1;
    *count = 0;
    if (n == 0) return SDC_OK;
    double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
    for (size_t i = 0; i < n; i++)
        for (int a = 0; a < 3; a++) {
            lo[a] = fmin(lo[a], pts[3 * i + a]);
            hi[a] = fmax(hi[a], pts[3 * i + a]);
        }
    double h = r;
    for (int a = 0; a < 3; a++) h = fmax(h, (hi[a] - lo[a]) / (double)(AXIS_MAX - 1));
    const double inv = 1.0 / h;
    keyed *ks = malloc(n * sizeof *ks);
    if (!ks) return SDC_ERR_NOMEM;
    for (size_t i = 0; i < n; i++) {
        uint64_t c[3];
        for (int a = 0; a < 3; a++) {
            double t = floor((pts[3 * i + a] - lo[a]) * inv);
            c[a] = t < 0 ? 0 : t > AXIS_MAX ? AXIS_MAX : (uint64_t)t;
        }
        ks[i].key = pack(c[0], c[1], c[2]);
        ks[i].idx = (uint32_t)i;
    }
    qsort(ks, n, sizeof *ks, cmp_keyed);
    const double r2 = r * r;
    long long edges = 0;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(+ : edges)
    for (long long i = 0; i < (long long)n; i++) {
        const double *p = pts + 3 * i, *np = nrm + 3 * i;
        long long c[3];
        for (int a = 0; a < 3; a++) {
            double t = floor((p[a] - lo[a]) * inv);
            c[a] = t < 0 ? 0 : t > AXIS_MAX ? AXIS_MAX : (long long)t;
        }
        int found = 0;
        for (int dx = -1; dx <= 1 && !found; dx++)
            for (int dy = -1; dy <= 1 && !found; dy++)
                for (int dz = -1; dz <= 1 && !found; dz++) {
                    long long x = c[0] + dx, y = c[1] + dy, z = c[2] + dz;
                    if (x < 0 || y < 0 || z < 0 || x > AXIS_MAX || y > AXIS_MAX || z > AXIS_MAX)
                        continue;
                    uint64_t key = pack((uint64_t)x, (uint64_t)y, (uint64_t)z);
                    size_t a = 0, b = n;
                    while (a < b) {
                        size_t mid = a + (b - a) / 2;
                        if (ks[mid].key < key) a = mid + 1;
                        else b = mid;
                    }
                    for (size_t s = a; s < n && ks[s].key == key; s++) {
                        size_t j = ks[s].idx;
                        if (j == (size_t)i) continue;
                        const double *q = pts + 3 * j, *nq = nrm + 3 * j;
                        double d0 = q[0] - p[0], d1 = q[1] - p[1], d2 = q[2] - p[2];
                        if (d0 * d0 + d1 * d1 + d2 * d2 > r2) continue;
                        double cs = fabs(np[0] * nq[0] + np[1] * nq[1] + np[2] * nq[2]);
                        if (cs < cos_thr) {
                            found = 1;
                            break;
                        }
                    }
                }
        flag[i] = (uint8_t)found;
        edges += found;
    }
    free(ks);
    *count = (size_t)edges;
    return SDC_OK;
}
