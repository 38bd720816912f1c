/* The validation pass (train/session.h): the loss on the val split (clean input, no
 * augmentation) beside the same loss of DC's vertices, and CD/NC of a few val shapes against
 * their ground-truth meshes (or DC's meshes when they have none). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "train/session.h"
#include "sdc/sdcmesh.h"
#include "sdc/ndc.h"

static void eval_opts(const session *S, sdc_eval_options *o, int gt)
{
    memset(o, 0, sizeof *o);
    o->samples = (size_t)S->cfg.val_samples;
    o->seed = 12345;
    o->threads = S->threads;
    o->normalize = gt ? SDC_EVAL_NORMALIZE_GT_SDF : SDC_EVAL_NORMALIZE_NONE;
    o->skip = SDC_EVAL_SKIP_SI | SDC_EVAL_SKIP_GT_SI | SDC_EVAL_SKIP_IOU | SDC_EVAL_SKIP_LSDP;
}

/* Picks the metric shapes: the first val_metric_shapes val shapes, each at its highest
 * configured resolution; reads their GT meshes. */
sdc_status sdc__train_metric_setup(session *S)
{
    size_t want = (size_t)S->cfg.val_metric_shapes;
    S->metric_item = calloc(want + 1, sizeof(size_t));
    S->gt = calloc(want + 1, sizeof(sdc_mesh));
    S->dc_cd = calloc(want + 1, sizeof(double));
    S->dc_nc = calloc(want + 1, sizeof(double));
    S->dc_loss = malloc((3 * S->nval + 1) * sizeof(double));
    if (!S->metric_item || !S->gt || !S->dc_cd || !S->dc_nc || !S->dc_loss) return SDC_ERR_NOMEM;
    for (size_t i = 0; i < S->nval && S->nmetric < want; i++) {
        size_t best = i;
        for (size_t j = i + 1; j < S->nval && S->val[j].shape == S->val[i].shape; j++)
            if (S->val[j].res > S->val[best].res) best = j;
        if (i > 0 && S->val[i - 1].shape == S->val[i].shape) continue;
        size_t k = S->nmetric++;
        S->metric_item[k] = best;
        const char *mp = S->man.shapes[S->val[best].shape].mesh;
        if (mp) {
            sdc_diag d;
            memset(&d, 0, sizeof d);
            sdc_status ms =
                sdc__train_file_exists(mp) ? sdc_mesh_read(&S->gt[k], mp, &d) : SDC_ERR_IO;
            if (ms == SDC_ERR_NOMEM) return ms; /* not "unreadable": the run fails */
            if (ms) {
                sdc_mesh_free(&S->gt[k]);
                memset(&S->gt[k], 0, sizeof S->gt[k]);
                sdc__train_warn(S, "%s: ground-truth mesh unreadable (%s)", mp,
                                d.msg[0] ? d.msg : "missing");
            }
        }
    }
    /* One reference for all: the GT meshes when some shape has one (the others are left out),
     * else the DC mesh of each grid. */
    size_t with_gt = 0;
    for (size_t k = 0; k < S->nmetric; k++) with_gt += S->gt[k].nt > 0;
    if (with_gt && with_gt < S->nmetric) {
        size_t o = 0;
        for (size_t k = 0; k < S->nmetric; k++) {
            if (S->gt[k].nt == 0) {
                sdc_mesh_free(&S->gt[k]);
                continue;
            }
            S->metric_item[o] = S->metric_item[k];
            S->gt[o] = S->gt[k];
            if (o != k) memset(&S->gt[k], 0, sizeof S->gt[k]);
            o++;
        }
        S->nmetric = o;
    }
    return SDC_OK;
}

/* Supervised mode: the masked MSE of the raw offsets `off` of val item it (clean grid g, dual
 * d) against its targets; NaN when it has none. */
static sdc_status val_sup_loss(session *S, item *it, const sdc_grid *g, const sdc_dual *d,
                               const float *off, double *loss)
{
    *loss = NAN;
    sdc__train_gt tmp;
    memset(&tmp, 0, sizeof tmp);
    sdc_status st = SDC_OK;
    const sdc__train_gt *gt = sdc__train_item_gt(S, it, 1, g, &tmp, &st);
    if (!gt) return st;
    float *t = malloc((d->ncells * 3 + 1) * sizeof(float));
    uint8_t *mask = malloc(d->ncells + 1);
    if (!t || !mask) {
        st = SDC_ERR_NOMEM;
    } else {
        const size_t n[3] = { g->nx, g->ny, g->nz }, lo[3] = { 0, 0, 0 };
        if (sdc__train_gt_gather(gt, 0, n, d, lo, t, mask)) {
            sdc_ndc_loss_terms lt;
            st = sdc_ndc_loss_forward(&lt, off, t, mask, d->ncells, S->threads);
            if (!st) *loss = lt.loss;
        }
    }
    free(t);
    free(mask);
    sdc__train_gt_free(&tmp);
    return st;
}

/* The loss pass: the network's loss on every val item (clean input), the same loss for DC's
 * vertices (computed once per run: the bar to beat) and, supervised, the masked MSE. */
static sdc_status val_losses(session *S, sdc_train_event *ev)
{
    double sum[3] = { 0, 0, 0 }, sdc[3] = { 0, 0, 0 }, sup = 0;
    size_t n = 0, ndc = 0, nsup = 0;
    sdc_status st = SDC_OK;
    sdc_loss_options lo;
    sdc__train_loss_options(S, &lo);
    for (size_t i = 0; i < S->nval; i++) {
        sdc_grid tmp = { 0 };
        const sdc_grid *g = sdc__train_item_grid(S, &S->val[i], &tmp, &st);
        if (st) return st;
        if (!g) continue;
        sdc_dual d = { 0 };
        float *v = NULL, *off = NULL;
        st = sdc__train_infer(S, g, &d, &v, S->cfg.supervised ? &off : NULL);
        if (!st && d.ncells && S->cfg.supervised) {
            double ls;
            st = val_sup_loss(S, &S->val[i], g, &d, off, &ls);
            if (!st && isfinite(ls)) {
                sup += ls;
                nsup++;
            }
        }
        free(off);
        if (!st && d.ncells) {
            sdc_loss_terms t;
            st = S->loss(S->loss_ctx, g, g, &d, v, &lo, &t, NULL);
            if (!st) {
                sum[0] += t.total;
                sum[1] += t.dist;
                sum[2] += t.normal;
                n++;
            }
            /* the same loss for DC's vertices (unclamped), once: the bar to beat */
            double *dl = S->dc_loss + 3 * i;
            if (!st && !S->dc_loss_done) {
                dl[0] = dl[1] = dl[2] = NAN;
                sdc_dc_options dco;
                memset(&dco, 0, sizeof dco);
                dco.threads = S->threads;
                if (sdc_dc_solve(g, &d, &dco, v, NULL) == SDC_OK) {
                    for (size_t c = 0; c < d.ncells; c++)
                        for (int a = 0; a < 3; a++)
                            v[3 * c + a] = (float)((v[3 * c + a] - g->origin[a]) / g->spacing[a]);
                    sdc_status ls = S->loss(S->loss_ctx, g, g, &d, v, &lo, &t, NULL);
                    if (ls == SDC_OK)
                        dl[0] = t.total, dl[1] = t.dist, dl[2] = t.normal;
                    else if (ls == SDC_ERR_NOMEM) /* not a NaN for the whole run: fail */
                        st = ls;
                }
            }
            if (!st && isfinite(dl[0])) {
                sdc[0] += dl[0];
                sdc[1] += dl[1];
                sdc[2] += dl[2];
                ndc++;
            }
        }
        free(v);
        sdc_dual_free(&d);
        sdc_grid_free(&tmp);
        if (st) return st;
    }
    S->dc_loss_done = 1;
    ev->val_items = n;
    ev->val_loss_sup = nsup ? sup / (double)nsup : NAN;
    ev->loss.total = n ? sum[0] / (double)n : NAN;
    ev->loss.dist = n ? sum[1] / (double)n : NAN;
    ev->loss.normal = n ? sum[2] / (double)n : NAN;
    ev->val_loss_dc.total = ndc ? sdc[0] / (double)ndc : NAN;
    ev->val_loss_dc.dist = ndc ? sdc[1] / (double)ndc : NAN;
    ev->val_loss_dc.normal = ndc ? sdc[2] / (double)ndc : NAN;
    return SDC_OK;
}

/* The metric pass: CD / NC of a few shapes against their GT mesh (or DC's mesh when there is
 * none), beside DC's (computed once per run). */
static sdc_status val_metrics(session *S, sdc_train_event *ev)
{
    sdc_status st = SDC_OK;
    double cd = 0, nc = 0, cdd = 0, ncd = 0;
    size_t m = 0, md = 0;
    for (size_t k = 0; k < S->nmetric; k++) {
        item *it = &S->val[S->metric_item[k]];
        sdc_grid tmp = { 0 };
        const sdc_grid *g = sdc__train_item_grid(S, it, &tmp, &st);
        if (st) return st;
        if (!g) continue;
        sdc_dual d = { 0 };
        float *v = NULL;
        sdc_mesh pred = { 0 }, dcm = { 0 };
        int have_gt = S->gt[k].nt > 0;
        sdc_eval_options eo;
        eval_opts(S, &eo, have_gt);
        sdc_eval_result r;
        sdc_sdc_options so;
        sdc_sdc_options_default(&so);
        so.threads = S->threads;
        if (!S->cfg.gate) so.gate_hi = 0.0; /* the network alone, as trained */
        st = sdc_dual_build(g, 0.0f, S->threads, &d);
        /* the mesh `sdc mesh --model` would give (the test-time eps margin included) */
        if (!st && d.nquads) st = sdc_sdc_extract(g, &S->model, &so, &pred, NULL);
        if (!st && d.nquads) {
            if (!have_gt || !S->dc_done) {
                sdc_dc_options dco;
                memset(&dco, 0, sizeof dco);
                dco.threads = S->threads;
                st = sdc_dc_extract(g, &dco, &dcm, NULL);
            }
            const sdc_mesh *ref = have_gt ? &S->gt[k] : &dcm;
            /* an unmeasurable mesh is left out of the means, but out of memory fails the
             * run (leaving it out would change val.csv) */
            sdc_status es = st ? st : sdc_eval(&pred, ref, &eo, &r, NULL);
            if (!st && es == SDC_OK) {
                cd += r.cd;
                nc += r.nc;
                m++;
            }
            if (es == SDC_ERR_NOMEM) st = es;
            if (!st && have_gt && !S->dc_done) {
                S->dc_cd[k] = NAN;
                S->dc_nc[k] = NAN;
                es = sdc_eval(&dcm, ref, &eo, &r, NULL);
                if (es == SDC_OK) {
                    S->dc_cd[k] = r.cd;
                    S->dc_nc[k] = r.nc;
                }
                if (es == SDC_ERR_NOMEM) st = es;
            }
            if (have_gt && isfinite(S->dc_cd[k])) {
                cdd += S->dc_cd[k];
                ncd += S->dc_nc[k];
                md++;
            }
        }
        sdc_mesh_free(&pred);
        sdc_mesh_free(&dcm);
        free(v);
        sdc_dual_free(&d);
        sdc_grid_free(&tmp);
        if (st) return st;
    }
    S->dc_done = 1;
    ev->val_measured = m;
    ev->val_cd = m ? cd / (double)m : NAN;
    ev->val_nc = m ? nc / (double)m : NAN;
    ev->val_cd_dc = md ? cdd / (double)md : NAN;
    ev->val_nc_dc = md ? ncd / (double)md : NAN;
    return SDC_OK;
}

sdc_status sdc__train_validate(session *S, sdc_train_event *ev)
{
    sdc_status st = val_losses(S, ev);
    return st ? st : val_metrics(S, ev);
}
