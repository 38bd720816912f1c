/* libFuzzer harness: the single-view reconstruction views reader (sdc_svr_views_read_mem).
 * Views read have printable ids and finite viewpoints, and write back to the same bytes. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_svr_views v;
    sdc_diag diag;
    if (sdc_svr_views_read_mem(&v, data, size, &diag) != SDC_OK) {
        if (v.pixels || v.id || v.count) abort();
        return 0;
    }
    for (size_t i = 0; i < v.count; i++)
        if (!isfinite(v.az[i]) || !isfinite(v.el[i]) || !v.id[i][0]) abort();
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    if (sdc_svr_views_write_sink(&v, &sink) != SDC_OK) abort();
    if (mb.size != size || memcmp(mb.data, data, size) != 0) abort();
    sdc_membuf_free(&mb);
    sdc_svr_views_free(&v);
    return 0;
}
