/* Naive double-precision references of the neural field's ops: the plain loops of the maths
 * in sdc/field.h, for the tests (fast float op == reference; finite differences of the
 * reference == its backward). Legend as src/field/ops.c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "field/field_internal.h"

#define PI 3.14159265358979323846

void sdc__field_ref_encode_forward(double *out, const double *pos, size_t n, int bands)
{
    int E = sdc_field_encoding_dim(bands);
    for (size_t s = 0; s < n; s++) {
        double *o = out + s * (size_t)E;
        for (int a = 0; a < 3; a++) o[a] = pos[3 * s + a];
        for (int l = 0; l < bands; l++)
            for (int a = 0; a < 3; a++) {
                double fr = pow(2.0, l) * PI;
                o[3 + 6 * l + a] = sin(fr * pos[3 * s + a]);
                o[6 + 6 * l + a] = cos(fr * pos[3 * s + a]);
            }
    }
}

void sdc__field_ref_encode_backward(double *dpos, const double *dout, const double *pos,
                                    size_t n, int bands)
{
    int E = sdc_field_encoding_dim(bands);
    for (size_t s = 0; s < n; s++)
        for (int a = 0; a < 3; a++) {
            const double *g = dout + s * (size_t)E;
            double x = pos[3 * s + a], d = g[a];
            for (int l = 0; l < bands; l++) {
                double fr = pow(2.0, l) * PI;
                d += g[3 + 6 * l + a] * fr * cos(fr * x) - g[6 + 6 * l + a] * fr * sin(fr * x);
            }
            dpos[3 * s + a] += d;
        }
}

void sdc__field_ref_linear_forward(double *out, const double *in, const double *w,
                                   const double *b, size_t n, int C, int OC)
{
    for (size_t s = 0; s < n; s++)
        for (int o = 0; o < OC; o++) {
            double t = b ? b[o] : 0.0;
            for (int c = 0; c < C; c++) t += in[s * (size_t)C + (size_t)c] * w[(size_t)c * (size_t)OC + (size_t)o];
            out[s * (size_t)OC + (size_t)o] = t;
        }
}

void sdc__field_ref_linear_backward(double *din, double *dw, double *db, const double *dout,
                                    const double *in, const double *w, size_t n, int C, int OC)
{
    for (size_t s = 0; s < n; s++)
        for (int o = 0; o < OC; o++) {
            double g = dout[s * (size_t)OC + (size_t)o];
            if (db) db[o] += g;
            for (int c = 0; c < C; c++) {
                size_t wi = (size_t)c * (size_t)OC + (size_t)o, xi = s * (size_t)C + (size_t)c;
                if (dw) dw[wi] += in[xi] * g;
                if (din) din[xi] += w[wi] * g;
            }
        }
}

void sdc__field_ref_relu_forward(double *out, const double *in, size_t m)
{
    for (size_t i = 0; i < m; i++) out[i] = in[i] > 0 ? in[i] : 0.0;
}

void sdc__field_ref_relu_backward(double *dx, const double *dy, const double *y, size_t m)
{
    for (size_t i = 0; i < m; i++)
        if (y[i] > 0) dx[i] += dy[i];
}

static double clampd(double v, double d)
{
    if (!(d > 0)) return v;
    return fmin(fmax(v, -d), d);
}

double sdc__field_ref_loss_forward(const double *pred, const double *target, size_t n,
                                   double delta)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) s += fabs(clampd(pred[i], delta) - clampd(target[i], delta));
    return n ? s / (double)n : 0.0;
}

void sdc__field_ref_loss_backward(double *dpred, const double *pred, const double *target,
                                  size_t n, double delta, double scale)
{
    for (size_t i = 0; i < n; i++) {
        double dc = (delta > 0 && !(fabs(pred[i]) < delta)) ? 0.0 : 1.0; /* d clamp / d pred */
        double r = clampd(pred[i], delta) - clampd(target[i], delta);
        double sg = r > 0 ? 1.0 : r < 0 ? -1.0 : 0.0;
        dpred[i] += scale * sg * dc / (double)n;
    }
}

void sdc__field_ref_net_forward(double *out, const sdc_field *f, const double *params,
                                const double *pos, size_t n)
{
    int maxd = 1;
    for (int i = 0; i <= f->nlayers; i++)
        if (f->dims[i] > maxd) maxd = f->dims[i];
    double *a = malloc(n * (size_t)maxd * sizeof *a), *b = malloc(n * (size_t)maxd * sizeof *b);
    if (!a || !b) {
        free(a);
        free(b);
        for (size_t s = 0; s < n; s++) out[s] = NAN;
        return;
    }
    sdc__field_ref_encode_forward(a, pos, n, f->cfg.bands);
    for (int i = 0; i < f->nlayers; i++) {
        sdc__field_ref_linear_forward(b, a, params + f->w_off[i], params + f->b_off[i], n,
                                      f->dims[i], f->dims[i + 1]);
        if (i < f->nlayers - 1) sdc__field_ref_relu_forward(b, b, n * (size_t)f->dims[i + 1]);
        double *t = a;
        a = b;
        b = t;
    }
    memcpy(out, a, n * sizeof *out);
    free(a);
    free(b);
}
