/* sdf/tri_fast.h - private: precomputed point-triangle distances, four triangles at a time.
 *
 * A filter in front of the exact routine (sdc_tri_closest_point, the reference): each
 * well-shaped triangle is stored in its own orthonormal frame (origin A, x along the longest
 * edge AB, z the unit normal), where it is the planar triangle A = (0,0), B = (a,0), C = (b,c),
 * c > 0. A query p maps to (x, y, z) = frame (p - A) and its squared distance is
 * z^2 + (distance of (x, y) to the planar triangle)^2: three clamped edge projections and an
 * inside test, branch-free, four lanes at once (scalar and AVX2 kernels, bitwise equal: the same
 * operations in the same order, no contraction).
 *
 * The fast value d2f is not the result; it only decides whether the reference must be run.
 * With d_ref the reference distance, for a well-shaped triangle (flatness, 2 area / longest
 * edge^2, at least 1e-3, where both routines are accurate to ~1e-13 of d + L)
 *     d_ref >= (1 - SDC__TRI4_ALPHA) sqrt(d2f) - slack,
 * slack = SDC__TRI4_ALPHA * L + the rounding residuals of the frame (how far B and C sit off
 * the model). So a triangle can be skipped when that bound exceeds the best distance so far
 * (sdc__tri4_may_beat == 0). Other lanes (slivers, degenerate or non-finite triangles, unused
 * lanes) have slack = INFINITY: they are always sent to the reference. tests/test_geom.c checks
 * the bound on random triangles and the two kernels against each other. */
#ifndef SDC_GEOM_TRI_FAST_H
#define SDC_GEOM_TRI_FAST_H

#include <stdint.h>

/* Relative safety factor of the bound: ~1e7 times the rounding it covers. */
#define SDC__TRI4_ALPHA 1e-6

typedef struct sdc__tri4 {
    double o[3][4];        /* A, the frame origin, per lane */
    double f[9][4];        /* frame rows ex, ey, ez (row r component k at f[3r+k]) */
    double a[4], ia[4];    /* B = (a, 0) and 1/a */
    double b[4], c[4];     /* C = (b, c), c > 0 */
    double il1[4], il2[4]; /* 1/|BC|^2 and 1/|CA|^2 */
    double slack[4];       /* absolute slack of the bound; INFINITY: always run the reference */
    uint32_t slot[4];      /* BVH slot of each lane */
    uint32_t count;        /* lanes in use (1..4) */
} sdc__tri4;

/* Empties the block (count 0, every lane always-exact). */
void sdc__tri4_clear(sdc__tri4 *t);
/* Sets lane `lane` (and count = lane + 1) to the triangle v (9 doubles: v0, v1, v2). */
void sdc__tri4_set(sdc__tri4 *t, int lane, const double v[9], uint32_t slot);

/* d2f[l] for the four lanes (unused lanes give some finite value or NaN: ignore them), and
 * the lanes in use that may beat sbest (sdc__tri4_may_beat) as bits (lane l = bit l). */
unsigned sdc__tri4_dist2_scalar(const sdc__tri4 *t, const double p[3], double sbest,
                                double d2f[4]);
/* The same with AVX2 (call only if sdc__geom_have_avx2()); bitwise equal to the scalar one. */
unsigned sdc__tri4_dist2_avx2(const sdc__tri4 *t, const double p[3], double sbest,
                              double d2f[4]);
/* 1 if the CPU has AVX2 and FMA (and the build targets x86-64), else 0. */
int sdc__geom_have_avx2(void);

/* 0 if a lane with fast value d2f and slack `slack` is certainly farther than sbest (the
 * square root of the best squared distance so far), else 1. NaN-safe: NaN means "maybe". */
static inline int sdc__tri4_may_beat(double d2f, double slack, double sbest)
{
    const double k = (1 - SDC__TRI4_ALPHA) * (1 - SDC__TRI4_ALPHA);
    double r = sbest + slack;
    return !(d2f * k > r * r);
}

#endif
