/* Test-time refinement (sdc/refine.h): Adam on the per-cell offsets against the grid's own
 * self-supervised loss, projected into the cells, keeping the best iterate.
 *
 * Legend: n = 3 * ncells offset components; o the offsets, v = cells + o the vertices (cell
 * units), g the loss gradient (dL/dv = dL/do), m/s Adam's moments. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/refine.h"
#include "sdc/loss.h"
#include "core/adam.h"

void sdc_refine_options_default(sdc_refine_options *opt)
{
    if (!opt) return;
    opt->iters = SDC_REFINE_DEFAULT_ITERS;
    opt->lr = SDC_REFINE_DEFAULT_LR;
    opt->alpha_normal = SDC_LOSS_DEFAULT_ALPHA;
    opt->band = SDC_LOSS_DEFAULT_BAND;
    opt->threads = 1;
}

static float project(double o)
{
    const double lo = SDC_REFINE_MARGIN, hi = 1.0 - SDC_REFINE_MARGIN;
    return (float)(o < lo ? lo : o > hi ? hi : o);
}

sdc_status sdc_refine_offsets(const sdc_grid *g, const sdc_dual *d, const sdc_refine_options *opt,
                              float *offsets, sdc_refine_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!g || !d || (d->ncells && !offsets)) return SDC_ERR_INVALID;
    sdc_refine_options o;
    sdc_refine_options_default(&o);
    if (opt) o = *opt;
    if (!(o.lr > 0.0) || !isfinite(o.lr)) o.lr = SDC_REFINE_DEFAULT_LR;
    size_t n = 3 * d->ncells;
    for (size_t t = 0; t < n; t++)
        if (!isfinite(offsets[t])) return SDC_ERR_INVALID;
    if (n == 0 || o.iters <= 0) return SDC_OK;
    float *buf = malloc(5 * n * sizeof(float));
    if (!buf) return SDC_ERR_NOMEM;
    float *cur = buf, *v = buf + n, *grad = buf + 2 * n, *m = buf + 3 * n, *s = buf + 4 * n;
    float *best = NULL;
    for (size_t t = 0; t < n; t++) cur[t] = project(offsets[t]);
    memset(m, 0, 2 * n * sizeof(float));
    sdc_loss_options lo = { o.band, o.alpha_normal, o.threads };
    double best_loss = INFINITY;
    int best_iter = 0, it = 0;
    sdc_status st = SDC_OK;
    for (it = 0; it <= o.iters; it++) {
        for (size_t t = 0; t < n; t++) v[t] = (float)d->cells[t] + cur[t];
        sdc_loss_terms terms;
        st = sdc_loss_eval(g, g, d, v, &lo, &terms, grad);
        if (st) break;
        if (it == 0 && stats) stats->loss_start = terms.total;
        if (terms.total < best_loss) {
            best_loss = terms.total;
            best_iter = it;
            if (!best && !(best = malloc(n * sizeof(float)))) {
                st = SDC_ERR_NOMEM;
                break;
            }
            memcpy(best, cur, n * sizeof(float));
        }
        if (it == o.iters) break;
        /* the rate decays from lr to lr / 10 (cosine over the steps) */
        double lr = o.lr * (0.1 + 0.9 * 0.5 * (1.0 + cos(3.14159265358979323846 * (double)it / (double)o.iters)));
        sdc__adam_update(cur, grad, m, s, n, it + 1, (float)lr, 0.9f, 0.999f, 1e-8f, 0.0f);
        for (size_t t = 0; t < n; t++) cur[t] = project(cur[t]);
    }
    if (!st) {
        memcpy(offsets, best, n * sizeof(float));
        if (stats) {
            stats->iters = o.iters;
            stats->loss_end = best_loss;
            stats->best_iter = best_iter;
        }
    }
    free(best);
    free(buf);
    return st;
}
