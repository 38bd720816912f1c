/* The training loop (sdc/train.h, docs/training.md): the session's life (the run folder, the
 * model, resume), events and warnings, and the loop over epochs and steps. Its parts live in
 * the files train/session.h lists. */
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "train/session.h"

double sdc__train_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void sdc__train_emit(session *S, sdc_train_event *ev)
{
    if (S->hooks->event) S->hooks->event(S->hooks->ctx, ev);
}

void sdc__train_warn(session *S, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    sdc_train_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = SDC_TRAIN_EVENT_WARNING;
    ev.step = S->step;
    ev.epoch = S->epoch;
    ev.message = msg;
    sdc__train_emit(S, &ev);
}

static char *join(const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    char *s = malloc(a + b + 2);
    if (!s) return NULL;
    memcpy(s, dir, a);
    s[a] = '/';
    memcpy(s + a + 1, name, b + 1);
    return s;
}

typedef struct cfg_emit { const sdc_train_config *c; } cfg_emit;
static sdc_status emit_cfg(sdc_sink *sink, const void *ctx)
{
    return sdc_train_config_write_sink(((const cfg_emit *)ctx)->c, sink);
}

/* The library's own loss, used when the caller gives no loss hook. */
static sdc_status library_loss(void *ctx, const sdc_grid *input, const sdc_grid *target,
                               const sdc_dual *d, const float *verts, const sdc_loss_options *opt,
                               sdc_loss_terms *out, float *grad)
{
    (void)ctx;
    return sdc_loss_eval(input, target, d, verts, opt, out, grad);
}

/* ---- the loop ---------------------------------------------------------------------------- */

static void session_free(session *S)
{
    if (S->log) fclose(S->log);
    if (S->valf) fclose(S->valf);
    if (S->gtf) fclose(S->gtf);
    for (size_t i = 0; i < S->ntrain; i++) {
        sdc_grid_free(&S->train[i].grid);
        sdc__train_gt_free(&S->train[i].gt);
    }
    for (size_t i = 0; i < S->nval; i++) {
        sdc_grid_free(&S->val[i].grid);
        sdc__train_gt_free(&S->val[i].gt);
    }
    free(S->train);
    free(S->val);
    free(S->order);
    if (S->gt)
        for (size_t k = 0; k < S->nmetric; k++) sdc_mesh_free(&S->gt[k]);
    free(S->gt);
    free(S->metric_item);
    free(S->dc_cd);
    free(S->dc_nc);
    free(S->dc_loss);
    free(S->bbuf);
    free(S->bacc);
    free(S->bdraws);
    sdc_nn_model_free(&S->model);
    sdc_train_manifest_free(&S->man);
    sdc__train_series_free(&S->tr);
    sdc__train_series_free(&S->va);
    free(S->path_ckpt);
    free(S->path_model);
    free(S->path_log);
    free(S->path_val);
    free(S->path_png);
    free(S->path_cfg);
    free(S->path_gt);
}

/* The run folder's file names; 0 when out of memory. */
static int session_paths(session *S, const char *dir)
{
    S->path_ckpt = join(dir, "checkpoint.sdct");
    S->path_model = join(dir, "model.sdcnn");
    S->path_log = join(dir, "log.csv");
    S->path_val = join(dir, "val.csv");
    S->path_png = join(dir, "loss.png");
    S->path_cfg = join(dir, "config.txt");
    S->path_gt = join(dir, "gt_times.csv");
    return S->path_ckpt && S->path_model && S->path_log && S->path_val && S->path_png &&
           S->path_cfg && S->path_gt;
}

/* A fresh run's model for nc: the seed's initialisation, or the init hook's weights
 * (fine-tuning, same architecture); a residual head starts at the classical vertex. */
static sdc_status model_fresh(session *S, const sdc_nn_config *ncp, sdc_nn_head head)
{
    const sdc_train_config *cfg = &S->cfg;
    const sdc_train_hooks *hooks = S->hooks;
    sdc_diag *diag = S->diag;
    const sdc_nn_config nc = *ncp;
    sdc_status st;
    if ((st = sdc_nn_model_init(&S->model, &nc)) || (st = sdc_nn_model_alloc_train(&S->model)))
        return sdc__fail(diag, st, 0, -1, "cannot allocate the model");
    sdc_nn_model_init_params(&S->model, cfg->seed);
    if (hooks->init) {
        /* fine-tuning: the given weights, same architecture */
        const sdc_nn_model *im = hooks->init;
        int same = im->params && im->nparams == S->model.nparams &&
                   im->cfg.nlayers == nc.nlayers && im->cfg.head == nc.head &&
                   im->cfg.head_scale == nc.head_scale;
        for (int i = 0; same && i <= nc.nlayers; i++)
            same = im->cfg.channels[i] == nc.channels[i];
        if (!same) {
            st = sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                           "the initial model's network differs from the configuration's "
                           "(width %d, %s head, head_scale %g)", cfg->width,
                           head == SDC_NN_HEAD_RESIDUAL ? "residual" : "sigmoid",
                           cfg->head_scale);
            return st;
        }
        memcpy(S->model.params, im->params, S->model.nparams * sizeof(float));
    } else if (cfg->residual) {
        /* the residual head starts at the classical vertex: x = 0 gives the base */
        int L = nc.nlayers;
        size_t a = S->model.w_off[L - 1], b = S->model.b_off[L - 1] + (size_t)nc.channels[L];
        memset(S->model.params + a, 0, (b - a) * sizeof(float));
    }
    return SDC_OK;
}

/* The run's start after the manifest and items: the model (fresh, or the checkpoint's when
 * resuming, which must have the configured width and head) and its Adam state, the logs (new,
 * or cut back to the checkpoint's lengths), the ground-truth log (supervised), config.txt and,
 * for a fresh run, the first checkpoint. */
static sdc_status session_start(session *S, const char *dir, int resume)
{
    const sdc_train_config *cfg = &S->cfg;
    sdc_diag *diag = S->diag;
    sdc_status st;
    sdc_nn_config nc;
    const sdc_nn_head head = cfg->supervised ? SDC_NN_HEAD_LINEAR
                             : cfg->residual ? SDC_NN_HEAD_RESIDUAL : SDC_NN_HEAD_SIGMOID;
    sdc_nn_config_ndc(&nc, cfg->width, head);
    nc.head_scale = (float)cfg->head_scale;
    S->K = sdc_nn_config_conv3_count(&nc);
    sdc_nn_adam_default(&S->adam);
    if (resume) {
        uint64_t log_bytes = 0, val_bytes = 0;
        if ((st = sdc__train_checkpoint_read(S, &log_bytes, &val_bytes))) return st;
        if (S->model.cfg.channels[1] != cfg->width || S->model.cfg.head != head)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "checkpoint width or head differs");
        if ((st = sdc__train_logs_resume(S, log_bytes, val_bytes))) return st;
    } else {
        if ((st = model_fresh(S, &nc, head))) return st;
        sdc__pcg32_seed(&S->rng, sdc__splitmix64(cfg->seed ^ 0x57e9ull), 0x5dc7);
        if ((st = sdc__train_logs_create(S, dir))) return st;
    }
    if (cfg->supervised && (st = sdc__train_gt_log_open(S, resume))) return st;
    cfg_emit ce = { cfg };
    if ((st = sdc_write_atomic(S->path_cfg, emit_cfg, &ce, diag))) return st;
    if (!resume && (st = sdc__train_checkpoint_write(S))) return st;
    return SDC_OK;
}

/* The end of an epoch: validation (every val_every epochs), then the next epoch, the plot and
 * a checkpoint. */
static sdc_status end_of_epoch(session *S)
{
    const sdc_train_config *cfg = &S->cfg;
    sdc_diag *diag = S->diag;
    sdc_status st;
    sdc_train_event ev;
    if (cfg->val_every && (S->epoch + 1) % cfg->val_every == 0 && S->nval && S->rank == 0) {
        memset(&ev, 0, sizeof ev);
        st = sdc__train_validate(S, &ev);
        if (st) {
            sdc__fail(diag, st, 0, -1, "validation failed: %s", sdc_status_str(st));
            return st;
        }
        ev.kind = SDC_TRAIN_EVENT_VALIDATION;
        ev.step = S->step;
        ev.epoch = S->epoch;
        ev.seconds = S->seconds_before + (sdc__train_now() - S->t0);
        sdc__train_log_val(S, &ev);
        /* the plot's val points: the loss being trained */
        double vl = cfg->supervised ? ev.val_loss_sup : ev.loss.total;
        if (sdc__train_series_push(&S->va, (double)S->step, vl, ev.loss.dist,
                                   ev.loss.normal)) {
            st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
            return st;
        }
        sdc__train_emit(S, &ev);
    }
    S->epoch++;
    S->pos = 0;
    if ((st = sdc__train_plot_write(S))) return st;
    if ((st = sdc__train_checkpoint_write(S))) return st;
    return SDC_OK;
}

/* Rank 0's decision (a 0/1 flag), the same on every rank (the allreduce sums rank 0's value
 * with zeros). */
static sdc_status rank0_flag(session *S, int *flag)
{
    if (S->ranks <= 1) return SDC_OK;
    float f = S->rank == 0 ? (float)*flag : 0.0f;
    sdc_status st = S->hooks->allreduce(S->hooks->comm, &f, 1);
    if (st) return sdc__fail(S->diag, st, 0, -1, "the ranks' allreduce failed");
    *flag = (int)f;
    return SDC_OK;
}

/* The batch's items from the epoch's position: each rank's share of their gradients into its
 * slots, the allreduce, then the mean gradient over the items that had cells, summed in item
 * order in double; *terms the mean of their terms, *cells their cells. *nitems: items used. */
static sdc_status batch_grad(session *S, sdc_loss_terms *terms, size_t *cells, size_t *nitems,
                             int *have)
{
    const size_t P = S->model.nparams, slot = P + 4;
    size_t B = (size_t)S->cfg.batch, left = S->ntrain - S->pos;
    if (B > left) B = left;
    *nitems = B;
    memset(S->bbuf, 0, B * slot * sizeof(float));
    for (size_t b = 0; b < B; b++) sdc__train_step_draws(S, &S->bdraws[b]);
    /* who computes which item: longest first to the least loaded rank (the cost of an item
     * taken as res^2, its surface cells' order), ties to the lower item and rank: the same
     * deal on every rank, and which rank computes an item does not change its gradient */
    int owner[SDC__TRAIN_MAX_BATCH];
    if (S->ranks > 1) {
        double load[SDC__TRAIN_MAX_RANKS] = { 0 };
        char done[SDC__TRAIN_MAX_BATCH] = { 0 };
        for (size_t k = 0; k < B; k++) {
            size_t pick = B;
            double c = -1;
            for (size_t b = 0; b < B; b++) {
                double cb = (double)S->train[S->order[S->pos + b]].res;
                cb *= cb;
                if (!done[b] && cb > c) c = cb, pick = b;
            }
            int r = 0;
            for (int q = 1; q < S->ranks && q < SDC__TRAIN_MAX_RANKS; q++)
                if (load[q] < load[r]) r = q;
            done[pick] = 1;
            owner[pick] = r;
            load[r] += c;
        }
    }
    for (size_t b = 0; b < B; b++) {
        if (S->ranks > 1 && owner[b] != S->rank) continue;
        item *it = &S->train[S->order[S->pos + b]];
        sdc_loss_terms t;
        size_t c = 0;
        sdc_status st = sdc__train_item_grad(S, it, &S->bdraws[b], &t, &c);
        if (st) {
            sdc__fail(S->diag, st, 0, -1, "step %lld (%s at %d^3): %s", S->step,
                      S->man.shapes[it->shape].id, it->res, sdc_status_str(st));
            return st;
        }
        if (!c) continue;
        float *g = S->bbuf + b * slot;
        memcpy(g, S->model.grads, P * sizeof(float));
        g[P] = (float)t.total;
        g[P + 1] = (float)t.dist;
        g[P + 2] = (float)t.normal;
        g[P + 3] = (float)c;
    }
    if (S->ranks > 1) {
        sdc_status st = S->hooks->allreduce(S->hooks->comm, S->bbuf, B * slot);
        if (st) return sdc__fail(S->diag, st, 0, -1, "the ranks' allreduce failed");
    }
    memset(S->bacc, 0, P * sizeof(double));
    memset(terms, 0, sizeof *terms);
    size_t n = 0, nc = 0;
    double tt = 0, td = 0, tn = 0;
    for (size_t b = 0; b < B; b++) {
        const float *g = S->bbuf + b * slot;
        if (!(g[P + 3] > 0)) continue;
        for (size_t i = 0; i < P; i++) S->bacc[i] += (double)g[i];
        tt += g[P];
        td += g[P + 1];
        tn += g[P + 2];
        nc += (size_t)g[P + 3];
        n++;
    }
    *have = n > 0;
    *cells = nc;
    if (n) {
        for (size_t i = 0; i < P; i++) S->model.grads[i] = (float)(S->bacc[i] / (double)n);
        terms->total = tt / (double)n;
        terms->dist = td / (double)n;
        terms->normal = tn / (double)n;
        terms->alpha = S->cfg.alpha_normal;
    }
    return SDC_OK;
}

/* One step of the loop: the item at the epoch's position, its learning rate, the step, its log
 * row, plot point and event, and a checkpoint when one is due. */
static sdc_status one_step(session *S, long long total)
{
    const sdc_train_config *cfg = &S->cfg;
    sdc_diag *diag = S->diag;
    sdc_status st;
    sdc_train_event ev;
    if (S->order_epoch != S->epoch) {
        sdc__train_epoch_order(S, S->epoch);
        S->order_epoch = S->epoch;
    }
    item *it = &S->train[S->order[S->pos]];
    double lr = cfg->lr_cosine
                    ? sdc_nn_lr_cosine(cfg->lr, cfg->lr_min, S->step, cfg->max_steps)
                    : sdc_nn_lr_step((float)cfg->lr, S->epoch, cfg->lr_every,
                                     (float)cfg->lr_factor);
    sdc_loss_terms terms;
    size_t cells = 0, used = 1;
    if (S->cfg.batch <= 1 && S->ranks <= 1) {
        st = sdc__train_step(S, it, lr, &terms, &cells);
        if (st) {
            sdc__fail(diag, st, 0, -1, "step %lld (%s at %d^3): %s", S->step,
                      S->man.shapes[it->shape].id, it->res, sdc_status_str(st));
            return st;
        }
    } else {
        int have = 0;
        if ((st = batch_grad(S, &terms, &cells, &used, &have))) return st;
        if (have && (st = sdc_nn_adam_step(&S->model, &S->adam, (float)lr))) return st;
    }
    S->step++;
    S->pos += used;
    S->steps_this_run++;
    double secs = S->seconds_before + (sdc__train_now() - S->t0);
    sdc__train_log_step(S, lr, &terms, cells, secs);
    if (cells && sdc__train_series_push(&S->tr, (double)S->step, terms.total, terms.dist,
                                        terms.normal)) {
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
        return st;
    }
    memset(&ev, 0, sizeof ev);
    ev.kind = SDC_TRAIN_EVENT_STEP;
    ev.step = S->step;
    ev.steps_total = total;
    ev.epoch = S->epoch;
    ev.items = S->ntrain;
    ev.lr = lr;
    ev.loss = terms;
    ev.cells = cells;
    ev.seconds = secs;
    ev.steps_per_s = (double)S->steps_this_run / fmax(sdc__train_now() - S->t0, 1e-9);
    sdc__train_emit(S, &ev);
    int due = (cfg->checkpoint_steps && S->step % cfg->checkpoint_steps == 0) ||
              (cfg->checkpoint_seconds > 0 &&
               sdc__train_now() - S->t_ckpt >= cfg->checkpoint_seconds);
    if ((st = rank0_flag(S, &due))) return st;
    if (due && (st = sdc__train_checkpoint_write(S))) return st;
    return SDC_OK;
}

sdc_status sdc_train_run(const char *manifest_path, const char *dir,
                         const sdc_train_config *cfg, int resume, int threads,
                         const sdc_train_hooks *hooks, sdc_train_result *result,
                         sdc_diag *diag)
{
    if (!manifest_path || !dir || !cfg || !hooks)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    sdc_status st = sdc_train_config_check(cfg, diag);
    if (st) return st;
    session *S = calloc(1, sizeof *S);
    if (!S) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    S->cfg = *cfg;
    S->threads = threads > 0 ? threads : 1;
    S->hooks = hooks;
    S->loss = hooks->loss ? hooks->loss : library_loss;
    S->loss_ctx = hooks->loss ? hooks->loss_ctx : NULL;
    S->ranks = hooks->ranks > 1 ? hooks->ranks : 1;
    S->rank = S->ranks > 1 ? hooks->rank : 0;
    if (S->ranks > 1 && (!hooks->allreduce || hooks->rank < 0 || hooks->rank >= hooks->ranks ||
                         hooks->ranks > SDC__TRAIN_MAX_RANKS)) {
        free(S);
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "ranks > 1 needs an allreduce, a rank in 0..ranks-1 and at most %d ranks",
                         SDC__TRAIN_MAX_RANKS);
    }
    S->diag = diag;
    S->t0 = sdc__train_now();
    S->t_ckpt = S->t0;
    S->order_epoch = -1;
    S->run_hash = sdc__train_run_hash(cfg);
    if (result) memset(result, 0, sizeof *result);
    if (!session_paths(S, dir)) {
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
        goto done;
    }
    st = sdc_train_manifest_read(&S->man, manifest_path, diag);
    if (st) goto done;
    st = sdc__train_build_items(S);
    if (st) goto done;
    if ((st = sdc__train_metric_setup(S))) {
        sdc__fail(diag, st, 0, -1, "out of memory");
        goto done;
    }
    if ((st = session_start(S, dir, resume))) goto done;
    if (result) result->resumed = resume ? 1 : 0;
    if (cfg->batch > 1 || S->ranks > 1) {
        size_t P = S->model.nparams, B = (size_t)(cfg->batch > 1 ? cfg->batch : 1);
        S->bbuf = malloc(B * (P + 4) * sizeof(float));
        S->bacc = malloc(P * sizeof(double));
        S->bdraws = malloc(B * sizeof *S->bdraws);
        if (!S->bbuf || !S->bacc || !S->bdraws) {
            st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory (a batch of %zu)", B);
            goto done;
        }
    }

    long long per_epoch = cfg->batch > 1 ? ((long long)S->ntrain + cfg->batch - 1) / cfg->batch
                                         : (long long)S->ntrain;
    long long total = (long long)cfg->epochs * per_epoch;
    if (cfg->max_steps && cfg->max_steps < total) total = cfg->max_steps;
    sdc_train_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = SDC_TRAIN_EVENT_START;
    ev.items = S->ntrain;
    ev.val_items = S->nval;
    ev.steps_total = total;
    ev.step = S->step;
    ev.epoch = S->epoch;
    sdc__train_emit(S, &ev);

    int finished = 0;
    for (;;) {
        if (S->epoch >= cfg->epochs || (cfg->max_steps && S->step >= cfg->max_steps)) {
            finished = 1;
            break;
        }
        if (S->pos == S->ntrain) {
            if ((st = end_of_epoch(S))) goto done;
            continue;
        }
        int stop = hooks->stop ? hooks->stop(hooks->ctx, S->step) : SDC_TRAIN_CONTINUE;
        if ((st = rank0_flag(S, &stop))) goto done;
        if (stop == SDC_TRAIN_ABORT) goto aborted;
        if (stop == SDC_TRAIN_STOP) break;
        if ((st = one_step(S, total))) goto done;
    }
    if ((st = sdc__train_plot_write(S)) || (st = sdc__train_checkpoint_write(S))) goto done;
    if (result) result->finished = finished;
aborted: /* st: SDC_OK; an abort writes neither the plot nor a checkpoint */
    if (result) {
        result->steps = S->step;
        result->epochs_done = S->epoch;
    }
done:
    session_free(S);
    free(S);
    return st;
}
