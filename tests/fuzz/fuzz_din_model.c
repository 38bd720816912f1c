/* libFuzzer harness: the DIN model reader (sdc_din_model_read_mem). A model read is written
 * back and read again: the same parameters and codes; and it evaluates at one point. */
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_din_model m = { 0 };
    sdc_diag diag;
    if (sdc_din_model_read_mem(&m, data, size, &diag) != SDC_OK) {
        if (m.params || m.codes) abort();
        return 0;
    }
    if (!m.params || m.nparams != sdc_din_param_count(&m.cfg)) abort();
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    if (sdc_din_model_write_sink(&m, &sink) == SDC_OK) {
        sdc_din_model back = { 0 };
        if (sdc_din_model_read_mem(&back, mb.data, mb.size, NULL) != SDC_OK) abort();
        size_t nc = m.nshapes * (size_t)m.cfg.latent;
        if (back.nparams != m.nparams || back.nshapes != m.nshapes ||
            memcmp(back.params, m.params, m.nparams * sizeof(float)) != 0 ||
            (nc && memcmp(back.codes, m.codes, nc * sizeof(float)) != 0))
            abort();
        sdc_din_free(&back);
    }
    sdc_membuf_free(&mb);
    if (m.nparams < 100000) {
        sdc_din_ws *ws = NULL;
        float p[3] = { 0.1f, -0.2f, 0.3f }, out;
        uint32_t shape = 0;
        float *z = calloc((size_t)m.cfg.latent + 1, sizeof *z);
        if (z && sdc_din_ws_create(&ws, &m, 1, 0) == SDC_OK) {
            if (sdc_din_forward(&m, ws, z, &shape, p, 1, &out, 1) != SDC_OK) abort();
        }
        sdc_din_ws_free(ws);
        free(z);
    }
    sdc_din_free(&m);
    return 0;
}
