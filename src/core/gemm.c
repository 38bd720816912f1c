/* The gathered GEMM under every conv of the neural core, a scalar kernel and an AVX2+FMA one.
 *
 * Legend: M rows (sites), N columns (output channels), P gathered segments per row (kernel
 * offsets), K floats per segment, B [(P*K)][ldb], C [M][ldc].
 * Register blocking: 6 rows x 16 columns (12 ymm accumulators). Rows beyond M in the last
 * group repeat the last row and write to a scratch tile; columns beyond the last multiple of
 * 16 go through a scalar loop. Every C element is summed p = 0.., t = 0.. in order by exactly
 * one kernel call, so the result does not depend on how callers split M among threads.
 * Forward calls may pass an epilogue (bias, LeakyReLU or sigmoid) applied to the finished
 * tile before it is stored, with the same float operations as the separate ops. */
#include <string.h>
#include "core/gemm.h"

#if defined(__GNUC__) && defined(__x86_64__)
#define SDC__HAVE_X86 1
#include <immintrin.h>
#endif
#ifdef SDC_USE_OPENBLAS
#include <cblas.h>
#endif

#define MR 6
#define NR 16

/* Epilogue of a forward (overwrite) call: the finished sum s, then s + bias[n], then the
 * activation, exactly as the separate ops compute it (sdc_nn_bias_forward, then
 * sdc_nn_leaky_forward or sdc_nn_sigmoid_forward), so fused and unfused give the same bits. */
static float epi1(float s, const sdc__epi *e, size_t n)
{
    if (e->bias) s += e->bias[n];
    if (e->act == SDC__ACT_LEAKY) s = s > 0.0f ? s : e->slope * s;
    else if (e->act == SDC__ACT_SIGMOID) s = sdc__sigmoidf(e->slope * s);
    return s;
}

static void kern_scalar(size_t P, size_t K, const float *const *a, const float *B, size_t ldb,
                        float *const *c, int acc, const sdc__epi *e, size_t n0)
{
    float s[MR][NR];
    for (int r = 0; r < MR; r++)
        for (int j = 0; j < NR; j++) s[r][j] = acc ? c[r][j] : 0.0f;
    for (size_t p = 0; p < P; p++) {
        const float *b = B + p * K * ldb;
        const float *ar[MR];
        for (int r = 0; r < MR; r++) ar[r] = a[(size_t)r * P + p];
        for (size_t t = 0; t < K; t++, b += ldb) {
            for (int r = 0; r < MR; r++) {
                float x = ar[r][t];
                for (int j = 0; j < NR; j++) s[r][j] += x * b[j];
            }
        }
    }
    if (e)
        for (int r = 0; r < MR; r++)
            for (int j = 0; j < NR; j++) s[r][j] = epi1(s[r][j], e, n0 + (size_t)j);
    for (int r = 0; r < MR; r++) memcpy(c[r], s[r], sizeof s[r]);
}

#ifdef SDC__HAVE_X86
__attribute__((target("avx2,fma")))
static void kern_avx2(size_t P, size_t K, const float *const *a, const float *B, size_t ldb,
                      float *const *c, int acc, const sdc__epi *e, size_t n0)
{
    __m256 c00, c01, c10, c11, c20, c21, c30, c31, c40, c41, c50, c51;
    if (acc) {
        c00 = _mm256_loadu_ps(c[0]); c01 = _mm256_loadu_ps(c[0] + 8);
        c10 = _mm256_loadu_ps(c[1]); c11 = _mm256_loadu_ps(c[1] + 8);
        c20 = _mm256_loadu_ps(c[2]); c21 = _mm256_loadu_ps(c[2] + 8);
        c30 = _mm256_loadu_ps(c[3]); c31 = _mm256_loadu_ps(c[3] + 8);
        c40 = _mm256_loadu_ps(c[4]); c41 = _mm256_loadu_ps(c[4] + 8);
        c50 = _mm256_loadu_ps(c[5]); c51 = _mm256_loadu_ps(c[5] + 8);
    } else {
        c00 = c01 = c10 = c11 = c20 = c21 = _mm256_setzero_ps();
        c30 = c31 = c40 = c41 = c50 = c51 = _mm256_setzero_ps();
    }
    for (size_t p = 0; p < P; p++) {
        const float *b = B + p * K * ldb;
        const float *a0 = a[0 * P + p], *a1 = a[1 * P + p], *a2 = a[2 * P + p];
        const float *a3 = a[3 * P + p], *a4 = a[4 * P + p], *a5 = a[5 * P + p];
        for (size_t t = 0; t < K; t++, b += ldb) {
            __m256 b0 = _mm256_loadu_ps(b), b1 = _mm256_loadu_ps(b + 8), x;
            x = _mm256_broadcast_ss(a0 + t);
            c00 = _mm256_fmadd_ps(x, b0, c00); c01 = _mm256_fmadd_ps(x, b1, c01);
            x = _mm256_broadcast_ss(a1 + t);
            c10 = _mm256_fmadd_ps(x, b0, c10); c11 = _mm256_fmadd_ps(x, b1, c11);
            x = _mm256_broadcast_ss(a2 + t);
            c20 = _mm256_fmadd_ps(x, b0, c20); c21 = _mm256_fmadd_ps(x, b1, c21);
            x = _mm256_broadcast_ss(a3 + t);
            c30 = _mm256_fmadd_ps(x, b0, c30); c31 = _mm256_fmadd_ps(x, b1, c31);
            x = _mm256_broadcast_ss(a4 + t);
            c40 = _mm256_fmadd_ps(x, b0, c40); c41 = _mm256_fmadd_ps(x, b1, c41);
            x = _mm256_broadcast_ss(a5 + t);
            c50 = _mm256_fmadd_ps(x, b0, c50); c51 = _mm256_fmadd_ps(x, b1, c51);
        }
    }
    if (e && e->bias) {
        __m256 b0 = _mm256_loadu_ps(e->bias + n0), b1 = _mm256_loadu_ps(e->bias + n0 + 8);
        c00 = _mm256_add_ps(c00, b0); c01 = _mm256_add_ps(c01, b1);
        c10 = _mm256_add_ps(c10, b0); c11 = _mm256_add_ps(c11, b1);
        c20 = _mm256_add_ps(c20, b0); c21 = _mm256_add_ps(c21, b1);
        c30 = _mm256_add_ps(c30, b0); c31 = _mm256_add_ps(c31, b1);
        c40 = _mm256_add_ps(c40, b0); c41 = _mm256_add_ps(c41, b1);
        c50 = _mm256_add_ps(c50, b0); c51 = _mm256_add_ps(c51, b1);
    }
    if (e && e->act == SDC__ACT_LEAKY) {
        /* x > 0 ? x : slope*x (NaN takes the slope branch, as in the scalar op) */
        __m256 z = _mm256_setzero_ps(), sl = _mm256_set1_ps(e->slope);
#define LK(v) v = _mm256_blendv_ps(_mm256_mul_ps(sl, v), v, _mm256_cmp_ps(v, z, _CMP_GT_OQ));
        LK(c00) LK(c01) LK(c10) LK(c11) LK(c20) LK(c21)
        LK(c30) LK(c31) LK(c40) LK(c41) LK(c50) LK(c51)
#undef LK
    }
    _mm256_storeu_ps(c[0], c00); _mm256_storeu_ps(c[0] + 8, c01);
    _mm256_storeu_ps(c[1], c10); _mm256_storeu_ps(c[1] + 8, c11);
    _mm256_storeu_ps(c[2], c20); _mm256_storeu_ps(c[2] + 8, c21);
    _mm256_storeu_ps(c[3], c30); _mm256_storeu_ps(c[3] + 8, c31);
    _mm256_storeu_ps(c[4], c40); _mm256_storeu_ps(c[4] + 8, c41);
    _mm256_storeu_ps(c[5], c50); _mm256_storeu_ps(c[5] + 8, c51);
    if (e && e->act == SDC__ACT_SIGMOID)
        for (int r = 0; r < MR; r++)
            for (int j = 0; j < NR; j++) c[r][j] = sdc__sigmoidf(e->slope * c[r][j]);
}

/* AVX-512: 6 rows x 64 columns (24 zmm accumulators), one vector FMA per term as in the AVX2
 * kernel, in the same order: both give the same bits. */
__attribute__((target("avx512f")))
static void kern_avx512(size_t P, size_t K, const float *const *a, const float *B, size_t ldb,
                        float *const *c, int acc, const sdc__epi *e, size_t n0)
{
#define ACC_DECL(r) __m512 s##r##0, s##r##1, s##r##2, s##r##3;
#define ACC_INIT(r)                                                                 \
    if (acc) {                                                                      \
        s##r##0 = _mm512_loadu_ps(c[r]); s##r##1 = _mm512_loadu_ps(c[r] + 16);       \
        s##r##2 = _mm512_loadu_ps(c[r] + 32); s##r##3 = _mm512_loadu_ps(c[r] + 48);  \
    } else {                                                                        \
        s##r##0 = s##r##1 = s##r##2 = s##r##3 = _mm512_setzero_ps();                \
    }
#define ACC_STEP(r)                                                                 \
    x = _mm512_set1_ps(a##r[t]);                                                    \
    s##r##0 = _mm512_fmadd_ps(x, b0, s##r##0); s##r##1 = _mm512_fmadd_ps(x, b1, s##r##1); \
    s##r##2 = _mm512_fmadd_ps(x, b2, s##r##2); s##r##3 = _mm512_fmadd_ps(x, b3, s##r##3);
#define ACC_STORE(r)                                                                \
    _mm512_storeu_ps(c[r], s##r##0); _mm512_storeu_ps(c[r] + 16, s##r##1);          \
    _mm512_storeu_ps(c[r] + 32, s##r##2); _mm512_storeu_ps(c[r] + 48, s##r##3);
    ACC_DECL(0) ACC_DECL(1) ACC_DECL(2) ACC_DECL(3) ACC_DECL(4) ACC_DECL(5)
    ACC_INIT(0) ACC_INIT(1) ACC_INIT(2) ACC_INIT(3) ACC_INIT(4) ACC_INIT(5)
    for (size_t p = 0; p < P; p++) {
        const float *b = B + p * K * ldb;
        const float *a0 = a[0 * P + p], *a1 = a[1 * P + p], *a2 = a[2 * P + p];
        const float *a3 = a[3 * P + p], *a4 = a[4 * P + p], *a5 = a[5 * P + p];
        for (size_t t = 0; t < K; t++, b += ldb) {
            __m512 b0 = _mm512_loadu_ps(b), b1 = _mm512_loadu_ps(b + 16);
            __m512 b2 = _mm512_loadu_ps(b + 32), b3 = _mm512_loadu_ps(b + 48), x;
            ACC_STEP(0) ACC_STEP(1) ACC_STEP(2) ACC_STEP(3) ACC_STEP(4) ACC_STEP(5)
        }
    }
    if (e && e->bias) {
        __m512 b0 = _mm512_loadu_ps(e->bias + n0), b1 = _mm512_loadu_ps(e->bias + n0 + 16);
        __m512 b2 = _mm512_loadu_ps(e->bias + n0 + 32), b3 = _mm512_loadu_ps(e->bias + n0 + 48);
#define BI(r)                                                                       \
    s##r##0 = _mm512_add_ps(s##r##0, b0); s##r##1 = _mm512_add_ps(s##r##1, b1);      \
    s##r##2 = _mm512_add_ps(s##r##2, b2); s##r##3 = _mm512_add_ps(s##r##3, b3);
        BI(0) BI(1) BI(2) BI(3) BI(4) BI(5)
#undef BI
    }
    if (e && e->act == SDC__ACT_LEAKY) {
        /* x > 0 ? x : slope*x: keep x where x > 0 (ordered: NaN takes slope*x), as the op */
        __m512 z = _mm512_setzero_ps(), sl = _mm512_set1_ps(e->slope);
#define LK(v) v = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(v, z, _CMP_GT_OQ), _mm512_mul_ps(sl, v), v);
#define LK4(r) LK(s##r##0) LK(s##r##1) LK(s##r##2) LK(s##r##3)
        LK4(0) LK4(1) LK4(2) LK4(3) LK4(4) LK4(5)
#undef LK4
#undef LK
    }
    ACC_STORE(0) ACC_STORE(1) ACC_STORE(2) ACC_STORE(3) ACC_STORE(4) ACC_STORE(5)
    if (e && e->act == SDC__ACT_SIGMOID)
        for (int r = 0; r < MR; r++)
            for (int j = 0; j < 64; j++) c[r][j] = sdc__sigmoidf(e->slope * c[r][j]);
#undef ACC_DECL
#undef ACC_INIT
#undef ACC_STEP
#undef ACC_STORE
}
#endif

int sdc__gemm_have_avx512(void)
{
#ifdef SDC__HAVE_X86
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && sdc__gemm_have_avx2();
#else
    return 0;
#endif
}

int sdc__gemm_have_avx2(void)
{
#ifdef SDC__HAVE_X86
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return 0;
#endif
}

typedef void (*kern_fn)(size_t, size_t, const float *const *, const float *, size_t,
                        float *const *, int, const sdc__epi *, size_t);

#ifdef SDC_USE_OPENBLAS
/* Measurement build only: pack A contiguously and call single-threaded OpenBLAS. */
static void gemm_openblas(size_t M, size_t N, size_t P, size_t K, const float *const *arows,
                          const float *B, size_t ldb, float *C, size_t ldc, int accumulate)
{
    enum { MB = 64 };
    float pack[MB * 1728];
    size_t KK = P * K;
    if (KK > 1728) { /* fall back to row-at-a-time for odd shapes */
        for (size_t m = 0; m < M; m++)
            for (size_t p = 0; p < P; p++)
                cblas_sgemv(CblasRowMajor, CblasTrans, (int)K, (int)N, 1.0f, B + p * K * ldb,
                            (int)ldb, arows[m * P + p], 1, (accumulate || p) ? 1.0f : 0.0f,
                            C + m * ldc, 1);
        return;
    }
    for (size_t m0 = 0; m0 < M; m0 += MB) {
        size_t mb = M - m0 < MB ? M - m0 : MB;
        for (size_t m = 0; m < mb; m++)
            for (size_t p = 0; p < P; p++)
                memcpy(pack + m * KK + p * K, arows[(m0 + m) * P + p], K * sizeof(float));
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, (int)mb, (int)N, (int)KK, 1.0f,
                    pack, (int)KK, B, (int)ldb, accumulate ? 1.0f : 0.0f, C + m0 * ldc,
                    (int)ldc);
    }
}
#endif

void sdc__gemm_gather(size_t M, size_t N, size_t P, size_t K, const float *const *arows,
                      const float *B, size_t ldb, float *C, size_t ldc, int accumulate,
                      int impl)
{
    sdc__gemm_gather_epi(M, N, P, K, arows, B, ldb, C, ldc, accumulate, impl, NULL);
}

void sdc__gemm_gather_epi(size_t M, size_t N, size_t P, size_t K, const float *const *arows,
                          const float *B, size_t ldb, float *C, size_t ldc, int accumulate,
                          int impl, const sdc__epi *epi)
{
    if (M == 0 || N == 0) return;
    /* An epilogue only follows a finished sum (overwrite mode); none is a NULL epilogue. */
    const sdc__epi *e = (!accumulate && epi && (epi->bias || epi->act)) ? epi : NULL;
#ifdef SDC_USE_OPENBLAS
    if (impl == SDC__GEMM_AUTO && N >= NR && !e) {
        gemm_openblas(M, N, P, K, arows, B, ldb, C, ldc, accumulate);
        return;
    }
#endif
    kern_fn kern = kern_scalar, kern64 = NULL;
#ifdef SDC__HAVE_X86
    if (impl == SDC__GEMM_AVX2 || impl == SDC__GEMM_AVX512 ||
        (impl == SDC__GEMM_AUTO && sdc__gemm_have_avx2()))
        kern = kern_avx2;
    if (impl == SDC__GEMM_AVX512 || (impl == SDC__GEMM_AUTO && sdc__gemm_have_avx512()))
        kern64 = kern_avx512;
#endif
    size_t N16 = N / NR * NR;
    float scratch[MR][NR];
    const float *ap[MR * 64];
    for (size_t m0 = 0; m0 < M; m0 += MR) {
        size_t mr = M - m0 < MR ? M - m0 : MR;
        const float *const *a = arows + m0 * P;
        if (mr < MR || P > 64) {
            /* Tail group (or many segments): repeat the last row. */
            if (P <= 64) {
                for (size_t r = 0; r < MR; r++)
                    for (size_t p = 0; p < P; p++)
                        ap[r * P + p] = arows[(m0 + (r < mr ? r : mr - 1)) * P + p];
                a = ap;
            }
        }
        if (N16 && P <= 64) {
            size_t n0 = 0;
            for (; kern64 && n0 + 64 <= N16; n0 += 64) {
                float *c[MR];
                float wide[MR][64];
                for (size_t r = 0; r < MR; r++) c[r] = r < mr ? C + (m0 + r) * ldc + n0 : wide[r];
                kern64(P, K, a, B + n0, ldb, c, accumulate, e, n0);
            }
            for (; n0 < N16; n0 += NR) {
                float *c[MR];
                for (size_t r = 0; r < MR; r++) {
                    if (r < mr) c[r] = C + (m0 + r) * ldc + n0;
                    else c[r] = scratch[r];
                }
                kern(P, K, a, B + n0, ldb, c, accumulate, e, n0);
            }
        }
        /* Scalar columns: the tail, or everything for P > 64, in groups of 4, 3 or 1
         * columns with one register accumulator each (independent chains; an accumulator
         * array indexed by a variable would live in memory and chain through store
         * forwarding), each summed p = 0.., t = 0.. */
        size_t nstart = (P <= 64) ? N16 : 0;
        size_t r = 0;
        if (N - nstart == 1)
            /* One column (the input gradient of a C = 1 layer): four rows at a time, four
             * independent chains, each row still summed p = 0.., t = 0.. */
            for (; r + 4 <= mr; r += 4) {
                const float *const *ar = arows + (m0 + r) * P;
                float *c0 = C + (m0 + r) * ldc + nstart;
                float s0 = accumulate ? c0[0] : 0.0f, s1 = accumulate ? c0[ldc] : 0.0f;
                float s2 = accumulate ? c0[2 * ldc] : 0.0f, s3 = accumulate ? c0[3 * ldc] : 0.0f;
                for (size_t p = 0; p < P; p++) {
                    const float *a0 = ar[p], *a1 = ar[P + p], *a2 = ar[2 * P + p];
                    const float *a3 = ar[3 * P + p], *b = B + p * K * ldb + nstart;
                    for (size_t t = 0; t < K; t++, b += ldb) {
                        float y = b[0];
                        s0 += a0[t] * y; s1 += a1[t] * y; s2 += a2[t] * y; s3 += a3[t] * y;
                    }
                }
                c0[0] = e ? epi1(s0, e, nstart) : s0;
                c0[ldc] = e ? epi1(s1, e, nstart) : s1;
                c0[2 * ldc] = e ? epi1(s2, e, nstart) : s2;
                c0[3 * ldc] = e ? epi1(s3, e, nstart) : s3;
            }
        for (; r < mr; r++) {
            float *crow = C + (m0 + r) * ldc;
            const float *const *ar = arows + (m0 + r) * P;
            for (size_t nb = nstart; nb < N;) {
                size_t nw = N - nb >= 4 ? 4 : N - nb == 3 ? 3 : 1;
                float s0 = accumulate ? crow[nb] : 0.0f, s1 = 0.0f, s2 = 0.0f, s3 = 0.0f;
                if (nw > 1) s1 = accumulate ? crow[nb + 1] : 0.0f;
                if (nw > 2) s2 = accumulate ? crow[nb + 2] : 0.0f;
                if (nw > 3) s3 = accumulate ? crow[nb + 3] : 0.0f;
                for (size_t p = 0; p < P; p++) {
                    const float *ra = ar[p], *b = B + p * K * ldb + nb;
                    if (nw == 4)
                        for (size_t t = 0; t < K; t++, b += ldb) {
                            float x = ra[t];
                            s0 += x * b[0]; s1 += x * b[1]; s2 += x * b[2]; s3 += x * b[3];
                        }
                    else if (nw == 3)
                        for (size_t t = 0; t < K; t++, b += ldb) {
                            float x = ra[t];
                            s0 += x * b[0]; s1 += x * b[1]; s2 += x * b[2];
                        }
                    else
                        for (size_t t = 0; t < K; t++, b += ldb) s0 += ra[t] * b[0];
                }
                float sv[4] = { s0, s1, s2, s3 };
                for (size_t j = 0; j < nw; j++) crow[nb + j] = e ? epi1(sv[j], e, nb + j) : sv[j];
                nb += nw;
            }
        }
    }
}
