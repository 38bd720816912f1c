/* Analytic SDFs for tests, benchmarks and examples (see sdc/analytic.h). */
#include <math.h>
#include <string.h>
#include "sdc/analytic.h"

static const char *const names[SDC_SHAPE_COUNT] = { "sphere", "torus", "box", "csg" };

const char *sdc_shape_name(sdc_shape s)
{
    return (unsigned)s < SDC_SHAPE_COUNT ? names[s] : NULL;
}

sdc_status sdc_shape_parse(const char *name, sdc_shape *out)
{
    if (!name || !out) return SDC_ERR_INVALID;
    for (int i = 0; i < SDC_SHAPE_COUNT; i++)
        if (strcmp(name, names[i]) == 0) {
            *out = (sdc_shape)i;
            return SDC_OK;
        }
    return SDC_ERR_INVALID;
}

/* Exact box SDF: |max(q,0)| + min(max_i q_i, 0) with q = |p| - half. */
static double box_sdf(const double p[3], const double half[3])
{
    double q[3], out = 0.0, inside = -HUGE_VAL;
    for (int a = 0; a < 3; a++) {
        q[a] = fabs(p[a]) - half[a];
        double m = q[a] > 0.0 ? q[a] : 0.0;
        out += m * m;
        if (q[a] > inside) inside = q[a];
    }
    return sqrt(out) + (inside < 0.0 ? inside : 0.0);
}

double sdc_shape_eval(sdc_shape s, const double center[3], const double p[3])
{
    double x = p[0], y = p[1], z = p[2];
    if (center) {
        x -= center[0];
        y -= center[1];
        z -= center[2];
    }
    double q[3] = { x, y, z };
    switch (s) {
    case SDC_SHAPE_SPHERE:
        return sqrt(x * x + y * y + z * z) - 0.35;
    case SDC_SHAPE_TORUS: {
        double r = sqrt(x * x + y * y) - 0.28;
        return sqrt(r * r + z * z) - 0.12;
    }
    case SDC_SHAPE_BOX: {
        const double half[3] = { 0.30, 0.25, 0.20 };
        return box_sdf(q, half);
    }
    case SDC_SHAPE_CSG: {
        const double half[3] = { 0.3, 0.3, 0.3 };
        double b = box_sdf(q, half);
        double sp = sqrt(x * x + y * y + z * z) - 0.4;
        double cyl = sqrt(y * y + z * z) - 0.12;
        double d = b > sp ? b : sp;          /* intersection */
        return d > -cyl ? d : -cyl;          /* minus the cylinder */
    }
    default:
        return NAN;
    }
}

sdc_status sdc_grid_fill_shape(sdc_grid *g, sdc_shape s, const double center[3])
{
    if (!g || !g->values || (unsigned)s >= SDC_SHAPE_COUNT) return SDC_ERR_INVALID;
    for (size_t i = 0; i < g->nx; i++)
        for (size_t j = 0; j < g->ny; j++)
            for (size_t k = 0; k < g->nz; k++) {
                double p[3] = { g->origin[0] + g->spacing[0] * (double)i,
                                g->origin[1] + g->spacing[1] * (double)j,
                                g->origin[2] + g->spacing[2] * (double)k };
                g->values[sdc_grid_index(g, i, j, k)] = (float)sdc_shape_eval(s, center, p);
            }
    return SDC_OK;
}
