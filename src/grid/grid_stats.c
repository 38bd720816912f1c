/* Grid summary for `sdc info`: value range, inside nodes and sign-changing cells.
 *
 * Shape legend: nx, ny, nz node counts; a cell (i,j,k) has corners (i..i+1, j..j+1, k..k+1).
 * A node is inside when value < level (NaN is outside). A cell changes sign when its 8 corners
 * are not all inside and not all outside, the cells a mesher emits geometry in.
 * One pass over the values makes per node row a word of inside bits per 64 nodes (and the node
 * counts); the cells are then counted on the bits, 64 at a time. Parallel over rows with
 * integer counts and min/max reductions, so the result is exactly the same for any thread
 * count. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include "core/diag.h"
#include "grid/grid_io.h"
#ifdef _OPENMP
#include <omp.h>
static int omp_default_threads(void) { return omp_get_max_threads(); }
#else
static int omp_default_threads(void) { return 1; }
#endif

/* The float level equivalent to a double one: for every float x, x < level == x < lf (the
 * smallest float >= level; level itself when it is a float). */
static float level_f32(double level)
{
    float f = (float)level;
    if ((double)f < level) f = nextafterf(f, INFINITY);
    return f;
}

/* Baseline x86-64 has no POPCNT and gcc's fallback is a library call: SWAR, inlined. */
static inline size_t popc(uint64_t x)
{
    x = x - ((x >> 1) & 0x5555555555555555ull);
    x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
    x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
    return (size_t)((x * 0x0101010101010101ull) >> 56);
}

/* One node row of n values: bit k of bits (W words) set when v[k] < lf, and its min / max of
 * the finite values, inside (finite and < lf) and non-finite counts added to *acc. */
typedef struct row_acc {
    float mn, mx;
    size_t inside, nonfinite;
} row_acc;

#if defined(__SSE2__)
/* 64 values with SSE2 (baseline x86-64): bits of v < lf and of the finite values, four lanes
 * at a time through movemask; the finite values' min / max in *mn / *mx. The same bits and
 * counts as the scalar loop below; min / max the same values (of a +0 / -0 tie either zero). */
static void word_sse2(const float *v, float lf, uint64_t *b_out, uint64_t *fin_out, float *mn,
                      float *mx)
{
    const __m128i expm = _mm_set1_epi32(0x7f800000);
    const __m128 vlf = _mm_set1_ps(lf);
    __m128 vmn = _mm_set1_ps(*mn), vmx = _mm_set1_ps(*mx);
    uint64_t b = 0, fin = 0;
    for (int t = 0; t < 64; t += 4) {
        __m128 x = _mm_loadu_ps(v + t);
        __m128 nf = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(_mm_castps_si128(x), expm), expm));
        /* non-finite lanes compare against the running min / max themselves */
        vmn = _mm_min_ps(vmn, _mm_or_ps(_mm_and_ps(nf, vmn), _mm_andnot_ps(nf, x)));
        vmx = _mm_max_ps(vmx, _mm_or_ps(_mm_and_ps(nf, vmx), _mm_andnot_ps(nf, x)));
        b |= (uint64_t)_mm_movemask_ps(_mm_cmplt_ps(x, vlf)) << t;
        fin |= (uint64_t)(~_mm_movemask_ps(nf) & 0xf) << t;
    }
    float lo[4], hi[4];
    _mm_storeu_ps(lo, vmn);
    _mm_storeu_ps(hi, vmx);
    for (int k = 0; k < 4; k++) {
        *mn = lo[k] < *mn ? lo[k] : *mn;
        *mx = hi[k] > *mx ? hi[k] : *mx;
    }
    *b_out = b;
    *fin_out = fin;
}
#endif

static void row_scan(const float *v, size_t n, float lf, uint64_t *bits, row_acc *acc)
{
    float mn = acc->mn, mx = acc->mx;
    size_t inside = 0, nonfinite = 0;
    for (size_t w = 0, base = 0; base < n; w++, base += 64) {
        size_t m = n - base < 64 ? n - base : 64;
        uint64_t b = 0, fin = 0;
#if defined(__SSE2__)
        if (m == 64) {
            word_sse2(v + base, lf, &b, &fin, &mn, &mx);
            bits[w] = b;
            inside += popc(b & fin);
            nonfinite += m - popc(fin);
            continue;
        }
#endif
        for (size_t t = 0; t < m; t++) {
            float x = v[base + t];
            uint32_t u;
            memcpy(&u, &x, sizeof u);
            uint64_t f = (u & 0x7f800000u) != 0x7f800000u;
            /* fminf-free min/max: non-finite lanes compare against themselves */
            float y = f ? x : mn;
            mn = y < mn ? y : mn;
            y = f ? x : mx;
            mx = y > mx ? y : mx;
            b |= (uint64_t)(x < lf) << t;
            fin |= f << t;
        }
        bits[w] = b;
        inside += popc(b & fin);
        nonfinite += m - popc(fin);
    }
    acc->mn = mn;
    acc->mx = mx;
    acc->inside += inside;
    acc->nonfinite += nonfinite;
}

sdc_status sdc__stats_begin(sdc__stats_acc *a, size_t nx, size_t ny, size_t nz, double level,
                            int threads)
{
    memset(a, 0, sizeof *a);
    size_t n, W = (nz + 63) / 64, nw;
    if (nx < 2 || ny < 2 || nz < 2 || !isfinite(level)) return SDC_ERR_INVALID;
    if (!sdc__mul_ok(nx, ny, &n) || !sdc__mul_ok(n, nz, &n)) return SDC_ERR_INVALID;
    if (!sdc__mul_ok(nx * ny, W, &nw)) return SDC_ERR_INVALID;
    /* bit k of row (i, j): node (i, j, k) inside; 1/32 of the values' size */
    a->bits = malloc(nw * sizeof *a->bits);
    if (!a->bits) return SDC_ERR_NOMEM;
    a->nx = nx, a->ny = ny, a->nz = nz, a->W = W;
    a->lf = level_f32(level);
    a->mn = INFINITY, a->mx = -INFINITY;
    a->threads = threads;
    return SDC_OK;
}

/* Pass 1, the one pass over the values: per node row its bits and node counts. */
void sdc__stats_rows(sdc__stats_acc *a, const float *v, size_t row0, size_t nrows)
{
    float mn = a->mn, mx = a->mx;
    size_t inside = 0, nonfinite = 0;
    const size_t nz = a->nz, W = a->W;
    const float lf = a->lf;
    uint64_t *bits = a->bits + row0 * W;
    long long nr = (long long)nrows;
    int nt = a->threads > 0 ? a->threads : 0;
#pragma omp parallel for schedule(static) num_threads(nt > 0 ? nt : omp_default_threads()) \
    reduction(min : mn) reduction(max : mx) reduction(+ : inside, nonfinite)
    for (long long r = 0; r < nr; r++) {
        row_acc q = { INFINITY, -INFINITY, 0, 0 };
        row_scan(v + (size_t)r * nz, nz, lf, bits + (size_t)r * W, &q);
        mn = q.mn < mn ? q.mn : mn;
        mx = q.mx > mx ? q.mx : mx;
        inside += q.inside;
        nonfinite += q.nonfinite;
    }
    a->mn = mn, a->mx = mx;
    a->inside += inside;
    a->nonfinite += nonfinite;
}

/* Pass 2, on the bits: cell (i, j, k) is all inside when the AND of its four corner rows has
 * bits k and k + 1 set, all outside when their OR has neither; the rest change. */
void sdc__stats_end(sdc__stats_acc *a, sdc_grid_summary *out)
{
    const size_t nx = a->nx, ny = a->ny, nz = a->nz, W = a->W;
    const uint64_t *bits = a->bits;
    size_t changing = 0;
    long long nc = (long long)((nx - 1) * (ny - 1));
    const uint64_t last = (nz - 1) % 64 ? ((uint64_t)1 << ((nz - 1) % 64)) - 1 : ~(uint64_t)0;
    const size_t cw = (nz - 1 + 63) / 64; /* words of cells per row */
    int nt = a->threads > 0 ? a->threads : 0;
#pragma omp parallel for schedule(static) num_threads(nt > 0 ? nt : omp_default_threads()) \
    reduction(+ : changing)
    for (long long c = 0; c < nc; c++) {
        size_t i = (size_t)c / (ny - 1), j = (size_t)c % (ny - 1);
        const uint64_t *r00 = bits + (i * ny + j) * W, *r01 = r00 + W;
        const uint64_t *r10 = r00 + ny * W, *r11 = r10 + W;
        for (size_t w = 0; w < cw; w++) {
            uint64_t a0 = r00[w] & r01[w] & r10[w] & r11[w];
            uint64_t o0 = r00[w] | r01[w] | r10[w] | r11[w];
            uint64_t a1 = a0 >> 1, o1 = o0 >> 1;
            if (w + 1 < W) {
                a1 |= (r00[w + 1] & r01[w + 1] & r10[w + 1] & r11[w + 1]) << 63;
                o1 |= (r00[w + 1] | r01[w + 1] | r10[w + 1] | r11[w + 1]) << 63;
            }
            uint64_t ch = (o0 | o1) & ~(a0 & a1);
            if (w + 1 == cw) ch &= last;
            changing += popc(ch);
        }
    }
    free(a->bits);
    size_t n = nx * ny * nz;
    memset(out, 0, sizeof *out);
    out->nodes = n;
    out->cells = (nx - 1) * (ny - 1) * (nz - 1);
    out->min = a->nonfinite == n ? 0 : (double)a->mn;
    out->max = a->nonfinite == n ? 0 : (double)a->mx;
    out->nonfinite = a->nonfinite;
    out->inside = a->inside;
    out->sign_change_cells = changing;
    memset(a, 0, sizeof *a);
}

sdc_status sdc_grid_stats(const sdc_grid *g, double level, sdc_grid_summary *out)
{
    if (!out) return SDC_ERR_INVALID;
    memset(out, 0, sizeof *out);
    if (!g || !g->values || !isfinite(level)) return SDC_ERR_INVALID;
    sdc__stats_acc a;
    sdc_status st = sdc__stats_begin(&a, g->nx, g->ny, g->nz, level, 0);
    if (st) return st;
    sdc__stats_rows(&a, g->values, 0, g->nx * g->ny);
    sdc__stats_end(&a, out);
    return SDC_OK;
}
