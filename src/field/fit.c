/* Fitting a neural field to one mesh (sdc_field_fit): the sample pool, its exact targets, and
 * Adam on minibatches of the clamped L1 loss.
 *
 * Legend: N pool samples (positions [N][3] float, encodings [N][E], targets [N]); B samples per
 * step; P parameters. The pool is drawn once, sequentially from seeded streams, and encoded
 * once (the sines dominate a step otherwise). Each step takes the next B pool rows of a seeded
 * permutation (reshuffled when used up) and splits them into fixed chunks of CH samples; one
 * thread runs a chunk's forward and backward into the chunk's own gradient block, and the
 * blocks are summed in chunk order, so the step is bitwise independent of the thread count
 * (and costs one parallel region, not one per op). Then one Adam step over the flat blocks. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/field.h"
#include "sdc/metrics.h"
#include "core/diag.h"
#include "field/field_internal.h"
#include "core/adam.h"
#include "core/rng.h"

#define TWO_PI 6.283185307179586476925286766559
#define WINDOW 100 /* steps averaged by loss_first / loss_last */
#define CH 512     /* samples per chunk of a step */

void sdc_field_options_default(sdc_field_options *opt)
{
    if (!opt) return;
    memset(opt, 0, sizeof *opt);
    sdc_field_config_default(&opt->cfg);
    opt->iters = 2000;
    opt->stop_at = 0;
    opt->batch = 4096;
    opt->samples = 262144;
    opt->lr = 2e-3f;
    opt->clamp = 0.1f;
    opt->sigma[0] = 0.002;
    opt->sigma[1] = 0.01;
    opt->sigma[2] = 0.05;
    opt->uniform = 0.2;
    opt->seed = 1;
    opt->threads = 1;
    opt->sign = SDC_SDF_SIGN_AUTO;
    opt->report_every = 100;
}

static double unit(sdc__pcg32 *r) /* [0, 1), 53 bits */
{
    uint64_t hi = sdc__pcg32_next(r), lo = sdc__pcg32_next(r);
    return (double)((hi << 21) ^ (lo >> 11)) * (1.0 / 9007199254740992.0);
}

/* Box-Muller, one normal per call (the second is dropped to keep one draw per coordinate). */
static double normal(sdc__pcg32 *r)
{
    double u1 = 1.0 - unit(r), u2 = unit(r); /* u1 in (0, 1] */
    return sqrt(-2.0 * log(u1)) * cos(TWO_PI * u2);
}

/* The pool: positions (float, so the targets are those of the points the network sees). */
static sdc_status draw_pool(const sdc_mesh *m, const sdc_sdf_transform *xf,
                            const sdc_sdf_domain *dom, const sdc_field_options *o, size_t N,
                            size_t nuni, float *pos, sdc_diag *diag)
{
    size_t nnear = N - nuni;
    int ns = 0;
    for (int k = 0; k < 3; k++) ns += o->sigma[k] > 0;
    if (nnear > 0) {
        double *sp = malloc(nnear * 3 * sizeof *sp);
        if (!sp) return SDC_ERR_NOMEM;
        sdc_status st = sdc_surface_sample(m, nnear, o->seed, 0x6669656c64ull, xf->scale,
                                           xf->translate, o->threads, sp, NULL, NULL);
        if (st) {
            free(sp);
            return sdc__fail(diag, st, 0, -1, "cannot sample the mesh's surface: %s",
                             st == SDC_ERR_INVALID ? "a vertex index is out of range, or no triangle has an area"
                             : st == SDC_ERR_NUMERIC ? "a vertex is not finite" : sdc_status_str(st));
        }
        sdc__pcg32 r;
        sdc__pcg32_seed(&r, o->seed, 1);
        /* near sample q uses the scale of its share: the non-zero sigmas in order, evenly */
        for (size_t q = 0; q < nnear; q++) {
            int which = (int)((q * (size_t)ns) / nnear), k = -1;
            for (int t = 0, c = 0; t < 3; t++)
                if (o->sigma[t] > 0 && c++ == which) k = t;
            double s = o->sigma[k];
            for (int a = 0; a < 3; a++) pos[3 * q + a] = (float)(sp[3 * q + a] + s * normal(&r));
        }
        free(sp);
    }
    sdc__pcg32 r;
    sdc__pcg32_seed(&r, o->seed, 2);
    for (size_t q = nnear; q < N; q++)
        for (int a = 0; a < 3; a++)
            pos[3 * q + a] = (float)(dom->lo[a] + (dom->hi[a] - dom->lo[a]) * unit(&r));
    return SDC_OK;
}

/* Fisher-Yates with a PCG32 stream: perm becomes a fresh permutation of 0..N-1. */
static void shuffle(uint32_t *perm, size_t N, sdc__pcg32 *r)
{
    for (size_t i = 0; i < N; i++) perm[i] = (uint32_t)i;
    for (size_t i = N - 1; i > 0; i--) {
        size_t j = (size_t)(unit(r) * (double)(i + 1));
        if (j > i) j = i;
        uint32_t t = perm[i];
        perm[i] = perm[j];
        perm[j] = t;
    }
}

/* The options' and domain's contract; *ns = the near-surface sigmas in use. */
static sdc_status check_options(const sdc_field_options *o, const sdc_sdf_domain *dom,
                                int *ns_out, sdc_diag *diag)
{
    if (sdc_field_config_check(&o->cfg))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "bad field architecture (bands 0..%d, width 1..%d, depth 1..%d)",
                         SDC_FIELD_MAX_BANDS, SDC_FIELD_MAX_WIDTH, SDC_FIELD_MAX_DEPTH);
    if (o->iters < 1 || o->stop_at < 0 || o->batch < 1 || o->samples < 1 ||
        o->samples > ((size_t)1 << 28) || !(o->lr > 0) || !isfinite(o->lr) || !isfinite(o->clamp) ||
        !(o->uniform >= 0 && o->uniform <= 1))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "bad fit options (iters, batch, samples <= 2^28, lr > 0, uniform in [0, 1])");
    int ns = 0;
    for (int k = 0; k < 3; k++) {
        if (!(o->sigma[k] >= 0) || !isfinite(o->sigma[k]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "near-surface sigma %d is not >= 0", k);
        ns += o->sigma[k] > 0;
    }
    if (ns == 0 && o->uniform < 1)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no near-surface sigma, but uniform < 1");
    *ns_out = ns;
    for (int a = 0; a < 3; a++)
        if (!isfinite(dom->lo[a]) || !isfinite(dom->hi[a]) || !(dom->hi[a] > dom->lo[a]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the box of axis %d is empty or not finite", a);
    return SDC_OK;
}

/* Stage 1 of a fit: the pool of N samples (nuni uniform in the box, the rest near the
 * surface) into pos, and their exact signed distances (sdc_sdf_points, in double in pd/td)
 * into target. */
static sdc_status pool_targets(const sdc_mesh *m, const sdc_sdf_transform *xf,
                               const sdc_sdf_domain *dom, const sdc_field_options *o, size_t N,
                               size_t nuni, int threads, float *pos, double *pd, double *td,
                               float *target, sdc_sdf_stats *stats, sdc_diag *diag)
{
    sdc_status st = draw_pool(m, xf, dom, o, N, nuni, pos, diag);
    if (st) return st;
    for (size_t k = 0; k < 3 * N; k++) pd[k] = pos[k];
    sdc_sdf_options so;
    sdc_sdf_options_default(&so);
    so.threads = threads;
    so.sign = o->sign;
    st = sdc_sdf_points(m, xf, pd, N, &so, td, stats, diag);
    if (st) return st;
    for (size_t q = 0; q < N; q++) target[q] = (float)td[q];
    return SDC_OK;
}

/* One step's gradient: the batch (idx, B samples of the pool) in nch fixed chunks of CH, each
 * on one thread with its workspace; part[c] = chunk c's parameter gradient of the batch mean,
 * closs[c] = its loss terms (chunk mean * n). The caller adds them in chunk order, so the
 * result does not depend on the thread count. bt and dpred are [B] scratch. */
static void batch_gradient(sdc_field *f, sdc__field_ws *ws, const float *enc,
                           const float *target, const uint32_t *idx, size_t B, size_t nch,
                           float clamp, int threads, float *bt, float *dpred, float *part,
                           double *closs)
{
    const int E = f->dims[0];
    const size_t P = f->nparams;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
    for (long long c = 0; c < (long long)nch; c++) {
        size_t s0 = (size_t)c * CH, n = B - s0 < CH ? B - s0 : CH;
        sdc__field_ws *w = &ws[c];
        float *ct = bt + s0, *cd = dpred + s0, *cg = part + (size_t)c * P;
        for (size_t s = 0; s < n; s++) {
            size_t q = idx[s0 + s];
            memcpy(w->enc + s * (size_t)E, enc + q * (size_t)E, (size_t)E * sizeof(float));
            ct[s] = target[q];
        }
        sdc__field_forward(f, w, n, 1);
        const float *pred = w->act[f->nlayers - 1];
        /* chunk mean * n / B: the chunks' terms of the batch mean */
        closs[c] = sdc_field_loss_forward(pred, ct, n, clamp) * (double)n;
        memset(cd, 0, n * sizeof *cd);
        sdc_field_loss_backward(cd, pred, ct, n, clamp, (float)n / (float)B);
        memset(cg, 0, P * sizeof *cg);
        sdc__field_backward(f, w, cd, cg, n, 1);
    }
}

/* The fit's buffers (sdc_field_fit allocates and frees them). */
typedef struct fit_buffers {
    sdc__field_ws *ws;
    const float *enc, *target;
    uint32_t *perm;
    float *bt, *dpred, *part;
    double *closs;
    float *grads, *am, *av;
} fit_buffers;

/* Stage 2 of the fit: `steps` Adam steps on minibatches of B of the N pool samples (reshuffled
 * each pass), the cosine schedule, the loss reports and the first/last-window means in *S. */
static sdc_status adam_loop(sdc_field *f, const sdc_field_options *o, const fit_buffers *B_,
                            size_t N, size_t B, size_t nch, int steps, int threads,
                            sdc_field_stats *S, sdc_diag *diag)
{
    const size_t P = f->nparams;
    sdc_field_init_params(f, o->seed);
    sdc__pcg32 rs;
    sdc__pcg32_seed(&rs, o->seed, 3);
    shuffle(B_->perm, N, &rs);
    size_t cursor = 0;
    const int every = o->report_every > 0 ? o->report_every : 100;
    double rep_sum = 0, first_sum = 0, last_sum = 0;
    double *last = malloc(WINDOW * sizeof *last);
    if (!last) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    int rep_n = 0;
    float lr = o->lr;
    for (int t = 0; t < steps; t++) {
        if (cursor + B > N) {
            shuffle(B_->perm, N, &rs);
            cursor = 0;
        }
        const uint32_t *idx = B_->perm + cursor;
        cursor += B;
        batch_gradient(f, B_->ws, B_->enc, B_->target, idx, B, nch, o->clamp, threads, B_->bt,
                       B_->dpred, B_->part, B_->closs);
        double loss = 0;
        for (size_t c = 0; c < nch; c++) loss += B_->closs[c];
        loss /= (double)B;
        if (!isfinite(loss)) {
            free(last);
            return sdc__fail(diag, SDC_ERR_NUMERIC, 0, -1, "the loss is not finite at step %d", t);
        }
        memcpy(B_->grads, B_->part, P * sizeof *B_->grads);
        for (size_t c = 1; c < nch; c++) {
            const float *cg = B_->part + c * P;
            for (size_t k = 0; k < P; k++) B_->grads[k] += cg[k];
        }
        /* cosine schedule from lr to lr / 20 over iters (not over the early-stopped steps) */
        double c = 0.5 * (1.0 + cos(3.14159265358979323846 * (double)t / (double)o->iters));
        lr = (float)(o->lr * (0.05 + 0.95 * c));
        /* Adam (core/adam.h, the network's and refinement's step), t 0-based here */
        sdc__adam_update(f->params, B_->grads, B_->am, B_->av, P, (long long)t + 1, lr, 0.9f, 0.999f, 1e-8f,
                         0.0f);
        if (t < WINDOW) first_sum += loss;
        last[t % WINDOW] = loss;
        rep_sum += loss;
        rep_n++;
        if (o->report && (rep_n == every || t == steps - 1)) {
            o->report(o->report_ctx, t + 1, rep_sum / rep_n);
            rep_sum = 0;
            rep_n = 0;
        }
    }
    int nw = steps < WINDOW ? steps : WINDOW;
    for (int k = 0; k < nw; k++) last_sum += last[k];
    free(last);
    S->steps = steps;
    S->loss_first = first_sum / nw;
    S->loss_last = last_sum / nw;
    S->lr_last = lr;
    return SDC_OK;
}

sdc_status sdc_field_fit(sdc_field *f, const sdc_mesh *m, const sdc_sdf_transform *xf,
                         const sdc_sdf_domain *dom, const sdc_field_options *opt,
                         sdc_field_stats *stats, sdc_diag *diag)
{
    if (!f) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no field");
    memset(f, 0, sizeof *f);
    if (!m || !dom || !opt) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no mesh, domain or options");
    if (m->nt == 0 || !m->tris || !m->verts)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the mesh has no triangles");
    const sdc_field_options *o = opt;
    int ns = 0;
    sdc_status st = check_options(o, dom, &ns, diag);
    if (st) return st;
    sdc_sdf_transform id = { 1, { 0, 0, 0 } };
    if (!xf) xf = &id;
    if (!isfinite(xf->scale) || !(xf->scale > 0))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the transform is not finite with a positive scale");

    const int threads = o->threads > 0 ? o->threads : 1;
    const size_t N = o->samples;
    size_t nuni = (size_t)floor(o->uniform * (double)N + 0.5);
    if (ns == 0) nuni = N;
    const size_t B = (size_t)o->batch < N ? (size_t)o->batch : N;
    const int steps = (o->stop_at > 0 && o->stop_at < o->iters) ? o->stop_at : o->iters;

    float *pos = NULL, *enc = NULL, *target = NULL, *bt = NULL, *dpred = NULL;
    float *grads = NULL, *part = NULL, *am = NULL, *av = NULL;
    double *closs = NULL;
    double *pd = NULL, *td = NULL;
    uint32_t *perm = NULL;
    const size_t nch = (B + CH - 1) / CH;
    sdc__field_ws *ws = NULL;
    sdc_field_stats S;
    memset(&S, 0, sizeof S);

    st = sdc_field_init(f, &o->cfg);
    if (st) return sdc__fail(diag, st, 0, -1, "cannot allocate the field: %s", sdc_status_str(st));
    const int E = f->dims[0];
    size_t P = f->nparams;
    pos = malloc(N * 3 * sizeof *pos);
    pd = malloc(N * 3 * sizeof *pd);
    td = malloc(N * sizeof *td);
    target = malloc(N * sizeof *target);
    enc = malloc(N * (size_t)E * sizeof *enc);
    perm = malloc(N * sizeof *perm);
    bt = malloc(B * sizeof *bt);
    dpred = malloc(B * sizeof *dpred);
    grads = calloc(P, sizeof *grads);
    part = calloc(P * nch, sizeof *part);
    closs = calloc(nch, sizeof *closs);
    am = calloc(P, sizeof *am);
    av = calloc(P, sizeof *av);
    ws = calloc(nch, sizeof *ws);
    if (!pos || !pd || !td || !target || !enc || !perm || !bt || !dpred || !grads || !part ||
        !closs || !am || !av || !ws) {
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for a pool of %zu samples", N);
        goto fail;
    }
    for (size_t c = 0; c < nch; c++) {
        st = sdc__field_ws_init(&ws[c], f, CH, 1);
        if (st) {
            st = sdc__fail(diag, st, 0, -1, "out of memory for a batch of %zu samples", B);
            goto fail;
        }
    }

    /* 1. the pool and its exact targets */
    st = pool_targets(m, xf, dom, o, N, nuni, threads, pos, pd, td, target, &S.targets, diag);
    if (st) goto fail;
    free(pd);
    free(td);
    pd = NULL;
    td = NULL;
    sdc_field_encode_forward(enc, pos, N, o->cfg.bands, threads);
    S.samples = N;
    S.uniform = nuni;

    /* 2. Adam on minibatches */
    fit_buffers fb = { ws, enc, target, perm, bt, dpred, part, closs, grads, am, av };
    st = adam_loop(f, o, &fb, N, B, nch, steps, threads, &S, diag);
    if (st) goto fail;
    if (stats) *stats = S;
    st = SDC_OK;
    goto done;
fail:
    sdc_field_free(f);
done:
    if (ws)
        for (size_t c = 0; c < nch; c++) sdc__field_ws_free(&ws[c]);
    free(ws);
    free(part);
    free(closs);
    free(pos);
    free(pd);
    free(td);
    free(target);
    free(enc);
    free(perm);
    free(bt);
    free(dpred);
    free(grads);
    free(am);
    free(av);
    return st;
}
