/* sdc/io.h - byte sinks, memory buffers and atomic file writes shared by every writer.
 *
 * Every sdc writer has two front ends (as stb's writers do): one writing to a sink (memory,
 * a callback, a stream), used by tests and embedders, and one writing a file by path. File
 * writes are atomic: the data goes to a temporary file in the destination's directory, is
 * flushed and fsync'ed, then renamed over the destination. On any failure the temporary file
 * is removed and an existing destination is left untouched.
 *
 * The temporary is named PATH.tmp-XXXXXX (mkstemp's six characters). A process killed while
 * writing (SIGKILL, power loss) cannot remove it, so it stays beside PATH. The next successful
 * write of the same PATH removes such leftovers: regular files in PATH's directory named
 * exactly PATH's base name + ".tmp-" + six characters from [A-Za-z0-9], owned by the same user
 * and not modified for SDC_STALE_TEMP_SECONDS (a live writer keeps touching its temporary, so
 * one that old is taken as dead). Best effort: a file that cannot be listed, checked or removed
 * is left, and the write still succeeds. Nothing else is ever removed. */
#ifndef SDC_IO_H
#define SDC_IO_H

#include <stddef.h>
#include "sdc/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A byte sink: write(ctx, data, n) stores all n bytes or returns an error status. */
typedef struct sdc_sink {
    sdc_status (*write)(void *ctx, const void *data, size_t n);
    void *ctx;
} sdc_sink;

/* Growable memory buffer. Zero-initialise, use as a sink via sdc_membuf_sink, free with
 * sdc_membuf_free. The buffer owns `data`. */
typedef struct sdc_membuf {
    unsigned char *data;
    size_t size;
    size_t cap;
} sdc_membuf;

sdc_sink sdc_membuf_sink(sdc_membuf *buf);
void sdc_membuf_free(sdc_membuf *buf);

/* Writes whatever `emit` produces to `path` atomically (see above), then removes stale
 * temporaries of earlier writes to `path` (see above). `emit` receives a sink for the temporary
 * file and its own context. Returns emit's status, or SDC_ERR_IO (with `diag` naming the path
 * and the system error) if the file could not be written or renamed. */
sdc_status sdc_write_atomic(const char *path,
                            sdc_status (*emit)(sdc_sink *sink, const void *ctx),
                            const void *ctx, sdc_diag *diag);

/* Reads a whole file into a newly malloc'ed buffer (*data, *size; the caller frees *data).
 * Files larger than max_size bytes are refused with SDC_ERR_RANGE before anything is read.
 * A trailing NUL is appended (not counted in *size) so text parsers may rely on it. */
sdc_status sdc_read_file(const char *path, size_t max_size, unsigned char **data, size_t *size,
                         sdc_diag *diag);

/* Age (seconds since the last modification) after which a temporary of a write to the same
 * path is taken as left by a killed process and removed (see above): 10 minutes. */
#define SDC_STALE_TEMP_SECONDS 600

/* Default limit used by the file front ends of the readers: 4 GiB. */
#define SDC_MAX_FILE_BYTES ((size_t)1 << 32)

#ifdef __cplusplus
}
#endif
#endif
