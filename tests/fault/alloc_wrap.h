/* The allocator wrappers of the allocation-failure tests (tests/fault/test_*.c; docs/fuzzing.md
 * "Allocation failures"). alloc_wrap.c defines __wrap_malloc, __wrap_calloc, __wrap_realloc,
 * __wrap_free and __wrap_posix_memalign; the Makefile links it into each fault test with
 * -Wl,--wrap=... (FAULT_WRAP), so every allocation of the library and of the test goes through
 * them. It is not in tests/support/, whose objects every test program links: only a wrapped
 * link defines the __real_ functions it calls.
 *
 * A test arms the af_fail_at-th allocation call (counted in af_calls from 0) to fail once, or
 * with af_sticky every call from it on, and compares af_live before and after to find leaks. */
#ifndef SDC_TESTS_ALLOC_WRAP_H
#define SDC_TESTS_ALLOC_WRAP_H

extern long af_calls;   /* allocation calls since af_arm (paused ones not counted) */
extern long af_fail_at; /* the call to fail (1-based); 0: none */
extern int af_sticky;   /* 1: every call from af_fail_at on fails (the persistent mode) */
extern int af_injected; /* 1 once the armed call has failed */
extern long af_live;    /* blocks allocated and not yet freed (all of them, always counted) */
/* > 0: the test's own set-up inside an operation, neither counted nor failed (volatile: see
 * alloc_wrap.c) */
extern volatile int af_paused;
extern int af_trace;    /* 1: print a backtrace of the failed call to stderr */

/* Counts calls from 0 again, with call fail_at (1-based; 0: none) to fail. */
void af_arm(long fail_at);
void af_disarm(void);

#endif
