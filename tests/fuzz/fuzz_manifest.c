/* libFuzzer harness: the dataset manifest parser (sdc_train_manifest_parse), with and without
 * a base directory for relative paths. */
#include <stdlib.h>
#include <string.h>
#include "sdc/train.h"
#include "fuzz.h"

static void use(const sdc_train_manifest *m)
{
    if (m->nres < 0 || m->nres > SDC_TRAIN_MAX_RES || (m->nshapes && !m->shapes)) abort();
    for (size_t i = 0; i < m->nshapes; i++) {
        const sdc_train_shape *s = &m->shapes[i];
        if (!s->id || !s->id[0] || (unsigned)s->split > SDC_TRAIN_SPLIT_OTHER) abort();
        if (s->mesh && !s->mesh[0]) abort();
        for (int r = 0; r < m->nres; r++)
            if (s->grid[r] && !s->grid[r][0]) abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_diag diag;
    for (int with_base = 0; with_base < 2; with_base++) {
        sdc_train_manifest m;
        if (sdc_train_manifest_parse(&m, (const char *)data, size, with_base ? "data/set" : NULL,
                                     &diag) == SDC_OK)
            use(&m);
        sdc_train_manifest_free(&m);
    }
    return 0;
}
