/* The dataset manifest: a tab-separated table with a header row (docs/dataset.md). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/train.h"
#include "core/diag.h"

void sdc_train_manifest_free(sdc_train_manifest *m)
{
    if (!m) return;
    for (size_t i = 0; i < m->nshapes; i++) {
        free(m->shapes[i].id);
        free(m->shapes[i].mesh);
        for (int r = 0; r < SDC_TRAIN_MAX_RES; r++) free(m->shapes[i].grid[r]);
    }
    free(m->shapes);
    memset(m, 0, sizeof *m);
}

/* A field [a, b) resolved against base (NULL for an empty field, and on allocation failure,
 * which *nomem reports). */
static char *dup_path(const char *a, size_t n, const char *base, int *nomem)
{
    if (n == 0) return NULL;
    size_t bl = (base && *base && a[0] != '/') ? strlen(base) : 0;
    char *s = malloc(bl + 1 + n + 1);
    if (!s) {
        *nomem = 1;
        return NULL;
    }
    size_t o = 0;
    if (bl) {
        memcpy(s, base, bl);
        o = bl;
        if (s[o - 1] != '/') s[o++] = '/';
    }
    memcpy(s + o, a, n);
    s[o + n] = 0;
    return s;
}

#define MAX_COLS 256

/* Splits line [p, e) at tabs: fields[i] = start, lens[i] = length. Returns the count. */
static int split_tabs(const char *p, const char *e, const char **fields, size_t *lens)
{
    int n = 0;
    while (n < MAX_COLS) {
        const char *t = p;
        while (t < e && *t != '\t') t++;
        fields[n] = p;
        lens[n] = (size_t)(t - p);
        n++;
        if (t == e) break;
        p = t + 1;
    }
    return n;
}

static int field_is(const char *f, size_t n, const char *name)
{
    return strlen(name) == n && memcmp(f, name, n) == 0;
}

sdc_status sdc_train_manifest_parse(sdc_train_manifest *m, const char *text, size_t len,
                                    const char *base_dir, sdc_diag *diag)
{
    if (!m) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    memset(m, 0, sizeof *m);
    if (!text && len) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    const char *fields[MAX_COLS];
    size_t lens[MAX_COLS];
    int col_id = -1, col_split = -1, col_mesh = -1, col_grid[SDC_TRAIN_MAX_RES];
    int ncols = 0;
    size_t cap = 0;
    sdc_status st = SDC_OK;
    const char *p = text, *end = text + len;
    long line = 0;
    while (p < end) {
        const char *e = p;
        while (e < end && *e != '\n') e++;
        const char *le = e;
        if (le > p && le[-1] == '\r') le--;
        line++;
        /* a NUL would cut a field short once it is a C string: binary content, refused */
        const char *nul = memchr(p, 0, (size_t)(e - p));
        if (nul) {
            st = sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)(nul - text),
                           "NUL byte at offset %lld: binary content, not a text manifest",
                           (long long)(nul - text));
            goto fail;
        }
        if (le == p) goto next; /* blank line */
        int n = split_tabs(p, le, fields, lens);
        if (ncols == 0) { /* header */
            ncols = n;
            for (int c = 0; c < n; c++) {
                if (field_is(fields[c], lens[c], "id")) col_id = c;
                else if (field_is(fields[c], lens[c], "split")) col_split = c;
                else if (field_is(fields[c], lens[c], "mesh")) col_mesh = c;
                else if (lens[c] > 5 && memcmp(fields[c], "grid_", 5) == 0 &&
                         m->nres < SDC_TRAIN_MAX_RES) {
                    int r = 0, ok = 1;
                    for (size_t q = 5; q < lens[c]; q++) {
                        if (fields[c][q] < '0' || fields[c][q] > '9' || r > 100000) ok = 0;
                        else r = r * 10 + (fields[c][q] - '0');
                    }
                    if (ok && r >= 1) {
                        col_grid[m->nres] = c;
                        m->res[m->nres++] = r;
                    }
                }
            }
            if (col_id < 0 || col_split < 0) {
                st = sdc__fail(diag, SDC_ERR_FORMAT, line, 0,
                               "manifest header lacks the 'id' and 'split' columns");
                goto fail;
            }
            goto next;
        }
        if (n != ncols) {
            st = sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)(p - text),
                           "row has %d fields, the header %d", n, ncols);
            goto fail;
        }
        if (lens[col_id] == 0) {
            st = sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)(p - text), "empty id");
            goto fail;
        }
        if (m->nshapes == cap) {
            size_t nc = cap ? 2 * cap : 64;
            sdc_train_shape *ns = realloc(m->shapes, nc * sizeof *ns);
            if (!ns) goto nomem;
            m->shapes = ns;
            cap = nc;
        }
        sdc_train_shape *s = &m->shapes[m->nshapes++];
        memset(s, 0, sizeof *s);
        int nomem = 0;
        s->id = dup_path(fields[col_id], lens[col_id], NULL, &nomem);
        const char *sp = fields[col_split];
        size_t sl = lens[col_split];
        s->split = field_is(sp, sl, "train") ? SDC_TRAIN_SPLIT_TRAIN
                   : field_is(sp, sl, "val") || field_is(sp, sl, "validation")
                       ? SDC_TRAIN_SPLIT_VAL
                   : field_is(sp, sl, "test") ? SDC_TRAIN_SPLIT_TEST
                                              : SDC_TRAIN_SPLIT_OTHER;
        if (col_mesh >= 0) s->mesh = dup_path(fields[col_mesh], lens[col_mesh], base_dir, &nomem);
        for (int r = 0; r < m->nres; r++)
            s->grid[r] = dup_path(fields[col_grid[r]], lens[col_grid[r]], base_dir, &nomem);
        if (nomem) goto nomem;
    next:
        p = e + 1;
    }
    if (ncols == 0) {
        st = sdc__fail(diag, SDC_ERR_FORMAT, 1, 0, "empty manifest (no header row)");
        goto fail;
    }
    return SDC_OK;
nomem:
    st = sdc__fail(diag, SDC_ERR_NOMEM, line, -1, "out of memory reading the manifest");
fail:
    sdc_train_manifest_free(m);
    return st;
}

sdc_status sdc_train_manifest_read(sdc_train_manifest *m, const char *path, sdc_diag *diag)
{
    if (!m || !path) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    memset(m, 0, sizeof *m);
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_status st = sdc_read_file(path, (size_t)1 << 30, &data, &size, diag);
    if (st) return st;
    /* the directory of path */
    const char *slash = strrchr(path, '/');
    char *base = NULL;
    if (slash) {
        size_t bl = (size_t)(slash - path);
        base = malloc(bl + 2);
        if (!base) {
            free(data);
            return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
        }
        memcpy(base, path, bl ? bl : 1);
        base[bl ? bl : 1] = 0;
    }
    st = sdc_train_manifest_parse(m, (const char *)data, size, base, diag);
    if (st && diag) {
        char msg[sizeof diag->msg + 4096];
        snprintf(msg, sizeof msg, "%s:%ld: %s", path, diag->line, diag->msg);
        memcpy(diag->msg, msg, sizeof diag->msg - 1);
        diag->msg[sizeof diag->msg - 1] = 0;
    }
    free(base);
    free(data);
    return st;
}
