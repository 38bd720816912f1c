#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "check.h"

int check__failures_in_test;
int check__passed, check__failed;
const char *check__current = "";

void check__run(const char *name, void (*fn)(void))
{
    check__current = name;
    check__failures_in_test = 0;
    fn();
    if (check__failures_in_test) {
        check__failed++;
        fprintf(stderr, "FAIL %s\n", name);
    } else {
        check__passed++;
    }
}

int check_report(void)
{
    printf("%d passed, %d failed\n", check__passed, check__failed);
    return check__failed ? 1 : 0;
}

const char *check_shared_path(const char *rel)
{
    static char buf[4096];
    const char *env = getenv("SDC_SHARED");
    const char *bases[] = { env, "../shared", "../../shared", NULL };
    for (int i = 0; i < 3; i++) {
        if (!bases[i]) continue;
        snprintf(buf, sizeof buf, "%s/%s", bases[i], rel);
        if (access(buf, R_OK) == 0) return buf;
    }
    return NULL;
}
