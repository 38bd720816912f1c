/* Internal: opening a file for a streaming read, and replacing a file without fsync (io.c). */
#ifndef SDC__FILE_H
#define SDC__FILE_H

#include <stddef.h>
#include "sdc/status.h"

/* Opens path read-only and checks it as sdc_read_file does (a regular file of at most
 * max_size bytes), with sdc_read_file's messages, which name the path. On success *fd is open
 * (the caller closes it) and *size is the file's size; on failure *fd = -1. */
sdc_status sdc__open_read(const char *path, size_t max_size, int *fd, size_t *size,
                          sdc_diag *diag);

/* Reads up to n bytes, retrying short reads and EINTR; returns the count read (< n only at end
 * of file or on error). *err = 0, or the errno of a failed read. */
size_t sdc__read_full(int fd, void *buf, size_t n, int *err);

/* Writes n bytes of data to path + ".tmp" and renames it over path: readers never see half a
 * file, but without sdc_write_atomic's fsync (for files that can always be regenerated, such
 * as the training plot). SDC_ERR_NOMEM (the temporary's name), SDC_ERR_IO (the temporary is
 * removed), else SDC_OK. Fills no diagnostic: the caller names the file. */
sdc_status sdc__write_replace(const char *path, const void *data, size_t n);

#endif
