/* The rasteriser: project the vertices, shade each face once (flat), bin the triangles into
 * bands of image rows (count, scan, fill in triangle order), then fill each band's z-buffer of
 * supersamples with exact integer edge functions and average the samples into pixels.
 *
 * Legend: W, H image pixels; ss samples per pixel per axis; Ws = W ss, Hs = H ss samples;
 * SUB fixed-point steps per sample; a band is B pixel rows (B ss sample rows). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#include "render/render_internal.h"

#define SUB 256                 /* vertices snap to 1/SUB of a sample */
#define FAR ((int64_t)1 << 20)  /* farthest drawable vertex from the image centre, in samples */
#define NONE UINT32_MAX         /* sample covered by no triangle */

typedef struct raster {
    const sdc_render_options *o;
    const sdc_mesh *m;
    int Ws, Hs, ss, B;
    int32_t *vx, *vy;     /* nv: fixed-point sample coordinates */
    double *vk;           /* nv: depth key (larger is nearer) */
    uint8_t *vok;         /* nv: 1 if drawable */
    int32_t *ty0, *ty1;   /* nt: sample rows a triangle may cover (ty0 > ty1: not drawn) */
    unsigned char *tcol;  /* nt*3: shaded face colour */
    size_t *boff;         /* nb+1: start of each band's triangle list in bref */
    uint32_t *bref;       /* triangle indices per band, in index order */
} raster;

static int64_t floor_div(int64_t a, int64_t b)
{
    int64_t q = a / b;
    return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
}

/* First and last sample index whose centre (i SUB + SUB/2) lies in [lo, hi] (fixed point). */
static void sample_range(int64_t lo, int64_t hi, int64_t *i0, int64_t *i1)
{
    *i0 = -floor_div(-(lo - SUB / 2), SUB);
    *i1 = floor_div(hi - SUB / 2, SUB);
}

static void normalize3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0)
        for (int a = 0; a < 3; a++) v[a] /= l;
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Screen area sign, sample-row range and shaded colour of triangle t. */
static void setup_triangle(raster *R, const sdc__camera *cam, const double fill[3],
                           const uint8_t *flags, size_t t)
{
    const sdc_render_options *o = R->o;
    const uint32_t *v = R->m->tris + 3 * t;
    R->ty0[t] = 1;
    R->ty1[t] = 0;
    memset(R->tcol + 3 * t, 0, 3);
    if (!R->vok[v[0]] || !R->vok[v[1]] || !R->vok[v[2]]) return;
    int64_t x0 = R->vx[v[0]], y0 = R->vy[v[0]], x1 = R->vx[v[1]], y1 = R->vy[v[1]];
    int64_t x2 = R->vx[v[2]], y2 = R->vy[v[2]];
    int64_t A = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
    if (A == 0) return;
    int64_t lx = x0 < x1 ? x0 : x1, hx = x0 > x1 ? x0 : x1;
    int64_t ly = y0 < y1 ? y0 : y1, hy = y0 > y1 ? y0 : y1;
    lx = x2 < lx ? x2 : lx, hx = x2 > hx ? x2 : hx;
    ly = y2 < ly ? y2 : ly, hy = y2 > hy ? y2 : hy;
    int64_t i0, i1, j0, j1;
    sample_range(lx, hx, &i0, &i1);
    sample_range(ly, hy, &j0, &j1);
    if (i0 < 0) i0 = 0;
    if (j0 < 0) j0 = 0;
    if (i1 > R->Ws - 1) i1 = R->Ws - 1;
    if (j1 > R->Hs - 1) j1 = R->Hs - 1;
    if (i0 > i1 || j0 > j1) return;
    R->ty0[t] = (int32_t)j0;
    R->ty1[t] = (int32_t)j1;
    /* Counter-clockwise seen from the camera is a negative area with image y pointing down. */
    int front = A < 0;
    const float *p0 = R->m->verts + 3 * (size_t)v[0], *p1 = R->m->verts + 3 * (size_t)v[1];
    const float *p2 = R->m->verts + 3 * (size_t)v[2];
    double e1[3], e2[3], n[3], head[3];
    for (int a = 0; a < 3; a++) {
        e1[a] = (double)p1[a] - p0[a];
        e2[a] = (double)p2[a] - p0[a];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    normalize3(n);
    if (!front)
        for (int a = 0; a < 3; a++) n[a] = -n[a];
    if (cam->perspective) {
        for (int a = 0; a < 3; a++)
            head[a] = cam->c[a] + cam->dist * cam->d[a] - ((double)p0[a] + p1[a] + p2[a]) / 3;
        normalize3(head);
    } else {
        memcpy(head, cam->d, sizeof head);
    }
    double i = 0.22 + 0.62 * fmax(0, dot3(n, head)) + 0.30 * fmax(0, dot3(n, fill));
    if (i > 1) i = 1;
    const unsigned char *base = front ? o->front : o->back;
    if (flags && flags[t]) base = o->flag_rgb[flags[t] > 3 ? 2 : flags[t] - 1];
    for (int a = 0; a < 3; a++) R->tcol[3 * t + a] = (unsigned char)lround(base[a] * i);
}

/* Fills band b: kb, ib, wb are the band's z-buffer (Ws * B ss samples); writes its pixels. */
static void raster_band(const raster *R, int b, double *kb, uint32_t *ib, uint8_t *wb,
                        unsigned char *rgb)
{
    const sdc_render_options *o = R->o;
    const int Ws = R->Ws, ss = R->ss, BR = R->B * ss;
    const int sy0 = b * BR, sy1 = (sy0 + BR < R->Hs ? sy0 + BR : R->Hs) - 1;
    const size_t nsamp = (size_t)Ws * (size_t)(sy1 - sy0 + 1);
    for (size_t s = 0; s < nsamp; s++) {
        kb[s] = -INFINITY;
        ib[s] = NONE;
    }
    memset(wb, 0, nsamp);
    const double hw = 0.5 * o->wire_width * ss * SUB; /* half line width, fixed point */
    for (size_t r = R->boff[b]; r < R->boff[b + 1]; r++) {
        uint32_t t = R->bref[r];
        const uint32_t *v = R->m->tris + 3 * (size_t)t;
        int64_t X[3], Y[3];
        double K[3];
        for (int k = 0; k < 3; k++) {
            X[k] = R->vx[v[k]];
            Y[k] = R->vy[v[k]];
            K[k] = R->vk[v[k]];
        }
        int64_t A = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0]);
        if (A < 0) { /* make the area positive: swap vertices 1 and 2 */
            int64_t tx = X[1], ty = Y[1];
            double tk = K[1];
            X[1] = X[2], Y[1] = Y[2], K[1] = K[2];
            X[2] = tx, Y[2] = ty, K[2] = tk;
            A = -A;
        }
        int64_t lx = X[0], hx = X[0];
        for (int k = 1; k < 3; k++) {
            lx = X[k] < lx ? X[k] : lx;
            hx = X[k] > hx ? X[k] : hx;
        }
        int64_t i0, i1;
        sample_range(lx, hx, &i0, &i1);
        if (i0 < 0) i0 = 0;
        if (i1 > Ws - 1) i1 = Ws - 1;
        int j0 = R->ty0[t] > sy0 ? R->ty0[t] : sy0, j1 = R->ty1[t] < sy1 ? R->ty1[t] : sy1;
        /* Edge k runs from vertex k+1 to k+2: E_k(p) = ex (py - ay) - ey (px - ax) > 0 inside,
         * and E_k / A is the barycentric weight of vertex k. A sample exactly on the edge
         * belongs to the triangle only when (ey > 0 || (ey == 0 && ex < 0)): the neighbour
         * across a shared edge traverses it the other way, so exactly one of the two owns it. */
        int64_t ex[3], ey[3], ax[3], ay[3], bias[3];
        double thr[3];
        for (int k = 0; k < 3; k++) {
            int a = (k + 1) % 3, c = (k + 2) % 3;
            ax[k] = X[a], ay[k] = Y[a];
            ex[k] = X[c] - X[a], ey[k] = Y[c] - Y[a];
            bias[k] = (ey[k] > 0 || (ey[k] == 0 && ex[k] < 0)) ? 0 : -1;
            thr[k] = hw * sqrt((double)ex[k] * (double)ex[k] + (double)ey[k] * (double)ey[k]);
        }
        const double invA = 1.0 / (double)A;
        const int64_t px0 = i0 * SUB + SUB / 2;
        for (int j = j0; j <= j1; j++) {
            const int64_t py = (int64_t)j * SUB + SUB / 2;
            int64_t e[3];
            for (int k = 0; k < 3; k++) e[k] = ex[k] * (py - ay[k]) - ey[k] * (px0 - ax[k]);
            const int64_t dx0 = -ey[0] * SUB, dx1 = -ey[1] * SUB, dx2 = -ey[2] * SUB;
            size_t s = (size_t)(j - sy0) * (size_t)Ws + (size_t)i0;
            for (int64_t i = i0; i <= i1; i++, s++, e[0] += dx0, e[1] += dx1, e[2] += dx2) {
                if (((e[0] + bias[0]) | (e[1] + bias[1]) | (e[2] + bias[2])) < 0) continue;
                double key = ((double)e[0] * K[0] + (double)e[1] * K[1] + (double)e[2] * K[2]) *
                             invA;
                if (!(key > kb[s])) continue;
                kb[s] = key;
                ib[s] = t;
                if (o->wire)
                    wb[s] = (double)e[0] < thr[0] || (double)e[1] < thr[1] ||
                            (double)e[2] < thr[2];
            }
        }
    }
    /* resolve: the rounded mean of each pixel's ss x ss samples */
    const int n = ss * ss, py0 = sy0 / ss, py1 = sy1 / ss;
    const int W = Ws / ss;
    for (int y = py0; y <= py1; y++)
        for (int x = 0; x < W; x++) {
            unsigned sum[3] = { 0, 0, 0 };
            for (int sj = 0; sj < ss; sj++) {
                size_t s = (size_t)(y * ss + sj - sy0) * (size_t)Ws + (size_t)x * (size_t)ss;
                for (int si = 0; si < ss; si++, s++) {
                    const unsigned char *c = ib[s] == NONE ? o->background
                                             : wb[s]       ? o->wire_rgb
                                                           : R->tcol + 3 * (size_t)ib[s];
                    sum[0] += c[0];
                    sum[1] += c[1];
                    sum[2] += c[2];
                }
            }
            unsigned char *p = rgb + ((size_t)y * (size_t)W + (size_t)x) * 3;
            for (int a = 0; a < 3; a++)
                p[a] = (unsigned char)((sum[a] + (unsigned)n / 2) / (unsigned)n);
        }
}

sdc_status sdc_render_mesh(const sdc_mesh *m, const uint8_t *flags,
                           const sdc_render_options *o, int threads, unsigned char *rgb)
{
    if (!m || !o || !rgb || (m->nv && !m->verts) || (m->nt && !m->tris)) return SDC_ERR_INVALID;
    if (o->wire && !(o->wire_width > 0 && o->wire_width <= 16)) return SDC_ERR_INVALID;
    if (m->nt >= NONE) return SDC_ERR_RANGE;
    for (size_t i = 0; i < 3 * m->nt; i++)
        if (m->tris[i] >= m->nv) return SDC_ERR_INVALID;
    for (size_t i = 0; i < 3 * m->nv; i++)
        if (!isfinite(m->verts[i])) return SDC_ERR_NUMERIC;
    double lo[3], hi[3];
    if (o->fit_bounds) {
        memcpy(lo, o->lo, sizeof lo);
        memcpy(hi, o->hi, sizeof hi);
    } else if (sdc_mesh_bounds(m, lo, hi)) {
        return SDC_ERR_INVALID;
    }
    sdc__camera cam;
    sdc_status st = sdc__camera_fit(&cam, o, lo, hi);
    if (st) return st;
    int nth = threads > 0 ? threads : 1;
    raster R = { 0 };
    R.o = o;
    R.m = m;
    R.ss = o->ss;
    R.Ws = o->width * o->ss;
    R.Hs = o->height * o->ss;
    R.B = 65536 / (R.Ws * R.ss);
    R.B = R.B < 1 ? 1 : R.B > 64 ? 64 : R.B;
    const int BR = R.B * R.ss, nb = (o->height + R.B - 1) / R.B;
    const size_t band_samples = (size_t)R.Ws * (size_t)BR;
    if (nth > nb) nth = nb;
    size_t nv = m->nv ? m->nv : 1, nt = m->nt ? m->nt : 1;
    double *kb = NULL;
    uint32_t *ib = NULL;
    uint8_t *wb = NULL;
    size_t *count = NULL;
    R.vx = malloc(nv * sizeof *R.vx);
    R.vy = malloc(nv * sizeof *R.vy);
    R.vk = malloc(nv * sizeof *R.vk);
    R.vok = malloc(nv);
    R.ty0 = malloc(nt * sizeof *R.ty0);
    R.ty1 = malloc(nt * sizeof *R.ty1);
    R.tcol = malloc(nt * 3);
    R.boff = malloc(((size_t)nb + 1) * sizeof *R.boff);
    count = calloc((size_t)nb, sizeof *count);
    kb = malloc((size_t)nth * band_samples * sizeof *kb);
    ib = malloc((size_t)nth * band_samples * sizeof *ib);
    wb = malloc((size_t)nth * band_samples);
    st = SDC_ERR_NOMEM;
    if (!R.vx || !R.vy || !R.vk || !R.vok || !R.ty0 || !R.ty1 || !R.tcol || !R.boff || !count ||
        !kb || !ib || !wb)
        goto done;
    /* vertices to fixed-point samples; too far or behind the camera: not drawable */
    const double cxs = 0.5 * R.Ws, cys = 0.5 * R.Hs;
#pragma omp parallel for num_threads(nth) schedule(static)
    for (size_t i = 0; i < m->nv; i++) {
        double p[3] = { m->verts[3 * i], m->verts[3 * i + 1], m->verts[3 * i + 2] }, x, y, k;
        R.vok[i] = 0;
        R.vx[i] = R.vy[i] = 0;
        R.vk[i] = 0;
        if (!sdc__camera_project(&cam, p, &x, &y, &k)) continue;
        x *= R.ss;
        y *= R.ss;
        if (!(fabs(x - cxs) <= (double)FAR && fabs(y - cys) <= (double)FAR)) continue;
        R.vx[i] = (int32_t)llround(x * SUB);
        R.vy[i] = (int32_t)llround(y * SUB);
        R.vk[i] = k;
        R.vok[i] = 1;
    }
    double fill[3];
    for (int a = 0; a < 3; a++) fill[a] = -0.45 * cam.right[a] + 0.75 * cam.up[a] + 0.5 * cam.d[a];
    normalize3(fill);
#pragma omp parallel for num_threads(nth) schedule(static)
    for (size_t t = 0; t < m->nt; t++) setup_triangle(&R, &cam, fill, flags, t);
    /* bin: count per band, exclusive scan, fill in triangle order */
    for (size_t t = 0; t < m->nt; t++)
        for (int b = R.ty0[t] / BR; R.ty0[t] <= R.ty1[t] && b <= R.ty1[t] / BR; b++) count[b]++;
    R.boff[0] = 0;
    for (int b = 0; b < nb; b++) R.boff[b + 1] = R.boff[b] + count[b];
    R.bref = malloc((R.boff[nb] ? R.boff[nb] : 1) * sizeof *R.bref);
    if (!R.bref) goto done;
    memcpy(count, R.boff, (size_t)nb * sizeof *count);
    for (size_t t = 0; t < m->nt; t++)
        for (int b = R.ty0[t] / BR; R.ty0[t] <= R.ty1[t] && b <= R.ty1[t] / BR; b++)
            R.bref[count[b]++] = (uint32_t)t;
#pragma omp parallel num_threads(nth)
    {
        int id = 0;
#ifdef _OPENMP
        id = omp_get_thread_num();
#endif
        double *k = kb + (size_t)id * band_samples;
        uint32_t *ix = ib + (size_t)id * band_samples;
        uint8_t *w = wb + (size_t)id * band_samples;
#pragma omp for schedule(dynamic, 1)
        for (int b = 0; b < nb; b++) raster_band(&R, b, k, ix, w, rgb);
    }
    st = SDC_OK;
done:
    free(R.vx);
    free(R.vy);
    free(R.vk);
    free(R.vok);
    free(R.ty0);
    free(R.ty1);
    free(R.tcol);
    free(R.boff);
    free(R.bref);
    free(count);
    free(kb);
    free(ib);
    free(wb);
    return st;
}
