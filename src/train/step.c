/* One training step (train/session.h): augmentation, noise, crop, connectivity, the network,
 * the loss (self-supervised, or NDC's masked MSE in supervised mode), backward (one item's
 * gradient, sdc__train_item_grad) and Adam (sdc__train_step; batches: train.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "train/session.h"
#include "sdc/sdcmesh.h"
#include "sdc/ndc.h"

static uint32_t rng_below(sdc__pcg32 *r, uint32_t n)
{
    return (uint32_t)(((uint64_t)sdc__pcg32_next(r) * n) >> 32);
}

static double mean_spacing(const sdc_grid *g)
{
    return (g->spacing[0] + g->spacing[1] + g->spacing[2]) / 3.0;
}

/* The step's noise std in cells, from bits of its noise key (no extra draws, so a run with
 * the default fixed level draws exactly what it always did): clean with probability
 * noise_clean (the low 24 bits), else noise_std, times u in [0,1) (the high 32 bits) when
 * noise_uniform. */
static double step_noise_std(const sdc_train_config *c, uint64_t key)
{
    if (c->noise_clean > 0.0 && (double)(key & 0xffffffu) * 0x1p-24 < c->noise_clean) return 0.0;
    if (c->noise_uniform) return c->noise_std * (double)(key >> 32) * 0x1p-32;
    return c->noise_std;
}

/* Step 3, the crop window: the bounding box of the input's surface cells sc (nc of them), cut
 * to at most `crop` cells per axis at a position drawn from crop_u; lo..hi are its nodes, and
 * olo..ohi the nodes the network sees (K more real nodes per side where the grid has them). */
static void crop_window(const session *S, const sdc_grid *input, const uint32_t *sc, size_t nc,
                        const uint32_t crop_u[3], size_t lo[3], size_t hi[3], size_t olo[3],
                        size_t ohi[3])
{
    const size_t n[3] = { input->nx, input->ny, input->nz };
    for (int a = 0; a < 3; a++) lo[a] = (size_t)-1, hi[a] = 0;
    for (size_t c = 0; c < nc; c++)
        for (int a = 0; a < 3; a++) {
            if (sc[3 * c + a] < lo[a]) lo[a] = sc[3 * c + a];
            if (sc[3 * c + a] > hi[a]) hi[a] = sc[3 * c + a];
        }
    for (int a = 0; a < 3; a++) {
        size_t ext = hi[a] - lo[a] + 1, C = (size_t)S->cfg.crop;
        if (ext > C) {
            lo[a] += (size_t)(((uint64_t)crop_u[a] * (ext - C + 1)) >> 32);
            hi[a] = lo[a] + C - 1;
        }
        hi[a] += 1; /* cells lo..hi span nodes lo..hi+1 */
        olo[a] = lo[a] >= (size_t)S->K ? lo[a] - (size_t)S->K : 0;
        ohi[a] = hi[a] + (size_t)S->K <= n[a] - 1 ? hi[a] + (size_t)S->K : n[a] - 1;
    }
}

/* Step 5', the gate: *gw (malloc'ed, ncells) = the network's weight per cell on the noisy
 * input ig, as `sdc mesh` computes it, and verts blended with the classical vertices by it;
 * base is [ncells*3] scratch. */
static sdc_status step_gate(const session *S, const sdc_grid *ig, const sdc_dual *d,
                            float *verts, float *base, double **gw)
{
    *gw = malloc(d->ncells * sizeof(double));
    if (!*gw) return SDC_ERR_NOMEM;
    sdc_status st = sdc_sdc_gate_weights(ig, d, SDC_SDC_GATE_LO, SDC_SDC_GATE_HI,
                                         SDC_SDC_GATE_DEFECT_LO, SDC_SDC_GATE_DEFECT_HI,
                                         S->threads, *gw, base);
    if (st) return st;
    sdc_sdc_gate_apply(*gw, base, d->ncells, verts);
    return SDC_OK;
}

/* Step 6', supervised: NDC's masked MSE of the raw offsets against the targets (mask tmask);
 * grad = its gradient. */
static sdc_status loss_supervised(const session *S, const sdc_dual *d, const float *offsets,
                                  const float *target, const uint8_t *tmask,
                                  sdc_loss_terms *terms, float *grad)
{
    sdc_ndc_loss_terms lt;
    sdc_status st = sdc_ndc_loss_forward(&lt, offsets, target, tmask, d->ncells, S->threads);
    if (st) return st;
    memset(grad, 0, d->ncells * 3 * sizeof(float));
    sdc_ndc_loss_backward(grad, 1.0, offsets, target, tmask, d->ncells, lt.count, S->threads);
    terms->total = lt.loss;
    terms->dist = terms->normal = NAN;
    terms->band_nodes = lt.count;
    return SDC_OK;
}

/* Step 6, self-supervised: verts (offsets on entry) become cell + offset, then the loss of
 * input ig against target tg; grad = dL/doffsets, weighted by the gate (gw, may be NULL) and
 * through the residual head (toff: its offsets, NULL without one). */
static sdc_status loss_self(session *S, const sdc_grid *ig, const sdc_grid *tg,
                            const sdc_dual *d, const double *gw, const float *toff, float *verts,
                            sdc_loss_terms *terms, float *grad)
{
    const size_t n3 = d->ncells * 3;
    for (size_t t = 0; t < n3; t++) verts[t] += (float)d->cells[t];
    sdc_loss_options lo;
    sdc__train_loss_options(S, &lo);
    sdc_status st = S->loss(S->loss_ctx, ig, tg, d, verts, &lo, terms, grad);
    if (st) return st;
    if (gw)
        for (size_t t = 0; t < n3; t++) grad[t] = (float)((double)grad[t] * gw[t / 3]);
    if (toff) sdc_sdc_residual_backward(toff, grad, S->model.cfg.head_scale, d->ncells, grad);
    return SDC_OK;
}

void sdc__train_step_draws(session *S, step_draws *d)
{
    /* always the same number of draws */
    d->code = S->cfg.augment ? rng_below(&S->rng, SDC_TRAIN_SYMMETRIES) : 0;
    d->noise_key = ((uint64_t)sdc__pcg32_next(&S->rng) << 32) | sdc__pcg32_next(&S->rng);
    for (int a = 0; a < 3; a++) d->crop_u[a] = sdc__pcg32_next(&S->rng);
}

/* One training step on item `it`. *cells_out = active cells (0: nothing to learn, skipped). */
sdc_status sdc__train_step(session *S, item *it, double lr, sdc_loss_terms *terms,
                           size_t *cells_out)
{
    step_draws dr;
    sdc__train_step_draws(S, &dr);
    sdc_status st = sdc__train_item_grad(S, it, &dr, terms, cells_out);
    if (st || *cells_out == 0) return st;
    return sdc_nn_adam_step(&S->model, &S->adam, (float)lr);
}

sdc_status sdc__train_item_grad(session *S, item *it, const step_draws *dr,
                                sdc_loss_terms *terms, size_t *cells_out)
{
    memset(terms, 0, sizeof *terms);
    *cells_out = 0;
    sdc_nn_model_zero_grad(&S->model);
    const uint32_t code = dr->code;
    const uint64_t noise_key = dr->noise_key;
    const uint32_t *crop_u = dr->crop_u;

    sdc_grid tmp = { 0 }, target = { 0 }, input = { 0 }, tc = { 0 }, ic = { 0 }, io = { 0 };
    sdc_dual d = { 0 };
    sdc_nn_plan plan = { 0 };
    sdc_nn_ws ws = { 0 };
    sdc__train_gt gtmp;
    memset(&gtmp, 0, sizeof gtmp);
    float *buf = NULL;
    uint8_t *tmask = NULL;
    double *gw = NULL; /* gate = 1: the network's weight per cell */
    uint32_t *sc = NULL;
    sdc_status st = SDC_OK;
    const sdc_grid *clean = sdc__train_item_grid(S, it, &tmp, &st);
    if (!clean) goto done;
    const sdc__train_gt *gt = NULL;
    if (S->cfg.supervised && !(gt = sdc__train_item_gt(S, it, 0, clean, &gtmp, &st))) goto done;
    const size_t clean_n[3] = { clean->nx, clean->ny, clean->nz };
    /* 1. augmentation: the target */
    st = sdc_train_augment(&target, clean, (int)code, S->threads);
    if (st) goto done;
    /* 2. noise on a copy: the input */
    st = sdc__train_grid_copy(&input, &target);
    if (st) goto done;
    sdc_train_add_noise(&input, step_noise_std(&S->cfg, noise_key) * mean_spacing(&input),
                        noise_key, S->threads);
    /* 3. crop */
    const sdc_grid *tg = &target, *ig = &input, *og = &input;
    size_t off[3] = { 0, 0, 0 }, clo[3] = { 0, 0, 0 };
    if (S->cfg.crop > 0 && it->res >= S->cfg.crop_min_res) {
        size_t nc = 0;
        st = sdc_nn_surface_cells(&input, &sc, &nc);
        if (st) goto done;
        if (nc == 0) goto done;
        size_t lo[3], hi[3], olo[3], ohi[3];
        crop_window(S, &input, sc, nc, crop_u, lo, hi, olo, ohi);
        for (int a = 0; a < 3; a++) {
            off[a] = lo[a] - olo[a];
            clo[a] = lo[a];
        }
        if ((st = sdc__train_crop(&tc, &target, lo, hi)) ||
            (st = sdc__train_crop(&ic, &input, lo, hi)) ||
            (st = sdc__train_crop(&io, &input, olo, ohi)))
            goto done;
        tg = &tc;
        ig = &ic;
        og = &io;
    }
    /* 4. connectivity from the noisy signs */
    st = sdc_dual_build(ig, 0.0f, S->threads, &d);
    if (st) goto done;
    if (d.ncells == 0) goto done;
    /* 5. network: vertex = cell + offset */
    size_t n3 = d.ncells * 3;
    buf = malloc(4 * n3 * sizeof(float));
    tmask = malloc(d.ncells);
    if (!buf || !tmask) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    float *verts = buf, *grad = buf + n3, *toff = buf + 2 * n3, *rbase = buf + 3 * n3;
    st = sdc__train_net_forward(S, og, &d, off, 1, &plan, &ws, verts);
    if (st) goto done;
    const int residual = S->model.cfg.head == SDC_NN_HEAD_RESIDUAL;
    if (residual) {
        /* offsets = sigmoid(logit(clamped QEF point of the noisy input) + s x); kept in toff
         * for the backward pass */
        if ((st = sdc__train_residual_head(S, ig, &d, verts, rbase))) goto done;
        memcpy(toff, verts, n3 * sizeof(float));
    }
    /* 5'. the gate on the noisy input, as `sdc mesh` applies it; rbase is scratch */
    if (S->cfg.gate && (st = step_gate(S, ig, &d, verts, rbase, &gw))) goto done;
    if (S->cfg.supervised) {
        /* 6'. NDC: masked MSE of the raw offsets against the ground truth under the same
         * symmetry and crop; cells of the noisy connectivity without a clean target are out */
        size_t nt = sdc__train_gt_gather(gt, (int)code, clean_n, &d, clo, toff, tmask);
        if (nt == 0) goto done; /* nothing to learn: no Adam step */
        if ((st = loss_supervised(S, &d, verts, toff, tmask, terms, grad))) goto done;
    } else {
        /* 6. loss against the clean target, then backward and Adam below */
        if ((st = loss_self(S, ig, tg, &d, gw, residual ? toff : NULL, verts, terms, grad)))
            goto done;
    }
    st = sdc_nn_backward(&S->model, &plan, &ws, og, sdc_nn_grid_scale(og), grad, NULL,
                         S->threads);
    if (st) goto done;
    *cells_out = d.ncells;
done:
    free(gw);
    free(sc);
    free(buf);
    free(tmask);
    sdc__train_gt_free(&gtmp);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&plan);
    sdc_dual_free(&d);
    sdc_grid_free(&tc);
    sdc_grid_free(&ic);
    sdc_grid_free(&io);
    sdc_grid_free(&input);
    sdc_grid_free(&target);
    sdc_grid_free(&tmp);
    return st;
}
