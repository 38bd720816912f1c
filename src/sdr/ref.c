/* The naive reference of L_SDR's loss part (sdr_internal.h): no search structure, no float. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/geom.h"
#include "sdr/sdr_internal.h"

sdc_status sdc__sdr_ref_loss(const sdc_grid *g, const sdc_dual *d, const double *verts,
                             double band, int by_mesh, double *loss, size_t *nodes,
                             double *dverts, double *dvalues)
{
    size_t nx = g->nx, ny = g->ny, nz = g->nz, nn = nx * ny * nz, nt = 2 * d->nquads;
    double h = g->spacing[0];
    uint32_t (*tri)[3] = malloc((nt ? nt : 1) * sizeof *tri);
    uint32_t *bn = malloc(nn * sizeof *bn);
    if (!tri || !bn) {
        free(tri);
        free(bn);
        return SDC_ERR_NOMEM;
    }
    for (size_t q = 0; q < d->nquads; q++) {
        const uint32_t *c = d->quads[q].q;
        uint32_t t0[3] = { c[0], c[1], c[2] }, t1[3] = { c[0], c[2], c[3] };
        memcpy(tri[2 * q], t0, sizeof t0);
        memcpy(tri[2 * q + 1], t1, sizeof t1);
    }
    if (dverts) memset(dverts, 0, d->ncells * 3 * sizeof *dverts);
    if (dvalues) memset(dvalues, 0, nn * sizeof *dvalues);
    size_t nb = 0;
    for (size_t lin = 0; lin < nn && nt; lin++) {
        if (!by_mesh) {
            if (fabs((double)g->values[lin] / h) < band) bn[nb++] = (uint32_t)lin;
            continue;
        }
        double p[3] = { (double)(lin / (ny * nz)), (double)((lin / nz) % ny), (double)(lin % nz) };
        double best = INFINITY;
        for (size_t t = 0; t < nt; t++) {
            double dd = sdc_tri_closest_point(p, verts + 3 * tri[t][0], verts + 3 * tri[t][1],
                                              verts + 3 * tri[t][2], NULL);
            best = dd < best ? dd : best;
        }
        if (sqrt(best) < band) bn[nb++] = (uint32_t)lin;
    }
    double sum = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (size_t b = 0; b < nb; b++) {
            size_t lin = bn[b];
            double p[3] = { (double)(lin / (ny * nz)), (double)((lin / nz) % ny), (double)(lin % nz) };
            double best = INFINITY;
            size_t bt = 0;
            sdc_tri_closest bc, cl;
            for (size_t t = 0; t < nt; t++) {
                double dd = sdc_tri_closest_point(p, verts + 3 * tri[t][0], verts + 3 * tri[t][1],
                                                  verts + 3 * tri[t][2], &cl);
                if (dd < best) {
                    best = dd;
                    bt = t;
                    bc = cl;
                }
            }
            double f = (double)g->values[lin], dist = sqrt(best), r = fabs(f / h) - dist;
            if (pass == 0) {
                sum += r * r;
                continue;
            }
            double w = 1.0 / (double)nb;
            if (dvalues && f != 0.0) dvalues[lin] = w * 2.0 * r * (f > 0 ? 1.0 : -1.0) / h;
            if (dverts && dist > 0.0)
                for (int v = 0; v < 3; v++)
                    for (int a = 0; a < 3; a++)
                        dverts[3 * tri[bt][v] + a] +=
                            w * (-2.0 * r / dist) * bc.bary[v] * (bc.point[a] - p[a]);
        }
        if (!dverts && !dvalues) break;
    }
    *loss = nb ? sum / (double)nb : 0.0;
    if (nodes) *nodes = nb;
    free(tri);
    free(bn);
    return SDC_OK;
}
