/* libFuzzer harness: the image encoder's model file reader (sdc_encoder_read_mem). An encoder
 * read encodes a small image to finite or non-finite codes without crashing, and writes back
 * to the same bytes. */
#include <stdlib.h>
#include <string.h>
#include "sdc/enc.h"
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_encoder e;
    sdc_diag diag;
    if (sdc_encoder_read_mem(&e, data, size, &diag) != SDC_OK) {
        if (e.params || e.nparams) abort();
        return 0;
    }
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    if (sdc_encoder_write_sink(&e, &sink) != SDC_OK) abort();
    if (mb.size != size || memcmp(mb.data, data, size) != 0) abort();
    sdc_membuf_free(&mb);
    /* one small forward when the encoder is small enough to be quick */
    if (e.nparams < 200000 && e.cfg.stages <= 2) {
        int S = 4 << (e.cfg.stages - 1);
        float *img = calloc((size_t)S * S * e.cfg.in_channels, sizeof *img);
        float *code = malloc((size_t)e.cfg.code * sizeof *code);
        if (img && code && sdc_encoder_forward(&e, img, 1, S, S, NULL, code, 1) != SDC_OK) abort();
        free(img);
        free(code);
    }
    sdc_encoder_free(&e);
    return 0;
}
