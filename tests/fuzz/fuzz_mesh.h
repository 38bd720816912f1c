/* What the mesh harnesses do with a mesh a reader returned: the checks every reader promises
 * (indices in range, finite coordinates), its bounding box and topology statistics. */
#ifndef SDC_FUZZ_MESH_H
#define SDC_FUZZ_MESH_H

#include <stdlib.h>
#include "sdc/mesh.h"

static void fuzz_use_mesh(const sdc_mesh *m)
{
    if (sdc_mesh_validate(m, NULL) != SDC_OK) abort();
    double lo[3], hi[3];
    if (m->nv && sdc_mesh_bounds(m, lo, hi) != SDC_OK) abort();
    sdc_mesh_topology t;
    if (sdc_mesh_topology_compute(m, &t) != SDC_OK) abort();
    if (t.referenced_vertices > m->nv || t.degenerate_triangles > m->nt) abort();
}

/* The body of each mesh harness: read with `read`, use, free. */
#define FUZZ_MESH_BODY(read)                                                                   \
    do {                                                                                       \
        sdc_mesh m = { 0 };                                                                    \
        sdc_diag diag;                                                                         \
        if (read(&m, data, size, &diag) == SDC_OK) fuzz_use_mesh(&m);                          \
        sdc_mesh_free(&m);                                                                     \
    } while (0)

#endif
