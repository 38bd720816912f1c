/* Byte sinks, memory buffers, whole-file reads and atomic file writes. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include "sdc/io.h"
#include "core/diag.h"
#include "core/file.h"

static sdc_status membuf_write(void *ctx, const void *data, size_t n)
{
    sdc_membuf *b = ctx;
    if (n == 0) return SDC_OK;
    if (n > b->cap - b->size) {
        size_t need, cap = b->cap ? b->cap : 4096;
        if (!sdc__add_ok(b->size, n, &need)) return SDC_ERR_NOMEM;
        while (cap < need) {
            if (cap > (size_t)-1 / 2) { cap = need; break; }
            cap *= 2;
        }
        unsigned char *p = realloc(b->data, cap);
        if (!p) return SDC_ERR_NOMEM;
        b->data = p;
        b->cap = cap;
    }
    memcpy(b->data + b->size, data, n);
    b->size += n;
    return SDC_OK;
}

sdc_sink sdc_membuf_sink(sdc_membuf *buf)
{
    sdc_sink s = { membuf_write, buf };
    return s;
}

void sdc_membuf_free(sdc_membuf *buf)
{
    if (!buf) return;
    free(buf->data);
    buf->data = NULL;
    buf->size = buf->cap = 0;
}

/* A buffered file sink: stdio would do, but we want write errors reported at the call. */
typedef struct file_sink {
    int fd;
    int failed;
    int err;
    size_t used;
    unsigned char buf[1 << 16];
} file_sink;

static sdc_status fd_write_all(file_sink *f, const unsigned char *p, size_t n)
{
    while (n > 0) {
        ssize_t w = write(f->fd, p, n);
        if (w < 0) {
            if (errno == EINTR) continue;
            f->failed = 1;
            f->err = errno;
            return SDC_ERR_IO;
        }
        p += w;
        n -= (size_t)w;
    }
    return SDC_OK;
}

static sdc_status file_flush(file_sink *f)
{
    sdc_status st = fd_write_all(f, f->buf, f->used);
    f->used = 0;
    return st;
}

static sdc_status file_write(void *ctx, const void *data, size_t n)
{
    file_sink *f = ctx;
    const unsigned char *p = data;
    if (f->failed) return SDC_ERR_IO;
    if (n > sizeof f->buf - f->used) {
        sdc_status st = file_flush(f);
        if (st) return st;
        if (n >= sizeof f->buf) return fd_write_all(f, p, n);
    }
    memcpy(f->buf + f->used, p, n);
    f->used += n;
    return SDC_OK;
}

/* Removes the temporaries that writes to `path` killed before their rename left behind: in
 * path's directory, regular files named exactly BASE.tmp-XXXXXX (BASE path's last component,
 * X from mkstemp's alphabet [A-Za-z0-9]), owned by us and unmodified for
 * SDC_STALE_TEMP_SECONDS. Best effort: every failure just leaves the file. */
static void remove_stale_temps(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    size_t blen = strlen(base), dlen = slash ? (size_t)(slash - path) : 0;
    char *dir = malloc(dlen + 2);
    if (!dir || blen == 0) {
        free(dir);
        return;
    }
    if (!slash) memcpy(dir, ".", 2);
    else if (dlen == 0) memcpy(dir, "/", 2);
    else {
        memcpy(dir, path, dlen);
        dir[dlen] = 0;
    }
    DIR *d = opendir(dir);
    free(dir);
    if (!d) return;
    int dfd = dirfd(d);
    time_t now = time(NULL);
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        const char *name = e->d_name;
        if (strlen(name) != blen + 11 || memcmp(name, base, blen) != 0 ||
            memcmp(name + blen, ".tmp-", 5) != 0)
            continue;
        int ours = 1;
        for (const char *q = name + blen + 5; *q; q++)
            if (!((*q >= '0' && *q <= '9') || (*q >= 'A' && *q <= 'Z') || (*q >= 'a' && *q <= 'z')))
                ours = 0;
        struct stat sb;
        if (!ours || fstatat(dfd, name, &sb, AT_SYMLINK_NOFOLLOW) != 0) continue;
        if (!S_ISREG(sb.st_mode) || sb.st_uid != geteuid()) continue;
        if (now == (time_t)-1 || now - sb.st_mtime < SDC_STALE_TEMP_SECONDS) continue;
        unlinkat(dfd, name, 0);
    }
    closedir(d);
}

sdc_status sdc_write_atomic(const char *path,
                            sdc_status (*emit)(sdc_sink *sink, const void *ctx),
                            const void *ctx, sdc_diag *diag)
{
    if (!path || !*path || !emit)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output path given");
    size_t len = strlen(path);
    char *tmp = malloc(len + 32);
    file_sink *f = malloc(sizeof *f);
    if (!tmp || !f) {
        free(tmp);
        free(f);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory writing '%s'", path);
    }
    /* The temporary lives in the destination's directory so rename() is atomic. */
    snprintf(tmp, len + 32, "%s.tmp-XXXXXX", path);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        int e = errno;
        free(f);
        sdc_status st = sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot create '%s': %s", tmp,
                                  strerror(e));
        free(tmp);
        return st;
    }
    f->fd = fd;
    f->failed = 0;
    f->err = 0;
    f->used = 0;
    sdc_sink sink = { file_write, f };
    sdc_status st = emit(&sink, ctx);
    if (st == SDC_OK) st = file_flush(f);
    if (st == SDC_OK && fsync(fd) != 0 && errno != EINVAL) {
        f->failed = 1;
        f->err = errno;
        st = SDC_ERR_IO;
    }
    /* mkstemp creates 0600; give the file the usual permissions (umask applies). */
    if (st == SDC_OK) {
        mode_t um = umask(0);
        umask(um);
        if (fchmod(fd, 0666 & ~um) != 0) { /* not fatal */ }
    }
    if (close(fd) != 0 && st == SDC_OK) {
        f->failed = 1;
        f->err = errno;
        st = SDC_ERR_IO;
    }
    if (st == SDC_OK && rename(tmp, path) != 0) {
        f->failed = 1;
        f->err = errno;
        st = SDC_ERR_IO;
    }
    if (st == SDC_OK) remove_stale_temps(path);
    if (st != SDC_OK) {
        unlink(tmp);
        if (f->failed)
            sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot write '%s': %s", path, strerror(f->err));
        else if (diag)
            sdc__fail(diag, st, 0, -1, "cannot write '%s': %s", path, sdc_status_str(st));
    }
    free(f);
    free(tmp);
    return st;
}

sdc_status sdc__open_read(const char *path, size_t max_size, int *fdp, size_t *size,
                          sdc_diag *diag)
{
    *fdp = -1;
    *size = 0;
    if (!path || !*path) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no input path given");
    int fd = open(path, O_RDONLY);
    if (fd < 0)
        return sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot open '%s': %s", path, strerror(errno));
    struct stat sb;
    if (fstat(fd, &sb) != 0) {
        int e = errno;
        close(fd);
        return sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot stat '%s': %s", path, strerror(e));
    }
    if (S_ISDIR(sb.st_mode)) {
        close(fd);
        return sdc__fail(diag, SDC_ERR_IO, 0, -1, "'%s' is a directory", path);
    }
    if (!S_ISREG(sb.st_mode)) {
        close(fd);
        return sdc__fail(diag, SDC_ERR_IO, 0, -1, "'%s' is not a regular file", path);
    }
    if ((unsigned long long)sb.st_size > (unsigned long long)max_size) {
        close(fd);
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1, "'%s' is %lld bytes, more than the limit of %zu",
                         path, (long long)sb.st_size, max_size);
    }
    *fdp = fd;
    *size = (size_t)sb.st_size;
    return SDC_OK;
}

size_t sdc__read_full(int fd, void *buf, size_t n, int *err)
{
    unsigned char *p = buf;
    size_t got = 0;
    *err = 0;
    while (got < n) {
        /* Linux transfers at most about 2 GiB per read(). */
        size_t want = n - got < ((size_t)1 << 30) ? n - got : ((size_t)1 << 30);
        ssize_t r = read(fd, p + got, want);
        if (r < 0) {
            if (errno == EINTR) continue;
            *err = errno;
            break;
        }
        if (r == 0) break;
        got += (size_t)r;
    }
    return got;
}

sdc_status sdc_read_file(const char *path, size_t max_size, unsigned char **data, size_t *size,
                         sdc_diag *diag)
{
    *data = NULL;
    *size = 0;
    int fd;
    size_t n;
    sdc_status st = sdc__open_read(path, max_size, &fd, &n, diag);
    if (st) return st;
    unsigned char *buf = malloc(n + 1);
    if (!buf) {
        close(fd);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory reading '%s' (%zu bytes)", path, n);
    }
    int e;
    size_t got = sdc__read_full(fd, buf, n, &e); /* short: file shrank, parse what we have */
    if (e) {
        free(buf);
        close(fd);
        return sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot read '%s': %s", path, strerror(e));
    }
    close(fd);
    buf[got] = 0;
    *data = buf;
    *size = got;
    return SDC_OK;
}

sdc_status sdc__write_replace(const char *path, const void *data, size_t n)
{
    size_t len = strlen(path);
    char *tmp = malloc(len + 8);
    if (!tmp) return SDC_ERR_NOMEM;
    memcpy(tmp, path, len);
    memcpy(tmp + len, ".tmp", 5);
    FILE *f = fopen(tmp, "wb");
    int ok = f && fwrite(data, 1, n, f) == n;
    if (f && fclose(f) != 0) ok = 0;
    if (ok && rename(tmp, path) != 0) ok = 0;
    if (!ok) remove(tmp);
    free(tmp);
    return ok ? SDC_OK : SDC_ERR_IO;
}
