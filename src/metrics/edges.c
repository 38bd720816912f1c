/* Edge points of a sample set (NDC's rule), with a hashed uniform grid for the radius query.
 *
 * Cells have side h >= r, so every sample within r of a point lies in the 3^3 cells around
 * the point's cell. Cell coordinates (21 bits per axis, h enlarged if the extent needs more)
 * are packed into a 64-bit key (x, y, z from most to least significant); the samples are
 * sorted by (key, index), so the cells z - 1 .. z + 1 of one (x, y) column are one slot range
 * found by binary search, and each cell looks up its 9 neighbouring column ranges once for
 * all its points. */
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
    /* Points and normals in sorted (slot) order, and the runs of equal keys (the cells). */
    double *sp = malloc(n * 6 * sizeof *sp);
    size_t *run = malloc((n + 1) * sizeof *run);
    if (!sp || !run) {
        free(sp);
        free(run);
        free(ks);
        return SDC_ERR_NOMEM;
    }
    size_t nrun = 0;
    for (size_t s = 0; s < n; s++) {
        for (int a = 0; a < 3; a++) {
            sp[6 * s + a] = pts[3 * (size_t)ks[s].idx + a];
            sp[6 * s + 3 + a] = nrm[3 * (size_t)ks[s].idx + a];
        }
        if (s == 0 || ks[s].key != ks[s - 1].key) run[nrun++] = s;
    }
    run[nrun] = n;
    const double r2 = r * r;
    long long edges = 0;
    /* Per cell: the 9 slot ranges of the columns around it (z - 1 .. z + 1 of each (x, y)
     * neighbour are consecutive keys), then every point of the cell against them. */
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256) reduction(+ : edges)
    for (long long c = 0; c < (long long)nrun; c++) {
        uint64_t key = ks[run[c]].key;
        long long x = (long long)(key >> (2 * AXIS_BITS)), y = (long long)((key >> AXIS_BITS) & AXIS_MAX),
                  z = (long long)(key & AXIS_MAX);
        size_t rlo[9], rhi[9];
        int nr = 0;
        for (int dx = -1; dx <= 1; dx++)
            for (int dy = -1; dy <= 1; dy++) {
                long long xx = x + dx, yy = y + dy;
                if (xx < 0 || yy < 0 || xx > AXIS_MAX || yy > AXIS_MAX) continue;
                uint64_t k0 = pack((uint64_t)xx, (uint64_t)yy, (uint64_t)(z > 0 ? z - 1 : 0));
                uint64_t k1 = pack((uint64_t)xx, (uint64_t)yy, (uint64_t)(z < AXIS_MAX ? z + 1 : AXIS_MAX));
                size_t a = 0, b = n;
                while (a < b) { /* first slot with key >= k0 */
                    size_t mid = a + (b - a) / 2;
                    if (ks[mid].key < k0) a = mid + 1;
                    else b = mid;
                }
                size_t e = a;
                b = n;
                while (e < b) { /* first slot with key > k1 */
                    size_t mid = e + (b - e) / 2;
                    if (ks[mid].key <= k1) e = mid + 1;
                    else b = mid;
                }
                if (e > a) {
                    rlo[nr] = a;
                    rhi[nr] = e;
                    nr++;
                }
            }
        for (size_t s = run[c]; s < run[c + 1]; s++) {
            const double *p = sp + 6 * s, *np = p + 3;
            int found = 0;
            for (int q = 0; q < nr && !found; q++)
                for (size_t t = rlo[q]; t < rhi[q]; t++) {
                    if (t == s) continue;
                    const double *o = sp + 6 * t, *no = o + 3;
                    double d0 = o[0] - p[0], d1 = o[1] - p[1], d2 = o[2] - p[2];
                    if (d0 * d0 + d1 * d1 + d2 * d2 > r2) continue;
                    if (fabs(np[0] * no[0] + np[1] * no[1] + np[2] * no[2]) < cos_thr) {
                        found = 1;
                        break;
                    }
                }
            flag[ks[s].idx] = (uint8_t)found;
            edges += found;
        }
    }
    free(sp);
    free(run);
    free(ks);
    *count = (size_t)edges;
    return SDC_OK;
}
