/* Sparse site sets: the levels of one evaluation, their dilation and neighbour maps.
 *
 * A site is packed into a 64-bit key, 21 bits per axis, each coordinate offset by KOFF so the
 * padding (down to -K) stays non-negative: key = (i+KOFF) << 42 | (j+KOFF) << 21 | (k+KOFF).
 * Key order is (i, j, k) order. Adding a constant to every key of a sorted list keeps it
 * sorted, so dilating by one site along an axis is a 3-way merge of the list shifted by -1, 0
 * and +1 along that axis (linear time, no hashing, no dense volume), and the 3^3 dilation is
 * three such passes. */
#include <stdlib.h>
#include <string.h>
#include "sdc/nn.h"
#include "nn/nn_internal.h"
#include "core/diag.h"

#define KOFF 64
#define SX ((uint64_t)1 << 42)
#define SY ((uint64_t)1 << 21)
#define SZ ((uint64_t)1)

static uint64_t key_of(int64_t i, int64_t j, int64_t k)
{
    return ((uint64_t)(i + KOFF) << 42) | ((uint64_t)(j + KOFF) << 21) | (uint64_t)(k + KOFF);
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* out = in dilated by one along the axis with key step d; out has room for 3n. Returns size. */
static size_t dilate_axis(uint64_t *out, const uint64_t *in, size_t n, uint64_t d)
{
    size_t i0 = 0, i1 = 0, i2 = 0, m = 0;
    /* Streams: in[i0]-d, in[i1], in[i2]+d. */
    while (i0 < n || i1 < n || i2 < n) {
        uint64_t best = UINT64_MAX;
        if (i0 < n && in[i0] - d < best) best = in[i0] - d;
        if (i1 < n && in[i1] < best) best = in[i1];
        if (i2 < n && in[i2] + d < best) best = in[i2] + d;
        if (i0 < n && in[i0] - d == best) i0++;
        if (i1 < n && in[i1] == best) i1++;
        if (i2 < n && in[i2] + d == best) i2++;
        out[m++] = best;
    }
    return m;
}

void sdc_nn_plan_free(sdc_nn_plan *plan)
{
    if (!plan) return;
    for (int l = 0; l <= SDC_NN_MAX_LAYERS; l++) {
        free(plan->coords[l]);
        free(plan->nbr[l]);
        free(plan->inv[l]);
    }
    memset(plan, 0, sizeof *plan);
}

static void keys_to_coords(int32_t *c, const uint64_t *key, size_t n)
{
    const uint64_t mask = ((uint64_t)1 << 21) - 1;
    for (size_t s = 0; s < n; s++) {
        c[3 * s + 0] = (int32_t)((key[s] >> 42) & mask) - KOFF;
        c[3 * s + 1] = (int32_t)((key[s] >> 21) & mask) - KOFF;
        c[3 * s + 2] = (int32_t)(key[s] & mask) - KOFF;
    }
}

/* First index p in key[0..n) with key[p] >= q. */
static size_t lower_bound(const uint64_t *key, size_t n, uint64_t q)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (key[mid] < q) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

#define CHUNK 2048

/* nbr[s*9 + a*3+b] = index in lo of hi[s] + (a-1, b-1, -1): every such site exists. */
static void build_nbr(uint32_t *nbr, const uint64_t *hi, size_t nh, const uint64_t *lo,
                      size_t nl, int threads)
{
    long nchunks = (long)((nh + CHUNK - 1) / CHUNK);
#pragma omp parallel for schedule(static) num_threads(threads)
    for (long ch = 0; ch < nchunks; ch++) {
        size_t s0 = (size_t)ch * CHUNK, s1 = s0 + CHUNK < nh ? s0 + CHUNK : nh;
        for (int ab = 0; ab < 9; ab++) {
            uint64_t delta_add = 0, delta_sub = SZ;
            int a = ab / 3, b = ab % 3;
            if (a == 0) delta_sub += SX; else if (a == 2) delta_add += SX;
            if (b == 0) delta_sub += SY; else if (b == 2) delta_add += SY;
            size_t p = lower_bound(lo, nl, hi[s0] + delta_add - delta_sub);
            for (size_t s = s0; s < s1; s++) {
                uint64_t q = hi[s] + delta_add - delta_sub;
                while (p < nl && lo[p] < q) p++;
                nbr[s * 9 + (size_t)ab] = (uint32_t)p;
            }
        }
    }
}

/* inv[t*27 + o] = index in hi of lo[t] - d(o), or UINT32_MAX. */
static void build_inv(uint32_t *inv, const uint64_t *lo, size_t nl, const uint64_t *hi,
                      size_t nh, int threads)
{
    long nchunks = (long)((nl + CHUNK - 1) / CHUNK);
#pragma omp parallel for schedule(static) num_threads(threads)
    for (long ch = 0; ch < nchunks; ch++) {
        size_t t0 = (size_t)ch * CHUNK, t1 = t0 + CHUNK < nl ? t0 + CHUNK : nl;
        for (int o = 0; o < 27; o++) {
            int a = o / 9, b = (o / 3) % 3, e = o % 3;
            /* q = lo[t] - (a-1)SX - (b-1)SY - (e-1)SZ, kept in unsigned arithmetic. */
            uint64_t add = 0, sub = 0;
            if (a == 0) add += SX; else if (a == 2) sub += SX;
            if (b == 0) add += SY; else if (b == 2) sub += SY;
            if (e == 0) add += SZ; else if (e == 2) sub += SZ;
            size_t p = lower_bound(hi, nh, lo[t0] + add - sub);
            for (size_t t = t0; t < t1; t++) {
                uint64_t q = lo[t] + add - sub;
                while (p < nh && hi[p] < q) p++;
                inv[t * 27 + (size_t)o] = (p < nh && hi[p] == q) ? (uint32_t)p : UINT32_MAX;
            }
        }
    }
}

sdc_status sdc_nn_plan_build(sdc_nn_plan *plan, int nconv3, size_t nx, size_t ny, size_t nz,
                             const uint32_t *cells, size_t ncells, int for_training,
                             int threads)
{
    if (!plan) return SDC_ERR_INVALID;
    memset(plan, 0, sizeof *plan);
    if (threads <= 0) threads = 1;
    if (nconv3 < 0 || nconv3 > SDC_NN_MAX_LAYERS || nx < 2 || ny < 2 || nz < 2 ||
        (ncells && !cells))
        return SDC_ERR_INVALID;
    if (nx > SDC_NN_MAX_EXTENT || ny > SDC_NN_MAX_EXTENT || nz > SDC_NN_MAX_EXTENT)
        return SDC_ERR_RANGE;
    for (size_t c = 0; c < ncells; c++)
        if (cells[3 * c] > nx - 2 || cells[3 * c + 1] > ny - 2 || cells[3 * c + 2] > nz - 2)
            return SDC_ERR_INVALID;
    int K = nconv3;
    plan->nlevels = K + 1;
    plan->nx = nx; plan->ny = ny; plan->nz = nz;

    /* Each dilation at most triples the count per axis pass: bound 27^K * ncells, but never
     * more than the padded volume; check sizes before allocating. */
    if (ncells > UINT32_MAX - 1) return SDC_ERR_RANGE;
    uint64_t *keys[SDC_NN_MAX_LAYERS + 1] = { 0 };
    uint64_t *tmp = NULL;
    sdc_status st = SDC_ERR_NOMEM;
    size_t n = ncells;
    keys[K] = malloc((n ? n : 1) * sizeof(uint64_t));
    if (!keys[K]) goto fail;
    for (size_t c = 0; c < n; c++)
        keys[K][c] = key_of(cells[3 * c], cells[3 * c + 1], cells[3 * c + 2]);
    qsort(keys[K], n, sizeof(uint64_t), cmp_u64);
    size_t m = 0;
    for (size_t c = 0; c < n; c++)
        if (m == 0 || keys[K][c] != keys[K][m - 1]) keys[K][m++] = keys[K][c];
    plan->n[K] = m;
    for (int l = K - 1; l >= 0; l--) {
        size_t nh = plan->n[l + 1];
        /* Each pass at most triples the count; allocate each pass from the last one's size. */
        if (nh > ((size_t)1 << 56) / 3) { st = SDC_ERR_RANGE; goto fail; }
        uint64_t *za = malloc((nh ? 3 * nh : 1) * sizeof(uint64_t));
        if (!za) goto fail;
        size_t a = dilate_axis(za, keys[l + 1], nh, SZ);
        tmp = malloc((a ? 3 * a : 1) * sizeof(uint64_t));
        if (!tmp) { free(za); goto fail; }
        size_t b = dilate_axis(tmp, za, a, SY);
        free(za);
        keys[l] = malloc((b ? 3 * b : 1) * sizeof(uint64_t));
        if (!keys[l]) goto fail;
        size_t c = dilate_axis(keys[l], tmp, b, SX);
        free(tmp);
        tmp = NULL;
        if (c > UINT32_MAX - 1) { st = SDC_ERR_RANGE; goto fail; }
        uint64_t *shrunk = realloc(keys[l], (c ? c : 1) * sizeof(uint64_t));
        if (shrunk) keys[l] = shrunk;
        plan->n[l] = c;
    }
    for (int l = 0; l <= K; l++) {
        size_t nl = plan->n[l];
        plan->coords[l] = malloc((nl ? nl : 1) * 3 * sizeof(int32_t));
        if (!plan->coords[l]) goto fail;
        keys_to_coords(plan->coords[l], keys[l], nl);
        if (l >= 1) {
            plan->nbr[l] = malloc((nl ? nl : 1) * 9 * sizeof(uint32_t));
            if (!plan->nbr[l]) goto fail;
            if (nl) build_nbr(plan->nbr[l], keys[l], nl, keys[l - 1], plan->n[l - 1], threads);
        }
        if (for_training && l < K) {
            plan->inv[l] = malloc((nl ? nl : 1) * 27 * sizeof(uint32_t));
            if (!plan->inv[l]) goto fail;
            if (nl) build_inv(plan->inv[l], keys[l], nl, keys[l + 1], plan->n[l + 1], threads);
        }
    }
    for (int l = 0; l <= K; l++) free(keys[l]);
    return SDC_OK;
fail:
    free(tmp);
    for (int l = 0; l <= K; l++) free(keys[l]);
    sdc_nn_plan_free(plan);
    return st;
}

sdc_status sdc_nn_surface_cells(const sdc_grid *g, uint32_t **cells, size_t *ncells)
{
    if (!g || !g->values || !cells || !ncells || g->nx < 2 || g->ny < 2 || g->nz < 2)
        return SDC_ERR_INVALID;
    *cells = NULL;
    *ncells = 0;
    size_t nx = g->nx, ny = g->ny, nz = g->nz;
    const float *v = g->values;
    /* Two passes (count, fill) over x-slabs; slabs in order keep the output sorted. */
    size_t count = 0;
    for (int pass = 0; pass < 2; pass++) {
        size_t m = 0;
        for (size_t i = 0; i + 1 < nx; i++)
            for (size_t j = 0; j + 1 < ny; j++)
                for (size_t k = 0; k + 1 < nz; k++) {
                    int in = 0;
                    for (int c = 0; c < 8; c++) {
                        size_t ii = i + (c >> 2), jj = j + ((c >> 1) & 1), kk = k + (c & 1);
                        in += v[(ii * ny + jj) * nz + kk] < 0.0f;
                    }
                    if (in == 0 || in == 8) continue;
                    if (pass == 1) {
                        (*cells)[3 * m] = (uint32_t)i;
                        (*cells)[3 * m + 1] = (uint32_t)j;
                        (*cells)[3 * m + 2] = (uint32_t)k;
                    }
                    m++;
                }
        if (pass == 0) {
            count = m;
            if (count == 0) return SDC_OK;
            size_t bytes;
            if (!sdc__mul_ok(count, 3 * sizeof(uint32_t), &bytes)) return SDC_ERR_RANGE;
            *cells = malloc(bytes);
            if (!*cells) return SDC_ERR_NOMEM;
        }
    }
    *ncells = count;
    return SDC_OK;
}
