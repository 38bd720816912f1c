/* Internal: exact orientation predicates on float32 points, and the closed (touching counts)
 * segment/triangle and triangle/triangle intersection tests built on them. Used by the
 * self-intersection count (si.c); declared here so tests can check them against a reference.
 *
 * Every function returns an exact answer for any finite float32 input: no tolerance, no
 * epsilon. Signs are -1, 0, +1. */
#ifndef SDC__METRICS_PREDICATES_H
#define SDC__METRICS_PREDICATES_H

/* Sign of det[a - d; b - d; c - d] (rows): +1 when d lies below the plane through a, b, c
 * seen with a, b, c counter-clockwise from above (Shewchuk's orient3d convention). */
int sdc__orient3d(const float a[3], const float b[3], const float c[3], const float d[3]);

/* The same without the floating-point filter: always the exact expansion (for tests). */
int sdc__orient3d_exact(const float a[3], const float b[3], const float c[3], const float d[3]);

/* Sign of det[b - a; c - a] of the projections of a, b, c onto the coordinate plane (u, v)
 * (u, v in {0, 1, 2}, u != v): +1 when a, b, c turn counter-clockwise in that plane. */
int sdc__orient2d(const float a[3], const float b[3], const float c[3], int u, int v);

/* 1 when a, b, c are collinear (including repeated points), exactly. */
int sdc__collinear(const float a[3], const float b[3], const float c[3]);

/* Closed segment (p, q) against the closed triangle (a, b, c): 1 if they share a point.
 * Preconditions: a, b, c not collinear; p != q. */
int sdc__seg_tri_intersect(const float p[3], const float q[3], const float a[3],
                           const float b[3], const float c[3]);

/* Closed triangle (a0, a1, a2) against the closed triangle (b0, b1, b2): 1 if they share a
 * point. Precondition: neither is collinear. */
int sdc__tri_tri_intersect(const float *const a[3], const float *const b[3]);

/* For two coplanar triangles sharing the edge (p, q), with third vertices r and s: 1 when r
 * and s lie strictly on the same side of the line pq (the triangles overlap). Preconditions:
 * p, q, r, s coplanar; p, q, r not collinear. */
int sdc__coplanar_same_side(const float p[3], const float q[3], const float r[3],
                            const float s[3]);

#endif
