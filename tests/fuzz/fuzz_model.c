/* libFuzzer harness: the model file reader (sdc_nn_model_read_mem). A model read is written
 * back (with its optimiser state when it has one) and read again: the same parameters. */
#include <stdlib.h>
#include <string.h>
#include "sdc/nn.h"
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_nn_model m = { 0 };
    sdc_diag diag;
    if (sdc_nn_model_read_mem(&m, data, size, &diag) != SDC_OK) return 0;
    if (!m.params && m.nparams) abort();
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    if (sdc_nn_model_write_sink(&m, m.m != NULL, &sink) == SDC_OK) {
        sdc_nn_model back = { 0 };
        if (sdc_nn_model_read_mem(&back, mb.data, mb.size, NULL) != SDC_OK) abort();
        if (back.nparams != m.nparams || (m.m == NULL) != (back.m == NULL) ||
            (m.nparams && memcmp(back.params, m.params, m.nparams * sizeof *m.params) != 0))
            abort();
        sdc_nn_model_free(&back);
    }
    sdc_membuf_free(&mb);
    sdc_nn_model_free(&m);
    return 0;
}
