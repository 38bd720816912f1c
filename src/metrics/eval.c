/* sdc_eval: a predicted mesh against a ground-truth mesh (definitions in docs/metrics.md).
 *
 * Legend: n samples per mesh; "pg" = from prediction samples to the ground truth, "gp" = from
 * GT samples to the prediction. Passes, in order: normalise, sample both surfaces, k-d trees
 * over the sample sets (nearest sample: CD, NC, F1), edge points and their sets (ECD, edge
 * F1), BVHs over the meshes (exact nearest surface point: p2s, LSD-A, edge-to-surface,
 * LSD-P), occupancy grids (IoU), then per-mesh statistics (SI, angles, topology). */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/metrics.h"
#include "sdc/geom.h"
#include "sdc/sdf.h"
#include "core/diag.h"
#include "metrics/metrics_internal.h"

typedef sdc__xform xform;

/* Mean of sqrt(d2[i]) over i (deterministic). */
static double mean_sqrt(const double *d2, size_t n, double *tmp, int threads)
{
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long i = 0; i < (long long)n; i++) tmp[i] = sqrt(d2[i]);
    return sdc__sum(tmp, n, threads) / (double)n;
}

static double mean_of(const double *x, size_t n, int threads)
{
    return sdc__sum(x, n, threads) / (double)n;
}

static size_t count_below(const double *d2, size_t n, double tau)
{
    size_t c = 0;
    for (size_t i = 0; i < n; i++) c += sqrt(d2[i]) < tau;
    return c;
}

static double f1_of(double p, double r)
{
    return p + r > 0 ? 2 * p * r / (p + r) : 0.0;
}

/* Nearest-sample distances both ways between point sets a (na) and b (nb): d2_ab[i] for a[i]
 * to b, d2_ba for b to a, with the nearest indices when the idx arrays are non-NULL. */
static sdc_status nearest_both(const double *a, size_t na, const double *b, size_t nb,
                               int threads, double *d2_ab, size_t *idx_ab, double *d2_ba,
                               size_t *idx_ba)
{
    sdc_kdtree ta, tb;
    sdc_status st = sdc_kdtree_build(&ta, a, na);
    if (st) return st;
    st = sdc_kdtree_build(&tb, b, nb);
    if (st) {
        sdc_kdtree_free(&ta);
        return st;
    }
    st = sdc_kdtree_nearest_many(&tb, a, na, INFINITY, threads, idx_ab, d2_ab);
    if (!st) st = sdc_kdtree_nearest_many(&ta, b, nb, INFINITY, threads, idx_ba, d2_ba);
    sdc_kdtree_free(&ta);
    sdc_kdtree_free(&tb);
    return st;
}

/* Gathers the flagged points of p (n) into out; returns the count. */
static size_t gather(const double *p, const uint8_t *flag, size_t n, double *out)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++)
        if (flag[i]) {
            memcpy(out + 3 * k, p + 3 * i, 3 * sizeof *out);
            k++;
        }
    return k;
}

/* Occupancy of mesh m (mapped by x) at the nodes of dom: inside = negative signed distance
 * (generalised winding number >= 0.5, sdc/sdf.h). Writes occ[node]. */
static sdc_status occupancy(const sdc_mesh *m, const xform *x, const sdc_sdf_domain *dom,
                            double beta, int threads, uint8_t *occ, sdc_diag *diag)
{
    sdc_sdf_transform xf = { x->s, { x->t[0], x->t[1], x->t[2] } };
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.threads = threads;
    o.beta = beta;
    o.sign = SDC_SDF_SIGN_AUTO;
    sdc_grid g;
    sdc_status st = sdc_sdf_from_mesh(m, &xf, dom, &o, &g, NULL, diag);
    if (st) return st;
    size_t n = g.nx * g.ny * g.nz;
    for (size_t i = 0; i < n; i++) occ[i] = g.values[i] < 0;
    sdc_grid_free(&g);
    return SDC_OK;
}

/* Reorders samples (points and normals, n each) by their triangle (a stable counting sort):
 * neighbouring queries then hit neighbouring tree nodes, which is what the BVH's hint chain
 * and the caches need. The order is a function of the samples, so results stay deterministic. */
static sdc_status sort_by_triangle(double *pts, double *nrm, const uint32_t *tri, size_t n,
                                   size_t nt)
{
    size_t *start = calloc(nt + 1, sizeof *start);
    double *tmp = malloc(n * 6 * sizeof *tmp);
    if (!start || !tmp) {
        free(start);
        free(tmp);
        return SDC_ERR_NOMEM;
    }
    for (size_t i = 0; i < n; i++) start[tri[i] + 1]++;
    for (size_t t = 0; t < nt; t++) start[t + 1] += start[t];
    for (size_t i = 0; i < n; i++) {
        size_t d = start[tri[i]]++;
        memcpy(tmp + 6 * d, pts + 3 * i, 3 * sizeof *tmp);
        memcpy(tmp + 6 * d + 3, nrm + 3 * i, 3 * sizeof *tmp);
    }
    for (size_t i = 0; i < n; i++) {
        memcpy(pts + 3 * i, tmp + 6 * i, 3 * sizeof *tmp);
        memcpy(nrm + 3 * i, tmp + 6 * i + 3, 3 * sizeof *tmp);
    }
    free(start);
    free(tmp);
    return SDC_OK;
}

/* Progress before stage k of sdc_eval (metrics.h). */
static void stage(const sdc_eval_options *o, size_t k, const char *name)
{
    if (o->progress) o->progress(o->progress_user, name, k, SDC_EVAL_STAGES);
}

/* "evaluation failed: <status>" for a failure of a library call or an allocation. */
static sdc_status eval_fail(sdc_diag *diag, sdc_status st)
{
    return sdc__fail(diag, st, 0, -1, "evaluation failed: %s", sdc_status_str(st));
}

/* The options with defaults filled in; SDC_ERR_INVALID for one out of range. */
static sdc_status resolve_options(const sdc_eval_options *opt, sdc_eval_options *o,
                                  sdc_diag *diag)
{
    memset(o, 0, sizeof *o);
    if (opt) *o = *opt;
    if (o->samples == 0) o->samples = 100000;
    if (o->threads <= 0) o->threads = 1;
    if (!(o->f1_tau > 0)) o->f1_tau = 0.003;
    if (!(o->edge_radius > 0)) o->edge_radius = 0.004;
    if (!(o->edge_cos > 0)) o->edge_cos = 0.2;
    if (o->lsdp_res <= 0) o->lsdp_res = 64;
    if (!(o->lsdp_band > 0)) o->lsdp_band = 2;
    if (o->iou_res <= 0) o->iou_res = 64;
    if (!(o->winding_beta > 0)) o->winding_beta = 2;
    if (!(o->margin > 0)) o->margin = SDC_SDF_DEFAULT_MARGIN;
    if (o->samples >= UINT32_MAX || o->lsdp_res > 1024 || o->iou_res < 2 || o->iou_res > 1024 ||
        !isfinite(o->f1_tau) || !isfinite(o->edge_radius) || !isfinite(o->lsdp_band) ||
        !(o->margin < 0.5))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "an evaluation option is out of range");
    return SDC_OK;
}

/* What the stages share: both meshes and their maps, the samples (p: prediction, g: GT) and
 * the per-sample buffers, and the BVHs over the meshes. */
typedef struct eval_ws {
    const sdc_mesh *pred, *gt;
    const sdc_eval_options *o;
    xform xp, xg;
    size_t n;
    int th;
    double *gp, *gn, *pp, *pn;   /* samples, normals [n][3] */
    double *d2_pg, *d2_gp;       /* squared nearest-sample distances [n] */
    double *s2_pg, *s2_gp;       /* squared nearest-surface distances [n] */
    double *tmp;                 /* scratch [n] */
    size_t *i_pg, *i_gp;         /* nearest sample indices [n] */
    uint8_t *ef_p, *ef_g;        /* edge-point flags [n] */
    uint32_t *stri;              /* sample triangles [n] */
    sdc_bvh bp, bg;
} eval_ws;

static void ws_free(eval_ws *w)
{
    sdc_bvh_free(&w->bp);
    sdc_bvh_free(&w->bg);
    free(w->gp);
    free(w->gn);
    free(w->pp);
    free(w->pn);
    free(w->d2_pg);
    free(w->d2_gp);
    free(w->s2_pg);
    free(w->s2_gp);
    free(w->tmp);
    free(w->i_pg);
    free(w->i_gp);
    free(w->ef_p);
    free(w->ef_g);
    free(w->stri);
}

static sdc_status ws_alloc(eval_ws *w)
{
    const size_t n = w->n;
    w->gp = malloc(n * 3 * sizeof *w->gp);
    w->gn = malloc(n * 3 * sizeof *w->gn);
    w->pp = malloc(n * 3 * sizeof *w->pp);
    w->pn = malloc(n * 3 * sizeof *w->pn);
    w->d2_pg = malloc(n * sizeof *w->d2_pg);
    w->d2_gp = malloc(n * sizeof *w->d2_gp);
    w->s2_pg = malloc(n * sizeof *w->s2_pg);
    w->s2_gp = malloc(n * sizeof *w->s2_gp);
    w->tmp = malloc(n * sizeof *w->tmp);
    w->i_pg = malloc(n * sizeof *w->i_pg);
    w->i_gp = malloc(n * sizeof *w->i_gp);
    w->ef_p = malloc(n);
    w->ef_g = malloc(n);
    w->stri = malloc(n * sizeof *w->stri);
    if (!w->stri || !w->gp || !w->gn || !w->pp || !w->pn || !w->d2_pg || !w->d2_gp ||
        !w->s2_pg || !w->s2_gp || !w->tmp || !w->i_pg || !w->i_gp || !w->ef_p || !w->ef_g)
        return SDC_ERR_NOMEM;
    return SDC_OK;
}

/* Stage 0: n area-uniform samples of each surface, sorted by triangle. The GT's stream (0)
 * depends only on the seed. */
static sdc_status stage_sampling(eval_ws *w, sdc_diag *diag)
{
    const sdc_eval_options *o = w->o;
    sdc_status st = sdc_surface_sample(w->gt, w->n, o->seed, 0, w->xg.s, w->xg.t, w->th, w->gp,
                                       w->gn, w->stri);
    if (!st) st = sort_by_triangle(w->gp, w->gn, w->stri, w->n, w->gt->nt);
    if (st)
        return sdc__fail(diag, st, 0, -1, "cannot sample the ground-truth mesh: %s",
                         st == SDC_ERR_INVALID ? "it has zero surface area" : sdc_status_str(st));
    st = sdc_surface_sample(w->pred, w->n, o->seed, 1, w->xp.s, w->xp.t, w->th, w->pp, w->pn,
                            w->stri);
    if (!st) st = sort_by_triangle(w->pp, w->pn, w->stri, w->n, w->pred->nt);
    if (st)
        return sdc__fail(diag, st, 0, -1, "cannot sample the predicted mesh: %s",
                         st == SDC_ERR_INVALID ? "it has zero surface area" : sdc_status_str(st));
    return SDC_OK;
}

/* Stage 1, sample to sample: CD (and NDC's squared CD), NC, F1. */
static sdc_status stage_nearest_samples(eval_ws *w, sdc_eval_result *r, sdc_diag *diag)
{
    const size_t n = w->n;
    const int th = w->th;
    double *tmp = w->tmp;
    sdc_status st = nearest_both(w->pp, n, w->gp, n, th, w->d2_pg, w->i_pg, w->d2_gp, w->i_gp);
    if (st) return eval_fail(diag, st);
    r->cd_pred_to_gt = mean_sqrt(w->d2_pg, n, tmp, th);
    r->cd_gt_to_pred = mean_sqrt(w->d2_gp, n, tmp, th);
    r->cd = r->cd_pred_to_gt + r->cd_gt_to_pred;
    r->cd_squared = mean_of(w->d2_pg, n, th) + mean_of(w->d2_gp, n, th);
    const double *pn = w->pn, *gn = w->gn;
    const size_t *i_pg = w->i_pg, *i_gp = w->i_gp;
#pragma omp parallel for num_threads(th) schedule(static)
    for (long long i = 0; i < (long long)n; i++) {
        const double *a = pn + 3 * i, *b = gn + 3 * i_pg[i];
        tmp[i] = fabs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
    }
    double nc_pg = mean_of(tmp, n, th);
#pragma omp parallel for num_threads(th) schedule(static)
    for (long long i = 0; i < (long long)n; i++) {
        const double *a = gn + 3 * i, *b = pn + 3 * i_gp[i];
        tmp[i] = fabs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
    }
    r->nc = 0.5 * (nc_pg + mean_of(tmp, n, th));
    r->precision = (double)count_below(w->d2_pg, n, w->o->f1_tau) / (double)n;
    r->recall = (double)count_below(w->d2_gp, n, w->o->f1_tau) / (double)n;
    r->f1 = f1_of(r->precision, r->recall);
    return SDC_OK;
}

/* Stage 2, sample to surface: the BVHs over both meshes, p2s and LSD-A. */
static sdc_status stage_sample_to_surface(eval_ws *w, sdc_eval_result *r, sdc_diag *diag)
{
    const size_t n = w->n;
    const int th = w->th;
    sdc_status st = sdc_bvh_build_mesh(&w->bg, w->gt, w->xg.s, w->xg.t, NULL, diag);
    if (!st) st = sdc_bvh_build_mesh(&w->bp, w->pred, w->xp.s, w->xp.t, NULL, diag);
    if (!st) st = sdc_bvh_nearest_many(&w->bg, w->pp, n, INFINITY, th, w->s2_pg, NULL, NULL);
    if (!st) st = sdc_bvh_nearest_many(&w->bp, w->gp, n, INFINITY, th, w->s2_gp, NULL, NULL);
    if (st) return eval_fail(diag, st);
    r->p2s_pred_to_gt = mean_sqrt(w->s2_pg, n, w->tmp, th);
    r->p2s_gt_to_pred = mean_sqrt(w->s2_gp, n, w->tmp, th);
    r->p2s = r->p2s_pred_to_gt + r->p2s_gt_to_pred;
    r->lsd_a = r->p2s_gt_to_pred;
    return SDC_OK;
}

/* Stage 3, edge points: ECD, edge F1 and the GT edge points' distance to the prediction. */
static sdc_status stage_edges(eval_ws *w, sdc_eval_result *r, sdc_diag *diag)
{
    const sdc_eval_options *o = w->o;
    const size_t n = w->n;
    const int th = w->th;
    double *tmp = w->tmp;
    sdc_status st = sdc__edge_points(w->pp, w->pn, n, o->edge_radius, o->edge_cos, th, w->ef_p,
                                     &r->edge_pred);
    if (!st)
        st = sdc__edge_points(w->gp, w->gn, n, o->edge_radius, o->edge_cos, th, w->ef_g,
                              &r->edge_gt);
    if (st) return eval_fail(diag, st);
    r->edge_precision = r->edge_recall = r->edge_f1 = r->edge_to_surface = NAN;
    if (r->edge_gt == 0) {
        r->ecd_case = SDC_ECD_NO_GT_EDGES;
        r->ecd = 0.0;
        return SDC_OK;
    }
    size_t k = 0;
    for (size_t i = 0; i < n; i++)
        if (w->ef_g[i]) tmp[k++] = sqrt(w->s2_gp[i]);
    r->edge_to_surface = mean_of(tmp, k, th);
    if (r->edge_pred == 0) {
        r->ecd_case = SDC_ECD_NO_PRED_EDGES;
        r->ecd = NAN;
        r->edge_recall = 0.0;
        r->edge_f1 = 0.0;
        return SDC_OK;
    }
    double *ep = malloc(r->edge_pred * 3 * sizeof *ep);
    double *eg = malloc(r->edge_gt * 3 * sizeof *eg);
    if (!ep || !eg) {
        st = eval_fail(diag, SDC_ERR_NOMEM);
        goto done;
    }
    gather(w->pp, w->ef_p, n, ep);
    gather(w->gp, w->ef_g, n, eg);
    /* Reuse d2_pg / d2_gp (their first edge_* entries) for the edge sets. */
    double *d2_pg = w->d2_pg, *d2_gp = w->d2_gp;
    st = nearest_both(ep, r->edge_pred, eg, r->edge_gt, th, d2_pg, NULL, d2_gp, NULL);
    if (st) {
        st = eval_fail(diag, st);
        goto done;
    }
    r->ecd_case = SDC_ECD_OK;
    r->ecd = mean_sqrt(d2_pg, r->edge_pred, tmp, th) + mean_sqrt(d2_gp, r->edge_gt, tmp, th);
    r->edge_precision = (double)count_below(d2_pg, r->edge_pred, o->f1_tau) / (double)r->edge_pred;
    r->edge_recall = (double)count_below(d2_gp, r->edge_gt, o->f1_tau) / (double)r->edge_gt;
    r->edge_f1 = f1_of(r->edge_precision, r->edge_recall);
done:
    free(ep);
    free(eg);
    return st;
}

/* The evaluation cube: the GT's bounding box, centred, side 1.1 x its largest extent; sets
 * r->grid_lo and r->grid_cell (LSD-P's node spacing) and returns the side. */
static double eval_cube(const eval_ws *w, sdc_eval_result *r)
{
    double lo[3], hi[3], ext = 0;
    sdc__metrics_ref_bounds(w->gt, &w->xg, lo, hi);
    for (int a = 0; a < 3; a++) ext = fmax(ext, hi[a] - lo[a]);
    if (!(ext > 0)) ext = 1;
    double side = 1.1 * ext;
    for (int a = 0; a < 3; a++) r->grid_lo[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * side;
    r->grid_cell = side / w->o->lsdp_res;
    return side;
}

/* Stage 4, LSD-P: mean | |d_gt| - |d_pred| | over the cube's nodes within lsdp_band cells of
 * the GT surface. */
static sdc_status stage_lsdp(eval_ws *w, sdc_eval_result *r, sdc_diag *diag)
{
    const sdc_eval_options *o = w->o;
    const int th = w->th;
    const size_t R1 = (size_t)o->lsdp_res + 1, nn = R1 * R1 * R1;
    sdc_status st = SDC_OK;
    double *nodes = malloc(nn * 3 * sizeof *nodes);
    double *nd2 = malloc(nn * sizeof *nd2), *dp = NULL;
    if (!nodes || !nd2) {
        st = eval_fail(diag, SDC_ERR_NOMEM);
        goto done;
    }
    for (size_t i = 0; i < R1; i++)
        for (size_t j = 0; j < R1; j++)
            for (size_t k = 0; k < R1; k++) {
                double *q = nodes + 3 * ((i * R1 + j) * R1 + k);
                q[0] = r->grid_lo[0] + (double)i * r->grid_cell;
                q[1] = r->grid_lo[1] + (double)j * r->grid_cell;
                q[2] = r->grid_lo[2] + (double)k * r->grid_cell;
            }
    st = sdc_bvh_nearest_many(&w->bg, nodes, nn, o->lsdp_band * r->grid_cell, th, nd2, NULL,
                              NULL);
    if (st) {
        st = eval_fail(diag, st);
        goto done;
    }
    /* Compact the band nodes (in node order) and their |d_gt|. */
    size_t nb = 0;
    for (size_t q = 0; q < nn; q++)
        if (isfinite(nd2[q])) {
            memmove(nodes + 3 * nb, nodes + 3 * q, 3 * sizeof *nodes);
            nd2[nb] = sqrt(nd2[q]);
            nb++;
        }
    r->lsd_p_nodes = nb;
    if (nb) {
        dp = malloc(nb * sizeof *dp);
        if (!dp) {
            st = eval_fail(diag, SDC_ERR_NOMEM);
            goto done;
        }
        st = sdc_bvh_nearest_many(&w->bp, nodes, nb, INFINITY, th, dp, NULL, NULL);
        if (st) {
            st = eval_fail(diag, st);
            goto done;
        }
        for (size_t q = 0; q < nb; q++) dp[q] = fabs(nd2[q] - sqrt(dp[q]));
        r->lsd_p = mean_of(dp, nb, th);
    }
done:
    free(dp);
    free(nodes);
    free(nd2);
    return st;
}

/* Stage 5, IoU of the occupancy grids (iou_res^3 voxel centres of the cube of side `side`). */
static sdc_status stage_iou(eval_ws *w, double side, sdc_eval_result *r, sdc_diag *diag)
{
    const sdc_eval_options *o = w->o;
    const size_t R = (size_t)o->iou_res, nv = R * R * R;
    double hv = side / (double)R;
    sdc_sdf_domain dom;
    for (int a = 0; a < 3; a++) {
        dom.nodes[a] = R;
        dom.lo[a] = r->grid_lo[a] + 0.5 * hv;
        dom.hi[a] = r->grid_lo[a] + side - 0.5 * hv;
    }
    sdc_status st;
    uint8_t *occ_p = malloc(nv), *occ_g = malloc(nv);
    if (!occ_p || !occ_g) {
        st = eval_fail(diag, SDC_ERR_NOMEM);
        goto done;
    }
    st = occupancy(w->pred, &w->xp, &dom, o->winding_beta, w->th, occ_p, diag);
    if (!st) st = occupancy(w->gt, &w->xg, &dom, o->winding_beta, w->th, occ_g, diag);
    if (st) goto done;
    size_t a = 0, b = 0, both = 0, any = 0;
    for (size_t q = 0; q < nv; q++) {
        a += occ_p[q];
        b += occ_g[q];
        both += occ_p[q] & occ_g[q];
        any += occ_p[q] | occ_g[q];
    }
    r->occupied_pred = a;
    r->occupied_gt = b;
    r->occupied_both = both;
    r->iou = any ? (double)both / (double)any : NAN;
done:
    free(occ_p);
    free(occ_g);
    return st;
}

/* Stages 6 and 7, the meshes themselves: self-intersections, angles, topology. */
static sdc_status stage_meshes(eval_ws *w, sdc_eval_result *r, sdc_diag *diag)
{
    const sdc_eval_options *o = w->o;
    const sdc_mesh *pred = w->pred, *gt = w->gt;
    sdc_status st;
    stage(o, 6, "self-intersections");
    r->pred_vertices = pred->nv;
    r->pred_triangles = pred->nt;
    r->gt_vertices = gt->nv;
    r->gt_triangles = gt->nt;
    if (!(o->skip & SDC_EVAL_SKIP_SI)) {
        st = sdc_si_count(pred, w->th, &r->si_pred, NULL, NULL);
        if (st) return eval_fail(diag, st);
        r->si_done = 1;
        if (!(o->skip & SDC_EVAL_SKIP_GT_SI)) {
            st = sdc_si_count(gt, w->th, &r->si_gt, NULL, NULL);
            if (st) return eval_fail(diag, st);
            r->si_gt_done = 1;
        }
    }
    stage(o, 7, "mesh statistics");
    st = sdc_angle_stats_compute(pred, w->th, &r->angles_pred);
    if (!st) st = sdc_angle_stats_compute(gt, w->th, &r->angles_gt);
    if (!st) st = sdc_mesh_topology_compute(pred, &r->topo_pred);
    if (!st) st = sdc_mesh_topology_compute(gt, &r->topo_gt);
    if (st) return eval_fail(diag, st);
    return SDC_OK;
}

sdc_status sdc_eval(const sdc_mesh *pred, const sdc_mesh *gt, const sdc_eval_options *opt,
                    sdc_eval_result *out, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no result");
    sdc_status st = sdc__metrics_check_mesh(pred, "predicted", diag);
    if (!st) st = sdc__metrics_check_mesh(gt, "ground-truth", diag);
    if (st) return st;
    sdc_eval_options o;
    if ((st = resolve_options(opt, &o, diag))) return st;

    eval_ws w;
    memset(&w, 0, sizeof w);
    w.pred = pred;
    w.gt = gt;
    w.o = &o;
    w.n = o.samples;
    w.th = o.threads;
    sdc_eval_result r;
    memset(&r, 0, sizeof r);
    st = sdc__metrics_frame(gt, o.normalize, o.margin, &w.xp, &w.xg, diag);
    if (st) return st;
    r.samples = w.n;
    r.pred_scale = w.xp.s;
    r.gt_scale = w.xg.s;
    memcpy(r.pred_translate, w.xp.t, sizeof w.xp.t);
    memcpy(r.gt_translate, w.xg.t, sizeof w.xg.t);

    if ((st = ws_alloc(&w))) {
        st = eval_fail(diag, st);
        goto done;
    }
    stage(&o, 0, "sampling");
    if ((st = stage_sampling(&w, diag))) goto done;
    stage(&o, 1, "nearest samples");
    if ((st = stage_nearest_samples(&w, &r, diag))) goto done;
    stage(&o, 2, "sample to surface");
    if ((st = stage_sample_to_surface(&w, &r, diag))) goto done;
    stage(&o, 3, "edge points");
    if ((st = stage_edges(&w, &r, diag))) goto done;
    double side = eval_cube(&w, &r);
    r.lsd_p = NAN;
    stage(&o, 4, "LSD-P");
    if (!(o.skip & SDC_EVAL_SKIP_LSDP) && (st = stage_lsdp(&w, &r, diag))) goto done;
    r.iou = NAN;
    stage(&o, 5, "IoU");
    if (!(o.skip & SDC_EVAL_SKIP_IOU) && (st = stage_iou(&w, side, &r, diag))) goto done;
    if ((st = stage_meshes(&w, &r, diag))) goto done;

    *out = r;
    stage(&o, SDC_EVAL_STAGES, "done");
    st = SDC_OK;
done:
    ws_free(&w);
    return st;
}

void sdc_eval_options_default(sdc_eval_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->samples = 100000;
    o->threads = 1;
    o->f1_tau = 0.003;
    o->edge_radius = 0.004;
    o->edge_cos = 0.2;
    o->lsdp_res = 64;
    o->lsdp_band = 2.0;
    o->iou_res = 64;
    o->winding_beta = 2.0;
    o->normalize = SDC_EVAL_NORMALIZE_NONE;
    o->margin = SDC_SDF_DEFAULT_MARGIN;
}
