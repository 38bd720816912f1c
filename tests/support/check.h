/* Minimal test harness. A test program is a list of `static void test_x(void)` functions run by
 * RUN(test_x) from main; a test passes when none of its CHECKs failed. check_report() prints
 * "N passed, N failed" (counting tests) and returns the exit status. */
#ifndef SDC_TEST_CHECK_H
#define SDC_TEST_CHECK_H

#include <stdio.h>

extern int check__failures_in_test;
extern int check__passed, check__failed;
extern const char *check__current;

#define CHECK(cond)                                                                   \
    do {                                                                              \
        if (!(cond)) {                                                                \
            check__failures_in_test++;                                                \
            fprintf(stderr, "%s:%d: %s: CHECK failed: %s\n", __FILE__, __LINE__,      \
                    check__current, #cond);                                           \
        }                                                                             \
    } while (0)

/* CHECK with a printf-style explanation on failure. */
#define CHECKF(cond, ...)                                                             \
    do {                                                                              \
        if (!(cond)) {                                                                \
            check__failures_in_test++;                                                \
            fprintf(stderr, "%s:%d: %s: CHECK failed: %s: ", __FILE__, __LINE__,      \
                    check__current, #cond);                                           \
            fprintf(stderr, __VA_ARGS__);                                             \
            fputc('\n', stderr);                                                      \
        }                                                                             \
    } while (0)

#define RUN(fn) check__run(#fn, fn)

void check__run(const char *name, void (*fn)(void));
int check_report(void);

/* Path of a file under ../shared/data/meshes (the shared test data), or NULL if the folder is
 * missing. Looks at $SDC_SHARED, then ../shared and ../../shared from the working directory. */
const char *check_shared_path(const char *rel);

#endif
