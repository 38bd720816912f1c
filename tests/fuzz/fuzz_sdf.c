/* libFuzzer harness: the .sdf grid reader (NDC's binary and SDFGen's text;
 * sdc_grid_read_sdf_mem). */
#include "sdc/grid.h"
#include "fuzz.h"
#include "fuzz_grid.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_grid g = { 0 };
    sdc_diag diag;
    if (sdc_grid_read_sdf_mem(&g, data, size, &diag) == SDC_OK) fuzz_use_grid(&g);
    sdc_grid_free(&g);
    return 0;
}
