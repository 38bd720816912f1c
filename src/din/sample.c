/* Training samples of one shape for the DIN (sdc_din_sample_mesh): DeepSDF's recipe of surface
 * points with Gaussian offsets of two scales plus a share uniform in the box, exact signed
 * distances, stored inside points first.
 *
 * Legend: N points, the first N - U near the surface (split evenly among the non-zero sigmas,
 * in order), the last U uniform. Surface points come from sdc_surface_sample (a per-sample
 * hash, independent of the thread count); the offsets and the uniform points from two
 * sequential PCG32 streams of the seed; the distances from sdc_sdf_points (identical for any
 * thread count). Positions are rounded to float first, so each target is the exact distance
 * of the point the network sees. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "sdc/metrics.h"
#include "core/diag.h"
#include "din/din_internal.h"

void sdc_din_sample_options_default(sdc_din_sample_options *o)
{
    if (!o) return;
    memset(o, 0, sizeof *o);
    o->count = 100000;
    o->sigma[0] = 0.025;
    o->sigma[1] = 0.0079;
    o->uniform = 0.06;
    o->seed = 1;
    o->threads = 1;
    o->margin = SDC_SDF_DEFAULT_MARGIN;
}

sdc_status sdc_din_sample_mesh(const sdc_mesh *m, const sdc_sdf_transform *xf_in,
                               const sdc_din_sample_options *o, sdc_din_samples *out,
                               sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output given");
    memset(out, 0, sizeof *out);
    if (!m || !o) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no mesh or options given");
    int ns = 0;
    double sg[2]; /* the non-zero sigmas, in order */
    for (int k = 0; k < 2; k++) {
        if (!(o->sigma[k] >= 0) || !isfinite(o->sigma[k]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "sigma %d is not finite and >= 0", k);
        if (o->sigma[k] > 0) sg[ns++] = o->sigma[k];
    }
    if (o->count < 1 || o->count > ((size_t)1 << 28) || !(o->uniform >= 0 && o->uniform <= 1) ||
        (ns == 0 && o->uniform < 1))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "bad sample options (count 1..2^28, uniform in [0, 1], a sigma > 0 unless all uniform)");
    sdc_sdf_transform xf;
    if (xf_in) {
        xf = *xf_in;
        if (!isfinite(xf.scale) || !(xf.scale > 0))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the transform is not finite with a positive scale");
    } else {
        sdc_status st = sdc_sdf_normalize(m, o->margin, &xf, diag);
        if (st) return st;
    }
    const size_t N = o->count;
    size_t nuni = ns == 0 ? N : (size_t)floor(o->uniform * (double)N + 0.5);
    size_t nnear = N - nuni;
    int threads = o->threads > 0 ? o->threads : 1;
    float *pos = malloc(N * 3 * sizeof *pos);
    double *pd = malloc(N * 3 * sizeof *pd), *sd = malloc(N * sizeof *sd);
    sdc_status st = SDC_OK;
    if (!pos || !pd || !sd) {
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for %zu samples", N);
        goto done;
    }
    if (nnear > 0) {
        st = sdc_surface_sample(m, nnear, o->seed, 0x64696e73616d70ull /* "dinsamp" */, xf.scale,
                                xf.translate, threads, pd, NULL, NULL);
        if (st) {
            st = sdc__fail(diag, st, 0, -1, "cannot sample the mesh's surface: %s",
                           st == SDC_ERR_INVALID ? "no triangle has an area, or an index is out of range"
                                                 : sdc_status_str(st));
            goto done;
        }
        sdc__pcg32 r;
        sdc__pcg32_seed(&r, o->seed, 11);
        for (size_t q = 0; q < nnear; q++) {
            int which = (int)((q * (size_t)ns) / nnear);
            double s = sg[which];
            for (int a = 0; a < 3; a++)
                pos[3 * q + a] = (float)(pd[3 * q + a] + s * sdc__din_normal(&r));
        }
    }
    sdc__pcg32 ru;
    sdc__pcg32_seed(&ru, o->seed, 12);
    for (size_t q = nnear; q < N; q++)
        for (int a = 0; a < 3; a++) pos[3 * q + a] = (float)(sdc__din_unit(&ru) - 0.5);
    for (size_t k = 0; k < 3 * N; k++) pd[k] = pos[k];
    sdc_sdf_options so;
    sdc_sdf_options_default(&so);
    so.threads = threads;
    st = sdc_sdf_points(m, &xf, pd, N, &so, sd, NULL, diag);
    if (st) goto done;
    out->pts = malloc(N * 3 * sizeof(float));
    out->sdf = malloc(N * sizeof(float));
    if (!out->pts || !out->sdf) {
        sdc_din_samples_free(out);
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory for %zu samples", N);
        goto done;
    }
    /* stable split: inside (d < 0, as float) first */
    size_t w = 0;
    for (int pass = 0; pass < 2; pass++)
        for (size_t q = 0; q < N; q++) {
            float d = (float)sd[q];
            if ((d < 0) != (pass == 0)) continue;
            memcpy(out->pts + 3 * w, pos + 3 * q, 3 * sizeof(float));
            out->sdf[w] = d;
            w++;
            if (pass == 0) out->nneg = w;
        }
    out->n = N;
    out->xf = xf;
done:
    free(pos);
    free(pd);
    free(sd);
    return st;
}

void sdc__din_draw_balanced(const sdc_din_samples *s, size_t K, sdc__pcg32 *r, float *pts,
                            float *tgt)
{
    size_t npos = s->n - s->nneg;
    for (size_t q = 0; q < K; q++) {
        size_t lo = 0, cnt = s->n;
        if (s->nneg > 0 && npos > 0) {
            if (q < K / 2) cnt = s->nneg;
            else {
                lo = s->nneg;
                cnt = npos;
            }
        }
        size_t i = lo + (size_t)(sdc__din_unit(r) * (double)cnt);
        if (i >= lo + cnt) i = lo + cnt - 1;
        memcpy(pts + 3 * q, s->pts + 3 * i, 3 * sizeof(float));
        tgt[q] = s->sdf[i];
    }
}
