/* The allocator wrappers of the allocation-failure tests (alloc_wrap.h). */
#include <execinfo.h>
#include <stdlib.h>
#include "alloc_wrap.h"

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
int __real_posix_memalign(void **p, size_t align, size_t n);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t size);
void *__wrap_realloc(void *p, size_t n);
void __wrap_free(void *p);
int __wrap_posix_memalign(void **p, size_t align, size_t n);

long af_calls, af_fail_at, af_live;
int af_sticky, af_injected, af_trace;
/* volatile: the compiler takes malloc for a builtin that reads no program variable, and with a
 * plain int it may drop an af_paused++ and af_paused-- around a malloc call (as GCC -O2 did when
 * these wrappers sat in test_alloc_fail.c, which then counted its own set-up allocations). */
volatile int af_paused;

void af_arm(long fail_at)
{
    af_calls = 0;
    af_fail_at = fail_at;
    af_injected = 0;
}

void af_disarm(void) { af_fail_at = 0; }

/* 1 if this allocation call is the one to fail. */
static int af_fail_now(void)
{
    if (af_paused) return 0;
    af_calls++;
    if (af_fail_at && (af_calls == af_fail_at || (af_sticky && af_calls > af_fail_at))) {
        af_injected = 1;
        if (af_trace) { /* addresses for addr2line -f -e PROGRAM */
            void *bt[32];
            backtrace_symbols_fd(bt, backtrace(bt, 32), 2);
        }
        return 1;
    }
    return 0;
}

void *__wrap_malloc(size_t n)
{
    if (af_fail_now()) return NULL;
    void *p = __real_malloc(n);
    if (p) af_live++;
    return p;
}

void *__wrap_calloc(size_t n, size_t size)
{
    if (af_fail_now()) return NULL;
    void *p = __real_calloc(n, size);
    if (p) af_live++;
    return p;
}

void *__wrap_realloc(void *p, size_t n)
{
    if (af_fail_now()) return NULL; /* as a real failure: p stays valid */
    void *q = __real_realloc(p, n);
    if (!p && q) af_live++;
    if (p && !q && n == 0) af_live--; /* realloc(p, 0) freed p */
    return q;
}

void __wrap_free(void *p)
{
    if (p) af_live--;
    __real_free(p);
}

int __wrap_posix_memalign(void **p, size_t align, size_t n)
{
    if (af_fail_now()) return 12; /* ENOMEM */
    int r = __real_posix_memalign(p, align, n);
    if (r == 0) af_live++;
    return r;
}
