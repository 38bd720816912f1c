/* libFuzzer harness: the DIN sample cache reader (sdc_din_samples_read_mem). Samples read are
 * finite, split inside-first as the header says, and write back to the same bytes. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_din_samples s = { 0 };
    sdc_diag diag;
    if (sdc_din_samples_read_mem(&s, data, size, &diag) != SDC_OK) {
        if (s.pts || s.sdf || s.n) abort();
        return 0;
    }
    if (s.nneg > s.n || !s.pts || !s.sdf) abort();
    for (size_t q = 0; q < s.n; q++)
        if (!isfinite(s.sdf[q]) || (q < s.nneg) != (s.sdf[q] < 0)) abort();
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    if (sdc_din_samples_write_sink(&s, &sink) != SDC_OK) abort();
    if (mb.size != size || memcmp(mb.data, data, size) != 0) abort();
    sdc_membuf_free(&mb);
    sdc_din_samples_free(&s);
    return 0;
}
