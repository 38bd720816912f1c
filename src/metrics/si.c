/* Self-intersection count: bounding-box culling with a uniform grid, then exact tests
 * (metrics/predicates.c) under the adjacency rules stated in sdc/metrics.h.
 *
 * Culling: each non-degenerate triangle is listed in every grid cell its (closed, float)
 * bounding box overlaps (count, exclusive scan, fill). Cell coordinates are a monotone function
 * of the coordinate, so two overlapping boxes share the cell of the maximum of their lower
 * corners; a pair is tested only in that cell, hence exactly once. The grid has about one cell
 * per triangle, coarsened while the listing would exceed 8 entries per triangle (long slivers
 * across the model would otherwise fill many cells).
 *
 * Parallelism: triangles f are split over threads; each thread tests pairs (f, g > f) and
 * appends hits to its own list; the lists are concatenated and sorted, so the output does not
 * depend on the thread count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#include "sdc/metrics.h"
#include "metrics/predicates.h"

typedef struct pair_list {
    uint32_t *p; /* 2 per pair */
    size_t n, cap;
} pair_list;

static int push_pair(pair_list *l, uint32_t a, uint32_t b)
{
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 256;
        uint32_t *q = realloc(l->p, cap * 2 * sizeof *q);
        if (!q) return -1;
        l->p = q;
        l->cap = cap;
    }
    l->p[2 * l->n] = a;
    l->p[2 * l->n + 1] = b;
    l->n++;
    return 0;
}

static int cmp_pair(const void *x, const void *y)
{
    const uint32_t *a = x, *b = y;
    if (a[0] != b[0]) return a[0] < b[0] ? -1 : 1;
    if (a[1] != b[1]) return a[1] < b[1] ? -1 : 1;
    return 0;
}

/* The rule for one pair of non-degenerate triangles (see sdc/metrics.h). */
static int pair_intersects(const float *V, const uint32_t *tf, const uint32_t *tg)
{
    int fi[3], gi[3], ns = 0; /* shared positions: tf[fi[k]] == tg[gi[k]] */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            if (tf[i] == tg[j]) {
                fi[ns] = i;
                gi[ns] = j;
                ns++;
            }
    const float *a[3], *b[3];
    for (int i = 0; i < 3; i++) {
        a[i] = V + 3 * (size_t)tf[i];
        b[i] = V + 3 * (size_t)tg[i];
    }
    if (ns >= 3) return 1; /* the same three vertices: coincident triangles */
    if (ns == 2) {
        /* Shared edge p q; r, s the third vertices (the index not shared: 3 - i - j). */
        const float *p = a[fi[0]], *q = a[fi[1]];
        const float *r = a[3 - fi[0] - fi[1]], *s = b[3 - gi[0] - gi[1]];
        /* Both must hold; the projected side test first, since an unfolded pair on a flat
         * face (opposite sides) then needs no exact coplanarity test. */
        return sdc__coplanar_same_side(p, q, r, s) && sdc__orient3d(p, q, r, s) == 0;
    }
    if (ns == 1) {
        /* Shared vertex: the opposite edge of each against the other triangle. */
        int i = fi[0], j = gi[0];
        const float *a1 = a[(i + 1) % 3], *a2 = a[(i + 2) % 3];
        const float *b1 = b[(j + 1) % 3], *b2 = b[(j + 2) % 3];
        return sdc__seg_tri_intersect(b1, b2, a[0], a[1], a[2]) ||
               sdc__seg_tri_intersect(a1, a2, b[0], b[1], b[2]);
    }
    return sdc__tri_tri_intersect(a, b);
}

static int cell_of(float x, double lo, double inv, int dim)
{
    double t = floor(((double)x - lo) * inv);
    if (!(t >= 0)) return 0;
    if (t >= dim - 1) return dim - 1;
    return (int)t;
}

/* The triangles' boxes [nt][6] (lo, hi) and degeneracy flags; returns the degenerate count. */
static size_t tri_boxes(const float *V, const uint32_t *T, size_t nt, int threads, float *box,
                        uint8_t *deg)
{
    long long ndeg = 0;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(+ : ndeg)
    for (long long t = 0; t < (long long)nt; t++) {
        const float *p = V + 3 * (size_t)T[3 * t], *q = V + 3 * (size_t)T[3 * t + 1],
                    *r = V + 3 * (size_t)T[3 * t + 2];
        deg[t] = (uint8_t)sdc__collinear(p, q, r);
        ndeg += deg[t];
        for (int a = 0; a < 3; a++) {
            box[6 * t + a] = fminf(p[a], fminf(q[a], r[a]));
            box[6 * t + 3 + a] = fmaxf(p[a], fmaxf(q[a], r[a]));
        }
    }
    return (size_t)ndeg;
}

/* The uniform grid over the boxes of the nlive non-degenerate triangles (bounds lo..hi): cell
 * size ext / cbrt(nlive), grown by 1.5 until the cell entries are at most 8 per triangle;
 * range[6t..] = each triangle's cell range (uint16: dims are capped at 1024). Sets dims, *ncell and
 * *entries. */
static void size_grid(const float *box, const uint8_t *deg, size_t nt, size_t nlive,
                      const double lo[3], const double hi[3], uint16_t *range, int dims[3],
                      size_t *ncell_out, size_t *entries_out)
{
    double ext = 0;
    for (int a = 0; a < 3; a++) ext = fmax(ext, hi[a] - lo[a]);
    double h = ext / cbrt((double)nlive);
    if (!(h > 0)) h = 1;
    size_t ncell = 0, entries = 0;
    for (;;) {
        double inv = 1.0 / h;
        ncell = 1;
        for (int a = 0; a < 3; a++) {
            double d = ceil((hi[a] - lo[a]) * inv);
            dims[a] = d < 1 ? 1 : d > 1024 ? 1024 : (int)d;
            ncell *= (size_t)dims[a];
        }
        entries = 0;
        for (size_t t = 0; t < nt; t++) {
            if (deg[t]) continue;
            size_t e = 1;
            for (int a = 0; a < 3; a++) {
                int c0 = cell_of(box[6 * t + a], lo[a], inv, dims[a]);
                int c1 = cell_of(box[6 * t + 3 + a], lo[a], inv, dims[a]);
                range[6 * t + a] = (uint16_t)c0; /* dims <= 1024 */
                range[6 * t + 3 + a] = (uint16_t)c1;
                e *= (size_t)(c1 - c0 + 1);
            }
            entries += e;
        }
        if (entries <= 8 * nlive || ncell == 1) break;
        h *= 1.5;
    }
    *ncell_out = ncell;
    *entries_out = entries;
}

#define CELL(i, j, k) (((size_t)(i) * (size_t)dims[1] + (size_t)(j)) * (size_t)dims[2] + (size_t)(k))

/* Bins the non-degenerate triangles into the grid's cells: cell c's triangles are
 * list[start[c] .. start[c + 1]), ascending (start: ncell + 1 zeroed entries). SDC_ERR_NOMEM
 * without the fill cursors. */
static sdc_status bin_triangles(const uint8_t *deg, const uint16_t *range, size_t nt,
                                const int dims[3], size_t ncell, size_t *start, uint32_t *list)
{
    for (size_t t = 0; t < nt; t++) {
        if (deg[t]) continue;
        const uint16_t *r = range + 6 * t;
        for (int i = r[0]; i <= r[3]; i++)
            for (int j = r[1]; j <= r[4]; j++)
                for (int k = r[2]; k <= r[5]; k++) start[CELL(i, j, k) + 1]++;
    }
    for (size_t c = 0; c < ncell; c++) start[c + 1] += start[c];
    size_t *fill = malloc(ncell * sizeof *fill);
    if (!fill) return SDC_ERR_NOMEM;
    memcpy(fill, start, ncell * sizeof *fill);
    for (size_t t = 0; t < nt; t++) { /* ascending t: each cell's list is sorted */
        if (deg[t]) continue;
        const uint16_t *r = range + 6 * t;
        for (int i = r[0]; i <= r[3]; i++)
            for (int j = r[1]; j <= r[4]; j++)
                for (int k = r[2]; k <= r[5]; k++) list[fill[CELL(i, j, k)]++] = (uint32_t)t;
    }
    free(fill);
    return SDC_OK;
}

/* The exact tests: each pair of non-degenerate triangles whose boxes overlap, once (in the
 * first cell they share), the intersecting ones into the threads' lists. *tested = the pairs
 * tested; returns 1 when a list could not grow. */
static int test_pairs(const float *V, const uint32_t *T, size_t nt, int threads,
                      const float *box, const uint8_t *deg, const uint16_t *range, const int dims[3],
                      const size_t *start, const uint32_t *list, pair_list *lists,
                      size_t *tested_out)
{
    long long tested = 0;
    int oom = 0;
#pragma omp parallel num_threads(threads) reduction(+ : tested)
    {
#ifdef _OPENMP
        pair_list *mine = &lists[omp_get_thread_num()];
#else
        pair_list *mine = &lists[0];
#endif
#pragma omp for schedule(dynamic, 64)
        for (long long f = 0; f < (long long)nt; f++) {
            if (deg[f]) continue;
            const uint16_t *rf = range + 6 * f;
            const float *bf = box + 6 * f;
            for (int i = rf[0]; i <= rf[3]; i++)
                for (int j = rf[1]; j <= rf[4]; j++)
                    for (int k = rf[2]; k <= rf[5]; k++) {
                        size_t c = CELL(i, j, k);
                        for (size_t e = start[c + 1]; e-- > start[c];) {
                            uint32_t g = list[e];
                            if (g <= (uint32_t)f) break; /* the list is ascending */
                            const float *bg = box + 6 * (size_t)g;
                            if (bg[0] > bf[3] || bg[3] < bf[0] || bg[1] > bf[4] ||
                                bg[4] < bf[1] || bg[2] > bf[5] || bg[5] < bf[2])
                                continue;
                            const uint16_t *rg = range + 6 * (size_t)g;
                            /* Only in the first common cell. */
                            if (i != (rf[0] > rg[0] ? rf[0] : rg[0]) ||
                                j != (rf[1] > rg[1] ? rf[1] : rg[1]) ||
                                k != (rf[2] > rg[2] ? rf[2] : rg[2]))
                                continue;
                            tested++;
                            if (pair_intersects(V, T + 3 * f, T + 3 * (size_t)g) &&
                                push_pair(mine, (uint32_t)f, g)) {
#pragma omp atomic write
                                oom = 1;
                            }
                        }
                    }
        }
    }
    *tested_out = (size_t)tested;
    return oom;
}
#undef CELL

/* The threads' pairs, gathered and sorted into *all (np pairs; NULL when none). */
static sdc_status gather_pairs(const pair_list *lists, int threads, uint32_t **all_out,
                               size_t *np_out)
{
    size_t np = 0;
    for (int t = 0; t < threads; t++) np += lists[t].n;
    *np_out = np;
    if (!np) return SDC_OK;
    uint32_t *all = malloc(np * 2 * sizeof *all);
    if (!all) return SDC_ERR_NOMEM;
    size_t o = 0;
    for (int t = 0; t < threads; t++) {
        if (!lists[t].n) continue;
        memcpy(all + 2 * o, lists[t].p, lists[t].n * 2 * sizeof *all);
        o += lists[t].n;
    }
    qsort(all, np, 2 * sizeof *all, cmp_pair);
    *all_out = all;
    return SDC_OK;
}

/* Distinct triangles in pairs: mark, then count (flags: 1 in a pair, 2 degenerate, else 0;
 * a byte map of our own when flags is NULL). Sets out->triangles and out->si. */
static sdc_status count_triangles(const uint32_t *all, const uint8_t *deg, size_t nt,
                                  uint8_t *flags, sdc_si_result *out)
{
    uint8_t *mark = flags ? flags : calloc(nt, 1);
    if (!mark) return SDC_ERR_NOMEM;
    if (flags) memset(flags, 0, nt);
    for (size_t i = 0; i < 2 * out->pairs; i++) mark[all[i]] = 1;
    size_t ntri = 0;
    for (size_t t = 0; t < nt; t++) {
        ntri += mark[t] == 1;
        if (deg[t]) mark[t] = 2;
    }
    out->triangles = ntri;
    out->si = ntri + out->degenerate;
    if (!flags) free(mark);
    return SDC_OK;
}

sdc_status sdc_si_count(const sdc_mesh *m, int threads, sdc_si_result *out, uint8_t *flags,
                        uint32_t **pairs)
{
    if (!m || !out || (m->nt && (!m->tris || !m->verts))) return SDC_ERR_INVALID;
    if (pairs) *pairs = NULL;
    memset(out, 0, sizeof *out);
    if (threads <= 0) threads = 1;
    const size_t nt = m->nt;
    if (nt == 0) return SDC_OK;
    if (nt >= UINT32_MAX) return SDC_ERR_RANGE;
    for (size_t i = 0; i < 3 * nt; i++)
        if (m->tris[i] >= m->nv) return SDC_ERR_INVALID;
    for (size_t i = 0; i < 3 * m->nv; i++)
        if (!isfinite(m->verts[i])) return SDC_ERR_NUMERIC;

    sdc_status st = SDC_ERR_NOMEM;
    const float *V = m->verts;
    const uint32_t *T = m->tris;
    float *box = malloc(nt * 6 * sizeof *box);
    uint8_t *deg = malloc(nt);
    uint16_t *range = malloc(nt * 6 * sizeof *range);
    size_t *start = NULL;
    uint32_t *list = NULL;
    pair_list *lists = calloc((size_t)threads, sizeof *lists);
    uint32_t *all = NULL;
    if (!box || !deg || !range || !lists) goto fail;
    out->degenerate = tri_boxes(V, T, nt, threads, box, deg);

    /* Grid over the boxes of the non-degenerate triangles. */
    double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
    size_t nlive = 0;
    for (size_t t = 0; t < nt; t++) {
        if (deg[t]) continue;
        nlive++;
        for (int a = 0; a < 3; a++) {
            lo[a] = fmin(lo[a], box[6 * t + a]);
            hi[a] = fmax(hi[a], box[6 * t + 3 + a]);
        }
    }
    if (nlive >= 2) {
        int dims[3];
        size_t ncell, entries;
        size_grid(box, deg, nt, nlive, lo, hi, range, dims, &ncell, &entries);
        start = calloc(ncell + 1, sizeof *start);
        list = malloc((entries ? entries : 1) * sizeof *list);
        if (!start || !list) goto fail;
        if (bin_triangles(deg, range, nt, dims, ncell, start, list)) goto fail;
        if (test_pairs(V, T, nt, threads, box, deg, range, dims, start, list, lists,
                       &out->tested))
            goto fail;
        if (gather_pairs(lists, threads, &all, &out->pairs)) goto fail;
    }
    if (count_triangles(all, deg, nt, flags, out)) goto fail;
    if (pairs) {
        *pairs = all;
        all = NULL;
    }
    st = SDC_OK;
fail:
    if (st) memset(out, 0, sizeof *out);
    if (lists)
        for (int t = 0; t < threads; t++) free(lists[t].p);
    free(lists);
    free(all);
    free(box);
    free(deg);
    free(range);
    free(start);
    free(list);
    return st;
}
