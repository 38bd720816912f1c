/* Precomputed point-triangle distance, four lanes (see sdf/tri_fast.h for the bound).
 *
 * Legend: lane l = one triangle of a block; (x, y, z) the query in the lane's frame; the
 * planar triangle A = (0,0), B = (a,0), C = (b,c) with c > 0 (counter-clockwise), so (x, y) is
 * inside iff y >= 0, c x - b y >= 0 and (b - a) y - c (x - a) >= 0. Outside, the planar
 * distance is the smallest of the three clamped edge projections. */
#include <math.h>
#include <string.h>
#include "sdf/tri_fast.h"

#if defined(__GNUC__) && defined(__x86_64__)
#define SDC__HAVE_X86 1
#include <immintrin.h>
#endif

static void lane_exact(sdc__tri4 *t, int l)
{
    for (int k = 0; k < 3; k++) t->o[k][l] = 0;
    for (int k = 0; k < 9; k++) t->f[k][l] = 0;
    t->a[l] = t->b[l] = t->c[l] = 1;
    t->ia[l] = t->il1[l] = t->il2[l] = 1;
    t->slack[l] = INFINITY;
}

void sdc__tri4_clear(sdc__tri4 *t)
{
    memset(t, 0, sizeof *t);
    for (int l = 0; l < 4; l++) lane_exact(t, l);
    t->count = 0;
}

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

void sdc__tri4_set(sdc__tri4 *t, int l, const double v[9], uint32_t slot)
{
    t->slot[l] = slot;
    if ((uint32_t)l + 1 > t->count) t->count = (uint32_t)l + 1;
    /* The longest edge v_k v_(k+1) becomes AB (the best-conditioned frame). */
    double L2[3];
    for (int e = 0; e < 3; e++) {
        const double *p = v + 3 * e, *q = v + 3 * ((e + 1) % 3);
        double d[3] = { q[0] - p[0], q[1] - p[1], q[2] - p[2] };
        L2[e] = dot3(d, d);
    }
    int k = 0;
    if (L2[1] > L2[k]) k = 1;
    if (L2[2] > L2[k]) k = 2;
    const double *A = v + 3 * k, *B = v + 3 * ((k + 1) % 3), *C = v + 3 * ((k + 2) % 3);
    double u[3] = { B[0] - A[0], B[1] - A[1], B[2] - A[2] };
    double w[3] = { C[0] - A[0], C[1] - A[1], C[2] - A[2] };
    double n[3] = { u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0] };
    double L = sqrt(L2[k]), nn = sqrt(dot3(n, n));
    /* Flatness nn / L^2 >= 1e-3 (the reference's well-shaped regime), everything finite. */
    if (!(L > 0) || !isfinite(L) || !isfinite(nn) || !(nn >= 1e-3 * L2[k])) {
        lane_exact(t, l);
        return;
    }
    double ex[3], ey[3], ez[3];
    for (int i = 0; i < 3; i++) {
        ex[i] = u[i] / L;
        ez[i] = n[i] / nn;
    }
    ey[0] = ez[1] * ex[2] - ez[2] * ex[1];
    ey[1] = ez[2] * ex[0] - ez[0] * ex[2];
    ey[2] = ez[0] * ex[1] - ez[1] * ex[0];
    double a = dot3(ex, u), yb = dot3(ey, u), zb = dot3(ez, u);
    double b = dot3(ex, w), c = dot3(ey, w), zc = dot3(ez, w);
    double ba = b - a, l1 = ba * ba + c * c, l2 = b * b + c * c;
    if (!(a > 0) || !(c > 0) || !(l1 > 0) || !(l2 > 0)) {
        lane_exact(t, l);
        return;
    }
    for (int i = 0; i < 3; i++) {
        t->o[i][l] = A[i];
        t->f[i][l] = ex[i];
        t->f[3 + i][l] = ey[i];
        t->f[6 + i][l] = ez[i];
    }
    t->a[l] = a;
    t->ia[l] = 1 / a;
    t->b[l] = b;
    t->c[l] = c;
    t->il1[l] = 1 / l1;
    t->il2[l] = 1 / l2;
    /* The model moves B by (0, yb, zb) and C by (0, 0, zc): distances change by at most that. */
    t->slack[l] = SDC__TRI4_ALPHA * L + 2 * (fabs(yb) + fabs(zb) + fabs(zc));
}

/* Written with explicit ?: that match _mm256_max_pd / _mm256_min_pd lane for lane
 * (max(a, b) = a > b ? a : b, min(a, b) = a < b ? a : b), so both kernels round identically. */
static inline double vmax(double a, double b) { return a > b ? a : b; }
static inline double vmin(double a, double b) { return a < b ? a : b; }

unsigned sdc__tri4_dist2_scalar(const sdc__tri4 *t, const double p[3], double sbest,
                                double d2f[4])
{
    unsigned mask = 0;
    for (int l = 0; l < 4; l++) {
        double wx = p[0] - t->o[0][l], wy = p[1] - t->o[1][l], wz = p[2] - t->o[2][l];
        double x = t->f[0][l] * wx + t->f[1][l] * wy + t->f[2][l] * wz;
        double y = t->f[3][l] * wx + t->f[4][l] * wy + t->f[5][l] * wz;
        double z = t->f[6][l] * wx + t->f[7][l] * wy + t->f[8][l] * wz;
        double a = t->a[l], b = t->b[l], c = t->c[l];
        /* AB */
        double s = vmin(vmax(x * t->ia[l], 0.0), 1.0);
        double dx = x - s * a;
        double e0 = dx * dx + y * y;
        /* CA, from A along (b, c) */
        s = vmin(vmax((x * b + y * c) * t->il2[l], 0.0), 1.0);
        dx = x - s * b;
        double dy = y - s * c;
        double e2 = dx * dx + dy * dy;
        /* BC, from B along (b - a, c) */
        double xb = x - a, ba = b - a;
        s = vmin(vmax((xb * ba + y * c) * t->il1[l], 0.0), 1.0);
        dx = xb - s * ba;
        dy = y - s * c;
        double e1 = dx * dx + dy * dy;
        double e = vmin(e0, vmin(e1, e2));
        int inside = y >= 0 && c * x - b * y >= 0 && ba * y - c * xb >= 0;
        d2f[l] = z * z + (inside ? 0.0 : e);
        mask |= (unsigned)sdc__tri4_may_beat(d2f[l], t->slack[l], sbest) << l;
    }
    return mask & ((1u << t->count) - 1);
}

#ifdef SDC__HAVE_X86
__attribute__((target("avx2,fma")))
unsigned sdc__tri4_dist2_avx2(const sdc__tri4 *t, const double p[3], double sbest,
                              double d2f[4])
{
    const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
    __m256d wx = _mm256_sub_pd(_mm256_set1_pd(p[0]), _mm256_loadu_pd(t->o[0]));
    __m256d wy = _mm256_sub_pd(_mm256_set1_pd(p[1]), _mm256_loadu_pd(t->o[1]));
    __m256d wz = _mm256_sub_pd(_mm256_set1_pd(p[2]), _mm256_loadu_pd(t->o[2]));
#define ROW(r)                                                                                \
    _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(t->f[3 * (r)]), wx),            \
                                _mm256_mul_pd(_mm256_loadu_pd(t->f[3 * (r) + 1]), wy)),       \
                  _mm256_mul_pd(_mm256_loadu_pd(t->f[3 * (r) + 2]), wz))
    __m256d x = ROW(0), y = ROW(1), z = ROW(2);
#undef ROW
    __m256d a = _mm256_loadu_pd(t->a), b = _mm256_loadu_pd(t->b), c = _mm256_loadu_pd(t->c);
    /* AB */
    __m256d s = _mm256_min_pd(_mm256_max_pd(_mm256_mul_pd(x, _mm256_loadu_pd(t->ia)), zero), one);
    __m256d dx = _mm256_sub_pd(x, _mm256_mul_pd(s, a));
    __m256d e0 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(y, y));
    /* CA */
    s = _mm256_mul_pd(_mm256_add_pd(_mm256_mul_pd(x, b), _mm256_mul_pd(y, c)), _mm256_loadu_pd(t->il2));
    s = _mm256_min_pd(_mm256_max_pd(s, zero), one);
    dx = _mm256_sub_pd(x, _mm256_mul_pd(s, b));
    __m256d dy = _mm256_sub_pd(y, _mm256_mul_pd(s, c));
    __m256d e2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
    /* BC */
    __m256d xb = _mm256_sub_pd(x, a), ba = _mm256_sub_pd(b, a);
    s = _mm256_mul_pd(_mm256_add_pd(_mm256_mul_pd(xb, ba), _mm256_mul_pd(y, c)), _mm256_loadu_pd(t->il1));
    s = _mm256_min_pd(_mm256_max_pd(s, zero), one);
    dx = _mm256_sub_pd(xb, _mm256_mul_pd(s, ba));
    dy = _mm256_sub_pd(y, _mm256_mul_pd(s, c));
    __m256d e1 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
    __m256d e = _mm256_min_pd(e0, _mm256_min_pd(e1, e2));
    __m256d in = _mm256_and_pd(
        _mm256_cmp_pd(y, zero, _CMP_GE_OQ),
        _mm256_and_pd(_mm256_cmp_pd(_mm256_sub_pd(_mm256_mul_pd(c, x), _mm256_mul_pd(b, y)), zero, _CMP_GE_OQ),
                      _mm256_cmp_pd(_mm256_sub_pd(_mm256_mul_pd(ba, y), _mm256_mul_pd(c, xb)), zero, _CMP_GE_OQ)));
    e = _mm256_andnot_pd(in, e);
    __m256d d2 = _mm256_add_pd(_mm256_mul_pd(z, z), e);
    _mm256_storeu_pd(d2f, d2);
    /* sdc__tri4_may_beat, four lanes: !(d2 k > (sbest + slack)^2) */
    const double k = (1 - SDC__TRI4_ALPHA) * (1 - SDC__TRI4_ALPHA);
    __m256d r = _mm256_add_pd(_mm256_set1_pd(sbest), _mm256_loadu_pd(t->slack));
    __m256d beat = _mm256_cmp_pd(_mm256_mul_pd(d2, _mm256_set1_pd(k)), _mm256_mul_pd(r, r), _CMP_NGT_UQ);
    return (unsigned)_mm256_movemask_pd(beat) & ((1u << t->count) - 1);
}

int sdc__geom_have_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
#else
unsigned sdc__tri4_dist2_avx2(const sdc__tri4 *t, const double p[3], double sbest,
                              double d2f[4])
{
    return sdc__tri4_dist2_scalar(t, p, sbest, d2f);
}

int sdc__geom_have_avx2(void) { return 0; }
#endif
