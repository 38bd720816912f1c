/* Grid files: reading by content (.npy or .sdf), in memory and from a path. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "sdc/grid.h"
#include "core/diag.h"
#include "core/file.h"
#include "grid/grid_io.h"

sdc_status sdc_grid_read_mem(sdc_grid *g, const void *data, size_t size, sdc_diag *diag)
{
    sdc_status st = sdc__grid_read_begin(g, data, size, diag);
    if (st) return st;
    const unsigned char *p = data;
    /* Content dispatch has nothing to go on: say so rather than let the .sdf reader claim it. */
    if (size == 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "empty input (0 bytes): not a grid");
    if (p[0] == 0x93) return sdc_grid_read_npy_mem(g, data, size, diag);
    return sdc_grid_read_sdf_mem(g, data, size, diag);
}

/* .npy files are streamed into the grid (sdc__grid_read_npy_fd); the .sdf formats are parsed
 * from the whole file in memory. */
static sdc_status grid_read(sdc_grid *g, const char *path, int map, sdc_diag *diag);

sdc_status sdc_grid_read(sdc_grid *g, const char *path, sdc_diag *diag)
{
    return grid_read(g, path, 0, diag);
}

sdc_status sdc_grid_read_mapped(sdc_grid *g, const char *path, sdc_diag *diag)
{
    return grid_read(g, path, 1, diag);
}

typedef struct summary_ctx {
    const sdc_grid *g; /* dims set before the first rows arrive */
    double level;
    sdc__stats_acc acc;
    int started;
    sdc_status st;
} summary_ctx;

static void summary_rows(void *ctx, const float *v, size_t row0, size_t nrows)
{
    summary_ctx *c = ctx;
    if (!c->started) {
        c->started = 1;
        /* one thread: each 1 MiB chunk is too little work to share, and a team per chunk
         * costs more than it gains (134 ms instead of 31 at 256^3 with one core busy) */
        c->st = sdc__stats_begin(&c->acc, c->g->nx, c->g->ny, c->g->nz, c->level, 1);
    }
    if (!c->st) sdc__stats_rows(&c->acc, v, row0, nrows);
}

/* The streamed summary of a little-endian float32 C-order .npy; SDC_ERR_UNSUPPORTED (nothing
 * said) for any other file, which the caller reads whole. A non-finite value: *s counts it. */
static sdc_status stream_summary(sdc_grid *g, const char *path, double level, sdc_grid_summary *s,
                                 sdc_diag *diag)
{
    int fd;
    size_t size;
    sdc_status st = sdc__open_read(path, SDC_GRID_MAX_FILE_BYTES, &fd, &size, diag);
    if (st) return st;
    unsigned char first = 0;
    int err = 0;
    if (!(size > 0 && sdc__read_full(fd, &first, 1, &err) == 1 && first == 0x93 &&
          lseek(fd, 0, SEEK_SET) == 0)) {
        close(fd);
        return SDC_ERR_UNSUPPORTED;
    }
    summary_ctx c;
    memset(&c, 0, sizeof c);
    c.g = g;
    c.level = level;
    sdc_diag d = { { 0 }, 0, -1 };
    st = sdc__grid_stream_npy_rows(g, fd, size, summary_rows, &c, &d);
    close(fd);
    if (st == SDC_ERR_UNSUPPORTED) return st;
    if (st) {
        free(c.acc.bits);
        return sdc__fail(diag, st, d.line, d.offset, "'%s': %s", path, d.msg);
    }
    if (!c.started) c.st = SDC_ERR_INVALID; /* a grid has rows: not reached */
    if (c.st) {
        memset(g, 0, sizeof *g);
        return sdc__fail(diag, c.st, 0, -1, "'%s': %s", path, sdc_status_str(c.st));
    }
    sdc__stats_end(&c.acc, s);
    return SDC_OK;
}

sdc_status sdc_grid_read_summary(sdc_grid *g, const char *path, double level,
                                 sdc_grid_summary *s, sdc_diag *diag)
{
    if (!g || !s || !isfinite(level)) {
        if (g) memset(g, 0, sizeof *g);
        if (s) memset(s, 0, sizeof *s);
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid or summary given, or a "
                         "non-finite level");
    }
    memset(s, 0, sizeof *s);
    sdc_status st = stream_summary(g, path, level, s, diag);
    if (st == SDC_ERR_UNSUPPORTED) {
        /* another layout or format: read it whole */
        st = grid_read(g, path, 1, diag);
        if (st) return st;
        st = sdc_grid_stats(g, level, s);
        if (st) {
            sdc_grid_free(g);
            return sdc__fail(diag, st, 0, -1, "'%s': %s", path, sdc_status_str(st));
        }
    } else if (st) {
        memset(g, 0, sizeof *g);
        return st;
    } else if (s->nonfinite) {
        /* the reader's verdict, naming the first bad node */
        memset(s, 0, sizeof *s);
        st = grid_read(g, path, 1, diag);
        if (st) return st;
        st = SDC_ERR_IO; /* the file changed between the reads */
        sdc__fail(diag, st, 0, -1, "'%s' changed while it was read", path);
    }
    /* the geometry only: the values are not kept */
    sdc_grid keep = *g;
    keep.values = NULL;
    keep.mapping = NULL;
    keep.mapping_bytes = 0;
    sdc_grid_free(g);
    if (st) {
        memset(g, 0, sizeof *g);
        memset(s, 0, sizeof *s);
        return st;
    }
    *g = keep;
    return SDC_OK;
}

static sdc_status grid_read(sdc_grid *g, const char *path, int map, sdc_diag *diag)
{
    if (!g) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid given");
    memset(g, 0, sizeof *g);
    int fd;
    size_t size;
    sdc_status st = sdc__open_read(path, SDC_GRID_MAX_FILE_BYTES, &fd, &size, diag);
    if (st) return st; /* sdc__open_read's messages already name the path */
    unsigned char first = 0;
    int err = 0;
    if (size > 0 && sdc__read_full(fd, &first, 1, &err) == 1 && first == 0x93 &&
        lseek(fd, 0, SEEK_SET) == 0) {
        sdc_diag d = { { 0 }, 0, -1 };
        st = sdc__grid_read_npy_fd_map(g, fd, size, map, &d);
        close(fd);
        if (st) sdc__fail(diag, st, d.line, d.offset, "'%s': %s", path, d.msg);
        return st;
    }
    close(fd);
    unsigned char *data;
    st = sdc_read_file(path, SDC_MAX_FILE_BYTES, &data, &size, diag);
    if (st) return st; /* sdc_read_file's messages already name the path */
    if (size == 0) {
        /* The content names no format, so the file name does (an empty .npy used to be
         * reported as "empty .sdf input"). */
        free(data);
        size_t n = strlen(path);
        const char *ext = path + (n >= 4 ? n - 4 : n);
        const char *what =
            strcmp(ext, ".npy") == 0   ? ".npy file (0 bytes), no NumPy header"
            : strcmp(ext, ".sdf") == 0 ? ".sdf file (0 bytes), no '#sdf 1' or SDFGen header"
                                       : "file (0 bytes), not a grid";
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "'%s': empty %s", path, what);
    }
    sdc_diag d = { { 0 }, 0, -1 };
    st = sdc_grid_read_mem(g, data, size, &d);
    free(data);
    if (st) sdc__fail(diag, st, d.line, d.offset, "'%s': %s", path, d.msg);
    return st;
}
