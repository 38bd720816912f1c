/* The mesh regulariser L_SDR (sdc/sdr.h): the frozen network's vertices of the grid, L_D of
 * those vertices against the grid itself (sdc_loss_distance, which also gives the direct
 * gradient with respect to the values), and the vertex gradient carried back to the values
 * through the network's input gradient (sdc_nn_backward's dvalues). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdr.h"
#include "sdc/loss.h"
#include "sdc/sdcmesh.h"
#include "core/diag.h"
#include "sdr/sdr_internal.h"

void sdc_sdr_options_default(sdc_sdr_options *o)
{
    if (!o) return;
    o->band = SDC_LOSS_DEFAULT_BAND;
    o->nodes = SDC_SDR_NODES_MESH;
    o->threads = 1;
}

static void resolve(const sdc_sdr_options *o, double *band, int *by_mesh, int *threads)
{
    *band = SDC_LOSS_DEFAULT_BAND;
    *threads = 1;
    *by_mesh = 1;
    if (!o) return;
    *by_mesh = o->nodes != SDC_SDR_NODES_VALUE;
    if (o->band > 0.0 && isfinite(o->band)) *band = o->band;
    if (o->threads > 0) *threads = o->threads;
}

static sdc_status check_grid(const sdc_grid *g, const sdc_sdr_options *o, sdc_diag *diag)
{
    if (o && o->nodes != SDC_SDR_NODES_MESH && o->nodes != SDC_SDR_NODES_VALUE)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "unknown near-surface node set %d", o->nodes);
    if (!g || !g->values) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid given");
    if (g->nx < 2 || g->ny < 2 || g->nz < 2)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "the grid needs at least 2 nodes on every axis (it has %zu x %zu x %zu)",
                         g->nx, g->ny, g->nz);
    for (int a = 0; a < 3; a++)
        if (!(g->spacing[a] > 0.0) || !isfinite(g->spacing[a]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the grid's spacing must be positive");
    return SDC_OK;
}

static void fill_terms(sdc_sdr_terms *out, const sdc_loss_terms *t, const sdc_dual *d)
{
    out->loss = t->dist;
    out->nodes = t->band_nodes;
    out->verts = d->ncells;
    out->tris = 2 * d->nquads;
}

sdc_status sdc_sdr_eval_verts(const sdc_grid *g, const float *verts, size_t nverts,
                              const sdc_sdr_options *o, sdc_sdr_terms *out, float *grad,
                              float *dvalues, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output given");
    memset(out, 0, sizeof *out);
    sdc_status st = check_grid(g, o, diag);
    if (st) return st;
    double band;
    int threads, by_mesh;
    resolve(o, &band, &by_mesh, &threads);
    sdc_dual d;
    if ((st = sdc_dual_build(g, 0.0f, threads, &d)))
        return sdc__fail(diag, st, 0, -1, "cannot build the grid's connectivity: %s",
                         sdc_status_str(st));
    if (d.ncells != nverts || (nverts && !verts)) {
        sdc_dual_free(&d);
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "%zu vertices given, the grid has %zu sign-changing cells", nverts,
                         d.ncells);
    }
    sdc_loss_terms t;
    st = sdc_loss_distance(g, g, &d, verts, band, by_mesh, threads, &t, grad, dvalues);
    if (!st) fill_terms(out, &t, &d);
    sdc_dual_free(&d);
    return st ? sdc__fail(diag, st, 0, -1, "L_SDR: %s", sdc_status_str(st)) : SDC_OK;
}

sdc_status sdc_sdr_eval(const sdc_grid *g, sdc_nn_model *mesher, const sdc_sdr_options *o,
                        sdc_sdr_terms *out, float *dvalues, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output given");
    memset(out, 0, sizeof *out);
    sdc_status st = check_grid(g, o, diag);
    if (st) return st;
    if (!mesher || !mesher->params) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no mesher model");
    double band;
    int threads, by_mesh;
    resolve(o, &band, &by_mesh, &threads);
    const int backward = dvalues != NULL;
    const size_t nn = g->nx * g->ny * g->nz;
    /* the network's mesh, then L_D against the grid itself (its direct value gradient into
     * dvalues), then the vertex gradient back through the network */
    sdc_sdr_mesh sm;
    if ((st = sdc__sdr_mesh_build(&sm, g, mesher, backward, threads, diag))) return st;
    sdc__sdr_priv *p = sm.priv;
    float *dnet = NULL;
    if (sm.nverts == 0) { /* no surface: nothing to regularise */
        if (dvalues) memset(dvalues, 0, nn * sizeof *dvalues);
        goto done;
    }
    sdc_loss_terms t;
    st = sdc_loss_distance(g, g, &p->f.dual, sm.verts, band, by_mesh, threads, &t,
                           backward ? p->f.grad : NULL, dvalues);
    if (st) goto done;
    fill_terms(out, &t, &p->f.dual);
    if (backward) {
        dnet = malloc(nn * sizeof *dnet);
        if (!dnet) {
            st = SDC_ERR_NOMEM;
            goto done;
        }
        st = sdc_sdr_mesh_backward(&sm, g, mesher, p->f.grad, dnet, threads);
        if (!st)
            for (size_t i = 0; i < nn; i++) dvalues[i] = (float)((double)dvalues[i] + dnet[i]);
    }
done:
    free(dnet);
    sdc_sdr_mesh_free(&sm);
    if (st) {
        memset(out, 0, sizeof *out);
        return sdc__fail(diag, st, 0, -1, "L_SDR: %s", sdc_status_str(st));
    }
    return SDC_OK;
}
