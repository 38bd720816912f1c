/* Large allocations with a transparent-huge-page hint (see core/big_alloc.h). */
#define _DEFAULT_SOURCE 1 /* madvise, MADV_HUGEPAGE */
#include <stdint.h>
#include <stdlib.h>
#include "core/big_alloc.h"
#if defined(__linux__)
#include <sys/mman.h>
#endif

#define HUGE_PAGE ((size_t)2 << 20)

void *sdc__big_alloc(size_t n, size_t size)
{
    if (size && n > SIZE_MAX / size) return NULL;
    size_t bytes = n * size;
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (bytes >= HUGE_PAGE / 2) {
        void *p = NULL;
        if (posix_memalign(&p, HUGE_PAGE, bytes)) return NULL;
        /* Advisory only: if it fails the memory is ordinary pages. */
        (void)madvise(p, (bytes + HUGE_PAGE - 1) & ~(HUGE_PAGE - 1), MADV_HUGEPAGE);
        return p;
    }
#endif
    return malloc(bytes ? bytes : 1);
}
