/* The model files embedded at build time (sdc/nn.h, "Built-in models"). */
#include <stdio.h>
#include <string.h>
#include "sdc/nn.h"
#include "core/diag.h"
#include "nn/builtin.h"

size_t sdc_nn_builtin_count(void)
{
    return sdc__builtin_model_count;
}

const char *sdc_nn_builtin_name(size_t i)
{
    return i < sdc__builtin_model_count ? sdc__builtin_models[i].name : NULL;
}

sdc_status sdc_nn_model_builtin(sdc_nn_model *m, const char *name, sdc_diag *diag)
{
    if (m) memset(m, 0, sizeof *m);
    if (!m || !name) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no model or name given");
    for (size_t i = 0; i < sdc__builtin_model_count; i++)
        if (strcmp(sdc__builtin_models[i].name, name) == 0)
            return sdc_nn_model_read_mem(m, sdc__builtin_models[i].data,
                                         sdc__builtin_models[i].size, diag);
    char list[160] = "";
    size_t used = 0;
    for (size_t i = 0; i < sdc__builtin_model_count && used + 2 < sizeof list; i++) {
        int n = snprintf(list + used, sizeof list - used, "%s%s", i ? ", " : "",
                         sdc__builtin_models[i].name);
        if (n < 0) break;
        used += (size_t)n < sizeof list - used ? (size_t)n : sizeof list - used - 1;
    }
    return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no built-in model '%.64s' (this build has %s)",
                     name, sdc__builtin_model_count ? list : "none");
}
