/* core/big_alloc.h - private, below every module: allocation of large arrays backed by huge
 * pages where possible (the BVHs of src/geom, the SDF passes of src/sdf).
 *
 * On the shared VM the first touch of fresh memory costs ~13 us per 4 KiB page (a 10 MiB
 * array: 33 ms, measured), which was a third of a 64^3 sdc_sdf_from_mesh call. Large arrays
 * are therefore aligned to 2 MiB and advised MADV_HUGEPAGE (transparent huge pages in
 * "madvise" mode: the same 10 MiB then costs 0.5-9 ms). Elsewhere, or for small sizes, this
 * is plain malloc. The memory is released with free(), like any malloc'd block. */
#ifndef SDC__CORE_BIG_ALLOC_H
#define SDC__CORE_BIG_ALLOC_H

#include <stddef.h>

/* n * size bytes (NULL on overflow or failure). */
void *sdc__big_alloc(size_t n, size_t size);

#endif
