/* Core: status strings, memory sinks, atomic writes, whole-file reads, analytic shapes. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <math.h>
#include <fcntl.h>
#include <stdio.h>
#include <time.h>
#include <sys/stat.h>
#include "sdc/sdc.h"
#include "support/check.h"

static void test_status_strings(void)
{
    for (int s = 0; s <= SDC_ERR_RANGE; s++) CHECK(strlen(sdc_status_str((sdc_status)s)) > 0);
    CHECK(strcmp(sdc_status_str((sdc_status)99), "unknown status") == 0);
}

static void test_membuf(void)
{
    sdc_membuf b = { 0 };
    sdc_sink s = sdc_membuf_sink(&b);
    char chunk[1000];
    memset(chunk, 'x', sizeof chunk);
    for (int i = 0; i < 100; i++) CHECK(s.write(s.ctx, chunk, sizeof chunk) == SDC_OK);
    CHECK(b.size == 100000);
    sdc_membuf_free(&b);
    CHECK(b.data == NULL && b.size == 0);
}

static sdc_status emit_hello(sdc_sink *sink, const void *ctx)
{
    return sink->write(sink->ctx, ctx, strlen(ctx));
}
static sdc_status emit_fail(sdc_sink *sink, const void *ctx)
{
    sdc_status st = sink->write(sink->ctx, "partial", 7);
    return st ? st : SDC_ERR_NUMERIC;
}

static void test_atomic_write(void)
{
    char dir[] = "/tmp/sdc-test-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char path[256];
    snprintf(path, sizeof path, "%s/out.txt", dir);
    sdc_diag d = { { 0 }, 0, 0 };
    CHECK(sdc_write_atomic(path, emit_hello, "hello", &d) == SDC_OK);
    unsigned char *data;
    size_t n;
    CHECK(sdc_read_file(path, 100, &data, &n, &d) == SDC_OK);
    CHECK(n == 5 && memcmp(data, "hello", 5) == 0 && data[5] == 0);
    free(data);
    /* A failing writer leaves the old file untouched and no temporary behind. */
    CHECK(sdc_write_atomic(path, emit_fail, NULL, &d) == SDC_ERR_NUMERIC);
    CHECK(sdc_read_file(path, 100, &data, &n, &d) == SDC_OK);
    CHECK(n == 5 && memcmp(data, "hello", 5) == 0);
    free(data);
    /* Size limit is checked before reading. */
    CHECK(sdc_read_file(path, 4, &data, &n, &d) == SDC_ERR_RANGE);
    CHECK(strstr(d.msg, "limit") != NULL);
    /* Missing file and directory. */
    char missing[300];
    snprintf(missing, sizeof missing, "%s/nope", dir);
    CHECK(sdc_read_file(missing, 100, &data, &n, &d) == SDC_ERR_IO);
    CHECK(strstr(d.msg, "nope") != NULL);
    CHECK(sdc_read_file(dir, 100, &data, &n, &d) == SDC_ERR_IO);
    /* Unwritable destination directory. */
    snprintf(missing, sizeof missing, "%s/no/such/dir/x", dir);
    CHECK(sdc_write_atomic(missing, emit_hello, "x", &d) == SDC_ERR_IO);
    unlink(path);
    CHECK(rmdir(dir) == 0); /* fails if a temporary was left behind */
}

/* Creates PATH (empty) with its modification time `age` seconds in the past. */
static void make_aged(const char *path, long age)
{
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (f) fclose(f);
    struct timespec t[2];
    clock_gettime(CLOCK_REALTIME, &t[0]);
    t[0].tv_sec -= age;
    t[1] = t[0];
    CHECK(utimensat(AT_FDCWD, path, t, 0) == 0);
}

/* A write killed before its rename leaves PATH.tmp-XXXXXX behind; the next successful write of
 * the same PATH removes those of our exact pattern that are older than SDC_STALE_TEMP_SECONDS,
 * and nothing else (issue 16). */
static void test_stale_temporaries(void)
{
    char dir[] = "/tmp/sdc-test-XXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    static const struct { const char *name; long age; int removed; } f[] = {
        { "out.obj.tmp-Ab3xY9", 2 * SDC_STALE_TEMP_SECONDS, 1 },  /* stale: ours */
        { "out.obj.tmp-000000", SDC_STALE_TEMP_SECONDS + 60, 1 }, /* stale: ours */
        { "out.obj.tmp-Qw3rTy", SDC_STALE_TEMP_SECONDS / 2, 0 },  /* maybe a live writer */
        { "out.obj.tmp-Ab3xY", 2 * SDC_STALE_TEMP_SECONDS, 0 },   /* not mkstemp's 6 */
        { "out.obj.tmp-Ab3xY99", 2 * SDC_STALE_TEMP_SECONDS, 0 },
        { "out.obj.tmp-Ab3x.9", 2 * SDC_STALE_TEMP_SECONDS, 0 },
        { "xout.obj.tmp-Ab3xY9", 2 * SDC_STALE_TEMP_SECONDS, 0 }, /* another output's */
        { "out.ob.tmp-Ab3xY9", 2 * SDC_STALE_TEMP_SECONDS, 0 },
        { "out.objtmp-Ab3xY9", 2 * SDC_STALE_TEMP_SECONDS, 0 },
    };
    size_t n = sizeof f / sizeof *f;
    char path[300], p[300];
    for (size_t i = 0; i < n; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, f[i].name);
        make_aged(p, f[i].age);
    }
    /* A directory of the pattern is not ours to remove. */
    snprintf(p, sizeof p, "%s/out.obj.tmp-Dir123", dir);
    CHECK(mkdir(p, 0700) == 0);
    sdc_diag d = { { 0 }, 0, 0 };
    snprintf(path, sizeof path, "%s/out.obj", dir);
    /* A failed write removes nothing. */
    CHECK(sdc_write_atomic(path, emit_fail, NULL, &d) == SDC_ERR_NUMERIC);
    snprintf(p, sizeof p, "%s/%s", dir, f[0].name);
    CHECK(access(p, F_OK) == 0);
    CHECK(sdc_write_atomic(path, emit_hello, "hello", &d) == SDC_OK);
    for (size_t i = 0; i < n; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, f[i].name);
        CHECKF((access(p, F_OK) != 0) == f[i].removed, "%s: %s", f[i].name,
               f[i].removed ? "left behind" : "removed");
        unlink(p);
    }
    snprintf(p, sizeof p, "%s/out.obj.tmp-Dir123", dir);
    CHECK(rmdir(p) == 0);
    /* A bare file name writes in the working directory, and cleans there. */
    char cwd[300];
    CHECK(getcwd(cwd, sizeof cwd) != NULL);
    CHECK(chdir(dir) == 0);
    make_aged("g.npy.tmp-zzzzzz", 2 * SDC_STALE_TEMP_SECONDS);
    CHECK(sdc_write_atomic("g.npy", emit_hello, "x", &d) == SDC_OK);
    CHECK(access("g.npy.tmp-zzzzzz", F_OK) != 0);
    unlink("g.npy.tmp-zzzzzz");
    unlink("g.npy");
    CHECK(chdir(cwd) == 0);
    unlink(path);
    CHECK(rmdir(dir) == 0);
}

static void test_shapes(void)
{
    double c[3] = { 0, 0, 0 };
    double p0[3] = { 0, 0, 0 }, p1[3] = { 0.35, 0, 0 };
    CHECK(sdc_shape_eval(SDC_SHAPE_SPHERE, c, p0) < 0);
    CHECK(fabs(sdc_shape_eval(SDC_SHAPE_SPHERE, c, p1)) < 1e-12);
    double pt[3] = { 0.28 + 0.12, 0, 0 };
    CHECK(fabs(sdc_shape_eval(SDC_SHAPE_TORUS, c, pt)) < 1e-12);
    CHECK(sdc_shape_eval(SDC_SHAPE_TORUS, c, p0) > 0);
    double pb[3] = { 0.3, 0.1, 0.1 };
    CHECK(fabs(sdc_shape_eval(SDC_SHAPE_BOX, c, pb)) < 1e-12);
    CHECK(sdc_shape_eval(SDC_SHAPE_CSG, c, p0) > 0); /* the cylinder is removed */
    sdc_shape s;
    CHECK(sdc_shape_parse("torus", &s) == SDC_OK && s == SDC_SHAPE_TORUS);
    CHECK(sdc_shape_parse("blob", &s) == SDC_ERR_INVALID);
    sdc_grid g;
    CHECK(sdc_grid_init(&g, 9, 9, 9) == SDC_OK);
    CHECK(sdc_grid_fill_shape(&g, SDC_SHAPE_SPHERE, NULL) == SDC_OK);
    CHECK(g.values[sdc_grid_index(&g, 4, 4, 4)] < 0 && g.values[0] > 0);
    sdc_grid_free(&g);
    CHECK(sdc_grid_init(&g, 1, 9, 9) == SDC_ERR_INVALID);
    CHECK(sdc_grid_init(&g, (size_t)1 << 20, (size_t)1 << 20, 4) == SDC_ERR_RANGE);
}

int main(void)
{
    RUN(test_status_strings);
    RUN(test_membuf);
    RUN(test_atomic_write);
    RUN(test_stale_temporaries);
    RUN(test_shapes);
    return check_report();
}
