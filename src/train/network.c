/* The network on a dual (train/session.h): forward on the dual's cells, the residual head,
 * and inference on a clean grid as the validation pass uses it. */
#include <stdlib.h>
#include <string.h>
#include "train/session.h"
#include "sdc/sdcmesh.h"

/* offsets [ncells][3] of the network on grid `in` at the dual's cells shifted by off (the
 * dual's grid sits at node off of `in`). With train, ws/plan stay alive for backward. */
sdc_status sdc__train_net_forward(session *S, const sdc_grid *in, const sdc_dual *d,
                                  const size_t off[3], int train, sdc_nn_plan *plan, sdc_nn_ws *ws,
                                  float *offsets)
{
    uint32_t *cells = malloc(d->ncells * 3 * sizeof(uint32_t));
    if (!cells) return SDC_ERR_NOMEM;
    for (size_t c = 0; c < d->ncells; c++)
        for (int a = 0; a < 3; a++) cells[3 * c + a] = d->cells[3 * c + a] + (uint32_t)off[a];
    sdc_status st = sdc_nn_plan_build(plan, S->K, in->nx, in->ny, in->nz, cells, d->ncells,
                                      train, S->threads);
    free(cells);
    if (st) return st;
    if (plan->n[S->K] != d->ncells) return SDC_ERR_INVALID; /* our contract violated */
    st = sdc_nn_ws_init(ws, &S->model, plan, train);
    if (st) return st;
    return sdc_nn_forward(&S->model, plan, ws, in, sdc_nn_grid_scale(in), offsets, S->threads);
}

void sdc__train_loss_options(const session *S, sdc_loss_options *o)
{
    memset(o, 0, sizeof *o);
    o->band = S->cfg.band;
    o->alpha_normal = S->cfg.alpha_normal;
    o->threads = S->threads;
}

/* residual head: base offsets of the dual's cells on grid g, then offsets = the head of the
 * raw outputs x (in place); base is scratch [ncells*3] */
sdc_status sdc__train_residual_head(const session *S, const sdc_grid *g, const sdc_dual *d,
                                    float *x, float *base)
{
    sdc_status st = sdc_sdc_base_offsets(g, d, S->threads, base);
    if (st) return st;
    sdc_sdc_residual_forward(base, x, S->model.cfg.head_scale, d->ncells, x);
    return SDC_OK;
}

/* Network vertices of a clean grid: *d and *verts (cell units; malloc'ed) are the caller's.
 * offsets (may be NULL) receives a malloc'ed copy of the raw offsets (verts - cells, exact). */
sdc_status sdc__train_infer(session *S, const sdc_grid *g, sdc_dual *d, float **verts,
                            float **offsets)
{
    *verts = NULL;
    if (offsets) *offsets = NULL;
    sdc_status st = sdc_dual_build(g, 0.0f, S->threads, d);
    if (st || d->ncells == 0) return st;
    sdc_nn_plan plan = { 0 };
    sdc_nn_ws ws = { 0 };
    size_t off[3] = { 0, 0, 0 };
    float *v = malloc(d->ncells * 3 * sizeof(float));
    if (!v) return SDC_ERR_NOMEM;
    st = sdc__train_net_forward(S, g, d, off, 0, &plan, &ws, v);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&plan);
    if (!st && S->model.cfg.head == SDC_NN_HEAD_RESIDUAL) {
        float *base = malloc(d->ncells * 3 * sizeof(float));
        st = base ? sdc__train_residual_head(S, g, d, v, base) : SDC_ERR_NOMEM;
        free(base);
    }
    if (!st && S->cfg.gate)
        st = sdc_sdc_smooth_blend(g, d, SDC_SDC_GATE_LO, SDC_SDC_GATE_HI, SDC_SDC_GATE_DEFECT_LO,
                                  SDC_SDC_GATE_DEFECT_HI, S->threads, v, NULL);
    if (!st && offsets) {
        *offsets = malloc(d->ncells * 3 * sizeof(float));
        if (!*offsets) st = SDC_ERR_NOMEM;
        else memcpy(*offsets, v, d->ncells * 3 * sizeof(float));
    }
    if (st) {
        free(v);
        return st;
    }
    for (size_t t = 0; t < d->ncells * 3; t++) v[t] += (float)d->cells[t];
    *verts = v;
    return SDC_OK;
}
