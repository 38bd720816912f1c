/* libFuzzer harness: the training configuration parser (sdc_train_config_parse, config.txt).
 * A configuration that parses and passes sdc_train_config_check is written, parsed back and
 * written again: the same text (sdc_train_config_write_sink's round-trip promise). */
#include <stdlib.h>
#include <string.h>
#include "sdc/train.h"
#include "fuzz.h"

static int write_text(const sdc_train_config *cfg, sdc_membuf *mb)
{
    sdc_sink sink = sdc_membuf_sink(mb);
    return sdc_train_config_write_sink(cfg, &sink) == SDC_OK;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_train_config cfg;
    sdc_train_config_default(&cfg);
    sdc_diag diag;
    if (sdc_train_config_parse(&cfg, (const char *)data, size, &diag) != SDC_OK) return 0;
    if (sdc_train_config_check(&cfg, &diag) != SDC_OK) return 0;
    sdc_membuf a = { 0 }, b = { 0 };
    if (write_text(&cfg, &a)) {
        sdc_train_config back;
        sdc_train_config_default(&back);
        if (sdc_train_config_parse(&back, (const char *)a.data, a.size, NULL) != SDC_OK ||
            !write_text(&back, &b) || a.size != b.size || memcmp(a.data, b.data, a.size) != 0)
            abort();
    }
    sdc_membuf_free(&a);
    sdc_membuf_free(&b);
    return 0;
}
