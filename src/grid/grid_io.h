/* Internal: helpers shared by the grid readers and writers (npy.c, sdffile.c, grid_read.c).
 * Implemented in grid_io.c, except sdc__grid_read_npy_fd (npy.c). */
#ifndef SDC__GRID_IO_H
#define SDC__GRID_IO_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "sdc/grid.h"
#include "core/endian.h"

/* double -> float32 with round-to-nearest, done without an out-of-range cast: values above
 * FLT_MAX but below the midpoint 2^128 - 2^103 round to +-FLT_MAX (so FLT_MAX printed with 9
 * digits reads back); returns 0 for NaN, Inf and values that would round to infinity. */
static inline int sdc__to_f32(double v, float *out)
{
    if (!isfinite(v) || fabs(v) >= 0x1.ffffffp+127) return 0;
    *out = fabs(v) > FLT_MAX ? (v < 0 ? -FLT_MAX : FLT_MAX) : (float)v;
    return 1;
}

/* Checks node counts from a file: each axis >= 2 (SDC_ERR_UNSUPPORTED otherwise), product
 * without overflow and <= SDC_GRID_MAX_NODES (SDC_ERR_RANGE). `what` names the format in the
 * message. On success *nodes = nx*ny*nz. */
sdc_status sdc__grid_check_dims(const size_t dims[3], size_t *nodes, const char *what,
                                sdc_diag *diag);

/* Validates a grid about to be written: SDC_ERR_INVALID for a NULL/empty/oversized grid,
 * SDC_ERR_NUMERIC (with *bad = linear index of the first non-finite value) for NaN/Inf. */
sdc_status sdc__grid_check_writable(const sdc_grid *g, size_t *bad);

/* Shared by the writers' _sink front ends: sdc__grid_check_writable's status, else
 * SDC_ERR_INVALID without a sink or its write function, else SDC_OK. */
sdc_status sdc__grid_write_begin(const sdc_grid *g, const sdc_sink *sink);

/* Fills diag for a failed sdc__grid_check_writable when writing `path` (or "memory"). */
sdc_status sdc__grid_write_fail(const sdc_grid *g, sdc_status st, size_t bad, const char *path,
                                sdc_diag *diag);

/* The path front end of a grid writer: writes write_sink's output to path atomically
 * (sdc_write_atomic); if that fails with SDC_ERR_INVALID or SDC_ERR_NUMERIC because the grid
 * cannot be written, diag says why (sdc__grid_write_fail). */
sdc_status sdc__grid_write_path(const sdc_grid *g, const char *path,
                                sdc_status (*write_sink)(const sdc_grid *g, sdc_sink *sink),
                                sdc_diag *diag);

/* Shared by the readers' _mem front ends: fails (SDC_ERR_INVALID, diag filled) without a grid
 * or with size > 0 and no data; otherwise zeroes *g and returns SDC_OK. */
sdc_status sdc__grid_read_begin(sdc_grid *g, const void *data, size_t size, sdc_diag *diag);

/* The .npy reader on an open file of `size` bytes positioned at its start (npy.c): the header
 * is read and validated first (as sdc_grid_read_npy_mem, with its messages), then the data go
 * straight into the grid (little-endian float32 in C order) or through a 1 MiB buffer (every
 * other layout), so the file is never held whole beside the grid. Gives the grid and the
 * diagnostics sdc_grid_read_npy_mem gives on the file's bytes; a read error is SDC_ERR_IO. On
 * failure *g is zeroed. Does not close fd. */
sdc_status sdc__grid_read_npy_fd(sdc_grid *g, int fd, size_t size, sdc_diag *diag);
/* As sdc__grid_read_npy_fd, but the little-endian float32 C-order layout is mapped instead of
 * read when map is set (sdc_grid_read_mapped). */
/* Unmaps a mapping made by sdc__grid_read_npy_fd_map (sdc_grid_free). */
void sdc__grid_unmap(void *mapping, size_t bytes);
sdc_status sdc__grid_read_npy_fd_map(sdc_grid *g, int fd, size_t size, int map, sdc_diag *diag);

/* Rows row0 .. row0 + nrows - 1 of a grid (nz values each, C order) in v. */
typedef void (*sdc__rows_fn)(void *ctx, const float *v, size_t row0, size_t nrows);
/* A little-endian float32 C-order .npy open at offset 0 (size bytes), its header checked as
 * the reader checks it, fed to fn a 1 MiB chunk of whole rows at a time through one buffer: the
 * grid is never held. *g receives the dims and the default geometry, values NULL. Values are
 * passed on as they are (the caller checks them). SDC_ERR_UNSUPPORTED without a diagnostic for
 * another layout (or rows over 2^24 values): the caller reads the grid instead. */
sdc_status sdc__grid_stream_npy_rows(sdc_grid *g, int fd, size_t size, sdc__rows_fn fn,
                                     void *ctx, sdc_diag *diag);

/* sdc_grid_stats in pieces: begin (the bits, nodes/8 bytes), rows in any grouping but in order
 * or not (each row's bits and counts are its own), end (the cells, the summary; frees). */
typedef struct sdc__stats_acc {
    size_t nx, ny, nz, W;
    uint64_t *bits;
    float lf, mn, mx;
    size_t inside, nonfinite;
    int threads;
} sdc__stats_acc;
sdc_status sdc__stats_begin(sdc__stats_acc *a, size_t nx, size_t ny, size_t nz, double level,
                            int threads);
void sdc__stats_rows(sdc__stats_acc *a, const float *v, size_t row0, size_t nrows);
void sdc__stats_end(sdc__stats_acc *a, sdc_grid_summary *out);

/* Writes all values as float32 little-endian, x slowest, in fixed-size chunks. */
sdc_status sdc__grid_write_f32le(const sdc_grid *g, sdc_sink *sink);

/* Linear index -> (i, j, k) for a grid of ny*nz nodes per x slab. */
static inline void sdc__grid_node(size_t ny, size_t nz, size_t idx, size_t *i, size_t *j,
                                  size_t *k)
{
    *k = idx % nz;
    *j = idx / nz % ny;
    *i = idx / nz / ny;
}

#endif
