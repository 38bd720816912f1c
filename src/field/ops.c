/* The neural field's ops (sdc/field.h): Fourier encoding, linear, ReLU, clamped L1.
 *
 * Legend: n samples, C in-channels, OC out-channels, E = 3 + 6L encoded values, L bands.
 * Features are [n][C] (channels-last), a weight [C][OC]. The linear ops run on the neural
 * core's gathered GEMM (src/core/gemm.c, P = 1 segment per row), whose every output element is
 * summed in one fixed order by one call, so splitting rows among threads changes no bit. */
#include <math.h>
#include <string.h>
#include "sdc/field.h"
#include "core/gemm.h"

#define PI 3.14159265358979323846
/* Rows per parallel block (a multiple of the GEMM's 6-row register block). */
#define ROWB 48

void sdc_field_encode_forward(float *out, const float *pos, size_t n, int bands, int threads)
{
    const int E = sdc_field_encoding_dim(bands);
    int nt = threads > 0 ? threads : 1;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long s = 0; s < (long long)n; s++) {
        const float *x = pos + 3 * (size_t)s;
        float *o = out + (size_t)s * (size_t)E;
        o[0] = x[0]; o[1] = x[1]; o[2] = x[2];
        for (int l = 0; l < bands; l++) {
            double fr = ldexp(PI, l); /* 2^l pi */
            for (int a = 0; a < 3; a++) {
                double t = fr * (double)x[a];
                o[3 + 6 * l + a] = (float)sin(t);
                o[6 + 6 * l + a] = (float)cos(t);
            }
        }
    }
}

void sdc_field_encode_backward(float *dpos, const float *dout, const float *pos, size_t n,
                               int bands, int threads)
{
    const int E = sdc_field_encoding_dim(bands);
    int nt = threads > 0 ? threads : 1;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long s = 0; s < (long long)n; s++) {
        const float *x = pos + 3 * (size_t)s;
        const float *g = dout + (size_t)s * (size_t)E;
        for (int a = 0; a < 3; a++) {
            /* d sin(f x)/dx = f cos(f x), d cos(f x)/dx = -f sin(f x) */
            double d = g[a];
            for (int l = 0; l < bands; l++) {
                double fr = ldexp(PI, l), t = fr * (double)x[a];
                d += fr * (cos(t) * g[3 + 6 * l + a] - sin(t) * g[6 + 6 * l + a]);
            }
            dpos[3 * (size_t)s + a] += (float)d;
        }
    }
}

void sdc_field_linear_forward(float *out, const float *in, const float *w, const float *b,
                              size_t n, int C, int OC, int threads)
{
    long long nblk = (long long)((n + ROWB - 1) / ROWB);
    int nt = threads > 0 ? threads : 1;
    sdc__epi e = { b, SDC__ACT_NONE, 0.0f };
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long k = 0; k < nblk; k++) {
        size_t s0 = (size_t)k * ROWB, mr = n - s0 < ROWB ? n - s0 : ROWB;
        const float *rows[ROWB];
        for (size_t r = 0; r < mr; r++) rows[r] = in + (s0 + r) * (size_t)C;
        sdc__gemm_gather_epi(mr, (size_t)OC, 1, (size_t)C, rows, w, (size_t)OC,
                             out + s0 * (size_t)OC, (size_t)OC, 0, SDC__GEMM_AUTO,
                             b ? &e : NULL);
    }
}

size_t sdc_field_linear_scratch(size_t n, int C, int OC)
{
    return n * (size_t)C + (size_t)C * (size_t)OC;
}

void sdc_field_linear_backward(float *din, float *dw, float *db, const float *dout,
                               const float *in, const float *w, float *scratch, size_t n,
                               int C, int OC, int threads)
{
    int nt = threads > 0 ? threads : 1;
    size_t Cz = (size_t)C, OCz = (size_t)OC;
    if (dw) {
        /* dw[c][oc] += sum_s in[s][c] dout[s][oc]: rows of in^T against dout, summed over s in
         * order. Rows of dw belong to one thread each. */
        float *inT = scratch;
        long long nblk = (long long)((n + ROWB - 1) / ROWB);
#pragma omp parallel for num_threads(nt) schedule(static)
        for (long long k = 0; k < nblk; k++) {
            /* by 16 samples (one cache line of inT per channel): a plain column walk would
             * hit one cache set with every write (the row stride n is a power of two) */
            size_t s0 = (size_t)k * ROWB, s1 = s0 + ROWB < n ? s0 + ROWB : n;
            for (size_t t0 = s0; t0 < s1; t0 += 16) {
                size_t t1 = t0 + 16 < s1 ? t0 + 16 : s1;
                for (size_t c = 0; c < Cz; c++)
                    for (size_t s = t0; s < t1; s++) inT[c * n + s] = in[s * Cz + c];
            }
        }
        long long cblk = (long long)((Cz + 5) / 6);
#pragma omp parallel for num_threads(nt) schedule(static)
        for (long long k = 0; k < cblk; k++) {
            size_t c0 = (size_t)k * 6, mr = Cz - c0 < 6 ? Cz - c0 : 6;
            const float *rows[6];
            for (size_t r = 0; r < mr; r++) rows[r] = inT + (c0 + r) * n;
            sdc__gemm_gather(mr, OCz, 1, n, rows, dout, OCz, dw + c0 * OCz, OCz, 1,
                             SDC__GEMM_AUTO);
        }
    }
    if (db) {
        /* One pass over the rows, each bias summed s = 0.. in order. */
        for (size_t s = 0; s < n; s++) {
            const float *g = dout + s * OCz;
            for (size_t o = 0; o < OCz; o++) db[o] += g[o];
        }
    }
    if (din) {
        /* din[s][c] += sum_oc dout[s][oc] w[c][oc]: dout rows against w^T. */
        float *wT = scratch + n * Cz;
        for (size_t c = 0; c < Cz; c++)
            for (size_t o = 0; o < OCz; o++) wT[o * Cz + c] = w[c * OCz + o];
        long long nblk = (long long)((n + ROWB - 1) / ROWB);
#pragma omp parallel for num_threads(nt) schedule(static)
        for (long long k = 0; k < nblk; k++) {
            size_t s0 = (size_t)k * ROWB, mr = n - s0 < ROWB ? n - s0 : ROWB;
            const float *rows[ROWB];
            for (size_t r = 0; r < mr; r++) rows[r] = dout + (s0 + r) * OCz;
            sdc__gemm_gather(mr, Cz, 1, OCz, rows, wT, Cz, din + s0 * Cz, Cz, 1,
                             SDC__GEMM_AUTO);
        }
    }
}

void sdc_field_relu_forward(float *out, const float *in, size_t m, int threads)
{
    int nt = threads > 0 ? threads : 1;
    /* simd: a branch on the sign would be mispredicted half the time (5x slower, measured) */
#pragma omp parallel for simd num_threads(nt) schedule(static)
    for (long long i = 0; i < (long long)m; i++) out[i] = in[i] > 0.0f ? in[i] : 0.0f;
}

void sdc_field_relu_backward(float *dx, const float *dy, const float *y, size_t m, int threads)
{
    int nt = threads > 0 ? threads : 1;
    if (dx == dy) {
#pragma omp parallel for simd num_threads(nt) schedule(static)
        for (long long i = 0; i < (long long)m; i++) dx[i] = y[i] > 0.0f ? dx[i] : 0.0f;
    } else {
#pragma omp parallel for simd num_threads(nt) schedule(static)
        for (long long i = 0; i < (long long)m; i++) dx[i] += y[i] > 0.0f ? dy[i] : 0.0f;
    }
}

static inline double clampd(double v, double d)
{
    return d > 0 ? (v < -d ? -d : v > d ? d : v) : v;
}

double sdc_field_loss_forward(const float *pred, const float *target, size_t n, float delta)
{
    if (n == 0) return 0.0;
    double s = 0;
    for (size_t i = 0; i < n; i++)
        s += fabs(clampd(pred[i], delta) - clampd(target[i], delta));
    return s / (double)n;
}

void sdc_field_loss_backward(float *dpred, const float *pred, const float *target, size_t n,
                             float delta, float scale)
{
    if (n == 0) return;
    float g = scale / (float)n;
    for (size_t i = 0; i < n; i++) {
        if (delta > 0 && !(fabsf(pred[i]) < delta)) continue; /* the clamp is flat there */
        double r = clampd(pred[i], delta) - clampd(target[i], delta);
        if (r > 0) dpred[i] += g;
        else if (r < 0) dpred[i] -= g;
    }
}
