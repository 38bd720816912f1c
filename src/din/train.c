/* Training the DIN as an auto-decoder (sdc_din_trainer): Adam over the decoder's parameters and
 * the codes of the training shapes, L_SDF (clamped, hard-sample weighted) plus the code prior,
 * with the curriculum stages and step-halved learning rates of the options.
 *
 * Legend: S shapes, L latent size, P decoder parameters, k shapes per step, K points per shape,
 * B = k K points per step, processed in micro-batches of M points. Every random draw comes from
 * a PCG32 stream named by the seed and (epoch) or (epoch, batch), so an epoch is a function of
 * the state at its start: resuming from a checkpoint repeats an uninterrupted run. The
 * micro-batches run one after another, each accumulating into the same gradient blocks (the
 * ops' sums are fixed-order), so a step does not depend on the thread count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "sdc/nn.h"
#include "core/adam.h"
#include "core/diag.h"
#include "din/din_internal.h"

void sdc_din_train_options_default(sdc_din_train_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    sdc_din_config_default(&o->cfg);
    o->epochs = 200;
    o->shapes_per_batch = 8;
    o->points_per_shape = 2048;
    o->micro_batch = 4096;
    o->lr_net = 5e-4f;
    o->lr_code = 1e-3f;
    o->lr_halve_every = 0;
    o->code_reg = 1e-4f;
    o->code_std = 0;
    o->nstages = 1;
    o->stage[0].epoch = 0;
    o->stage[0].delta = 0.05f;
    o->stage[0].eps = 0.0f;
    o->seed = 1;
    o->threads = 1;
    o->reg = SDC_DIN_REG_NONE;
    o->reg_from = 0;
    o->reg_weight = 1.0f;
    o->reg_shapes = 1;
    o->reg_res = 32;
    o->reg_band = 1.5;
    o->reg_points = 512;
    o->reg_fd = 1e-3f;
    o->reg_sampling = SDC_DIN_SDR_GRID;
    o->reg_sigma = 0.5f;
    o->reg_mesher = NULL;
}

void sdc_din_curriculum_csdf(sdc_din_train_options *o)
{
    if (!o) return;
    static const float delta[5] = { 0.05f, 0.0125f, 0.005f, 0.00125f, 0.00125f };
    static const float eps[5] = { 0.0f, 0.0f, 0.1f, 0.2f, 0.5f };
    int E = o->epochs > 0 ? o->epochs : 1, n = 0;
    for (int k = 0; k < 5; k++) {
        int e = (int)(((long long)E * k) / 5);
        if (n > 0 && e <= o->stage[n - 1].epoch) continue; /* too few epochs for 5 stages */
        o->stage[n].epoch = e;
        o->stage[n].delta = delta[k];
        o->stage[n].eps = eps[k];
        n++;
    }
    o->nstages = n;
}

sdc_status sdc_din_train_options_check(const sdc_din_train_options *o, sdc_diag *diag)
{
    if (!o) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no options given");
    if (sdc_din_config_check(&o->cfg))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "bad architecture (latent 0..%d, width 1..%d, depth 2..%d, skip 0..depth)",
                         SDC_DIN_MAX_LATENT, SDC_DIN_MAX_WIDTH, SDC_DIN_MAX_DEPTH);
    if (o->epochs < 1 || o->shapes_per_batch < 1 || o->points_per_shape < 1 ||
        o->micro_batch < 1 || (long long)o->shapes_per_batch * o->points_per_shape > (1LL << 30))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "epochs, shapes per batch, points per shape and the micro-batch must be >= 1");
    if (!(o->lr_net > 0) || !isfinite(o->lr_net) || !(o->lr_code >= 0) || !isfinite(o->lr_code) ||
        o->lr_halve_every < 0 || !(o->code_reg >= 0) || !isfinite(o->code_reg) ||
        !isfinite(o->code_std))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "bad rates (lr_net > 0, lr_code >= 0, code_reg >= 0, lr_halve_every >= 0)");
    if (o->nstages < 1 || o->nstages > SDC_DIN_MAX_STAGES || o->stage[0].epoch != 0)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "1..%d curriculum stages, the first at epoch 0",
                         SDC_DIN_MAX_STAGES);
    for (int k = 0; k < o->nstages; k++)
        if ((k > 0 && o->stage[k].epoch <= o->stage[k - 1].epoch) || !isfinite(o->stage[k].delta) ||
            !(o->stage[k].eps >= 0) || !(o->stage[k].eps <= 1))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "curriculum stage %d: epochs must increase, eps in [0, 1]", k);
    if (o->reg != SDC_DIN_REG_NONE) {
        if (o->reg != SDC_DIN_REG_EIKONAL && o->reg != SDC_DIN_REG_MESH)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "unknown regulariser %d", o->reg);
        if (o->reg_from < 0 || o->reg_from > o->epochs || !(o->reg_weight > 0) ||
            !isfinite(o->reg_weight) || o->reg_shapes < 1)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "regulariser: first epoch in 0..epochs, weight > 0, >= 1 shape");
        if (o->reg == SDC_DIN_REG_EIKONAL &&
            (o->reg_points < 1 || o->reg_points > (1 << 24) || !(o->reg_fd > 0) ||
             !(o->reg_fd < 0.1f) || (size_t)o->micro_batch < 6))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "Eikonal: 1..2^24 points, step in (0, 0.1), micro-batch >= 6");
        if (o->reg == SDC_DIN_REG_MESH &&
            (!o->reg_mesher || !o->reg_mesher->params || o->reg_res < 4 || o->reg_res > 256 ||
             !(o->reg_band > 0) || !isfinite(o->reg_band)))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "mesh regulariser: a mesher model, 4..256 cells, band > 0");
        if (o->reg == SDC_DIN_REG_MESH &&
            ((o->reg_sampling != SDC_DIN_SDR_GRID && o->reg_sampling != SDC_DIN_SDR_SURFACE &&
              o->reg_sampling != SDC_DIN_SDR_NEAR) ||
             (o->reg_sampling != SDC_DIN_SDR_GRID &&
              (o->reg_points < 1 || o->reg_points > (1 << 24) || !(o->reg_sigma >= 0) ||
               !(o->reg_sigma <= 100)))))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                             "mesh regulariser: sampling grid, surface or near; 1..2^24 points, "
                             "sigma in [0, 100] cells");
    }
    return SDC_OK;
}

void sdc_din_trainer_free(sdc_din_trainer *t)
{
    if (!t) return;
    sdc_din_free(&t->m);
    free(t->gp);
    free(t->mp);
    free(t->vp);
    free(t->gc);
    free(t->mc);
    free(t->vc);
    sdc_din_ws_free(t->ws);
    free(t->pts);
    free(t->tgt);
    free(t->pred);
    free(t->dpred);
    free(t->shp);
    free(t->order);
    free(t->rpts);
    free(t->rpred);
    free(t->rdout);
    free(t->rshp);
    free(t);
}

sdc_status sdc_din_trainer_create(sdc_din_trainer **out, const sdc_din_train_options *o,
                                  const sdc_din_samples *shapes, size_t nshapes,
                                  sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no trainer given");
    *out = NULL;
    sdc_status st = sdc_din_train_options_check(o, diag);
    if (st) return st;
    if (!shapes || nshapes == 0 || nshapes > SDC_DIN_MAX_SHAPES)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no shapes to train on (or more than %u)",
                         (unsigned)SDC_DIN_MAX_SHAPES);
    if (o->cfg.latent == 0 && nshapes > 1)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "latent size 0 fits one shape only");
    for (size_t j = 0; j < nshapes; j++)
        if (shapes[j].n == 0 || !shapes[j].pts || !shapes[j].sdf)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "shape %zu has no samples", j);
    sdc_din_trainer *t = calloc(1, sizeof *t);
    if (!t) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    t->o = *o;
    t->shapes = shapes;
    t->S = nshapes;
    st = sdc_din_init(&t->m, &o->cfg, nshapes);
    if (st) {
        free(t);
        return sdc__fail(diag, st, 0, -1, "cannot allocate the model: %s", sdc_status_str(st));
    }
    sdc_din_init_params(&t->m, o->seed, o->code_std);
    size_t P = t->m.nparams, NC = nshapes * (size_t)o->cfg.latent;
    size_t k = (size_t)o->shapes_per_batch < nshapes ? (size_t)o->shapes_per_batch : nshapes;
    t->B = k * (size_t)o->points_per_shape;
    size_t M = (size_t)o->micro_batch < t->B ? (size_t)o->micro_batch : t->B;
    t->gp = calloc(P, sizeof(float));
    t->mp = calloc(P, sizeof(float));
    t->vp = calloc(P, sizeof(float));
    t->gc = calloc(NC ? NC : 1, sizeof(float));
    t->mc = calloc(NC ? NC : 1, sizeof(float));
    t->vc = calloc(NC ? NC : 1, sizeof(float));
    t->pts = malloc(t->B * 3 * sizeof(float));
    t->tgt = malloc(t->B * sizeof(float));
    t->pred = malloc(t->B * sizeof(float));
    t->dpred = malloc(t->B * sizeof(float));
    t->shp = malloc(t->B * sizeof(uint32_t));
    t->order = malloc(nshapes * sizeof(uint32_t));
    int rok = 1;
    if (o->reg != SDC_DIN_REG_NONE) {
        t->rpts = malloc(M * 3 * sizeof(float));
        t->rpred = malloc(M * sizeof(float));
        t->rdout = malloc(M * sizeof(float));
        t->rshp = malloc(M * sizeof(uint32_t));
        rok = t->rpts && t->rpred && t->rdout && t->rshp;
    }
    st = (rok && t->gp && t->mp && t->vp && t->gc && t->mc && t->vc && t->pts && t->tgt && t->pred &&
          t->dpred && t->shp && t->order)
             ? sdc_din_ws_create(&t->ws, &t->m, M, 1)
             : SDC_ERR_NOMEM;
    if (st) {
        size_t B = t->B;
        sdc_din_trainer_free(t);
        return sdc__fail(diag, st, 0, -1, "cannot allocate a batch of %zu points: %s", B,
                         sdc_status_str(st));
    }
    *out = t;
    return SDC_OK;
}

int sdc_din_trainer_epochs_done(const sdc_din_trainer *t) { return t ? t->epoch : 0; }

const sdc_din_model *sdc_din_trainer_model(const sdc_din_trainer *t) { return t ? &t->m : NULL; }

/* K draws of shape j into the batch at offset w: half inside, half outside when it has both
 * (DeepSDF's balanced subsample), each index uniform in its group. */
static void draw_points(sdc_din_trainer *t, uint32_t j, size_t w, sdc__pcg32 *r)
{
    size_t K = (size_t)t->o.points_per_shape;
    sdc__din_draw_balanced(&t->shapes[j], K, r, t->pts + 3 * w, t->tgt + w);
    for (size_t q = 0; q < K; q++) t->shp[w + q] = j;
}

static const sdc_din_stage *stage_of(const sdc_din_train_options *o, int epoch)
{
    int k = 0;
    while (k + 1 < o->nstages && o->stage[k + 1].epoch <= epoch) k++;
    return &o->stage[k];
}

sdc_status sdc_din_trainer_epoch(sdc_din_trainer *t, sdc_din_epoch_stats *out)
{
    if (!t) return SDC_ERR_INVALID;
    const sdc_din_train_options *o = &t->o;
    if (t->epoch >= o->epochs) return SDC_ERR_RANGE;
    const int L = o->cfg.latent, threads = o->threads > 0 ? o->threads : 1;
    const size_t S = t->S, P = t->m.nparams, NC = S * (size_t)L, M = t->ws->cap;
    const sdc_din_stage *sg = stage_of(o, t->epoch);
    double f = o->lr_halve_every > 0 ? ldexp(1.0, -(t->epoch / o->lr_halve_every)) : 1.0;
    float lr_net = (float)(o->lr_net * f), lr_code = (float)(o->lr_code * f);

    /* this epoch's shape order: Fisher-Yates on its own stream */
    sdc__pcg32 r;
    sdc__pcg32_seed(&r, o->seed, 0x100000000ull + (uint64_t)t->epoch);
    for (size_t j = 0; j < S; j++) t->order[j] = (uint32_t)j;
    for (size_t j = S; j > 1; j--) {
        size_t i = (size_t)(sdc__din_unit(&r) * (double)j);
        if (i >= j) i = j - 1;
        uint32_t tmp = t->order[j - 1];
        t->order[j - 1] = t->order[i];
        t->order[i] = tmp;
    }
    size_t kmax = (size_t)o->shapes_per_batch, nb = (S + kmax - 1) / kmax;
    double sum = 0, sum_sdf = 0, sum_reg = 0;
    for (size_t b = 0; b < nb; b++) {
        size_t j0 = b * kmax, k = S - j0 < kmax ? S - j0 : kmax;
        size_t n = k * (size_t)o->points_per_shape;
        sdc__pcg32 rb;
        sdc__pcg32_seed(&rb, o->seed, ((uint64_t)(t->epoch + 1) << 32) | (uint64_t)b);
        for (size_t q = 0; q < k; q++)
            draw_points(t, t->order[j0 + q], q * (size_t)o->points_per_shape, &rb);
        memset(t->gp, 0, P * sizeof(float));
        if (NC) memset(t->gc, 0, NC * sizeof(float));
        double lsdf = 0;
        for (size_t s0 = 0; s0 < n; s0 += M) {
            size_t mb = n - s0 < M ? n - s0 : M;
            float *pred = t->pred + s0, *dp = t->dpred + s0;
            sdc_status st = sdc_din_forward(&t->m, t->ws, t->m.codes, t->shp + s0,
                                            t->pts + 3 * s0, mb, pred, threads);
            if (st) return st;
            /* the micro-batch's share of the step's mean */
            lsdf += sdc_din_sdf_loss_forward(pred, t->tgt + s0, mb, sg->delta, sg->eps) *
                    (double)mb / (double)n;
            memset(dp, 0, mb * sizeof(float));
            sdc_din_sdf_loss_backward(dp, pred, t->tgt + s0, mb, sg->delta, sg->eps,
                                      (float)((double)mb / (double)n));
            st = sdc_din_backward(&t->m, t->ws, dp, t->gp, L > 0 ? t->gc : NULL, NULL, mb,
                                  threads);
            if (st) return st;
        }
        /* the prior over the step's shapes: lambda * mean_j ||z_j||^2 */
        double lprior = 0;
        for (size_t q = 0; q < k && L > 0; q++) {
            size_t j = t->order[j0 + q];
            lprior += sdc_din_prior_forward(t->m.codes + j * (size_t)L, 1, L, o->code_reg) / (double)k;
            sdc_din_prior_backward(t->gc + j * (size_t)L, t->m.codes + j * (size_t)L, 1, L,
                                   o->code_reg, (float)(1.0 / (double)k));
        }
        /* the regulariser over the step's first reg_shapes shapes */
        double lreg = 0;
        if (o->reg != SDC_DIN_REG_NONE && t->epoch >= o->reg_from) {
            size_t kr = (size_t)o->reg_shapes < k ? (size_t)o->reg_shapes : k;
            float sc = (float)((double)o->reg_weight / (double)kr);
            for (size_t q = 0; q < kr; q++) {
                uint32_t j = t->order[j0 + q];
                double term = 0;
                sdc_status st;
                if (o->reg == SDC_DIN_REG_EIKONAL) {
                    /* every (K / n)-th of the shape's drawn points: inside and outside */
                    size_t Kp = (size_t)o->points_per_shape;
                    size_t nr = (size_t)o->reg_points < Kp ? (size_t)o->reg_points : Kp;
                    st = sdc__din_reg_eikonal(t, j, t->pts + 3 * q * Kp, nr, Kp / nr, sc, &term);
                } else {
                    st = sdc__din_reg_mesh(t, j, sc, &term);
                }
                if (st) return st;
                lreg += term / (double)kr;
            }
            sum_reg += lreg;
        }
        double loss = lsdf + lprior + (double)o->reg_weight * lreg;
        if (!isfinite(loss)) return SDC_ERR_NUMERIC;
        t->step++;
        sdc__adam_update(t->m.params, t->gp, t->mp, t->vp, P, t->step, lr_net, 0.9f, 0.999f,
                         1e-8f, 0.0f);
        if (NC && lr_code > 0)
            sdc__adam_update(t->m.codes, t->gc, t->mc, t->vc, NC, t->step, lr_code, 0.9f, 0.999f,
                             1e-8f, 0.0f);
        sum += loss;
        sum_sdf += lsdf;
    }
    if (out) {
        out->epoch = t->epoch;
        out->step = t->step;
        out->loss = sum / (double)nb;
        out->sdf_loss = sum_sdf / (double)nb;
        out->reg_loss = sum_reg / (double)nb;
        out->lr_net = lr_net;
        out->lr_code = lr_code;
        out->delta = sg->delta;
        out->eps = sg->eps;
    }
    t->epoch++;
    return SDC_OK;
}
