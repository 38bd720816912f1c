/* NumPy .npy reader and writer.
 *
 * File layout (NumPy format versions 1.0, 2.0, 3.0):
 *   bytes 0-5   magic "\x93NUMPY"
 *   bytes 6-7   major, minor version: (1,0), (2,0) or (3,0)
 *   then        header length HLEN: uint16 LE (v1) or uint32 LE (v2, v3)
 *   then        HLEN bytes: a Python dict literal, e.g.
 *               {'descr': '<f4', 'fortran_order': False, 'shape': (65, 65, 65), }
 *               padded with spaces and ended by '\n' (ASCII for v1/v2, UTF-8 for v3)
 *   then        the array data, prod(shape) items of dtype descr, C or Fortran order.
 * The dict is parsed as the small subset of Python literals NumPy writes (strings, True/False,
 * tuples of integers), with any key order, whitespace and trailing commas. */
/* madvise and MADV_POPULATE_READ (Linux 5.14) are outside POSIX */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#if defined(__unix__) || defined(__APPLE__)
#include <sys/mman.h>
#include <sys/stat.h>
#define NPY_HAVE_MMAP 1
#endif
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include "sdc/grid.h"
#include "core/diag.h"
#include "core/file.h"
#include "grid/grid_io.h"

#define NPY_MAGIC "\x93NUMPY"
#define NPY_MAGIC_LEN 6

/* ---- header dict parser ------------------------------------------------------------------ */

typedef struct npy_parser {
    const unsigned char *p, *end; /* cursor and end of the header text */
    const unsigned char *file;    /* start of the file, for byte offsets in diagnostics */
    sdc_diag *diag;
} npy_parser;

typedef struct npy_header {
    int have_descr, have_fortran, have_shape;
    char descr[32];     /* the dtype string as written (truncated for the message if longer) */
    size_t descr_len;   /* its real length */
    int fortran;        /* 1 if fortran_order is True */
    size_t ndim;        /* number of shape entries */
    size_t shape[3];    /* the first three entries */
} npy_header;

static long long npy_off(const npy_parser *ps)
{
    return (long long)(ps->p - ps->file);
}

static sdc_status npy_bad(npy_parser *ps, const char *what)
{
    return sdc__fail(ps->diag, SDC_ERR_FORMAT, 0, npy_off(ps),
                     "malformed .npy header at byte %lld: %s", npy_off(ps), what);
}

static void npy_skip_ws(npy_parser *ps)
{
    while (ps->p < ps->end && (*ps->p == ' ' || *ps->p == '\t' || *ps->p == '\n' ||
                               *ps->p == '\r' || *ps->p == '\f' || *ps->p == '\v'))
        ps->p++;
}

static int npy_peek(const npy_parser *ps)
{
    return ps->p < ps->end ? *ps->p : -1;
}

/* A Python string literal without escapes: optional u/U prefix, '...' or "...". */
static sdc_status npy_string(npy_parser *ps, const unsigned char **s, size_t *len)
{
    if (npy_peek(ps) == 'u' || npy_peek(ps) == 'U') ps->p++;
    int q = npy_peek(ps);
    if (q != '\'' && q != '"') return npy_bad(ps, "expected a quoted string");
    ps->p++;
    const unsigned char *start = ps->p;
    while (ps->p < ps->end && *ps->p != q) {
        if (*ps->p == '\\') return npy_bad(ps, "escape sequences in strings are not supported");
        if (*ps->p == '\n') return npy_bad(ps, "unterminated string");
        ps->p++;
    }
    if (ps->p >= ps->end) return npy_bad(ps, "unterminated string");
    *s = start;
    *len = (size_t)(ps->p - start);
    ps->p++;
    return SDC_OK;
}

static int npy_word(npy_parser *ps, const char *w)
{
    size_t n = strlen(w);
    if ((size_t)(ps->end - ps->p) < n || memcmp(ps->p, w, n) != 0) return 0;
    /* Must not run on into an identifier ("Truely"). */
    if ((size_t)(ps->end - ps->p) > n) {
        int c = ps->p[n];
        if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')
            return 0;
    }
    ps->p += n;
    return 1;
}

/* A non-negative decimal integer (Python 2 reprs may end in 'L'). */
static sdc_status npy_uint(npy_parser *ps, size_t *out)
{
    const unsigned char *start = ps->p;
    size_t v = 0;
    int overflow = 0;
    if (npy_peek(ps) < '0' || npy_peek(ps) > '9') return npy_bad(ps, "expected an integer in 'shape'");
    while (ps->p < ps->end && *ps->p >= '0' && *ps->p <= '9') {
        size_t d = (size_t)(*ps->p - '0');
        if (v > ((size_t)-1 - d) / 10) overflow = 1;
        else v = v * 10 + d;
        ps->p++;
    }
    if (npy_peek(ps) == 'L' || npy_peek(ps) == 'l') ps->p++;
    if (overflow) {
        int n = (int)(ps->p - start);
        return sdc__fail(ps->diag, SDC_ERR_RANGE, 0, (long long)(start - ps->file),
                         ".npy shape entry %.*s is too large", n > 40 ? 40 : n,
                         (const char *)start);
    }
    *out = v;
    return SDC_OK;
}

/* '(' [int (',' int)* [',']] ')'. A single entry needs its comma, as in Python. */
static sdc_status npy_shape(npy_parser *ps, npy_header *h)
{
    if (npy_peek(ps) != '(') return npy_bad(ps, "'shape' must be a tuple");
    ps->p++;
    h->ndim = 0;
    int comma_after_last = 0;
    for (;;) {
        npy_skip_ws(ps);
        if (npy_peek(ps) == ')') {
            ps->p++;
            break;
        }
        size_t v = 0;
        sdc_status st = npy_uint(ps, &v);
        if (st) return st;
        if (h->ndim < 3) h->shape[h->ndim] = v;
        h->ndim++;
        comma_after_last = 0;
        npy_skip_ws(ps);
        if (npy_peek(ps) == ',') {
            ps->p++;
            comma_after_last = 1;
        } else if (npy_peek(ps) != ')') {
            return npy_bad(ps, "expected ',' or ')' in 'shape'");
        }
    }
    if (h->ndim == 1 && !comma_after_last) return npy_bad(ps, "'shape' (n) is not a tuple");
    return SDC_OK;
}

static sdc_status npy_parse_dict(npy_parser *ps, npy_header *h)
{
    sdc_status st;
    memset(h, 0, sizeof *h);
    npy_skip_ws(ps);
    if (npy_peek(ps) != '{') return npy_bad(ps, "expected '{'");
    ps->p++;
    for (;;) {
        npy_skip_ws(ps);
        if (npy_peek(ps) == '}') {
            ps->p++;
            break;
        }
        const unsigned char *key;
        size_t klen;
        const unsigned char *key_at = ps->p;
        if ((st = npy_string(ps, &key, &klen))) return st;
        npy_skip_ws(ps);
        if (npy_peek(ps) != ':') return npy_bad(ps, "expected ':' after a key");
        ps->p++;
        npy_skip_ws(ps);
        int *have;
        if (klen == 5 && memcmp(key, "descr", 5) == 0) {
            have = &h->have_descr;
        } else if (klen == 13 && memcmp(key, "fortran_order", 13) == 0) {
            have = &h->have_fortran;
        } else if (klen == 5 && memcmp(key, "shape", 5) == 0) {
            have = &h->have_shape;
        } else {
            int n = klen > 40 ? 40 : (int)klen;
            return sdc__fail(ps->diag, SDC_ERR_FORMAT, 0, (long long)(key_at - ps->file),
                             "malformed .npy header: unknown key '%.*s' (expected 'descr', "
                             "'fortran_order', 'shape')", n, (const char *)key);
        }
        if (*have) {
            ps->p = key_at;
            return npy_bad(ps, "duplicate key");
        }
        *have = 1;
        if (have == &h->have_descr) {
            if (npy_peek(ps) == '[')
                return sdc__fail(ps->diag, SDC_ERR_UNSUPPORTED, 0, npy_off(ps),
                                 "unsupported .npy dtype: structured (record) arrays are not "
                                 "supported; sdc reads '<f4', '>f4', '<f8', '>f8'");
            const unsigned char *s;
            size_t n;
            if ((st = npy_string(ps, &s, &n))) return st;
            h->descr_len = n;
            size_t m = n < sizeof h->descr - 1 ? n : sizeof h->descr - 1;
            for (size_t t = 0; t < m; t++) /* printable copy for messages */
                h->descr[t] = (s[t] >= 0x20 && s[t] < 0x7f) ? (char)s[t] : '?';
            h->descr[m] = 0;
        } else if (have == &h->have_fortran) {
            if (npy_word(ps, "True")) h->fortran = 1;
            else if (npy_word(ps, "False")) h->fortran = 0;
            else return npy_bad(ps, "'fortran_order' must be True or False");
        } else {
            if ((st = npy_shape(ps, h))) return st;
        }
        npy_skip_ws(ps);
        if (npy_peek(ps) == ',') {
            ps->p++;
        } else if (npy_peek(ps) != '}') {
            return npy_bad(ps, "expected ',' or '}'");
        }
    }
    npy_skip_ws(ps);
    if (ps->p != ps->end) return npy_bad(ps, "unexpected text after the header dict");
    if (!h->have_descr) return npy_bad(ps, "no 'descr' key");
    if (!h->have_fortran) return npy_bad(ps, "no 'fortran_order' key");
    if (!h->have_shape) return npy_bad(ps, "no 'shape' key");
    return SDC_OK;
}

/* ---- reader ------------------------------------------------------------------------------ */

static double npy_item(const unsigned char *q, int size, int big)
{
    if (size == 4) return sdc__f32_bits(big ? sdc__be32(q) : sdc__le32(q));
    uint64_t lo = big ? sdc__be32(q + 4) : sdc__le32(q);
    uint64_t hi = big ? sdc__be32(q) : sdc__le32(q + 4);
    uint64_t u = hi << 32 | lo;
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

/* What a validated header says about the data that follows it. */
typedef struct npy_layout {
    size_t shape[3];
    size_t off;   /* file offset of the first data byte */
    size_t need;  /* data bytes: nodes * item */
    int item;     /* 4 or 8 */
    int big;      /* big-endian items */
    int fortran;  /* Fortran order */
} npy_layout;

/* The preamble (magic, version, header length) of a file of `size` bytes, of which the first
 * min(size, 12) are at b. Sets *hstart (offset of the header dict) and *hlen. */
static sdc_status npy_preamble(const unsigned char *b, size_t size, size_t *hstart_out,
                               size_t *hlen_out, sdc_diag *diag)
{
    if (size == 0) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "empty .npy input");
    size_t mlen = size < NPY_MAGIC_LEN ? size : NPY_MAGIC_LEN;
    if (memcmp(b, NPY_MAGIC, mlen) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not a .npy file (no \\x93NUMPY magic)");
    if (size < NPY_MAGIC_LEN + 2)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "truncated .npy file: %zu bytes, no room for the version", size);
    int major = b[6], minor = b[7];
    if (!((major == 1 || major == 2 || major == 3) && minor == 0))
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 6,
                         "unsupported .npy format version %d.%d (sdc reads 1.0, 2.0, 3.0)", major,
                         minor);
    size_t lenbytes = major == 1 ? 2 : 4, hstart = 8 + lenbytes;
    if (size < hstart)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "truncated .npy file: %zu bytes, shorter than the %zu-byte preamble",
                         size, hstart);
    size_t hlen = major == 1 ? (size_t)(b[8] | b[9] << 8) : (size_t)sdc__le32(b + 8);
    if (hlen > SDC_NPY_MAX_HEADER_BYTES)
        return sdc__fail(diag, SDC_ERR_RANGE, 0, 8,
                         ".npy header of %zu bytes, more than sdc reads (%zu; NumPy writes "
                         "headers of a few hundred)",
                         hlen, (size_t)SDC_NPY_MAX_HEADER_BYTES);
    if (hlen > size - hstart)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "truncated .npy file: header declares %zu bytes but only %zu follow",
                         hlen, size - hstart);
    *hstart_out = hstart;
    *hlen_out = hlen;
    return SDC_OK;
}

/* The header dict at b + hstart (b: the file's first hstart + hlen bytes) of a file of `size`
 * bytes: dtype, shape and order, and that the data fill the rest of the file exactly. */
static sdc_status npy_layout_parse(const unsigned char *b, size_t hstart, size_t hlen,
                                   size_t size, npy_layout *L, sdc_diag *diag)
{
    npy_parser ps = { b + hstart, b + hstart + hlen, b, diag };
    npy_header h;
    sdc_status st = npy_parse_dict(&ps, &h);
    if (st) return st;

    int item, big;
    const char *d = h.descr;
    if (h.descr_len == 3 && (d[0] == '<' || d[0] == '>') && d[1] == 'f' &&
        (d[2] == '4' || d[2] == '8')) {
        big = d[0] == '>';
        item = d[2] == '4' ? 4 : 8;
    } else if (h.descr_len == 3 && (d[0] == '=' || d[0] == '|') && d[1] == 'f' &&
               (d[2] == '4' || d[2] == '8')) {
        /* '=' means "the writer's native order", which the file does not record. */
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, -1,
                         "unsupported .npy dtype '%s': byte order not stated (sdc reads '<f4', "
                         "'>f4', '<f8', '>f8')", d);
    } else {
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, -1,
                         "unsupported .npy dtype '%s%s' (sdc reads float32/float64: '<f4', "
                         "'>f4', '<f8', '>f8')", d, h.descr_len >= sizeof h.descr ? "..." : "");
    }
    if (h.ndim != 3)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, -1,
                         "unsupported .npy array: %zu-D (shape has %zu entries); sdc reads 3-D "
                         "arrays only", h.ndim, h.ndim);
    size_t nodes, need;
    if ((st = sdc__grid_check_dims(h.shape, &nodes, ".npy", diag))) return st;
    size_t off = hstart + hlen, have = size - off;
    if (!sdc__mul_ok(nodes, (size_t)item, &need))
        return sdc__fail(diag, SDC_ERR_RANGE, 0, -1, ".npy data size overflows");
    if (have < need)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)size,
                         "truncated .npy data: expected %zu bytes (%zu x %zu x %zu x %d), got %zu",
                         need, h.shape[0], h.shape[1], h.shape[2], item, have);
    if (have > need)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(off + need),
                         ".npy file has %zu unexpected bytes after the %zu data bytes",
                         have - need, need);
    memcpy(L->shape, h.shape, sizeof L->shape);
    L->off = off;
    L->need = need;
    L->item = item;
    L->big = big;
    L->fortran = h.fortran;
    return SDC_OK;
}

static sdc_status npy_grid_alloc(sdc_grid *g, const npy_layout *L, sdc_diag *diag)
{
    sdc_status st = sdc_grid_init(g, L->shape[0], L->shape[1], L->shape[2]);
    if (st)
        return sdc__fail(diag, st, 0, -1, "cannot allocate a %zu x %zu x %zu grid: %s",
                         L->shape[0], L->shape[1], L->shape[2], sdc_status_str(st));
    return SDC_OK;
}

/* The error for value v of node (i,j,k), file item s. */
static sdc_status npy_value_fail(sdc_diag *diag, const npy_layout *L, double v, size_t s,
                                 size_t i, size_t j, size_t k)
{
    return sdc__fail(diag, SDC_ERR_NUMERIC, 0, (long long)(L->off + s * (size_t)L->item),
                     isfinite(v) ? ".npy value %g at node (%zu,%zu,%zu) is outside the float32 "
                                   "range"
                                 : ".npy holds a non-finite value (%g) at node (%zu,%zu,%zu)",
                     v, i, j, k);
}

sdc_status sdc_grid_read_npy_mem(sdc_grid *g, const void *data, size_t size, sdc_diag *diag)
{
    sdc_status st = sdc__grid_read_begin(g, data, size, diag);
    if (st) return st;
    const unsigned char *b = data;
    size_t hstart, hlen;
    npy_layout L;
    if ((st = npy_preamble(b, size, &hstart, &hlen, diag))) return st;
    if ((st = npy_layout_parse(b, hstart, hlen, size, &L, diag))) return st;
    if ((st = npy_grid_alloc(g, &L, diag))) return st;
    const unsigned char *src = b + L.off;
    int item = L.item;
    size_t nx = g->nx, ny = g->ny, nz = g->nz;
    /* Output is C order (x slowest). A Fortran-order file stores node (i,j,k) at item
     * i + nx*(j + ny*k); we walk the output in order so the first bad node reported is the
     * first in C order either way. */
    for (size_t i = 0; i < nx; i++)
        for (size_t j = 0; j < ny; j++)
            for (size_t k = 0; k < nz; k++) {
                size_t o = (i * ny + j) * nz + k;
                size_t s = L.fortran ? i + nx * (j + ny * k) : o;
                double v = npy_item(src + s * (size_t)item, item, L.big);
                if (!sdc__to_f32(v, &g->values[o])) {
                    sdc_grid_free(g);
                    return npy_value_fail(diag, &L, v, s, i, j, k);
                }
            }
    return SDC_OK;
}

/* ---- streaming file reader --------------------------------------------------------------- */

/* Index of the first non-finite value of v[0..n), or n. Whole blocks of 64 are tested
 * branch-free on the bit patterns (exponent all ones: Inf or NaN), a loop of fixed length the
 * compiler vectorises at -O2; the block with a bad value and the tail are scanned one by one. */
static size_t npy_first_nonfinite(const float *v, size_t n)
{
    enum { BLOCK = 64 };
    size_t base = 0;
    for (; n - base >= BLOCK; base += BLOCK) {
        uint32_t bad = 0;
#if defined(__SSE2__)
        /* four lanes at a time: all-ones where the exponent is all ones (Inf, NaN) */
        const __m128i expm = _mm_set1_epi32(0x7f800000);
        __m128i acc = _mm_setzero_si128();
        for (int t = 0; t < BLOCK; t += 4) {
            __m128i u = _mm_castps_si128(_mm_loadu_ps(v + base + t));
            acc = _mm_or_si128(acc, _mm_cmpeq_epi32(_mm_and_si128(u, expm), expm));
        }
        bad = (uint32_t)_mm_movemask_epi8(acc);
#else
        for (int t = 0; t < BLOCK; t++) {
            uint32_t u;
            memcpy(&u, &v[base + t], sizeof u);
            bad |= (u & 0x7f800000u) == 0x7f800000u;
        }
#endif
        if (bad) break;
    }
    for (; base < n; base++)
        if (!isfinite(v[base])) return base;
    return n;
}

static int npy_host_le(void)
{
    const uint32_t one = 1;
    unsigned char c;
    memcpy(&c, &one, 1);
    return c == 1;
}

static sdc_status npy_read_fail(sdc_diag *diag, int err)
{
    return sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot read: %s", strerror(err));
}

/* The file shrank after its size was taken: as the in-memory reader would report a file of
 * the bytes there were. */
static sdc_status npy_short(sdc_diag *diag, const npy_layout *L, size_t got)
{
    return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)(L->off + got),
                     "truncated .npy data: expected %zu bytes (%zu x %zu x %zu x %d), got %zu",
                     L->need, L->shape[0], L->shape[1], L->shape[2], L->item, got);
}

/* Data read into place: little-endian float32 in C order on a little-endian host. Read in
 * 256 KiB pieces, each checked while it is still in cache. */
static sdc_status npy_read_direct(sdc_grid *g, int fd, const npy_layout *L, sdc_diag *diag)
{
    const size_t CHUNK = (size_t)1 << 16; /* floats */
    size_t n = L->need / 4;
    for (size_t base = 0; base < n; base += CHUNK) {
        size_t m = n - base < CHUNK ? n - base : CHUNK;
        int err;
        size_t got = sdc__read_full(fd, g->values + base, 4 * m, &err);
        if (err) return npy_read_fail(diag, err);
        if (got < 4 * m) return npy_short(diag, L, 4 * base + got);
        size_t t = npy_first_nonfinite(g->values + base, m);
        if (t < m) {
            size_t i, j, k, o = base + t;
            sdc__grid_node(g->ny, g->nz, o, &i, &j, &k);
            return npy_value_fail(diag, L, (double)g->values[o], o, i, j, k);
        }
    }
    return SDC_OK;
}

/* Every other layout: 1 MiB of items at a time, converted into place. A Fortran-order file
 * is scattered, and the bad node reported is the first in C order (as the in-memory reader),
 * so the whole file is read before a bad value in it is reported. */
static sdc_status npy_read_chunked(sdc_grid *g, int fd, const npy_layout *L, sdc_diag *diag)
{
    enum { CHUNK = 1 << 20 };
    unsigned char *buf = malloc(CHUNK);
    if (!buf)
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory (a %d-byte buffer)", CHUNK);
    size_t nx = g->nx, ny = g->ny, nz = g->nz, item = (size_t)L->item;
    size_t n = L->need / item, per = CHUNK / item;
    size_t i = 0, j = 0, k = 0; /* the node of file item s (Fortran order) */
    size_t bad_o = (size_t)-1, bad_s = 0;
    double bad_v = 0;
    sdc_status st = SDC_OK;
    for (size_t base = 0; base < n; base += per) {
        size_t m = n - base < per ? n - base : per;
        int err;
        size_t got = sdc__read_full(fd, buf, m * item, &err);
        if (err) {
            st = npy_read_fail(diag, err);
            goto done;
        }
        if (got < m * item) {
            st = npy_short(diag, L, base * item + got);
            goto done;
        }
        if (!L->fortran) {
            float *dst = g->values + base;
            for (size_t t = 0; t < m; t++) {
                double v = npy_item(buf + t * item, L->item, L->big);
                if (!sdc__to_f32(v, &dst[t])) {
                    bad_o = bad_s = base + t;
                    bad_v = v;
                    break;
                }
            }
            if (bad_o != (size_t)-1) break;
        } else {
            for (size_t t = 0; t < m; t++) {
                size_t o = (i * ny + j) * nz + k;
                double v = npy_item(buf + t * item, L->item, L->big);
                if (!sdc__to_f32(v, &g->values[o]) && o < bad_o) {
                    bad_o = o;
                    bad_s = base + t;
                    bad_v = v;
                }
                if (++i == nx) {
                    i = 0;
                    if (++j == ny) {
                        j = 0;
                        k++;
                    }
                }
            }
        }
    }
    if (bad_o != (size_t)-1) {
        size_t bi, bj, bk;
        sdc__grid_node(ny, nz, bad_o, &bi, &bj, &bk);
        st = npy_value_fail(diag, L, bad_v, bad_s, bi, bj, bk);
    }
done:
    free(buf);
    return st;
}

void sdc__grid_unmap(void *mapping, size_t bytes)
{
#ifdef NPY_HAVE_MMAP
    if (mapping) munmap(mapping, bytes);
#else
    (void)mapping;
    (void)bytes;
#endif
}

/* The zero-copy path of sdc_grid_read_mapped: the file mapped copy-on-write, g->values
 * pointing at its data, checked as npy_read_direct checks them. Returns 0 when it could not
 * map (the caller reads instead), else 1 with *st the result (on failure the grid's own
 * allocation is untouched, for the caller to free). */
static int npy_map_direct(sdc_grid *g, int fd, const npy_layout *L, sdc_status *st,
                          sdc_diag *diag)
{
#ifdef NPY_HAVE_MMAP
    size_t len = L->off + L->need;
    if (L->off % sizeof(float)) return 0;
    void *p = mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) return 0;
    /* A file that shrank since its size was taken would fault past its end: look again. */
    struct stat sb;
    if (fstat(fd, &sb) != 0 || sb.st_size < 0 || (size_t)sb.st_size < len) {
        munmap(p, len);
        return 0;
    }
#ifdef MADV_POPULATE_READ
    /* One call maps every page (read-only until written) instead of a fault per few pages. */
    (void)madvise(p, len, MADV_POPULATE_READ);
#endif
    float *v = (float *)((unsigned char *)p + L->off);
    size_t n = L->need / 4, t = npy_first_nonfinite(v, n);
    if (t < n) {
        size_t i, j, k;
        sdc__grid_node(g->ny, g->nz, t, &i, &j, &k);
        *st = npy_value_fail(diag, L, (double)v[t], t, i, j, k);
        munmap(p, len);
        return 1;
    }
    free(g->values);
    g->values = v;
    g->mapping = p;
    g->mapping_bytes = len;
    *st = SDC_OK;
    return 1;
#else
    (void)g, (void)fd, (void)L, (void)st, (void)diag;
    return 0;
#endif
}

sdc_status sdc__grid_read_npy_fd(sdc_grid *g, int fd, size_t size, sdc_diag *diag)
{
    return sdc__grid_read_npy_fd_map(g, fd, size, 0, diag);
}

/* The header of a .npy open at offset 0 (size bytes), checked as the reader checks it. *spill:
 * whether data bytes were read past it (the caller then seeks to L->off). */
static sdc_status npy_fd_layout(int fd, size_t size, npy_layout *L, size_t *spill_out,
                                sdc_diag *diag)
{
    unsigned char pre[12];
    size_t want = size < sizeof pre ? size : sizeof pre, hstart, hlen;
    int err;
    size_t got = sdc__read_full(fd, pre, want, &err);
    if (err) return npy_read_fail(diag, err);
    if (got < want) size = got; /* shrank: judge the bytes there are */
    sdc_status st = npy_preamble(pre, size, &hstart, &hlen, diag);
    if (st) return st;
    /* The header is at most the file's size (checked above); real ones are a few hundred
     * bytes. */
    unsigned char *hb = malloc(hstart + hlen);
    if (!hb)
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory (a %zu-byte .npy header)",
                         hlen);
    memcpy(hb, pre, got < hstart + hlen ? got : hstart + hlen);
    size_t have = got < hstart + hlen ? got : hstart + hlen;
    /* The 12 bytes read may run past a v1.0 header into the data. */
    size_t spill = got - have;
    if (have < hstart + hlen) {
        size_t more = sdc__read_full(fd, hb + have, hstart + hlen - have, &err);
        if (err) {
            free(hb);
            return npy_read_fail(diag, err);
        }
        if (more < hstart + hlen - have) {
            free(hb);
            return npy_preamble(pre, have + more, &hstart, &hlen, diag);
        }
    }
    st = npy_layout_parse(hb, hstart, hlen, size, L, diag);
    free(hb);
    *spill_out = spill;
    return st;
}

static int npy_direct(const npy_layout *L)
{
    return L->item == 4 && !L->big && !L->fortran && npy_host_le() && sizeof(float) == 4;
}

sdc_status sdc__grid_read_npy_fd_map(sdc_grid *g, int fd, size_t size, int map, sdc_diag *diag)
{
    memset(g, 0, sizeof *g);
    npy_layout L;
    size_t spill;
    sdc_status st = npy_fd_layout(fd, size, &L, &spill, diag);
    if (st) return st;
    if ((st = npy_grid_alloc(g, &L, diag))) return st;
    /* Put the spilled data bytes back: seek to the data. */
    int direct = npy_direct(&L);
    if (map && direct && npy_map_direct(g, fd, &L, &st, diag)) {
        if (st) sdc_grid_free(g);
        return st;
    }
    if (spill && lseek(fd, (off_t)L.off, SEEK_SET) == (off_t)-1) {
        st = npy_read_fail(diag, errno);
    } else if (direct) {
        st = npy_read_direct(g, fd, &L, diag);
    } else {
        st = npy_read_chunked(g, fd, &L, diag);
    }
    if (st) sdc_grid_free(g);
    return st;
}

sdc_status sdc__grid_stream_npy_rows(sdc_grid *g, int fd, size_t size, sdc__rows_fn fn,
                                     void *ctx, sdc_diag *diag)
{
    memset(g, 0, sizeof *g);
    npy_layout L;
    size_t spill;
    sdc_status st = npy_fd_layout(fd, size, &L, &spill, diag);
    if (st) return st;
    size_t nz = L.shape[2], rows = L.shape[0] * L.shape[1];
    if (!npy_direct(&L) || nz > ((size_t)1 << 24)) return SDC_ERR_UNSUPPORTED;
    if (lseek(fd, (off_t)L.off, SEEK_SET) == (off_t)-1) return npy_read_fail(diag, errno);
    /* the dims first: fn may size itself from *g on its first call */
    g->nx = L.shape[0], g->ny = L.shape[1], g->nz = nz;
    for (int a = 0; a < 3; a++) {
        g->origin[a] = -0.5;
        g->spacing[a] = 1.0 / (double)(L.shape[a] - 1);
    }
    size_t per = ((size_t)1 << 18) / nz; /* rows per 1 MiB */
    if (per < 1) per = 1;
    float *buf = malloc(per * nz * sizeof *buf);
    if (!buf) {
        memset(g, 0, sizeof *g);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory (a %zu-byte buffer)",
                         per * nz * sizeof *buf);
    }
    for (size_t r = 0; r < rows; r += per) {
        size_t m = rows - r < per ? rows - r : per;
        int err;
        size_t got = sdc__read_full(fd, buf, 4 * m * nz, &err);
        if (err || got < 4 * m * nz) {
            free(buf);
            memset(g, 0, sizeof *g);
            return err ? npy_read_fail(diag, err) : npy_short(diag, &L, 4 * r * nz + got);
        }
        fn(ctx, buf, r, m);
    }
    free(buf);
    return SDC_OK;
}

/* ---- writer ------------------------------------------------------------------------------ */

/* NumPy's writer: the dict with sorted keys and a trailing ", ", then spare spaces so the
 * first axis can grow to 21 digits in place, then spaces to make the preamble plus header a
 * multiple of 64 bytes, then '\n'. (If already aligned NumPy adds a full 64 spaces.) */
sdc_status sdc_grid_write_npy_sink(const sdc_grid *g, sdc_sink *sink)
{
    sdc_status st = sdc__grid_write_begin(g, sink);
    if (st) return st;
    char dict[160];
    int n = snprintf(dict, sizeof dict,
                     "{'descr': '<f4', 'fortran_order': False, 'shape': (%zu, %zu, %zu), }",
                     g->nx, g->ny, g->nz);
    char digits[32];
    int nd = snprintf(digits, sizeof digits, "%zu", g->nx);
    if (n < 0 || nd < 0) return SDC_ERR_INVALID;
    size_t growth = nd < 21 ? (size_t)(21 - nd) : 0;
    size_t hlen = (size_t)n + growth + 1;
    size_t pad = 64 - (10 + hlen) % 64;
    size_t total = hlen + pad; /* < 400: fits version 1.0's uint16 */
    unsigned char hdr[512];
    memcpy(hdr, NPY_MAGIC, NPY_MAGIC_LEN);
    hdr[6] = 1;
    hdr[7] = 0;
    hdr[8] = (unsigned char)(total & 0xff);
    hdr[9] = (unsigned char)(total >> 8);
    memcpy(hdr + 10, dict, (size_t)n);
    memset(hdr + 10 + n, ' ', growth + pad);
    hdr[10 + total - 1] = '\n';
    st = sink->write(sink->ctx, hdr, 10 + total);
    if (st) return st;
    return sdc__grid_write_f32le(g, sink);
}

sdc_status sdc_grid_write_npy(const sdc_grid *g, const char *path, sdc_diag *diag)
{
    return sdc__grid_write_path(g, path, sdc_grid_write_npy_sink, diag);
}
