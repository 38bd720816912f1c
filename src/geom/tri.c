/* Point-to-triangle closest point and triangle solid angle, in double.
 *
 * The closest point follows the Voronoi-region classification of the triangle (vertex regions,
 * then edge regions, then the face), computed from six dot products of the edge vectors with
 * the vertex-to-query vectors: d1 = ab.ap, d2 = ac.ap, d3 = ab.bp, d4 = ac.bp, d5 = ab.cp,
 * d6 = ac.cp. Every division is guarded: a zero-length edge or a zero-area face falls back to
 * the closest of the three segments, so degenerate triangles get the distance to the segment
 * or point they span. Accuracy: machine precision (relative to the triangle size and the
 * query distance) for ordinary triangles; for slivers of flatness s (height / longest edge)
 * about 1e-16 / s, and at most 1e-8 of the longest edge (below s = 1e-8 the triangle is
 * treated as its edges). */
#include <math.h>
#include "sdc/geom.h"

static inline double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void sub3(double *o, const double *a, const double *b)
{
    o[0] = a[0] - b[0];
    o[1] = a[1] - b[1];
    o[2] = a[2] - b[2];
}

/* Closest point of segment (a, b) to p, as the parameter t in [0,1] of a + t (b - a). */
static double seg_param(const double p[3], const double a[3], const double b[3])
{
    double ab[3], ap[3];
    sub3(ab, b, a);
    sub3(ap, p, a);
    double l2 = dot3(ab, ab), t = dot3(ab, ap);
    if (!(l2 > 0) || t <= 0) return 0;
    if (t >= l2) return 1;
    return t / l2;
}

/* Fills out from barycentrics (b0, b1, b2) and a feature. */
static double finish(const double p[3], const double a[3], const double b[3], const double c[3],
                     double b0, double b1, double b2, sdc_tri_feature f, sdc_tri_closest *out)
{
    double q[3], d[3];
    for (int i = 0; i < 3; i++) q[i] = b0 * a[i] + b1 * b[i] + b2 * c[i];
    /* Exact vertices for the vertex features (b0 a + 0 b + 0 c is exact, but keep it obvious). */
    if (f == SDC_TRI_FEATURE_VERT0) for (int i = 0; i < 3; i++) q[i] = a[i];
    if (f == SDC_TRI_FEATURE_VERT1) for (int i = 0; i < 3; i++) q[i] = b[i];
    if (f == SDC_TRI_FEATURE_VERT2) for (int i = 0; i < 3; i++) q[i] = c[i];
    sub3(d, p, q);
    double d2 = dot3(d, d);
    if (out) {
        for (int i = 0; i < 3; i++) out->point[i] = q[i];
        out->bary[0] = b0;
        out->bary[1] = b1;
        out->bary[2] = b2;
        out->dist2 = d2;
        out->feature = f;
    }
    return d2;
}

/* The closest of the three segments (degenerate triangles). */
static double closest_on_edges(const double p[3], const double a[3], const double b[3],
                               const double c[3], sdc_tri_closest *out)
{
    const double *v[3] = { a, b, c };
    double best = INFINITY, bt = 0;
    int be = 0;
    for (int e = 0; e < 3; e++) {
        const double *u = v[e], *w = v[(e + 1) % 3];
        double t = seg_param(p, u, w), d[3];
        for (int i = 0; i < 3; i++) d[i] = p[i] - (u[i] + t * (w[i] - u[i]));
        double d2 = dot3(d, d);
        if (d2 < best) {
            best = d2;
            be = e;
            bt = t;
        }
    }
    double bc[3] = { 0, 0, 0 };
    bc[be] = 1 - bt;
    bc[(be + 1) % 3] = bt;
    sdc_tri_feature f;
    if (bt <= 0) f = (sdc_tri_feature)(SDC_TRI_FEATURE_VERT0 + be);
    else if (bt >= 1) f = (sdc_tri_feature)(SDC_TRI_FEATURE_VERT0 + (be + 1) % 3);
    else f = (sdc_tri_feature)(SDC_TRI_FEATURE_EDGE0 + be);
    return finish(p, a, b, c, bc[0], bc[1], bc[2], f, out);
}

double sdc_tri_closest_point(const double p[3], const double a[3], const double b[3],
                             const double c[3], sdc_tri_closest *out)
{
    double ab[3], ac[3], ap[3], bp[3], cp[3];
    sub3(ab, b, a);
    sub3(ac, c, a);
    sub3(ap, p, a);
    double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
    if (d1 <= 0 && d2 <= 0) return finish(p, a, b, c, 1, 0, 0, SDC_TRI_FEATURE_VERT0, out);

    sub3(bp, p, b);
    double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
    if (d3 >= 0 && d4 <= d3) return finish(p, a, b, c, 0, 1, 0, SDC_TRI_FEATURE_VERT1, out);

    /* Edge ab: d1 - d3 = |ab|^2. */
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double den = d1 - d3;
        if (!(den > 0)) return closest_on_edges(p, a, b, c, out);
        double t = d1 / den;
        return finish(p, a, b, c, 1 - t, t, 0, SDC_TRI_FEATURE_EDGE0, out);
    }

    sub3(cp, p, c);
    double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
    if (d6 >= 0 && d5 <= d6) return finish(p, a, b, c, 0, 0, 1, SDC_TRI_FEATURE_VERT2, out);

    /* Edge ca (edge 2): d2 - d6 = |ac|^2. */
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double den = d2 - d6;
        if (!(den > 0)) return closest_on_edges(p, a, b, c, out);
        double t = d2 / den;
        return finish(p, a, b, c, 1 - t, 0, t, SDC_TRI_FEATURE_EDGE2, out);
    }

    /* Edge bc (edge 1): (d4 - d3) + (d5 - d6) = |bc|^2. */
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        double den = (d4 - d3) + (d5 - d6);
        if (!(den > 0)) return closest_on_edges(p, a, b, c, out);
        double t = (d4 - d3) / den;
        return finish(p, a, b, c, 0, 1 - t, t, SDC_TRI_FEATURE_EDGE1, out);
    }

    /* Face. Barycentrics from the dot products above (vb / (va + vb + vc), ...) lose precision
     * as 1/sin^2 of the flattest angle, so the point is the projection onto the plane (error
     * ~ 1/sin). Slivers flatter than 1e-8 (|n| below 1e-8 of the longest edge squared) are
     * measured as their edges, off by at most their height. */
    double bc2 = (d4 - d3) + (d5 - d6), l2 = dot3(ab, ab), l3 = dot3(ac, ac);
    if (bc2 > l2) l2 = bc2;
    if (l3 > l2) l2 = l3;
    double n[3] = { ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
                    ab[0] * ac[1] - ab[1] * ac[0] };
    double nn = dot3(n, n);
    if (!isfinite(nn) || !isfinite(l2))
        return finish(p, a, b, c, NAN, NAN, NAN, SDC_TRI_FEATURE_FACE, out);
    if (!(nn > 1e-16 * l2 * l2)) return closest_on_edges(p, a, b, c, out);
    double h = dot3(n, ap) / nn;
    double q[3] = { p[0] - h * n[0], p[1] - h * n[1], p[2] - h * n[2] };
    if (nn >= 1e-6 * l2 * l2) {
        /* Well-shaped (flatness >= 1e-3): the region tests are reliable to ~1e-10 of the size,
         * so the projection is the answer. */
        double dq[3];
        sub3(dq, p, q);
        double d2q = dot3(dq, dq);
        if (out) {
            double den = va + vb + vc, v = vb / den, w = vc / den;
            if (v < 0) v = 0;
            if (w < 0) w = 0;
            if (v + w > 1) {
                double sw = v + w;
                v /= sw;
                w /= sw;
            }
            for (int i = 0; i < 3; i++) out->point[i] = q[i];
            out->bary[0] = 1 - v - w > 0 ? 1 - v - w : 0;
            out->bary[1] = v;
            out->bary[2] = w;
            out->dist2 = d2q;
            out->feature = SDC_TRI_FEATURE_FACE;
        }
        return d2q;
    }
    /* For slivers the region tests above are ill-conditioned: accept the projection only if
     * it lies inside every edge (s_e = n . (edge_e x (q - v_e)) >= 0, twice the signed area of
     * the sub-triangle opposite vertex e+2, hence the barycentrics), else the closest edge
     * point is the answer. This keeps the face case from ever underestimating. */
    const double *vv[3] = { a, b, c };
    double sa[3];
    for (int e = 0; e < 3; e++) {
        const double *u = vv[e], *w = vv[(e + 1) % 3];
        double ed[3], uq[3], x[3];
        sub3(ed, w, u);
        sub3(uq, q, u);
        x[0] = ed[1] * uq[2] - ed[2] * uq[1];
        x[1] = ed[2] * uq[0] - ed[0] * uq[2];
        x[2] = ed[0] * uq[1] - ed[1] * uq[0];
        sa[e] = dot3(n, x);
        if (sa[e] < 0) return closest_on_edges(p, a, b, c, out);
    }
    double dq[3];
    sub3(dq, p, q);
    double d2q = dot3(dq, dq);
    if (out) {
        double sum = sa[0] + sa[1] + sa[2];
        for (int i = 0; i < 3; i++) out->point[i] = q[i];
        /* s_0 (edge ab) weights c, s_1 (edge bc) weights a, s_2 (edge ca) weights b. */
        out->bary[0] = sa[1] / sum;
        out->bary[1] = sa[2] / sum;
        out->bary[2] = sa[0] / sum;
        out->dist2 = d2q;
        out->feature = SDC_TRI_FEATURE_FACE;
    }
    return d2q;
}

double sdc_tri_solid_angle(const double p[3], const double a[3], const double b[3],
                           const double c[3])
{
    /* tan(omega / 2) = det(A, B, C) / (|A||B||C| + (A.B)|C| + (A.C)|B| + (B.C)|A|), with A, B, C
     * the vertices relative to p. atan2 keeps the quadrant, so omega is in [-2pi, 2pi]. */
    double A[3], B[3], C[3];
    sub3(A, a, p);
    sub3(B, b, p);
    sub3(C, c, p);
    double la = sqrt(dot3(A, A)), lb = sqrt(dot3(B, B)), lc = sqrt(dot3(C, C));
    double det = A[0] * (B[1] * C[2] - B[2] * C[1]) - A[1] * (B[0] * C[2] - B[2] * C[0]) +
                 A[2] * (B[0] * C[1] - B[1] * C[0]);
    double den = la * lb * lc + dot3(A, B) * lc + dot3(A, C) * lb + dot3(B, C) * la;
    if (det == 0 && den >= 0) return 0; /* on the plane outside the triangle, or degenerate */
    return 2 * atan2(det, den);
}
