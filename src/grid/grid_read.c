/* Grid files: reading by content (.npy or .sdf), in memory and from a path. */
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
