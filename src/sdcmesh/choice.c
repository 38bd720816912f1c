/* Which built-in SDC model meshes a grid (sdc/sdcmesh.h, sdc_sdc_builtin_for): the clean-input
 * model unless the grid's noise estimate says it is noisy and the build ships the noise model. */
#include <string.h>
#include "sdc/sdcmesh.h"

static int have_builtin(const char *name)
{
    for (size_t i = 0; i < sdc_nn_builtin_count(); i++)
        if (strcmp(sdc_nn_builtin_name(i), name) == 0) return 1;
    return 0;
}

const char *sdc_sdc_builtin_for(const sdc_grid *g, float level, int threads, double *sigma)
{
    if (sigma) *sigma = -1.0;
    sdc_grid_noise n;
    if (!g || sdc_grid_noise_estimate(g, (double)level, threads, &n) != SDC_OK || n.samples == 0)
        return SDC_SDC_BUILTIN_CLEAN;
    if (sigma) *sigma = n.sigma;
    if (n.sigma >= SDC_SDC_NOISY_SIGMA && have_builtin(SDC_SDC_BUILTIN_NOISY))
        return SDC_SDC_BUILTIN_NOISY;
    return SDC_SDC_BUILTIN_CLEAN;
}
