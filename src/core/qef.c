/* QEF accumulation and solve (core/qef.h), shared by Dual Contouring and the NDC targets. */
#include <math.h>
#include <string.h>
#include "core/qef.h"

void sdc__qef_add(sdc__qef *q, const double p[3], const double n[3])
{
    double d = n[0] * p[0] + n[1] * p[1] + n[2] * p[2];
    q->ata[0] += n[0] * n[0];
    q->ata[1] += n[0] * n[1];
    q->ata[2] += n[0] * n[2];
    q->ata[3] += n[1] * n[1];
    q->ata[4] += n[1] * n[2];
    q->ata[5] += n[2] * n[2];
    for (int a = 0; a < 3; a++) {
        q->atb[a] += n[a] * d;
        q->psum[a] += p[a];
    }
    q->count++;
}

/* One Jacobi rotation in the (p,q) plane that zeroes a_pq; r is the third index. With
 * theta = (a_qq - a_pp) / (2 a_pq) and t = tan of the angle (the smaller root of
 * t^2 + 2 theta t - 1 = 0): a_pp -= t a_pq, a_qq += t a_pq, and the r-row and V's columns p, q
 * rotate by (c, s). theta^2 may overflow for a negligible a_pq: then t = 0, a no-op. */
static void jacobi_rotate(double *app, double *aqq, double *apq, double *arp, double *arq,
                          double v[9], int p, int q)
{
    double theta = (*aqq - *app) / (2.0 * *apq);
    double t = 1.0 / (fabs(theta) + sqrt(theta * theta + 1.0));
    if (theta < 0.0) t = -t;
    double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
    *app -= t * *apq;
    *aqq += t * *apq;
    *apq = 0.0;
    double rp = *arp, rq = *arq;
    *arp = c * rp - s * rq;
    *arq = s * rp + c * rq;
    for (int k = 0; k < 3; k++) {
        double vp = v[k * 3 + p], vq = v[k * 3 + q];
        v[k * 3 + p] = c * vp - s * vq;
        v[k * 3 + q] = s * vp + c * vq;
    }
}

void sdc__sym3_eigen(const double a6[6], double w[3], double v[9])
{
    double d0 = a6[0], d1 = a6[3], d2 = a6[5], o01 = a6[1], o02 = a6[2], o12 = a6[4];
    for (int r = 0; r < 9; r++) v[r] = (r % 4 == 0) ? 1.0 : 0.0;
    /* Cyclic Jacobi: each rotation zeroes one off-diagonal element; their norm falls
     * quadratically, so a 3x3 matrix needs 3-5 sweeps. An element below 1e-14 of the matrix
     * scale (the sum of |diagonal|, the trace for the positive semi-definite A^T A) is set to
     * zero instead of rotated: eigenvalues move by at most that much, far below any useful
     * cutoff, and the loop ends with exact zeros. */
    const double tiny = 1e-14 * (fabs(d0) + fabs(d1) + fabs(d2));
    for (int sweep = 0; sweep < 50; sweep++) {
        if (fabs(o01) <= tiny) o01 = 0.0;
        else jacobi_rotate(&d0, &d1, &o01, &o02, &o12, v, 0, 1);
        if (fabs(o02) <= tiny) o02 = 0.0;
        else jacobi_rotate(&d0, &d2, &o02, &o01, &o12, v, 0, 2);
        if (fabs(o12) <= tiny) o12 = 0.0;
        else jacobi_rotate(&d1, &d2, &o12, &o01, &o02, v, 1, 2);
        if (o01 == 0.0 && o02 == 0.0 && o12 == 0.0) break;
    }
    w[0] = d0;
    w[1] = d1;
    w[2] = d2;
}

int sdc__qef_solve(const sdc__qef *q, double cutoff, double x[3])
{
    double inv = 1.0 / (double)q->count, m[3];
    for (int a = 0; a < 3; a++) x[a] = m[a] = q->psum[a] * inv;
    const double *A = q->ata;
    /* r = atb - ata m: the gradient of E at the mass point, up to a factor -2 */
    double r[3] = { q->atb[0] - (A[0] * m[0] + A[1] * m[1] + A[2] * m[2]),
                    q->atb[1] - (A[1] * m[0] + A[3] * m[1] + A[4] * m[2]),
                    q->atb[2] - (A[2] * m[0] + A[4] * m[1] + A[5] * m[2]) };
    double w[3], v[9];
    sdc__sym3_eigen(A, w, v);
    double wmax = fmax(w[0], fmax(w[1], w[2]));
    if (!(wmax > 0.0) || !isfinite(wmax)) return 1;
    double y[3] = { m[0], m[1], m[2] };
    int kept = 0;
    for (int c = 0; c < 3; c++) {
        if (!(w[c] >= cutoff * wmax) || !(w[c] > 0.0)) continue;
        double vr = v[c] * r[0] + v[3 + c] * r[1] + v[6 + c] * r[2];
        double s = vr / w[c];
        for (int a = 0; a < 3; a++) y[a] += s * v[a * 3 + c];
        kept++;
    }
    if (!kept || !isfinite(y[0]) || !isfinite(y[1]) || !isfinite(y[2])) return 1;
    memcpy(x, y, sizeof y);
    return 0;
}
