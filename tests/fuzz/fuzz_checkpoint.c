/* libFuzzer harness: the training checkpoint reader (sdc_train_checkpoint_parse), then what a
 * resume reads from a parsed one: its model with optimiser state and its grid table. */
#include <stdlib.h>
#include "sdc/nn.h"
#include "sdc/train.h"
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_train_checkpoint ck;
    sdc_diag diag;
    if (sdc_train_checkpoint_parse(&ck, data, size, &diag) != SDC_OK) return 0;
    const uint8_t *end = data + size;
    if (ck.model < data || ck.model_size > (size_t)(end - ck.model)) abort();
    if (ck.version == 1 ? ck.grid_table != NULL || ck.grid_entries
                        : !ck.grid_table || ck.grid_entries > (size_t)(end - ck.grid_table) / 24)
        abort();
    volatile unsigned sum = 0;
    for (size_t i = 0; i < 24 * ck.grid_entries; i++) sum += ck.grid_table[i]; /* ASan: in bounds */
    (void)sum;
    sdc_nn_model m = { 0 };
    if (sdc_nn_model_read_mem(&m, ck.model, ck.model_size, &diag) == SDC_OK && !m.params) abort();
    sdc_nn_model_free(&m);
    return 0;
}
