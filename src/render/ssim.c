/* Two meshes compared by their renderings (sdc_render_ssim, sdc/render.h): the same fitted
 * orthographic camera for both, each view rendered and compared by SSIM on its luma. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/render.h"
#include "sdc/image.h"

void sdc_render_ssim_options_default(sdc_render_ssim_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->views = 8;
    o->size = 256;
    o->ss = 2;
    o->azimuth0 = 30;
    o->elevation = 20;
    o->up = 1;
}

sdc_status sdc_render_ssim(const sdc_mesh *pred, const sdc_mesh *gt,
                           const sdc_render_ssim_options *o, int threads, double *mean,
                           double *per_view)
{
    sdc_render_ssim_options d;
    if (!o) {
        sdc_render_ssim_options_default(&d);
        o = &d;
    }
    if (!pred || !gt || !mean || o->views < 1 || o->views > 64 || o->size < 11 ||
        o->size > SDC_RENDER_MAX_SIDE || gt->nt == 0 || gt->nv == 0)
        return SDC_ERR_INVALID;
    /* gt's box over its referenced vertices */
    double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
    for (size_t t = 0; t < 3 * gt->nt; t++) {
        if (gt->tris[t] >= gt->nv) return SDC_ERR_INVALID;
        const float *v = gt->verts + 3 * (size_t)gt->tris[t];
        for (int a = 0; a < 3; a++) {
            if (!isfinite(v[a])) return SDC_ERR_NUMERIC;
            lo[a] = v[a] < lo[a] ? v[a] : lo[a];
            hi[a] = v[a] > hi[a] ? v[a] : hi[a];
        }
    }
    sdc_render_options ro;
    sdc_render_options_default(&ro);
    ro.width = ro.height = o->size;
    ro.ss = o->ss;
    ro.up = o->up;
    ro.fit_bounds = 1;
    memcpy(ro.lo, lo, sizeof lo);
    memcpy(ro.hi, hi, sizeof hi);
    size_t px = (size_t)o->size * (size_t)o->size * 3;
    unsigned char *ia = malloc(px), *ib = malloc(px);
    if (!ia || !ib) {
        free(ia);
        free(ib);
        return SDC_ERR_NOMEM;
    }
    sdc_status st = SDC_OK;
    double sum = 0;
    for (int k = 0; k < o->views && !st; k++) {
        ro.azimuth = o->az ? o->az[k] : o->azimuth0 + 360.0 * k / o->views;
        ro.elevation = o->el ? o->el[k] : o->elevation;
        st = sdc_render_mesh(gt, NULL, &ro, threads, ib);
        if (!st) st = sdc_render_mesh(pred, NULL, &ro, threads, ia); /* empty: background */
        double s = 0;
        if (!st) st = sdc_ssim_rgb(ia, ib, o->size, o->size, threads, &s);
        if (!st && per_view) per_view[k] = s;
        sum += s;
    }
    if (!st) *mean = sum / o->views;
    free(ia);
    free(ib);
    return st;
}
