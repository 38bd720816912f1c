/* Exact orientation predicates on float32 points, and closed intersection tests built on them.
 *
 * Why exact evaluation is cheap here: the inputs are float32 (24-bit significands, exponents
 * in [-149, 127]). The product of two floats needs at most 48 significant bits and lies in
 * [2^-298, 2^256], so it is exact in double (no rounding, no underflow, no overflow). The
 * product of that double and a third float is represented exactly by two doubles,
 * hi = fl(t * z) and lo = fma(t, z, -hi) (the error of a product is exact when it does not
 * underflow: here it is a multiple of 2^-447, far above double's 2^-1074). orient3d(a,b,c,d)
 * = det[a-d; b-d; c-d] expands (last column of ones of the 4x4 determinant) into
 * det3(a,b,c) - det3(a,b,d) + det3(a,c,d) - det3(b,c,d): 24 signed products of three
 * coordinates, so it is an exact sum of 48 doubles. We sum them without error into a
 * non-overlapping expansion (Knuth's two-sum, Shewchuk's grow-expansion with zero
 * elimination) and read the sign off its largest component. orient2d is the same with six
 * two-float products, each already a single exact double.
 *
 * The exact path runs only when a floating-point filter cannot decide: the determinant of the
 * rounded differences is trusted when its magnitude exceeds (7 + 56 eps) eps times the
 * permanent (the sum of the absolute values of its terms), Shewchuk's (1997) first-stage
 * error bound for this evaluation order; (3 + 16 eps) eps for orient2d. When the filter
 * fails, the differences to d are usually exact in double (checked): the determinant is then
 * the exact sum of three cofactors times a difference, 24 components (coplanar points on a
 * CAD face, the common case, take this path); otherwise the 48-term expansion above. */
#include <math.h>
#include <stddef.h>
#include "metrics/predicates.h"

#define EPS 1.1102230246251565e-16 /* 2^-53, half an ulp of 1 */
#define O3D_BOUND ((7.0 + 56.0 * EPS) * EPS)
#define O2D_BOUND ((3.0 + 16.0 * EPS) * EPS)

/* Adds b to the expansion e[0..*n) (non-overlapping, increasing magnitude, no zeros) exactly;
 * keeps the invariant. e must have room for *n + 1 components. */
static void grow(double *e, int *n, double b)
{
    double q = b;
    int m = 0;
    for (int i = 0; i < *n; i++) {
        double a = e[i];
        double s = q + a;               /* two-sum: s + err == q + a exactly */
        double bv = s - q, av = s - bv;
        double err = (q - av) + (a - bv);
        if (err != 0.0) e[m++] = err;
        q = s;
    }
    if (q != 0.0) e[m++] = q;
    *n = m;
}

static int expansion_sign(const double *e, int n)
{
    /* The largest component decides; zero-elimination means the last one is nonzero. */
    if (n == 0) return 0;
    return e[n - 1] > 0 ? 1 : -1;
}

/* Adds sign * x * y * z (floats) to the expansion exactly. */
static void add_triple(double *e, int *n, int sign, float x, float y, float z)
{
    double t = (double)x * (double)y; /* exact: 48 bits */
    double hi = t * (double)z;
    double lo = fma(t, (double)z, -hi); /* exact error of the product */
    if (sign < 0) {
        hi = -hi;
        lo = -lo;
    }
    grow(e, n, lo);
    grow(e, n, hi);
}

/* Adds sign * det3(p, q, r) (rows) to the expansion. */
static void add_det3(double *e, int *n, int sign, const float *p, const float *q, const float *r)
{
    add_triple(e, n, sign, p[0], q[1], r[2]);
    add_triple(e, n, -sign, p[0], q[2], r[1]);
    add_triple(e, n, -sign, p[1], q[0], r[2]);
    add_triple(e, n, sign, p[1], q[2], r[0]);
    add_triple(e, n, sign, p[2], q[0], r[1]);
    add_triple(e, n, -sign, p[2], q[1], r[0]);
}

int sdc__orient3d_exact(const float a[3], const float b[3], const float c[3], const float d[3])
{
    double e[49];
    int n = 0;
    add_det3(e, &n, 1, a, b, c);
    add_det3(e, &n, -1, a, b, d);
    add_det3(e, &n, 1, a, c, d);
    add_det3(e, &n, -1, b, c, d);
    return expansion_sign(e, n);
}

/* d = x - y in double, 1 if exact (Knuth's two-diff error is zero). */
static int diff_exact(float x, float y, double *d)
{
    double s = (double)x - (double)y;
    double bv = (double)x - s, av = s + bv;
    double err = ((double)x - av) + (bv - (double)y);
    *d = s;
    return err == 0.0;
}

/* Adds z * (x1 y1 - x2 y2) (doubles) to the expansion exactly: the 2x2 cofactor as an
 * expansion of the four exact product halves (fma), each component then scaled by z exactly. */
static void add_cofactor(double *e, int *n, double z, double x1, double y1, double x2, double y2)
{
    double h1 = x1 * y1, l1 = fma(x1, y1, -h1);
    double h2 = x2 * y2, l2 = fma(x2, y2, -h2);
    double c[5];
    int nc = 0;
    grow(c, &nc, l1);
    grow(c, &nc, h1);
    grow(c, &nc, -l2);
    grow(c, &nc, -h2);
    for (int i = 0; i < nc; i++) {
        double hi = c[i] * z, lo = fma(c[i], z, -hi);
        grow(e, n, lo);
        grow(e, n, hi);
    }
}

/* The exact sign from the differences to d when all nine are exact in double (the usual case:
 * coordinates of similar magnitude): 3 cofactors of at most 8 exact components each, a 24-term
 * expansion instead of the 48 of sdc__orient3d_exact. Returns 2 when a difference is not exact.
 * Every product is exact: the inputs are floats, so no partial product underflows (each is a
 * multiple of 2^-447 at least) or overflows (below 2^390). */
static int orient3d_diff_exact(const float a[3], const float b[3], const float c[3],
                               const float d[3])
{
    double ad[3], bd[3], cd[3];
    for (int i = 0; i < 3; i++)
        if (!diff_exact(a[i], d[i], &ad[i]) || !diff_exact(b[i], d[i], &bd[i]) ||
            !diff_exact(c[i], d[i], &cd[i]))
            return 2;
    /* det = adz (bdx cdy - cdx bdy) + bdz (cdx ady - adx cdy) + cdz (adx bdy - bdx ady) */
    double e[25];
    int n = 0;
    add_cofactor(e, &n, ad[2], bd[0], cd[1], cd[0], bd[1]);
    add_cofactor(e, &n, bd[2], cd[0], ad[1], ad[0], cd[1]);
    add_cofactor(e, &n, cd[2], ad[0], bd[1], bd[0], ad[1]);
    return expansion_sign(e, n);
}

int sdc__orient3d(const float a[3], const float b[3], const float c[3], const float d[3])
{
    double adx = (double)a[0] - d[0], ady = (double)a[1] - d[1], adz = (double)a[2] - d[2];
    double bdx = (double)b[0] - d[0], bdy = (double)b[1] - d[1], bdz = (double)b[2] - d[2];
    double cdx = (double)c[0] - d[0], cdy = (double)c[1] - d[1], cdz = (double)c[2] - d[2];
    double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
    double cdxady = cdx * ady, adxcdy = adx * cdy;
    double adxbdy = adx * bdy, bdxady = bdx * ady;
    double det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
    double perm = (fabs(bdxcdy) + fabs(cdxbdy)) * fabs(adz) +
                  (fabs(cdxady) + fabs(adxcdy)) * fabs(bdz) +
                  (fabs(adxbdy) + fabs(bdxady)) * fabs(cdz);
    double bound = O3D_BOUND * perm;
    if (det > bound) return 1;
    if (-det > bound) return -1;
    int o = orient3d_diff_exact(a, b, c, d);
    return o != 2 ? o : sdc__orient3d_exact(a, b, c, d);
}

int sdc__orient2d(const float a[3], const float b[3], const float c[3], int u, int v)
{
    double l = ((double)b[u] - a[u]) * ((double)c[v] - a[v]);
    double r = ((double)b[v] - a[v]) * ((double)c[u] - a[u]);
    double det = l - r, bound = O2D_BOUND * (fabs(l) + fabs(r));
    if (det > bound) return 1;
    if (-det > bound) return -1;
    /* Exact: bu cv - bu av - au cv - bv cu + bv au + av cu, each a float product (exact). */
    double t[6] = { (double)b[u] * c[v], -(double)b[u] * a[v], -(double)a[u] * c[v],
                    -(double)b[v] * c[u], (double)b[v] * a[u], (double)a[v] * c[u] };
    double e[7];
    int n = 0;
    for (int i = 0; i < 6; i++) grow(e, &n, t[i]);
    return expansion_sign(e, n);
}

int sdc__collinear(const float a[3], const float b[3], const float c[3])
{
    /* (b - a) x (c - a) = 0 iff each component, the orient2d of one projection, is 0. */
    return sdc__orient2d(a, b, c, 1, 2) == 0 && sdc__orient2d(a, b, c, 2, 0) == 0 &&
           sdc__orient2d(a, b, c, 0, 1) == 0;
}

/* A projection (u, v) onto a coordinate plane in which the non-collinear triangle a, b, c
 * stays non-degenerate: drop the axis of the largest normal component (approximately), and
 * confirm exactly. A projection along a direction not parallel to the triangle's plane is an
 * affine bijection of that plane, so in-plane orientations and incidences are preserved. */
static void plane_axes(const float a[3], const float b[3], const float c[3], int *u, int *v)
{
    double e1[3], e2[3], nrm[3];
    for (int i = 0; i < 3; i++) {
        e1[i] = (double)b[i] - a[i];
        e2[i] = (double)c[i] - a[i];
    }
    nrm[0] = fabs(e1[1] * e2[2] - e1[2] * e2[1]);
    nrm[1] = fabs(e1[2] * e2[0] - e1[0] * e2[2]);
    nrm[2] = fabs(e1[0] * e2[1] - e1[1] * e2[0]);
    int order[3] = { 0, 1, 2 };
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (nrm[order[j]] > nrm[order[i]]) {
                int t = order[i];
                order[i] = order[j];
                order[j] = t;
            }
    for (int i = 0; i < 3; i++) {
        int k = order[i];
        if (sdc__orient2d(a, b, c, (k + 1) % 3, (k + 2) % 3) != 0) {
            *u = (k + 1) % 3;
            *v = (k + 2) % 3;
            return;
        }
    }
    *u = 0; /* unreachable for a non-collinear triangle */
    *v = 1;
}

/* Point r (collinear with p, q) lies on the closed segment pq. */
static int between(const float p[3], const float q[3], const float r[3], int u, int v)
{
    return fminf(p[u], q[u]) <= r[u] && r[u] <= fmaxf(p[u], q[u]) && fminf(p[v], q[v]) <= r[v] &&
           r[v] <= fmaxf(p[v], q[v]);
}

/* Closed segments pq and rs in the plane (u, v); neither is a single point. */
static int seg_seg_2d(const float p[3], const float q[3], const float r[3], const float s[3],
                      int u, int v)
{
    int o1 = sdc__orient2d(p, q, r, u, v), o2 = sdc__orient2d(p, q, s, u, v);
    if (o1 * o2 > 0) return 0;
    int o3 = sdc__orient2d(r, s, p, u, v), o4 = sdc__orient2d(r, s, q, u, v);
    if (o3 * o4 > 0) return 0;
    if (o1 != 0 || o2 != 0 || o3 != 0 || o4 != 0) {
        /* Not all collinear: the straddle tests decide, except for an endpoint lying on the
         * other segment's line, which must also lie within it. */
        if (o1 * o2 < 0 && o3 * o4 < 0) return 1;
        if (o1 == 0 && between(p, q, r, u, v)) return 1;
        if (o2 == 0 && between(p, q, s, u, v)) return 1;
        if (o3 == 0 && between(r, s, p, u, v)) return 1;
        if (o4 == 0 && between(r, s, q, u, v)) return 1;
        return 0;
    }
    /* All four collinear: overlap of the projections on the line. */
    return between(p, q, r, u, v) || between(p, q, s, u, v) || between(r, s, p, u, v) ||
           between(r, s, q, u, v);
}

/* Point p in the closed, non-degenerate (in this projection) triangle a, b, c. */
static int point_in_tri_2d(const float p[3], const float a[3], const float b[3], const float c[3],
                           int u, int v)
{
    int o1 = sdc__orient2d(a, b, p, u, v), o2 = sdc__orient2d(b, c, p, u, v),
        o3 = sdc__orient2d(c, a, p, u, v);
    int pos = o1 > 0 || o2 > 0 || o3 > 0, neg = o1 < 0 || o2 < 0 || o3 < 0;
    return !(pos && neg);
}

static int seg_tri_2d(const float p[3], const float q[3], const float a[3], const float b[3],
                      const float c[3], int u, int v)
{
    if (point_in_tri_2d(p, a, b, c, u, v) || point_in_tri_2d(q, a, b, c, u, v)) return 1;
    return seg_seg_2d(p, q, a, b, u, v) || seg_seg_2d(p, q, b, c, u, v) ||
           seg_seg_2d(p, q, c, a, u, v);
}

/* Segment pq against triangle abc, given op = orient3d(a,b,c,p) and oq = orient3d(a,b,c,q). */
static int seg_tri_signs(const float p[3], const float q[3], const float a[3], const float b[3],
                         const float c[3], int op, int oq)
{
    if (op * oq > 0) return 0; /* both strictly on one side of the plane */
    if (op == 0 && oq == 0) {  /* the segment lies in the triangle's plane */
        int u, v;
        plane_axes(a, b, c, &u, &v);
        return seg_tri_2d(p, q, a, b, c, u, v);
    }
    /* The line pq crosses the plane at one point X (within the segment, by the signs above);
     * orient3d(p, q, e0, e1) has the sign of X's side of the edge e0 e1, the same convention
     * for all three edges, so X is in the closed triangle iff no two signs are opposite. */
    int s1 = sdc__orient3d(p, q, a, b), s2 = sdc__orient3d(p, q, b, c);
    if (s1 * s2 < 0) return 0;
    int s3 = sdc__orient3d(p, q, c, a);
    if (s1 * s3 < 0 || s2 * s3 < 0) return 0;
    return 1;
}

int sdc__seg_tri_intersect(const float p[3], const float q[3], const float a[3],
                           const float b[3], const float c[3])
{
    return seg_tri_signs(p, q, a, b, c, sdc__orient3d(a, b, c, p), sdc__orient3d(a, b, c, q));
}

int sdc__tri_tri_intersect(const float *const a[3], const float *const b[3])
{
    int sb[3], sa[3];
    for (int i = 0; i < 3; i++) sb[i] = sdc__orient3d(a[0], a[1], a[2], b[i]);
    if ((sb[0] > 0 && sb[1] > 0 && sb[2] > 0) || (sb[0] < 0 && sb[1] < 0 && sb[2] < 0)) return 0;
    if (sb[0] == 0 && sb[1] == 0 && sb[2] == 0) {
        /* Coplanar: an edge crossing, or one triangle containing a vertex of the other. */
        int u, v;
        plane_axes(a[0], a[1], a[2], &u, &v);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                if (seg_seg_2d(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3], u, v)) return 1;
        return point_in_tri_2d(a[0], b[0], b[1], b[2], u, v) ||
               point_in_tri_2d(b[0], a[0], a[1], a[2], u, v);
    }
    for (int i = 0; i < 3; i++) sa[i] = sdc__orient3d(b[0], b[1], b[2], a[i]);
    if ((sa[0] > 0 && sa[1] > 0 && sa[2] > 0) || (sa[0] < 0 && sa[1] < 0 && sa[2] < 0)) return 0;
    /* Not coplanar: the intersection, if any, is a segment of the line where the planes meet;
     * its endpoints are endpoints of (T1 on the line) or (T2 on the line), which lie on edges.
     * So the triangles meet iff an edge of one meets the other. */
    for (int i = 0; i < 3; i++) {
        int j = (i + 1) % 3;
        if (seg_tri_signs(b[i], b[j], a[0], a[1], a[2], sb[i], sb[j])) return 1;
        if (seg_tri_signs(a[i], a[j], b[0], b[1], b[2], sa[i], sa[j])) return 1;
    }
    return 0;
}

int sdc__coplanar_same_side(const float p[3], const float q[3], const float r[3],
                            const float s[3])
{
    int u, v;
    plane_axes(p, q, r, &u, &v);
    int sr = sdc__orient2d(p, q, r, u, v), ss = sdc__orient2d(p, q, s, u, v);
    return ss != 0 && sr == ss;
}
