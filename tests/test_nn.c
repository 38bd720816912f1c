/* Neural core: GEMM kernels against a naive loop, the sparse plan against brute force,
 * finite-difference gradients of the dense double reference, sparse float == dense reference
 * (forward and every gradient), thread-count determinism, Adam, and model files. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "sdc/nn.h"
#include "sdc/sdf.h"
#include "sdc/mesh.h"
#include "sdc/analytic.h"
#include "nn/nn_internal.h"
#include "support/check.h"

static sdc__pcg32 rng;
static double urand(void) { return (sdc__pcg32_next(&rng) >> 8) * (1.0 / 16777216.0); }
static double srand1(void) { return 2.0 * urand() - 1.0; }
static int irand(int lo, int hi) { return lo + (int)(urand() * (hi - lo + 1)); }

/* max |a-b| / max |b| */
static double rel_err_fd(const float *a, const double *b, size_t n)
{
    double e = 0, m = 1e-30;
    for (size_t i = 0; i < n; i++) {
        e = fmax(e, fabs((double)a[i] - b[i]));
        m = fmax(m, fabs(b[i]));
    }
    return e / m;
}

/* ---- GEMM --------------------------------------------------------------------------- */

static void test_gemm_kernels(void)
{
    for (int trial = 0; trial < 30; trial++) {
        size_t M = (size_t)irand(1, 40), N = (size_t)(trial % 3 == 0 ? 64 * irand(1, 2) : irand(1, 140)), P = (size_t)irand(1, 27);
        size_t K = (size_t)irand(1, 40), ldb = N + (size_t)irand(0, 3), ldc = N + (size_t)irand(0, 3);
        int acc = trial & 1;
        size_t nsrc = 50 * K;
        float *src = malloc(nsrc * sizeof(float)), *B = malloc(P * K * ldb * sizeof(float));
        float *C0 = malloc(M * ldc * sizeof(float)), *C1 = malloc(M * ldc * sizeof(float));
        float *C2 = malloc(M * ldc * sizeof(float));
        const float **rows = malloc(M * P * sizeof(*rows));
        for (size_t i = 0; i < nsrc; i++) src[i] = (float)srand1();
        for (size_t i = 0; i < P * K * ldb; i++) B[i] = (float)srand1();
        for (size_t i = 0; i < M * ldc; i++) C0[i] = C1[i] = C2[i] = (float)srand1();
        for (size_t i = 0; i < M * P; i++) rows[i] = src + (size_t)irand(0, 49) * K;
        double maxerr = 0, maxerr2 = 0;
        sdc__gemm_gather(M, N, P, K, rows, B, ldb, C1, ldc, acc, SDC__GEMM_SCALAR);
        if (sdc__gemm_have_avx2())
            sdc__gemm_gather(M, N, P, K, rows, B, ldb, C2, ldc, acc, SDC__GEMM_AVX2);
        if (sdc__gemm_have_avx512()) {
            /* the AVX-512 kernel gives the AVX2 kernel's bits */
            float *C3 = malloc(M * ldc * sizeof(float));
            memcpy(C3, C0, M * ldc * sizeof(float));
            sdc__gemm_gather(M, N, P, K, rows, B, ldb, C3, ldc, acc, SDC__GEMM_AVX512);
            CHECK(memcmp(C3, C2, M * ldc * sizeof(float)) == 0);
            free(C3);
        }
        for (size_t m = 0; m < M; m++)
            for (size_t n = 0; n < ldc; n++) {
                if (n >= N) { /* padding columns untouched */
                    CHECK(C1[m * ldc + n] == C0[m * ldc + n]);
                    continue;
                }
                double s = acc ? C0[m * ldc + n] : 0.0;
                for (size_t p = 0; p < P; p++)
                    for (size_t t = 0; t < K; t++)
                        s += (double)rows[m * P + p][t] * B[(p * K + t) * ldb + n];
                maxerr = fmax(maxerr, fabs(C1[m * ldc + n] - s));
                if (sdc__gemm_have_avx2()) maxerr2 = fmax(maxerr2, fabs(C2[m * ldc + n] - s));
            }
        double tol = 1e-6 * sqrt((double)(P * K)) * 4;
        CHECKF(maxerr < tol, "scalar err %g (M%zu N%zu P%zu K%zu)", maxerr, M, N, P, K);
        CHECKF(maxerr2 < tol, "avx2 err %g (M%zu N%zu P%zu K%zu)", maxerr2, M, N, P, K);
        free(src); free(B); free(C0); free(C1); free(C2); free(rows);
    }
}

/* The forward epilogue (bias + activation in the GEMM, sdc__gemm_gather_epi) and the fused
 * layer ops give the bits of the separate conv, bias and activation ops, for every kernel. */
static void unfused_epi(float *C, size_t M, size_t N, size_t ldc, const float *bias, int act,
                        float slope)
{
    for (size_t m = 0; m < M; m++) {
        if (bias) sdc_nn_bias_forward(C + m * ldc, bias, 1, (int)N, 1);
        if (act == SDC__ACT_LEAKY) sdc_nn_leaky_forward(C + m * ldc, C + m * ldc, N, slope, 1);
        if (act == SDC__ACT_SIGMOID) sdc_nn_sigmoid_forward(C + m * ldc, C + m * ldc, N, slope, 1);
    }
}

static void test_fused_forward(void)
{
    static const size_t Ns[] = { 3, 16, 20, 64, 70, 128, 131 };
    for (int trial = 0; trial < 42; trial++) {
        size_t M = (size_t)irand(1, 40), N = Ns[trial % 7], P = (size_t)irand(1, 27);
        size_t K = (size_t)irand(1, 40), ldc = N + (size_t)irand(0, 3);
        int act = trial % 3, use_bias = (trial / 3) % 2 == 0 || act == SDC__ACT_NONE;
        float slope = act == SDC__ACT_SIGMOID ? 10.0f : 0.01f;
        size_t nsrc = 50 * K;
        float *src = malloc(nsrc * sizeof(float)), *B = malloc(P * K * N * sizeof(float));
        float *bias = malloc(N * sizeof(float));
        float *Cu = malloc(M * ldc * sizeof(float)), *Cf = malloc(M * ldc * sizeof(float));
        float *Cf2 = malloc(M * ldc * sizeof(float));
        const float **rows = malloc(M * P * sizeof(*rows));
        for (size_t i = 0; i < nsrc; i++) src[i] = (float)srand1();
        for (size_t i = 0; i < P * K * N; i++) B[i] = (float)srand1();
        for (size_t i = 0; i < N; i++) bias[i] = (float)srand1();
        for (size_t i = 0; i < M * P; i++) rows[i] = src + (size_t)irand(0, 49) * K;
        sdc__epi e = { use_bias ? bias : NULL, act, slope };
        int impls[3] = { SDC__GEMM_SCALAR, SDC__GEMM_AVX2, SDC__GEMM_AVX512 };
        for (int k = 0; k < 3; k++) {
            if (k == 1 && !sdc__gemm_have_avx2()) continue;
            if (k == 2 && !sdc__gemm_have_avx512()) continue;
            for (size_t i = 0; i < M * ldc; i++) Cu[i] = Cf[i] = (float)srand1();
            sdc__gemm_gather(M, N, P, K, rows, B, N, Cu, ldc, 0, impls[k]);
            unfused_epi(Cu, M, N, ldc, e.bias, act, slope);
            sdc__gemm_gather_epi(M, N, P, K, rows, B, N, Cf, ldc, 0, impls[k], &e);
            CHECKF(memcmp(Cu, Cf, M * ldc * sizeof(float)) == 0, "impl %d act %d N %zu", k, act, N);
            if (k == 2) /* AVX-512 == AVX2 (kept in Cf2), over the N columns */
                for (size_t m = 0; m < M; m++)
                    CHECK(memcmp(Cf2 + m * ldc, Cf + m * ldc, N * sizeof(float)) == 0);
            /* accumulate mode ignores the epilogue */
            memcpy(Cf, Cu, M * ldc * sizeof(float));
            memcpy(Cf2, Cu, M * ldc * sizeof(float));
            sdc__gemm_gather(M, N, P, K, rows, B, N, Cf2, ldc, 1, impls[k]);
            sdc__gemm_gather_epi(M, N, P, K, rows, B, N, Cf, ldc, 1, impls[k], &e);
            CHECK(memcmp(Cf, Cf2, M * ldc * sizeof(float)) == 0);
            if (k == 1) { /* keep the AVX2 fused result for the AVX-512 comparison */
                for (size_t i = 0; i < M * ldc; i++) Cf2[i] = (float)srand1();
                sdc__gemm_gather_epi(M, N, P, K, rows, B, N, Cf2, ldc, 0, impls[k], &e);
            }
        }
        free(src); free(B); free(bias); free(Cu); free(Cf); free(Cf2); free(rows);
    }

    /* Layer ops on a real plan: conv3 fused == conv3 + bias + leaky; a chain of 1^3 layers
     * (scratch intermediates, or every output kept) == the layers one by one. */
    sdc_grid g;
    sdc_grid_init(&g, 14, 13, 15);
    sdc_grid_fill_shape(&g, SDC_SHAPE_CSG, NULL);
    uint32_t *cells;
    size_t nc;
    CHECK(sdc_nn_surface_cells(&g, &cells, &nc) == SDC_OK);
    sdc_nn_plan plan;
    CHECK(sdc_nn_plan_build(&plan, 1, g.nx, g.ny, g.nz, cells, nc, 0, 2) == SDC_OK);
    int ch[3] = { irand(1, 20), 64, irand(1, 80) };
    size_t n0 = plan.n[0], n1 = plan.n[1];
    float *in = malloc(n0 * (size_t)ch[0] * sizeof(float));
    float *w3 = malloc(27 * (size_t)ch[0] * 64 * sizeof(float)), *b3 = malloc(64 * sizeof(float));
    for (size_t i = 0; i < n0 * (size_t)ch[0]; i++) in[i] = (float)srand1();
    for (size_t i = 0; i < 27 * (size_t)ch[0] * 64; i++) w3[i] = (float)srand1();
    for (int i = 0; i < 64; i++) b3[i] = (float)srand1();
    float *u = malloc(n1 * 64 * sizeof(float)), *f = malloc(n1 * 64 * sizeof(float));
    sdc_nn_conv3_forward(u, in, w3, &plan, 1, ch[0], 64, 2);
    sdc_nn_bias_forward(u, b3, n1, 64, 2);
    sdc_nn_leaky_forward(u, u, n1 * 64, 0.01f, 2);
    sdc__epi e3 = { b3, SDC__ACT_LEAKY, 0.01f };
    sdc__conv3_forward_fused(f, in, w3, &e3, &plan, 1, ch[0], 64, 3);
    CHECK(memcmp(u, f, n1 * 64 * sizeof(float)) == 0);
    float *w[3], *b[3], *ref[3], *keep[3], *last = malloc(n1 * 3 * sizeof(float));
    sdc__epi e[3];
    const float *src = u;
    int cc[4] = { 64, ch[2], 64, 3 }; /* the chain's channels */
    for (int i = 0; i < 3; i++) {
        w[i] = malloc((size_t)cc[i] * (size_t)cc[i + 1] * sizeof(float));
        b[i] = malloc((size_t)cc[i + 1] * sizeof(float));
        ref[i] = malloc(n1 * (size_t)cc[i + 1] * sizeof(float));
        keep[i] = malloc(n1 * (size_t)cc[i + 1] * sizeof(float));
        for (int k = 0; k < cc[i] * cc[i + 1]; k++) w[i][k] = (float)srand1();
        for (int k = 0; k < cc[i + 1]; k++) b[i][k] = (float)srand1();
        sdc__epi ei = { b[i], i < 2 ? SDC__ACT_LEAKY : SDC__ACT_SIGMOID, i < 2 ? 0.01f : 10.0f };
        e[i] = ei;
        sdc_nn_conv1_forward(ref[i], src, w[i], n1, cc[i], cc[i + 1], 2);
        sdc_nn_bias_forward(ref[i], b[i], n1, cc[i + 1], 2);
        if (i < 2) sdc_nn_leaky_forward(ref[i], ref[i], n1 * (size_t)cc[i + 1], 0.01f, 2);
        else sdc_nn_sigmoid_forward(ref[i], ref[i], n1 * 3, 10.0f, 2);
        src = ref[i];
    }
    float *outs[3] = { NULL, NULL, last };
    const float *wc[3] = { w[0], w[1], w[2] };
    CHECK(sdc__conv1_chain_forward(outs, u, wc, e, cc, 3, n1, 2) == SDC_OK);
    CHECK(memcmp(last, ref[2], n1 * 3 * sizeof(float)) == 0);
    float *outk[3] = { keep[0], keep[1], keep[2] };
    CHECK(sdc__conv1_chain_forward(outk, u, wc, e, cc, 3, n1, 3) == SDC_OK);
    for (int i = 0; i < 3; i++)
        CHECK(memcmp(keep[i], ref[i], n1 * (size_t)cc[i + 1] * sizeof(float)) == 0);
    for (int i = 0; i < 3; i++) { free(w[i]); free(b[i]); free(ref[i]); free(keep[i]); }
    free(last); free(in); free(w3); free(b3); free(u); free(f); free(cells);
    sdc_nn_plan_free(&plan);
    sdc_grid_free(&g);
}

/* ---- plan --------------------------------------------------------------------------- */

static void test_plan_brute_force(void)
{
    size_t nx = 7, ny = 5, nz = 9;
    int K = 2;
    uint32_t cells[3 * 12];
    size_t nc = 12;
    for (size_t c = 0; c < nc; c++) {
        cells[3 * c] = (uint32_t)irand(0, (int)nx - 2);
        cells[3 * c + 1] = (uint32_t)irand(0, (int)ny - 2);
        cells[3 * c + 2] = (uint32_t)irand(0, (int)nz - 2);
    }
    cells[3] = cells[0]; cells[4] = cells[1]; cells[5] = cells[2]; /* a duplicate */
    sdc_nn_plan p;
    CHECK(sdc_nn_plan_build(&p, K, nx, ny, nz, cells, nc, 1, 2) == SDC_OK);
    CHECK(p.nlevels == K + 1);
    /* Dense occupancy per level over the padded box [-K, n-1+K]. */
    int W = 20, off = 4;
    static unsigned char occ[4][20][20][20];
    memset(occ, 0, sizeof occ);
    for (size_t c = 0; c < nc; c++) occ[K][cells[3 * c] + off][cells[3 * c + 1] + off][cells[3 * c + 2] + off] = 1;
    for (int l = K - 1; l >= 0; l--)
        for (int i = 1; i < W - 1; i++)
            for (int j = 1; j < W - 1; j++)
                for (int k = 1; k < W - 1; k++)
                    if (occ[l + 1][i][j][k])
                        for (int o = 0; o < 27; o++) occ[l][i + o / 9 - 1][j + (o / 3) % 3 - 1][k + o % 3 - 1] = 1;
    for (int l = 0; l <= K; l++) {
        size_t cnt = 0;
        for (int i = 0; i < W; i++)
            for (int j = 0; j < W; j++)
                for (int k = 0; k < W; k++)
                    if (occ[l][i][j][k]) {
                        /* sorted order = the brute-force scan order */
                        CHECK(cnt < p.n[l] && p.coords[l][3 * cnt] == i - off &&
                              p.coords[l][3 * cnt + 1] == j - off && p.coords[l][3 * cnt + 2] == k - off);
                        cnt++;
                    }
        CHECKF(cnt == p.n[l], "level %d: %zu sites, expected %zu", l, p.n[l], cnt);
    }
    for (int l = 1; l <= K; l++)
        for (size_t s = 0; s < p.n[l]; s++)
            for (int o = 0; o < 27; o++) {
                uint32_t t = p.nbr[l][s * 9 + (size_t)(o / 3)] + (uint32_t)(o % 3);
                const int32_t *a = p.coords[l] + 3 * s, *b = p.coords[l - 1] + 3 * t;
                CHECK(b[0] == a[0] + o / 9 - 1 && b[1] == a[1] + (o / 3) % 3 - 1 && b[2] == a[2] + o % 3 - 1);
            }
    for (int l = 0; l < K; l++)
        for (size_t t = 0; t < p.n[l]; t++)
            for (int o = 0; o < 27; o++) {
                const int32_t *b = p.coords[l] + 3 * t;
                int i = b[0] - (o / 9 - 1) + off, j = b[1] - ((o / 3) % 3 - 1) + off, k = b[2] - (o % 3 - 1) + off;
                uint32_t s = p.inv[l][t * 27 + (size_t)o];
                CHECK((s != UINT32_MAX) == (occ[l + 1][i][j][k] != 0));
                if (s != UINT32_MAX) {
                    const int32_t *a = p.coords[l + 1] + 3 * s;
                    CHECK(a[0] == i - off && a[1] == j - off && a[2] == k - off);
                }
            }
    sdc_nn_plan_free(&p);
    /* Bad cells and sizes. */
    uint32_t bad[3] = { 6, 0, 0 };
    CHECK(sdc_nn_plan_build(&p, K, nx, ny, nz, bad, 1, 0, 1) == SDC_ERR_INVALID);
    CHECK(sdc_nn_plan_build(&p, K, 1, ny, nz, NULL, 0, 0, 1) == SDC_ERR_INVALID);
    CHECK(sdc_nn_plan_build(&p, K, nx, ny, nz, NULL, 0, 1, 1) == SDC_OK && p.n[0] == 0);
    sdc_nn_plan_free(&p);
}

/* ---- models ------------------------------------------------------------------------- */

static void random_config(sdc_nn_config *cfg, int width, sdc_nn_head head)
{
    sdc_nn_config_ndc(cfg, width, head);
    for (int i = 1; i < 5; i++) cfg->channels[i] = irand(2, width);
    cfg->head_scale = head == SDC_NN_HEAD_SIGMOID ? 1.5f : 10.0f;
}

/* Dense double copy of a model's parameters. */
static double *params_d(const sdc_nn_model *m)
{
    double *p = malloc(m->nparams * sizeof(double));
    for (size_t i = 0; i < m->nparams; i++) p[i] = m->params[i];
    return p;
}

static void random_grid(sdc_grid *g, size_t nx, size_t ny, size_t nz, double amp)
{
    sdc_grid_init(g, nx, ny, nz);
    for (size_t i = 0; i < nx * ny * nz; i++) g->values[i] = (float)(amp * srand1());
}

/* FD check of the dense reference network in double: projection loss L = sum r * out. */
static void fd_check_ref(sdc_nn_head head)
{
    sdc_nn_config cfg;
    random_config(&cfg, 4, head);
    sdc_nn_model m;
    CHECK(sdc_nn_model_init(&m, &cfg) == SDC_OK);
    sdc_nn_model_init_params(&m, 7 + (uint64_t)head);
    size_t nx = (size_t)irand(3, 5), ny = (size_t)irand(3, 5), nz = (size_t)irand(3, 5);
    double scale = (double)(nx - 1) / 2.0;
    double *vals = malloc(nx * ny * nz * sizeof(double));
    for (size_t i = 0; i < nx * ny * nz; i++) {
        /* keep |scale*v| away from the clip kink */
        double v;
        do v = 3.0 * srand1() / scale; while (fabs(fabs(scale * v) - cfg.input_clip) < 0.05);
        vals[i] = v;
    }
    double *P = params_d(&m);
    sdc__ref_net r;
    CHECK(sdc__ref_net_forward(&r, &cfg, m.w_off, m.b_off, P, vals, nx, ny, nz, scale));
    size_t nout = nx * ny * nz * 3;
    double *proj = malloc(nout * sizeof(double));
    for (size_t i = 0; i < nout; i++) proj[i] = srand1();
    double *dp = calloc(m.nparams, sizeof(double)), *dv = calloc(nx * ny * nz, sizeof(double));
    CHECK(sdc__ref_net_backward(&r, m.w_off, m.b_off, P, proj, dp, dv, scale, vals));
    sdc__ref_net_free(&r);
    /* loss(P, vals) */
#define LOSS(out_) do { \
        sdc__ref_net rr; \
        sdc__ref_net_forward(&rr, &cfg, m.w_off, m.b_off, P, vals, nx, ny, nz, scale); \
        double s_ = 0; \
        for (size_t q = 0; q < nout; q++) s_ += proj[q] * rr.act[cfg.nlayers - 1][q]; \
        sdc__ref_net_free(&rr); \
        (out_) = s_; \
    } while (0)
    double h = 1e-5, worst = 0;
    /* a random sample of parameters, every layer's first weight and bias */
    for (int trial = 0; trial < 60; trial++) {
        size_t i = trial < 2 * cfg.nlayers
                       ? (trial & 1 ? m.b_off[trial / 2] : m.w_off[trial / 2])
                       : (size_t)irand(0, (int)m.nparams - 1);
        double save = P[i], lp, lm;
        P[i] = save + h; LOSS(lp);
        P[i] = save - h; LOSS(lm);
        P[i] = save;
        double fd = (lp - lm) / (2 * h);
        double e = fabs(fd - dp[i]) / fmax(1e-3, fabs(fd) + fabs(dp[i]));
        worst = fmax(worst, e);
    }
    for (size_t i = 0; i < nx * ny * nz; i++) {
        double save = vals[i], lp, lm;
        vals[i] = save + h; LOSS(lp);
        vals[i] = save - h; LOSS(lm);
        vals[i] = save;
        double fd = (lp - lm) / (2 * h);
        worst = fmax(worst, fabs(fd - dv[i]) / fmax(1e-3, fabs(fd) + fabs(dv[i])));
    }
#undef LOSS
    CHECKF(worst < 1e-5, "FD relative error %g (head %d)", worst, (int)head);
    free(vals); free(P); free(proj); free(dp); free(dv);
    sdc_nn_model_free(&m);
}

static void test_fd_ref_network(void)
{
    fd_check_ref(SDC_NN_HEAD_LINEAR);
    fd_check_ref(SDC_NN_HEAD_SIGMOID);
}

/* FD check of one dense conv op alone (ks 1 and 3), random shapes. */
static void test_fd_ref_conv(void)
{
    for (int ks = 1; ks <= 3; ks += 2) {
        size_t X = (size_t)irand(3, 5), Y = (size_t)irand(3, 5), Z = (size_t)irand(3, 5);
        int C = irand(1, 4), OC = irand(1, 4);
        size_t nin = X * Y * Z * (size_t)C, nw = (size_t)(ks * ks * ks * C * OC);
        size_t nout = (X - ks + 1) * (Y - ks + 1) * (Z - ks + 1) * (size_t)OC;
        double *in = malloc(nin * 8), *w = malloc(nw * 8), *r = malloc(nout * 8), *o = malloc(nout * 8);
        double *din = calloc(nin, 8), *dw = calloc(nw, 8);
        for (size_t i = 0; i < nin; i++) in[i] = srand1();
        for (size_t i = 0; i < nw; i++) w[i] = srand1();
        for (size_t i = 0; i < nout; i++) r[i] = srand1();
        sdc__ref_conv_backward(din, dw, r, in, w, X, Y, Z, C, OC, ks);
        double worst = 0, h = 1e-6;
        for (int t = 0; t < 40; t++) {
            int which = t & 1;
            double *v = which ? w : in, *g = which ? dw : din;
            size_t i = (size_t)irand(0, (int)(which ? nw : nin) - 1);
            double save = v[i], lp = 0, lm = 0;
            v[i] = save + h; sdc__ref_conv_forward(o, in, w, X, Y, Z, C, OC, ks);
            for (size_t q = 0; q < nout; q++) lp += r[q] * o[q];
            v[i] = save - h; sdc__ref_conv_forward(o, in, w, X, Y, Z, C, OC, ks);
            for (size_t q = 0; q < nout; q++) lm += r[q] * o[q];
            v[i] = save;
            double fd = (lp - lm) / (2 * h);
            worst = fmax(worst, fabs(fd - g[i]) / fmax(1e-3, fabs(fd) + fabs(g[i])));
        }
        CHECKF(worst < 1e-7, "conv ks=%d FD error %g", ks, worst);
        free(in); free(w); free(r); free(o); free(din); free(dw);
    }
}

/* Sparse float network == dense double reference at the plan's cells, forward and backward. */
static void compare_sparse_dense(const sdc_nn_config *cfg, const sdc_grid *g, const uint32_t *cells,
                                 size_t nc, uint64_t seed, double tol, const char *what)
{
    sdc_nn_model m;
    CHECK(sdc_nn_model_init(&m, cfg) == SDC_OK);
    CHECK(sdc_nn_model_alloc_train(&m) == SDC_OK);
    sdc_nn_model_init_params(&m, seed);
    int K = sdc_nn_config_conv3_count(cfg);
    float scale = sdc_nn_grid_scale(g);
    sdc_nn_plan plan;
    CHECK(sdc_nn_plan_build(&plan, K, g->nx, g->ny, g->nz, cells, nc, 1, 2) == SDC_OK);
    sdc_nn_ws ws;
    CHECK(sdc_nn_ws_init(&ws, &m, &plan, 1) == SDC_OK);
    int OC = cfg->channels[cfg->nlayers];
    size_t nout = plan.n[K] * (size_t)OC, nv = g->nx * g->ny * g->nz;
    float *out = malloc((nout + 1) * sizeof(float)), *dout = malloc((nout + 1) * sizeof(float));
    float *dv = calloc(nv, sizeof(float));
    CHECK(sdc_nn_forward(&m, &plan, &ws, g, scale, out, 2) == SDC_OK);
    for (size_t i = 0; i < nout; i++) dout[i] = (float)srand1();
    sdc_nn_model_zero_grad(&m);
    CHECK(sdc_nn_backward(&m, &plan, &ws, g, scale, dout, dv, 2) == SDC_OK);

    double *P = params_d(&m), *vals = malloc(nv * sizeof(double));
    for (size_t i = 0; i < nv; i++) vals[i] = g->values[i];
    sdc__ref_net r;
    CHECK(sdc__ref_net_forward(&r, cfg, m.w_off, m.b_off, P, vals, g->nx, g->ny, g->nz, scale));
    size_t ndense = nv * (size_t)OC;
    double *ref_out = malloc(nout * sizeof(double) + 8), *ddense = calloc(ndense, sizeof(double));
    for (size_t s = 0; s < plan.n[K]; s++) {
        const int32_t *c = plan.coords[K] + 3 * s;
        size_t v = ((size_t)c[0] * g->ny + (size_t)c[1]) * g->nz + (size_t)c[2];
        for (int o = 0; o < OC; o++) {
            ref_out[s * (size_t)OC + (size_t)o] = r.act[cfg->nlayers - 1][v * (size_t)OC + (size_t)o];
            ddense[v * (size_t)OC + (size_t)o] = dout[s * (size_t)OC + (size_t)o];
        }
    }
    double *dp = calloc(m.nparams, sizeof(double)), *dvr = calloc(nv, sizeof(double));
    CHECK(sdc__ref_net_backward(&r, m.w_off, m.b_off, P, ddense, dp, dvr, scale, vals));
    double e_out = rel_err_fd(out, ref_out, nout);
    double e_dv = rel_err_fd(dv, dvr, nv);
    double e_dp = 0;
    for (int l = 0; l < cfg->nlayers; l++) {
        size_t nw = m.b_off[l] - m.w_off[l], nb = (size_t)cfg->channels[l + 1];
        e_dp = fmax(e_dp, rel_err_fd(m.grads + m.w_off[l], dp + m.w_off[l], nw));
        e_dp = fmax(e_dp, rel_err_fd(m.grads + m.b_off[l], dp + m.b_off[l], nb));
    }
    CHECKF(e_out < tol && e_dv < tol && e_dp < tol, "%s: rel err out %g dvalues %g dparams %g",
           what, e_out, e_dv, e_dp);
    sdc__ref_net_free(&r);
    free(out); free(dout); free(dv); free(P); free(vals); free(ref_out); free(ddense); free(dp); free(dvr);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&plan);
    sdc_nn_model_free(&m);
}

static void test_sparse_vs_dense_random(void)
{
    for (int trial = 0; trial < 6; trial++) {
        sdc_nn_config cfg;
        random_config(&cfg, 9, trial & 1 ? SDC_NN_HEAD_SIGMOID : SDC_NN_HEAD_LINEAR);
        if (trial == 5) { /* a different architecture: 3^3 layers between 1^3 ones */
            cfg.nlayers = 4;
            cfg.kernel[0] = 1; cfg.kernel[1] = 3; cfg.kernel[2] = 1; cfg.kernel[3] = 3;
            cfg.channels[4] = 2;
        }
        sdc_grid g;
        random_grid(&g, (size_t)irand(2, 8), (size_t)irand(2, 8), (size_t)irand(2, 8), 0.4);
        /* random cells, sometimes all of them */
        size_t ncell = (g.nx - 1) * (g.ny - 1) * (g.nz - 1), nc = trial == 0 ? ncell : (size_t)irand(1, 20);
        uint32_t *cells = malloc(nc * 3 * sizeof(uint32_t));
        for (size_t c = 0; c < nc; c++) {
            size_t q = trial == 0 ? c : (size_t)irand(0, (int)ncell - 1);
            cells[3 * c] = (uint32_t)(q / ((g.ny - 1) * (g.nz - 1)));
            cells[3 * c + 1] = (uint32_t)(q / (g.nz - 1) % (g.ny - 1));
            cells[3 * c + 2] = (uint32_t)(q % (g.nz - 1));
        }
        compare_sparse_dense(&cfg, &g, cells, nc, 100 + (uint64_t)trial, 1e-5, "random grid");
        free(cells);
        sdc_grid_free(&g);
    }
}

static void test_sparse_vs_dense_shapes(void)
{
    for (int s = 0; s < SDC_SHAPE_COUNT; s++) {
        sdc_grid g;
        size_t n = s == 0 ? 10 : 13;
        sdc_grid_init(&g, n, n, n);
        sdc_grid_fill_shape(&g, (sdc_shape)s, NULL);
        uint32_t *cells;
        size_t nc;
        CHECK(sdc_nn_surface_cells(&g, &cells, &nc) == SDC_OK && nc > 0);
        sdc_nn_config cfg;
        /* the full NDC width on the smallest grid, 16 channels on the others (reference speed) */
        sdc_nn_config_ndc(&cfg, s == 0 ? 64 : 16, SDC_NN_HEAD_SIGMOID);
        compare_sparse_dense(&cfg, &g, cells, nc, 42, 1e-5, sdc_shape_name((sdc_shape)s));
        free(cells);
        sdc_grid_free(&g);
    }
}

/* Sparse == dense on real SDF grids: the exact SDF of two shared meshes (a CAD part and an
 * organic shape) at 10^3 cells, the full 64-channel network on the first. */
static void test_sparse_vs_dense_real(void)
{
    const char *names[2] = { "data/meshes/prusa-M3_hex_nut.stl", "data/meshes/npm-bunny.obj" };
    for (int f = 0; f < 2; f++) {
        const char *path = check_shared_path(names[f]);
        CHECKF(path != NULL, "shared mesh %s not found", names[f]);
        if (!path) continue;
        sdc_mesh mesh = { 0 };
        sdc_diag d;
        CHECK(sdc_mesh_read(&mesh, path, &d) == SDC_OK);
        sdc_sdf_transform xf;
        sdc_sdf_domain dom;
        sdc_sdf_options so;
        sdc_sdf_options_default(&so);
        sdc_grid g;
        CHECK(sdc_sdf_normalize(&mesh, 1.0 / 10.0, &xf, &d) == SDC_OK);
        CHECK(sdc_sdf_domain_ndc(&dom, 10) == SDC_OK);
        CHECK(sdc_sdf_from_mesh(&mesh, &xf, &dom, &so, &g, NULL, &d) == SDC_OK);
        uint32_t *cells;
        size_t nc;
        CHECK(sdc_nn_surface_cells(&g, &cells, &nc) == SDC_OK && nc > 0);
        sdc_nn_config cfg;
        sdc_nn_config_ndc(&cfg, f == 0 ? 64 : 16, f == 0 ? SDC_NN_HEAD_SIGMOID : SDC_NN_HEAD_LINEAR);
        compare_sparse_dense(&cfg, &g, cells, nc, 7 + (uint64_t)f, 1e-5, names[f]);
        free(cells);
        sdc_grid_free(&g);
        sdc_mesh_free(&mesh);
    }
}

/* The surface cells are those with corners of both signs. */
static void test_surface_cells(void)
{
    sdc_grid g;
    sdc_grid_init(&g, 12, 11, 10);
    sdc_grid_fill_shape(&g, SDC_SHAPE_TORUS, NULL);
    uint32_t *cells;
    size_t nc, m = 0;
    CHECK(sdc_nn_surface_cells(&g, &cells, &nc) == SDC_OK);
    for (size_t i = 0; i + 1 < g.nx; i++)
        for (size_t j = 0; j + 1 < g.ny; j++)
            for (size_t k = 0; k + 1 < g.nz; k++) {
                int neg = 0;
                for (int c = 0; c < 8; c++)
                    neg += g.values[sdc_grid_index(&g, i + (c >> 2), j + ((c >> 1) & 1), k + (c & 1))] < 0;
                if (neg == 0 || neg == 8) continue;
                CHECK(m < nc && cells[3 * m] == i && cells[3 * m + 1] == j && cells[3 * m + 2] == k);
                m++;
            }
    CHECK(m == nc);
    free(cells);
    sdc_grid_free(&g);
}

/* Forward and backward give identical bytes for 1, 2 and 3 threads. */
static void test_thread_determinism(void)
{
    sdc_grid g;
    sdc_grid_init(&g, 24, 24, 24);
    sdc_grid_fill_shape(&g, SDC_SHAPE_CSG, NULL);
    uint32_t *cells;
    size_t nc;
    CHECK(sdc_nn_surface_cells(&g, &cells, &nc) == SDC_OK);
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, 24, SDC_NN_HEAD_SIGMOID);
    sdc_nn_model m;
    sdc_nn_model_init(&m, &cfg);
    sdc_nn_model_alloc_train(&m);
    sdc_nn_model_init_params(&m, 5);
    float *out[3], *grads[3], *dv[3];
    size_t nv = g.nx * g.ny * g.nz, nout = 0;
    for (int t = 0; t < 3; t++) {
        sdc_nn_plan plan;
        sdc_nn_ws ws;
        CHECK(sdc_nn_plan_build(&plan, 3, g.nx, g.ny, g.nz, cells, nc, 1, t + 1) == SDC_OK);
        CHECK(sdc_nn_ws_init(&ws, &m, &plan, 1) == SDC_OK);
        nout = plan.n[3] * 3;
        out[t] = malloc(nout * sizeof(float));
        dv[t] = calloc(nv, sizeof(float));
        float *dout = malloc(nout * sizeof(float));
        for (size_t i = 0; i < nout; i++) dout[i] = (float)sin((double)i);
        CHECK(sdc_nn_forward(&m, &plan, &ws, &g, 23.0f, out[t], t + 1) == SDC_OK);
        sdc_nn_model_zero_grad(&m);
        CHECK(sdc_nn_backward(&m, &plan, &ws, &g, 23.0f, dout, dv[t], t + 1) == SDC_OK);
        grads[t] = malloc(m.nparams * sizeof(float));
        memcpy(grads[t], m.grads, m.nparams * sizeof(float));
        free(dout);
        sdc_nn_ws_free(&ws);
        sdc_nn_plan_free(&plan);
    }
    for (int t = 1; t < 3; t++) {
        CHECK(memcmp(out[0], out[t], nout * sizeof(float)) == 0);
        CHECK(memcmp(grads[0], grads[t], m.nparams * sizeof(float)) == 0);
        CHECK(memcmp(dv[0], dv[t], nv * sizeof(float)) == 0);
    }
    /* Inference mode gives the same outputs as training mode. */
    sdc_nn_plan plan;
    sdc_nn_ws ws;
    CHECK(sdc_nn_plan_build(&plan, 3, g.nx, g.ny, g.nz, cells, nc, 0, 2) == SDC_OK);
    CHECK(sdc_nn_ws_init(&ws, &m, &plan, 0) == SDC_OK);
    float *o2 = malloc(nout * sizeof(float));
    CHECK(sdc_nn_forward(&m, &plan, &ws, &g, 23.0f, o2, 2) == SDC_OK);
    CHECK(memcmp(o2, out[0], nout * sizeof(float)) == 0);
    /* backward refuses an inference workspace/plan */
    CHECK(sdc_nn_backward(&m, &plan, &ws, &g, 23.0f, o2, NULL, 2) == SDC_ERR_INVALID);
    free(o2);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&plan);
    for (int t = 0; t < 3; t++) { free(out[t]); free(grads[t]); free(dv[t]); }
    free(cells);
    sdc_nn_model_free(&m);
    sdc_grid_free(&g);
}

/* ---- init, Adam, schedule ----------------------------------------------------------------- */

static void test_init_adam(void)
{
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, 64, SDC_NN_HEAD_SIGMOID);
    CHECK(sdc_nn_config_param_count(&cfg) == 231619);
    sdc_nn_model a, b;
    sdc_nn_model_init(&a, &cfg);
    sdc_nn_model_init(&b, &cfg);
    sdc_nn_model_init_params(&a, 1);
    sdc_nn_model_init_params(&b, 1);
    CHECK(memcmp(a.params, b.params, a.nparams * sizeof(float)) == 0);
    /* bounds 1/sqrt(fan_in), mean near 0 */
    for (int l = 0; l < cfg.nlayers; l++) {
        double bound = 1.0 / sqrt((cfg.kernel[l] == 3 ? 27.0 : 1.0) * cfg.channels[l]), mx = 0, mean = 0;
        for (size_t i = a.w_off[l]; i < a.b_off[l]; i++) { mx = fmax(mx, fabs(a.params[i])); mean += a.params[i]; }
        mean /= (double)(a.b_off[l] - a.w_off[l]);
        CHECK(mx <= bound && mx > 0.9 * bound && fabs(mean) < 0.1 * bound);
    }
    sdc_nn_model_init_params(&b, 2);
    CHECK(memcmp(a.params, b.params, a.nparams * sizeof(float)) != 0);
    sdc_nn_model_free(&b);
    /* Adam against a double-precision transcription of torch.optim.Adam. */
    sdc_nn_adam opt;
    sdc_nn_adam_default(&opt);
    opt.weight_decay = 0.01f;
    CHECK(sdc_nn_adam_step(&a, &opt, 1e-3f) == SDC_ERR_INVALID);
    CHECK(sdc_nn_model_alloc_train(&a) == SDC_OK);
    size_t N = 50;
    double p[50], m[50] = { 0 }, v[50] = { 0 };
    for (size_t i = 0; i < N; i++) p[i] = a.params[i];
    for (int t = 1; t <= 5; t++) {
        for (size_t i = 0; i < a.nparams; i++) a.grads[i] = (float)sin(0.1 * (double)i + t);
        CHECK(sdc_nn_adam_step(&a, &opt, 1e-3f) == SDC_OK);
        for (size_t i = 0; i < N; i++) {
            double g = (float)sin(0.1 * (double)i + t) + 0.01 * p[i];
            m[i] = 0.9 * m[i] + 0.1 * g;
            v[i] = 0.999 * v[i] + 0.001 * g * g;
            double mh = m[i] / (1 - pow(0.9, t)), vh = v[i] / (1 - pow(0.999, t));
            p[i] -= 1e-3 * mh / (sqrt(vh) + 1e-8);
        }
    }
    CHECK(a.step == 5);
    double worst = 0;
    for (size_t i = 0; i < N; i++) worst = fmax(worst, fabs(p[i] - a.params[i]));
    CHECKF(worst < 1e-6, "Adam differs by %g", worst);
    CHECK(sdc_nn_lr_step(1e-4f, 0, 100, 0.5f) == 1e-4f);
    CHECK(fabsf(sdc_nn_lr_step(1e-4f, 99, 100, 0.5f) - 1e-4f) < 1e-12f);
    CHECK(fabsf(sdc_nn_lr_step(1e-4f, 100, 100, 0.5f) - 5e-5f) < 1e-12f);
    CHECK(fabsf(sdc_nn_lr_step(1e-4f, 399, 100, 0.5f) - 1.25e-5f) < 1e-12f);
    CHECK(sdc_nn_lr_step(1e-4f, 399, 0, 0.5f) == 1e-4f);
    sdc_nn_model_free(&a);
    /* invalid configs */
    sdc_nn_config_ndc(&cfg, 64, SDC_NN_HEAD_SIGMOID);
    cfg.kernel[2] = 2;
    CHECK(sdc_nn_config_check(&cfg) == SDC_ERR_INVALID);
    CHECK(sdc_nn_model_init(&a, &cfg) == SDC_ERR_INVALID && a.params == NULL);
    sdc_nn_config_ndc(&cfg, 64, SDC_NN_HEAD_SIGMOID);
    cfg.head_scale = NAN;
    CHECK(sdc_nn_config_check(&cfg) == SDC_ERR_INVALID);
}

/* ---- model files ---------------------------------------------------------------------------- */

static void test_model_file(void)
{
    sdc_nn_config cfg;
    random_config(&cfg, 6, SDC_NN_HEAD_SIGMOID);
    sdc_nn_model m, r;
    sdc_nn_model_init(&m, &cfg);
    sdc_nn_model_init_params(&m, 3);
    sdc_membuf buf = { 0 };
    sdc_sink sink = sdc_membuf_sink(&buf);
    sdc_diag d;
    /* without optimiser state */
    CHECK(sdc_nn_model_write_sink(&m, 1, &sink) == SDC_OK); /* no state to write: plain */
    CHECK(sdc_nn_model_read_mem(&r, buf.data, buf.size, &d) == SDC_OK);
    CHECK(r.nparams == m.nparams && memcmp(r.params, m.params, m.nparams * 4) == 0);
    CHECK(memcmp(&r.cfg, &m.cfg, sizeof cfg) == 0 && r.grads == NULL && r.m == NULL);
    sdc_nn_model_free(&r);
    /* with optimiser state */
    sdc_nn_model_alloc_train(&m);
    for (size_t i = 0; i < m.nparams; i++) { m.m[i] = (float)i; m.v[i] = (float)(2 * i); }
    m.step = 77;
    sdc_membuf_free(&buf);
    sink = sdc_membuf_sink(&buf);
    CHECK(sdc_nn_model_write_sink(&m, 1, &sink) == SDC_OK);
    CHECK(sdc_nn_model_read_mem(&r, buf.data, buf.size, &d) == SDC_OK);
    CHECK(r.step == 77 && r.m && memcmp(r.m, m.m, m.nparams * 4) == 0 &&
          memcmp(r.v, m.v, m.nparams * 4) == 0 && r.grads && r.grads[0] == 0.0f);
    sdc_nn_model_free(&r);
    /* every truncation length: a clear error, never a crash */
    int all_clear = 1;
    for (size_t n = 0; n < buf.size; n++) {
        unsigned char *copy = malloc(n ? n : 1);
        memcpy(copy, buf.data, n);
        d.msg[0] = 0;
        sdc_status st = sdc_nn_model_read_mem(&r, copy, n, &d);
        if (st != SDC_ERR_FORMAT || strlen(d.msg) == 0 || r.params != NULL) all_clear = 0;
        free(copy);
    }
    CHECK(all_clear);
    /* trailing garbage */
    unsigned char *big = malloc(buf.size + 1);
    memcpy(big, buf.data, buf.size);
    big[buf.size] = 0;
    CHECK(sdc_nn_model_read_mem(&r, big, buf.size + 1, &d) == SDC_ERR_FORMAT && strstr(d.msg, "trailing"));
    free(big);
    /* random corruption: every flipped byte is detected */
    int detected = 1;
    for (int t = 0; t < 300; t++) {
        unsigned char *copy = malloc(buf.size);
        memcpy(copy, buf.data, buf.size);
        size_t at = t < 100 ? (size_t)t : (size_t)irand(0, (int)buf.size - 1);
        copy[at] ^= (unsigned char)irand(1, 255);
        sdc_status st = sdc_nn_model_read_mem(&r, copy, buf.size, &d);
        if (st == SDC_OK) { detected = 0; sdc_nn_model_free(&r); }
        free(copy);
    }
    CHECK(detected);
    CHECK(sdc_nn_model_read_mem(&r, "SDCNNMOD\2\0\0\0", 12, &d) == SDC_ERR_FORMAT);
    /* file front end: atomic write and read back */
    char dir[] = "/tmp/sdc-nn-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[256];
    snprintf(path, sizeof path, "%s/m.sdcnn", dir);
    CHECK(sdc_nn_model_write(&m, 0, path, &d) == SDC_OK);
    CHECK(sdc_nn_model_read(&r, path, &d) == SDC_OK && r.m == NULL);
    CHECK(memcmp(r.params, m.params, m.nparams * 4) == 0);
    sdc_nn_model_free(&r);
    unlink(path);
    CHECK(sdc_nn_model_read(&r, path, &d) == SDC_ERR_IO);
    rmdir(dir);
    sdc_membuf_free(&buf);
    sdc_nn_model_free(&m);
}

/* A few Adam steps on a tiny problem lower a simple loss: the pieces work together. */
static void test_training_smoke(void)
{
    sdc_grid g;
    sdc_grid_init(&g, 12, 12, 12);
    sdc_grid_fill_shape(&g, SDC_SHAPE_SPHERE, NULL);
    uint32_t *cells;
    size_t nc;
    sdc_nn_surface_cells(&g, &cells, &nc);
    sdc_nn_config cfg;
    sdc_nn_config_ndc(&cfg, 8, SDC_NN_HEAD_SIGMOID);
    sdc_nn_model m;
    sdc_nn_model_init(&m, &cfg);
    sdc_nn_model_alloc_train(&m);
    sdc_nn_model_init_params(&m, 9);
    sdc_nn_plan plan;
    sdc_nn_ws ws;
    sdc_nn_plan_build(&plan, 3, 12, 12, 12, cells, nc, 1, 2);
    sdc_nn_ws_init(&ws, &m, &plan, 1);
    size_t nout = plan.n[3] * 3;
    float *out = malloc(nout * 4), *dout = malloc(nout * 4);
    sdc_nn_adam opt;
    sdc_nn_adam_default(&opt);
    double first = 0, last = 0;
    for (int it = 0; it < 30; it++) {
        sdc_nn_forward(&m, &plan, &ws, &g, 11.0f, out, 2);
        double loss = 0; /* pull every offset to 0.25 */
        for (size_t i = 0; i < nout; i++) {
            double e = out[i] - 0.25;
            loss += e * e;
            dout[i] = (float)(2 * e / (double)nout);
        }
        loss /= (double)nout;
        if (it == 0) first = loss;
        last = loss;
        sdc_nn_model_zero_grad(&m);
        sdc_nn_backward(&m, &plan, &ws, &g, 11.0f, dout, NULL, 2);
        sdc_nn_adam_step(&m, &opt, 1e-2f);
    }
    CHECKF(last < 0.5 * first, "loss %g -> %g", first, last);
    free(out); free(dout); free(cells);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&plan);
    sdc_nn_model_free(&m);
    sdc_grid_free(&g);
}

int main(void)
{
    sdc__pcg32_seed(&rng, 2024, 1);
    RUN(test_gemm_kernels);
    RUN(test_fused_forward);
    RUN(test_plan_brute_force);
    RUN(test_surface_cells);
    RUN(test_fd_ref_conv);
    RUN(test_fd_ref_network);
    RUN(test_sparse_vs_dense_random);
    RUN(test_sparse_vs_dense_shapes);
    RUN(test_sparse_vs_dense_real);
    RUN(test_thread_determinism);
    RUN(test_init_adam);
    RUN(test_model_file);
    RUN(test_training_smoke);
    return check_report();
}
