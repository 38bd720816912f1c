/* sdc_vertex_offsets: the signed offset of each predicted vertex from the ground-truth surface,
 * by the region (flat, curved, sharp) of the GT around its nearest GT point (docs/metrics.md,
 * "Vertex offsets").
 *
 * Legend: nv predicted vertices, processed in blocks of BLOCK consecutive vertices (the unit
 * of parallel work, each block's nearest-triangle queries chained by their hint); "slot" a
 * triangle's position in the GT BVH. Passes: the frame; the GT BVH with its winding
 * expansions; unit normals per slot; sharp edges (faces joined by vertex position, one bit
 * per triangle edge); per vertex, the signed distance, the nearest point c, and the GT
 * triangles whose boxes meet the cube [c - r, c + r] (distance to c, sharp edges within r,
 * largest normal turn within r); then the per-region statistics in vertex order. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/metrics.h"
#include "sdc/geom.h"
#include "sdc/sdf.h"
#include "core/diag.h"
#include "metrics/metrics_internal.h"

#define BLOCK 64

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Squared distance from p to the segment ab. */
static double seg_dist2(const double p[3], const double a[3], const double b[3])
{
    double ab[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] };
    double ap[3] = { p[0] - a[0], p[1] - a[1], p[2] - a[2] };
    double ll = dot3(ab, ab), t = ll > 0 ? dot3(ap, ab) / ll : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double d[3] = { ap[0] - t * ab[0], ap[1] - t * ab[1], ap[2] - t * ab[2] };
    return dot3(d, d);
}

/* ---- sharp edges -------------------------------------------------------------------------- */

typedef struct vkey {
    float x, y, z;
    uint32_t i;
} vkey;

static int cmp_vkey(const void *pa, const void *pb)
{
    const vkey *a = pa, *b = pb;
    if (a->x != b->x) return a->x < b->x ? -1 : 1;
    if (a->y != b->y) return a->y < b->y ? -1 : 1;
    if (a->z != b->z) return a->z < b->z ? -1 : 1;
    return a->i < b->i ? -1 : a->i > b->i;
}

typedef struct erec {
    uint32_t lo, hi;  /* position ids of the two ends, lo < hi */
    uint32_t slot;    /* the face */
    uint8_t e, fwd;   /* its edge number; 1 when it runs lo -> hi */
} erec;

static int cmp_erec(const void *pa, const void *pb)
{
    const erec *a = pa, *b = pb;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    if (a->slot != b->slot) return a->slot < b->slot ? -1 : 1;
    return (a->e > b->e) - (a->e < b->e);
}

/* flags[slot] bit e: edge e of the face at slot is sharp. Faces are joined by vertex position
 * (float equality: -0 == +0). nrm[slot] is the unit normal, all zero for a degenerate face.
 * *nsharp = undirected sharp edges. */
static sdc_status sharp_edges(const sdc_mesh *gt, const sdc_bvh *bvh, const double *nrm,
                              double sharp_cos, uint8_t *flags, size_t *nsharp)
{
    const size_t nv = gt->nv, nt = bvh->n_tris;
    vkey *vk = malloc((nv ? nv : 1) * sizeof *vk);
    uint32_t *pos = malloc((nv ? nv : 1) * sizeof *pos);
    uint32_t *slot_of = malloc(nt * sizeof *slot_of);
    erec *er = malloc(3 * nt * sizeof *er);
    if (!vk || !pos || !slot_of || !er) {
        free(vk);
        free(pos);
        free(slot_of);
        free(er);
        return SDC_ERR_NOMEM;
    }
    for (size_t i = 0; i < nv; i++) {
        vk[i].x = gt->verts[3 * i];
        vk[i].y = gt->verts[3 * i + 1];
        vk[i].z = gt->verts[3 * i + 2];
        vk[i].i = (uint32_t)i;
    }
    qsort(vk, nv, sizeof *vk, cmp_vkey);
    for (size_t k = 0, id = 0; k < nv; k++) {
        if (k > 0 && (vk[k - 1].x != vk[k].x || vk[k - 1].y != vk[k].y || vk[k - 1].z != vk[k].z))
            id = k;
        pos[vk[k].i] = (uint32_t)id;
    }
    for (size_t s = 0; s < nt; s++) slot_of[bvh->tri_index[s]] = (uint32_t)s;
    size_t ne = 0;
    for (size_t t = 0; t < nt; t++) {
        uint32_t s = slot_of[t];
        const double *n = nrm + 3 * (size_t)s;
        if (n[0] == 0 && n[1] == 0 && n[2] == 0) continue;
        for (int e = 0; e < 3; e++) {
            uint32_t a = pos[gt->tris[3 * t + e]], b = pos[gt->tris[3 * t + (e + 1) % 3]];
            if (a == b) continue;
            er[ne].lo = a < b ? a : b;
            er[ne].hi = a < b ? b : a;
            er[ne].slot = s;
            er[ne].e = (uint8_t)e;
            er[ne].fwd = a < b;
            ne++;
        }
    }
    qsort(er, ne, sizeof *er, cmp_erec);
    size_t count = 0;
    for (size_t g = 0; g < ne;) {
        size_t h = g + 1;
        while (h < ne && er[h].lo == er[g].lo && er[h].hi == er[g].hi) h++;
        int sharp = 0;
        for (size_t i = g; i < h; i++)
            for (size_t j = i + 1; j < h; j++) {
                double c = dot3(nrm + 3 * (size_t)er[i].slot, nrm + 3 * (size_t)er[j].slot);
                if (er[i].fwd == er[j].fwd) c = -c; /* misoriented pair: flip one normal */
                if (c < sharp_cos) {
                    flags[er[i].slot] |= (uint8_t)(1u << er[i].e);
                    flags[er[j].slot] |= (uint8_t)(1u << er[j].e);
                    sharp = 1;
                }
            }
        count += (size_t)sharp;
        g = h;
    }
    *nsharp = count;
    free(vk);
    free(pos);
    free(slot_of);
    free(er);
    return SDC_OK;
}

/* ---- statistics --------------------------------------------------------------------------- */

/* Statistics of x[0..n) (deterministic chunked sums); tmp holds n doubles. */
static sdc_offset_stats stats_of(const double *x, size_t n, double *tmp, int threads)
{
    sdc_offset_stats s;
    s.count = n;
    if (n == 0) {
        s.bias = s.std = s.mean_abs = s.max_abs = NAN;
        return s;
    }
    s.bias = sdc__sum(x, n, threads) / (double)n;
    double mx = 0;
    for (size_t i = 0; i < n; i++) {
        double d = x[i] - s.bias;
        tmp[i] = d * d;
        mx = fmax(mx, fabs(x[i]));
    }
    s.std = sqrt(sdc__sum(tmp, n, threads) / (double)n);
    for (size_t i = 0; i < n; i++) tmp[i] = fabs(x[i]);
    s.mean_abs = sdc__sum(tmp, n, threads) / (double)n;
    s.max_abs = mx;
    return s;
}

/* What measure_vertex needs: the prediction and its map, the GT's BVH (winding prepared), its
 * unit normals and sharp-edge flags per slot, the radius and the curvature threshold. */
typedef struct vo_ctx {
    const sdc_mesh *pred;
    const sdc__xform *xp;
    const sdc_bvh *bg;
    const double *nrm;
    const uint8_t *flags;
    double rad, r2, cos_curved, beta;
} vo_ctx;

/* Vertex i: its signed offset off[i] (negative inside the GT, by the winding number) from its
 * nearest GT point c, and its region cls[i]: sharp (a sharp GT edge within r of c), curved (a
 * normal within r turns more than the threshold from c's) or flat. *hint chains the BVH
 * queries; slots/cd2 (capacity *cap) are the caller's scratch, grown here. Returns 1 when
 * they cannot grow. */
static int measure_vertex(const vo_ctx *M, size_t i, uint32_t *hint, uint32_t **slots,
                          double **cd2, size_t *cap, double *off, uint8_t *cls)
{
    const sdc_bvh *bg = M->bg;
    const double rad = M->rad, r2 = M->r2;
    double p[3];
    for (int a = 0; a < 3; a++) p[a] = M->xp->s * (double)M->pred->verts[3 * i + a] + M->xp->t[a];
    sdc_bvh_hit hit;
    sdc_bvh_nearest(bg, p, INFINITY, *hint, &hit); /* always found: nt > 0 */
    *hint = hit.slot;
    double d = sqrt(hit.closest.dist2);
    if (sdc_bvh_winding(bg, p, M->beta) >= 0.5) d = -d;
    off[i] = d;
    const double *c = hit.closest.point;
    double lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
        lo[a] = c[a] - rad;
        hi[a] = c[a] + rad;
    }
    size_t k = sdc_bvh_box_triangles(bg, lo, hi, *slots, *cap);
    if (k > *cap) {
        size_t nc = k + k / 2;
        uint32_t *ns = realloc(*slots, nc * sizeof *ns);
        if (ns) *slots = ns;
        double *nd = realloc(*cd2, nc * sizeof *nd);
        if (nd) *cd2 = nd;
        if (!ns || !nd) return 1;
        *cap = nc;
        k = sdc_bvh_box_triangles(bg, lo, hi, *slots, *cap);
    }
    const uint32_t *sl = *slots;
    double *cd = *cd2;
    /* Pass 1: distances to c, sharp edges within r, the reference normal. */
    int sharp = 0;
    const double *n0 = M->nrm + 3 * (size_t)hit.slot;
    int have_ref = !(n0[0] == 0 && n0[1] == 0 && n0[2] == 0);
    double ref_d2 = INFINITY;
    size_t ref_tri = SIZE_MAX;
    for (size_t q = 0; q < k; q++) {
        uint32_t s = sl[q];
        const double *v = bg->tri_verts + 9 * (size_t)s;
        double e2 = sdc_tri_closest_point(c, v, v + 3, v + 6, NULL);
        cd[q] = e2;
        if (e2 > r2) continue;
        for (int e = 0; e < 3 && !sharp; e++)
            if ((M->flags[s] >> e & 1) && seg_dist2(c, v + 3 * e, v + 3 * ((e + 1) % 3)) <= r2)
                sharp = 1;
        const double *ns = M->nrm + 3 * (size_t)s;
        if (!have_ref && !(ns[0] == 0 && ns[1] == 0 && ns[2] == 0) &&
            (e2 < ref_d2 || (e2 == ref_d2 && bg->tri_index[s] < ref_tri))) {
            ref_d2 = e2;
            ref_tri = bg->tri_index[s];
            n0 = ns;
        }
    }
    if (sharp) {
        cls[i] = SDC_REGION_SHARP;
        return 0;
    }
    /* Pass 2: the largest normal turn (|cos|) within r. */
    int curved = 0;
    if (have_ref || ref_tri != SIZE_MAX)
        for (size_t q = 0; q < k && !curved; q++) {
            if (cd[q] > r2) continue;
            const double *ns = M->nrm + 3 * (size_t)sl[q];
            if (ns[0] == 0 && ns[1] == 0 && ns[2] == 0) continue;
            curved = fabs(dot3(ns, n0)) < M->cos_curved;
        }
    cls[i] = curved ? SDC_REGION_CURVED : SDC_REGION_FLAT;
    return 0;
}

/* Unit normals per BVH slot, zero for a degenerate face; returns the non-degenerate count. */
static size_t slot_normals(const sdc_bvh *bg, double *nrm)
{
    size_t good = 0;
    for (size_t s = 0; s < bg->n_tris; s++) {
        const double *v = bg->tri_verts + 9 * s;
        double u[3] = { v[3] - v[0], v[4] - v[1], v[5] - v[2] };
        double w[3] = { v[6] - v[0], v[7] - v[1], v[8] - v[2] };
        double c[3] = { u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                        u[0] * w[1] - u[1] * w[0] };
        double l = sqrt(dot3(c, c));
        for (int a = 0; a < 3; a++) nrm[3 * s + a] = l > 0 ? c[a] / l : 0;
        good += l > 0;
    }
    return good;
}

/* The statistics of the offsets of each region in vertex order, then of all of them, and
 * the unreferenced count; sorted and tmp are [nv] scratch. */
static void region_stats(const double *off, const uint8_t *cls, size_t nv, int th,
                         double *sorted, double *tmp, sdc_vertex_offset_result *r)
{
    size_t n_all = 0;
    for (int g = 0; g < SDC_REGION_COUNT; g++) {
        size_t k = 0;
        for (size_t i = 0; i < nv; i++)
            if (cls[i] == g) sorted[k++] = off[i];
        r->region[g] = stats_of(sorted, k, tmp, th);
        n_all += k;
    }
    {
        size_t k = 0;
        for (size_t i = 0; i < nv; i++)
            if (cls[i] != SDC_REGION_NONE) sorted[k++] = off[i];
        r->all = stats_of(sorted, k, tmp, th);
    }
    r->unreferenced = nv - n_all;
}

/* ---- the measure -------------------------------------------------------------------------- */

sdc_status sdc_vertex_offsets(const sdc_mesh *pred, const sdc_mesh *gt,
                              const sdc_vertex_offset_options *opt,
                              sdc_vertex_offset_result *out, double *offset, uint8_t *region,
                              sdc_diag *diag)
{
    if (!opt || !out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no options or no result");
    sdc_status st = sdc__metrics_check_mesh(pred, "predicted", diag);
    if (!st) st = sdc__metrics_check_mesh(gt, "ground-truth", diag);
    if (st) return st;
    sdc_vertex_offset_options o = *opt;
    if (!(o.sharp_cos > 0)) o.sharp_cos = 0.2;
    if (!(o.curved_deg > 0)) o.curved_deg = 2;
    if (!(o.winding_beta > 0)) o.winding_beta = 2;
    if (o.threads <= 0) o.threads = 1;
    if (!(o.margin > 0)) o.margin = SDC_SDF_DEFAULT_MARGIN;
    if (!(o.radius > 0) || !isfinite(o.radius) || !(o.sharp_cos <= 1) || !(o.curved_deg < 90) ||
        !(o.margin < 0.5))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "a vertex-offset option is out of range (radius %g)", o.radius);
    const int th = o.threads;
    sdc__xform xp, xg;
    st = sdc__metrics_frame(gt, o.normalize, o.margin, &xp, &xg, diag);
    if (st) return st;

    sdc_vertex_offset_result r;
    memset(&r, 0, sizeof r);
    r.radius = o.radius;
    r.pred_scale = xp.s;
    r.gt_scale = xg.s;
    memcpy(r.pred_translate, xp.t, sizeof xp.t);
    memcpy(r.gt_translate, xg.t, sizeof xg.t);

    const size_t nv = pred->nv;
    sdc_bvh bg;
    memset(&bg, 0, sizeof bg);
    double *nrm = NULL, *off = NULL, *sorted = NULL, *tmp = NULL;
    uint8_t *flags = NULL, *cls = NULL;
    st = sdc_bvh_build_mesh(&bg, gt, xg.s, xg.t, NULL, diag);
    if (st) return st;
    st = sdc_bvh_prepare_winding(&bg);
    if (st) goto lib_fail;
    const size_t nt = bg.n_tris;
    st = SDC_ERR_NOMEM;
    nrm = malloc(3 * nt * sizeof *nrm);
    flags = calloc(nt, 1);
    off = malloc((nv ? nv : 1) * sizeof *off);
    cls = malloc(nv ? nv : 1);
    if (!nrm || !flags || !off || !cls) goto lib_fail;

    /* Unit normals per slot, zero for a degenerate face. */
    if (!slot_normals(&bg, nrm)) {
        st = sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                       "the ground-truth mesh has no triangle of non-zero area");
        goto fail;
    }
    st = sharp_edges(gt, &bg, nrm, o.sharp_cos, flags, &r.gt_sharp_edges);
    if (st) goto lib_fail;

    /* Referenced vertices: cls = 0 until measured. */
    memset(cls, SDC_REGION_NONE, nv);
    for (size_t i = 0; i < 3 * pred->nt; i++) cls[pred->tris[i]] = 0;

    const vo_ctx M = { pred, &xp, &bg, nrm, flags, o.radius, o.radius * o.radius,
                       cos(o.curved_deg * (3.14159265358979323846 / 180.0)), o.winding_beta };
    const long long nblocks = (long long)((nv + BLOCK - 1) / BLOCK);
    int oom = 0;
#pragma omp parallel num_threads(th) reduction(| : oom)
    {
        size_t cap = 256;
        uint32_t *slots = malloc(cap * sizeof *slots);
        double *cd2 = malloc(cap * sizeof *cd2);
        if (!slots || !cd2) oom = 1;
#pragma omp for schedule(dynamic, 4)
        for (long long b = 0; b < nblocks; b++) {
            if (oom) continue;
            size_t i0 = (size_t)b * BLOCK, i1 = i0 + BLOCK < nv ? i0 + BLOCK : nv;
            uint32_t hint = SDC_BVH_NO_HINT;
            for (size_t i = i0; i < i1; i++) {
                if (cls[i] == SDC_REGION_NONE) {
                    off[i] = NAN;
                    continue;
                }
                if (measure_vertex(&M, i, &hint, &slots, &cd2, &cap, off, cls)) {
                    oom = 1;
                    break;
                }
            }
        }
        free(slots);
        free(cd2);
    }
    if (oom) {
        st = SDC_ERR_NOMEM;
        goto lib_fail;
    }

    /* Statistics: the offsets of each region in vertex order, then all of them. */
    st = SDC_ERR_NOMEM;
    sorted = malloc((nv ? nv : 1) * sizeof *sorted);
    tmp = malloc((nv ? nv : 1) * sizeof *tmp);
    if (!sorted || !tmp) goto lib_fail;
    region_stats(off, cls, nv, th, sorted, tmp, &r);
    if (offset) memcpy(offset, off, nv * sizeof *off);
    if (region) memcpy(region, cls, nv);
    *out = r;
    st = SDC_OK;
    goto done;
lib_fail:
    sdc__fail(diag, st, 0, -1, "vertex offsets failed: %s", sdc_status_str(st));
fail:
done:
    sdc_bvh_free(&bg);
    free(nrm);
    free(flags);
    free(off);
    free(cls);
    free(sorted);
    free(tmp);
    return st;
}

void sdc_vertex_offset_options_default(sdc_vertex_offset_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->sharp_cos = 0.2;
    o->curved_deg = 2.0;
    o->winding_beta = 2.0;
    o->threads = 1;
    o->normalize = SDC_EVAL_NORMALIZE_NONE;
    o->margin = SDC_SDF_DEFAULT_MARGIN;
}
