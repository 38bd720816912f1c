/* Dense double-precision reference of the network: the naive loops the sparse float ops are
 * tested against, and the network the finite-difference checks differentiate. Not fast. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "nn/nn_internal.h"

void sdc__ref_conv_forward(double *out, const double *in, const double *w, size_t X, size_t Y,
                           size_t Z, int C, int OC, int ks)
{
    /* out[x][y][z][oc] = sum_{a,b,e<ks} sum_c in[x+a][y+b][z+e][c] * w[(a*ks+b)*ks+e][c][oc] */
    size_t OX = X - (size_t)ks + 1, OY = Y - (size_t)ks + 1, OZ = Z - (size_t)ks + 1;
    for (size_t x = 0; x < OX; x++)
        for (size_t y = 0; y < OY; y++)
            for (size_t z = 0; z < OZ; z++) {
                double *o = out + ((x * OY + y) * OZ + z) * (size_t)OC;
                for (int oc = 0; oc < OC; oc++) o[oc] = 0.0;
                for (int a = 0; a < ks; a++)
                    for (int b = 0; b < ks; b++)
                        for (int e = 0; e < ks; e++) {
                            const double *ip = in + (((x + a) * Y + y + b) * Z + z + e) * (size_t)C;
                            const double *wp = w + (size_t)((a * ks + b) * ks + e) * C * OC;
                            for (int c = 0; c < C; c++)
                                for (int oc = 0; oc < OC; oc++) o[oc] += ip[c] * wp[c * OC + oc];
                        }
            }
}

void sdc__ref_conv_backward(double *din, double *dw, const double *dout, const double *in,
                            const double *w, size_t X, size_t Y, size_t Z, int C, int OC,
                            int ks)
{
    size_t OX = X - (size_t)ks + 1, OY = Y - (size_t)ks + 1, OZ = Z - (size_t)ks + 1;
    for (size_t x = 0; x < OX; x++)
        for (size_t y = 0; y < OY; y++)
            for (size_t z = 0; z < OZ; z++) {
                const double *g = dout + ((x * OY + y) * OZ + z) * (size_t)OC;
                for (int a = 0; a < ks; a++)
                    for (int b = 0; b < ks; b++)
                        for (int e = 0; e < ks; e++) {
                            size_t ii = (((x + a) * Y + y + b) * Z + z + e) * (size_t)C;
                            size_t wo = (size_t)((a * ks + b) * ks + e) * C * OC;
                            for (int c = 0; c < C; c++)
                                for (int oc = 0; oc < OC; oc++) {
                                    if (dw) dw[wo + (size_t)(c * OC + oc)] += in[ii + c] * g[oc];
                                    if (din) din[ii + c] += w[wo + (size_t)(c * OC + oc)] * g[oc];
                                }
                        }
            }
}

void sdc__ref_net_free(sdc__ref_net *r)
{
    free(r->x);
    for (int i = 0; i < SDC_NN_MAX_LAYERS; i++) {
        free(r->pre[i]);
        free(r->act[i]);
    }
    memset(r, 0, sizeof *r);
}

static size_t vol(const size_t d[3]) { return d[0] * d[1] * d[2]; }

int sdc__ref_net_forward(sdc__ref_net *r, const sdc_nn_config *cfg, const size_t *w_off,
                         const size_t *b_off, const double *params, const double *values,
                         size_t nx, size_t ny, size_t nz, double scale)
{
    memset(r, 0, sizeof *r);
    r->cfg = *cfg;
    r->nx = nx; r->ny = ny; r->nz = nz;
    int K = sdc_nn_config_conv3_count(cfg);
    size_t *d0 = r->dim[0];
    d0[0] = nx + 2 * (size_t)K; d0[1] = ny + 2 * (size_t)K; d0[2] = nz + 2 * (size_t)K;
    r->x = malloc(vol(d0) * sizeof(double));
    if (!r->x) return 0;
    double clip = cfg->input_clip;
    double pad = values[0] < 0 ? -cfg->pad_value : cfg->pad_value;
    for (size_t i = 0; i < d0[0]; i++)
        for (size_t j = 0; j < d0[1]; j++)
            for (size_t k = 0; k < d0[2]; k++) {
                long ii = (long)i - K, jj = (long)j - K, kk = (long)k - K;
                double v;
                if (ii < 0 || jj < 0 || kk < 0 || ii >= (long)nx || jj >= (long)ny || kk >= (long)nz) {
                    v = pad < -clip ? -clip : (pad > clip ? clip : pad);
                } else {
                    /* clip decided on the float product, as the sparse op decides it (nodes
                     * exactly on the bound are common in real grids), value in double */
                    double raw = values[((size_t)ii * ny + (size_t)jj) * nz + (size_t)kk];
                    float f = (float)scale * (float)raw;
                    v = f < -(float)clip ? -clip : (f > (float)clip ? clip : scale * raw);
                }
                r->x[(i * d0[1] + j) * d0[2] + k] = v;
            }
    const double *in = r->x;
    for (int l = 0; l < cfg->nlayers; l++) {
        int ks = cfg->kernel[l], C = cfg->channels[l], OC = cfg->channels[l + 1];
        const size_t *di = r->dim[l];
        size_t *dn = r->dim[l + 1];
        for (int a = 0; a < 3; a++) dn[a] = di[a] - (size_t)ks + 1;
        size_t n = vol(dn) * (size_t)OC;
        r->pre[l] = malloc(n * sizeof(double));
        r->act[l] = malloc(n * sizeof(double));
        if (!r->pre[l] || !r->act[l]) return 0;
        sdc__ref_conv_forward(r->pre[l], in, params + w_off[l], di[0], di[1], di[2], C, OC, ks);
        for (size_t s = 0; s < n; s++) {
            double z = r->pre[l][s] + params[b_off[l] + s % (size_t)OC];
            r->pre[l][s] = z;
            if (l < cfg->nlayers - 1) r->act[l][s] = z > 0 ? z : cfg->leaky_slope * z;
            else if (cfg->head == SDC_NN_HEAD_SIGMOID)
                r->act[l][s] = 1.0 / (1.0 + exp(-(double)cfg->head_scale * z));
            else r->act[l][s] = z;
        }
        in = r->act[l];
    }
    return 1;
}

int sdc__ref_net_backward(sdc__ref_net *r, const size_t *w_off, const size_t *b_off,
                          const double *params, const double *dout, double *dparams,
                          double *dvalues, double scale, const double *values)
{
    const sdc_nn_config *cfg = &r->cfg;
    int L = cfg->nlayers, K = sdc_nn_config_conv3_count(cfg);
    size_t nlast = vol(r->dim[L]) * (size_t)cfg->channels[L];
    double *d = malloc(nlast * sizeof(double));
    if (!d) return 0;
    for (size_t s = 0; s < nlast; s++) {
        double y = r->act[L - 1][s];
        d[s] = cfg->head == SDC_NN_HEAD_SIGMOID ? dout[s] * cfg->head_scale * y * (1 - y) : dout[s];
    }
    for (int l = L - 1; l >= 0; l--) {
        int ks = cfg->kernel[l], C = cfg->channels[l], OC = cfg->channels[l + 1];
        const size_t *di = r->dim[l];
        size_t n = vol(r->dim[l + 1]);
        for (size_t s = 0; s < n * (size_t)OC; s++) dparams[b_off[l] + s % (size_t)OC] += d[s];
        size_t nin = vol(di) * (size_t)C;
        double *din = calloc(nin, sizeof(double));
        if (!din) { free(d); return 0; }
        const double *in = l > 0 ? r->act[l - 1] : r->x;
        sdc__ref_conv_backward(din, dparams + w_off[l], d, in, params + w_off[l], di[0], di[1],
                               di[2], C, OC, ks);
        if (l > 0)
            for (size_t s = 0; s < nin; s++)
                if (!(r->pre[l - 1][s] > 0)) din[s] *= cfg->leaky_slope;
        free(d);
        d = din;
    }
    if (dvalues) {
        const size_t *d0 = r->dim[0];
        for (size_t i = 0; i < r->nx; i++)
            for (size_t j = 0; j < r->ny; j++)
                for (size_t k = 0; k < r->nz; k++) {
                    size_t p = (i * r->ny + j) * r->nz + k;
                    /* the clip decision on the float product, as the sparse op makes it */
                    double sv = (double)((float)scale * (float)values[p]);
                    if (sv < -cfg->input_clip || sv > cfg->input_clip) continue;
                    size_t P = ((i + (size_t)K) * d0[1] + j + (size_t)K) * d0[2] + k + (size_t)K;
                    dvalues[p] += d[P] * scale;
                }
    }
    free(d);
    return 1;
}
