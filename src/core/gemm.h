/* The gathered GEMM, the kernel the sparse CNN (src/nn) and the neural field (src/field)
 * share: internal to the library, below every module (core/gemm.c). */
#ifndef SDC__CORE_GEMM_H
#define SDC__CORE_GEMM_H

#include <stddef.h>
#include <math.h>

/* sigmoid(z), evaluated so exp never overflows (the head's formula, shared by the network's
 * op and the fused epilogue below). */
static inline float sdc__sigmoidf(float z)
{
    if (z >= 0.0f) return 1.0f / (1.0f + expf(-z));
    float e = expf(z);
    return e / (1.0f + e);
}

/* GEMM kernels. */
enum { SDC__GEMM_AUTO = 0, SDC__GEMM_SCALAR = 1, SDC__GEMM_AVX2 = 2, SDC__GEMM_AVX512 = 3 };
/* 1 if this CPU (and build) can run the AVX2+FMA / AVX-512F kernel. The AVX-512 kernel covers
 * 64-column panels and gives the same bits as the AVX2 one (one FMA per term, same order). */
int sdc__gemm_have_avx2(void);
int sdc__gemm_have_avx512(void);

/* Gathered GEMM:  C[m][n] (+)= sum_{p<P} sum_{t<K} A[m][p][t] * B[p*K + t][n]
 * arows [M][P]: pointer to the K contiguous floats of segment p of row m.
 * B [(P*K)][ldb] row-major (n < N <= ldb), C [M][ldc]. accumulate = 0 overwrites C.
 * The sum for each C element runs p = 0.., t = 0.. in order, whatever the blocking. */
void sdc__gemm_gather(size_t M, size_t N, size_t P, size_t K, const float *const *arows,
                      const float *B, size_t ldb, float *C, size_t ldc, int accumulate,
                      int impl);

/* Forward epilogue of a gathered GEMM in overwrite mode: C = act(sum + bias[n]), applied while
 * the tile is in registers; the same float operations as sdc_nn_bias_forward followed by
 * sdc_nn_leaky_forward (act LEAKY, slope) or sdc_nn_sigmoid_forward (act SIGMOID, slope is
 * the head scale), so the bits equal the unfused ops'. bias may be NULL. */
enum { SDC__ACT_NONE = 0, SDC__ACT_LEAKY = 1, SDC__ACT_SIGMOID = 2 };
typedef struct sdc__epi {
    const float *bias; /* [N] or NULL */
    int act;
    float slope;
} sdc__epi;
void sdc__gemm_gather_epi(size_t M, size_t N, size_t P, size_t K, const float *const *arows,
                          const float *B, size_t ldb, float *C, size_t ldc, int accumulate,
                          int impl, const sdc__epi *epi);

#endif
