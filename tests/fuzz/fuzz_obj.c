/* libFuzzer harness: the OBJ mesh reader (sdc_mesh_read_obj_mem). */
#include "sdc/mesh.h"
#include "fuzz.h"
#include "fuzz_mesh.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    FUZZ_MESH_BODY(sdc_mesh_read_obj_mem);
    return 0;
}
