/* .sdf grid files: the NDC binary variant and Batty's SDFGen text variant.
 *
 * NDC binary (what NDC's data preparation writes and its read_sdf_file_as_3d_array reads):
 *   "#sdf 1\n" "dim NX NY NZ\n" "data\n" then NX*NY*NZ float32 little-endian, x slowest.
 * SDFGen text (Christopher Batty's SDFGen):
 *   "NI NJ NK\n" "OX OY OZ\n" "DX\n" then NI*NJ*NK decimal values, one per line, i fastest:
 *   value n belongs to node (i,j,k) with n = i + NI*(j + NJ*k). OX.. is the world position of
 *   node (0,0,0) and DX the spacing on every axis.
 * They are told apart by content: a file starting "#sdf" is binary, anything else is text. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"
#include "core/diag.h"
#include "grid/grid_io.h"

static int is_space(int c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

/* ---- shared token helpers ---------------------------------------------------------------- */

typedef struct sdf_cursor {
    const unsigned char *p, *end, *base;
    long line; /* 1-based line of p */
    sdc_diag *diag;
} sdf_cursor;

static long long cur_off(const sdf_cursor *c)
{
    return (long long)(c->p - c->base);
}

/* Skips blanks; across newlines only if `lines`. */
static void cur_skip(sdf_cursor *c, int lines)
{
    while (c->p < c->end && is_space(*c->p) && (lines || *c->p != '\n')) {
        if (*c->p == '\n') c->line++;
        c->p++;
    }
}

/* Next whitespace-delimited token; returns its length (0 at the end or, with !lines, at '\n'). */
static size_t cur_token(sdf_cursor *c, int lines, const unsigned char **tok)
{
    cur_skip(c, lines);
    *tok = c->p;
    while (c->p < c->end && !is_space(*c->p)) c->p++;
    return (size_t)(c->p - *tok);
}

/* Token -> non-negative integer. 0 ok, 1 not an integer, 2 overflow. */
static int tok_uint(const unsigned char *t, size_t n, size_t *out)
{
    size_t v = 0, i = 0;
    int overflow = 0;
    if (n > 0 && t[0] == '+') i = 1;
    if (i == n) return 1;
    for (; i < n; i++) {
        if (t[i] < '0' || t[i] > '9') return 1;
        size_t d = (size_t)(t[i] - '0');
        if (v > ((size_t)-1 - d) / 10) overflow = 1;
        else v = v * 10 + d;
    }
    if (overflow) return 2;
    *out = v;
    return 0;
}

/* Token -> double via strtod on a bounded copy (the input need not be NUL-terminated).
 * Returns 0 when the whole token is a number. */
static int tok_double(const unsigned char *t, size_t n, double *out)
{
    char buf[64];
    if (n == 0 || n >= sizeof buf) return 1;
    memcpy(buf, t, n);
    buf[n] = 0;
    char *e;
    *out = strtod(buf, &e);
    return e != buf + n;
}

static void tok_print(char *dst, size_t cap, const unsigned char *t, size_t n)
{
    size_t m = n < cap - 1 ? n : cap - 1;
    for (size_t i = 0; i < m; i++) dst[i] = (t[i] >= 0x20 && t[i] < 0x7f) ? (char)t[i] : '?';
    dst[m] = 0;
}

/* ---- NDC binary -------------------------------------------------------------------------- */

static sdc_status ndc_bad(sdf_cursor *c, const char *what)
{
    return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, cur_off(c),
                     "malformed binary .sdf header (line %ld): %s", c->line, what);
}

/* Consumes the rest of a header line: blanks then '\n'. */
static sdc_status ndc_eol(sdf_cursor *c, const char *what)
{
    cur_skip(c, 0);
    if (c->p >= c->end) return ndc_bad(c, "truncated header");
    if (*c->p != '\n') return ndc_bad(c, what);
    c->p++;
    c->line++;
    return SDC_OK;
}

static sdc_status read_ndc(sdc_grid *g, sdf_cursor *c)
{
    const unsigned char *t;
    size_t n;
    sdc_status st;
    c->p += 4; /* "#sdf" */
    n = cur_token(c, 0, &t);
    size_t version;
    if (n == 0) return ndc_bad(c, c->p >= c->end ? "truncated header" : "expected '#sdf 1'");
    if (tok_uint(t, n, &version) != 0) return ndc_bad(c, "expected a version number after '#sdf'");
    if (version != 1)
        return sdc__fail(c->diag, SDC_ERR_UNSUPPORTED, c->line, (long long)(t - c->base),
                         "unsupported binary .sdf version %zu (sdc reads '#sdf 1')", version);
    if ((st = ndc_eol(c, "unexpected text after '#sdf 1'"))) return st;

    n = cur_token(c, 0, &t);
    if (!(n == 3 && memcmp(t, "dim", 3) == 0))
        return ndc_bad(c, c->p >= c->end ? "truncated header" : "expected 'dim NX NY NZ'");
    size_t dims[3];
    for (int a = 0; a < 3; a++) {
        n = cur_token(c, 0, &t);
        if (n == 0) return ndc_bad(c, c->p >= c->end ? "truncated header" : "expected 'dim NX NY NZ'");
        int r = tok_uint(t, n, &dims[a]);
        if (r == 2)
            return sdc__fail(c->diag, SDC_ERR_RANGE, c->line, (long long)(t - c->base),
                             "binary .sdf dimension on line %ld is too large", c->line);
        if (r) return ndc_bad(c, "dimensions must be non-negative integers");
    }
    if ((st = ndc_eol(c, "unexpected text after 'dim NX NY NZ'"))) return st;
    n = cur_token(c, 0, &t);
    if (!(n == 4 && memcmp(t, "data", 4) == 0))
        return ndc_bad(c, c->p >= c->end ? "truncated header" : "expected 'data'");
    if ((st = ndc_eol(c, "unexpected text after 'data'"))) return st;

    size_t nodes, need;
    if ((st = sdc__grid_check_dims(dims, &nodes, "binary .sdf", c->diag))) return st;
    if (!sdc__mul_ok(nodes, 4, &need))
        return sdc__fail(c->diag, SDC_ERR_RANGE, 0, -1, "binary .sdf data size overflows");
    size_t have = (size_t)(c->end - c->p), off = (size_t)(c->p - c->base);
    if (have < need)
        return sdc__fail(c->diag, SDC_ERR_FORMAT, 0, (long long)(off + have),
                         "truncated binary .sdf data: expected %zu bytes (%zu x %zu x %zu x 4), "
                         "got %zu", need, dims[0], dims[1], dims[2], have);
    if (have > need)
        return sdc__fail(c->diag, SDC_ERR_FORMAT, 0, (long long)(off + need),
                         "binary .sdf has %zu unexpected bytes after the %zu data bytes",
                         have - need, need);
    st = sdc_grid_init(g, dims[0], dims[1], dims[2]);
    if (st)
        return sdc__fail(c->diag, st, 0, -1, "cannot allocate a %zu x %zu x %zu grid: %s",
                         dims[0], dims[1], dims[2], sdc_status_str(st));
    for (size_t s = 0; s < nodes; s++) {
        float v = sdc__f32_bits(sdc__le32(c->p + 4 * s));
        if (!isfinite(v)) {
            size_t i, j, k;
            sdc__grid_node(g->ny, g->nz, s, &i, &j, &k);
            sdc_grid_free(g);
            return sdc__fail(c->diag, SDC_ERR_NUMERIC, 0, (long long)(off + 4 * s),
                             "binary .sdf holds a non-finite value (%g) at node (%zu,%zu,%zu)",
                             (double)v, i, j, k);
        }
        g->values[s] = v;
    }
    return SDC_OK;
}

/* ---- SDFGen text ------------------------------------------------------------------------- */

static sdc_status read_sdfgen(sdc_grid *g, sdf_cursor *c)
{
    const unsigned char *t;
    size_t n;
    char shown[48];
    sdc_status st;
    size_t dims[3];
    for (int a = 0; a < 3; a++) {
        n = cur_token(c, 1, &t);
        int r = n ? tok_uint(t, n, &dims[a]) : 1;
        if (r == 2)
            return sdc__fail(c->diag, SDC_ERR_RANGE, c->line, (long long)(t - c->base),
                             "SDFGen .sdf dimension on line %ld is too large", c->line);
        if (r) {
            if (a == 0 && n > 0)
                return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, (long long)(t - c->base),
                                 "not a grid .sdf file: expected '#sdf 1' (NDC binary) or "
                                 "'NI NJ NK' (SDFGen text) at the start");
            if (n == 0)
                return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, cur_off(c),
                                 "truncated SDFGen .sdf header: expected 'NI NJ NK' on line %ld",
                                 c->line);
            tok_print(shown, sizeof shown, t, n);
            return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, (long long)(t - c->base),
                             "SDFGen .sdf line %ld: '%s' is not a node count", c->line, shown);
        }
    }
    /* origin (3 numbers) and dx */
    double hdr[4];
    static const char *const names[4] = { "origin x", "origin y", "origin z", "spacing dx" };
    for (int a = 0; a < 4; a++) {
        n = cur_token(c, 1, &t);
        if (n == 0)
            return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, cur_off(c),
                             "truncated SDFGen .sdf header: missing %s", names[a]);
        if (tok_double(t, n, &hdr[a])) {
            tok_print(shown, sizeof shown, t, n);
            return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, (long long)(t - c->base),
                             "SDFGen .sdf line %ld: %s '%s' is not a number", c->line, names[a],
                             shown);
        }
        if (!isfinite(hdr[a]))
            return sdc__fail(c->diag, SDC_ERR_NUMERIC, c->line, (long long)(t - c->base),
                             "SDFGen .sdf line %ld: %s is not finite", c->line, names[a]);
    }
    if (!(hdr[3] > 0))
        return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, cur_off(c),
                         "SDFGen .sdf spacing dx = %g must be positive", hdr[3]);
    size_t nodes, need;
    if ((st = sdc__grid_check_dims(dims, &nodes, "SDFGen .sdf", c->diag))) return st;
    /* The geometry must suit float32 mesh coordinates (an origin of 1e39 is finite in double
     * but every vertex made from it would be infinite). */
    sdc_grid probe = { dims[0], dims[1], dims[2], { hdr[0], hdr[1], hdr[2] },
                       { hdr[3], hdr[3], hdr[3] }, 1, NULL, NULL, 0 };
    sdc_diag gd = { { 0 }, 0, -1 };
    if ((st = sdc_grid_check_geometry(&probe, &gd)))
        return sdc__fail(c->diag, st, c->line, cur_off(c), "SDFGen .sdf line %ld: %s", c->line,
                         gd.msg);
    /* Each value takes at least one character and one separator (none after the last). */
    size_t have = (size_t)(c->end - c->p);
    if (!sdc__mul_ok(nodes, 2, &need))
        return sdc__fail(c->diag, SDC_ERR_RANGE, 0, -1, "SDFGen .sdf size overflows");
    need -= 1;
    if (have < need)
        return sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, (long long)(c->end - c->base),
                         "truncated SDFGen .sdf: %zu values need at least %zu bytes, only %zu "
                         "remain", nodes, need, have);
    st = sdc_grid_init(g, dims[0], dims[1], dims[2]);
    if (st)
        return sdc__fail(c->diag, st, 0, -1, "cannot allocate a %zu x %zu x %zu grid: %s",
                         dims[0], dims[1], dims[2], sdc_status_str(st));
    for (int a = 0; a < 3; a++) {
        g->origin[a] = hdr[a];
        g->spacing[a] = hdr[3];
    }
    g->has_geometry = 1;
    size_t ni = dims[0], nj = dims[1], nk = dims[2], count = 0;
    for (size_t k = 0; k < nk; k++)
        for (size_t j = 0; j < nj; j++)
            for (size_t i = 0; i < ni; i++, count++) {
                n = cur_token(c, 1, &t);
                double v;
                if (n == 0) {
                    st = sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, cur_off(c),
                                   "truncated SDFGen .sdf: expected %zu values, found %zu", nodes,
                                   count);
                    goto fail;
                }
                if (tok_double(t, n, &v)) {
                    tok_print(shown, sizeof shown, t, n);
                    st = sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, (long long)(t - c->base),
                                   "SDFGen .sdf line %ld: '%s' is not a number", c->line, shown);
                    goto fail;
                }
                float f;
                if (!sdc__to_f32(v, &f)) {
                    st = sdc__fail(c->diag, SDC_ERR_NUMERIC, c->line, (long long)(t - c->base),
                                   "SDFGen .sdf line %ld: value at node (%zu,%zu,%zu) is %s",
                                   c->line, i, j, k,
                                   isfinite(v) ? "outside the float32 range" : "not finite");
                    goto fail;
                }
                g->values[(i * nj + j) * nk + k] = f;
            }
    n = cur_token(c, 1, &t);
    if (n != 0) {
        st = sdc__fail(c->diag, SDC_ERR_FORMAT, c->line, (long long)(t - c->base),
                       "SDFGen .sdf line %ld: unexpected text after the %zu values", c->line,
                       nodes);
        goto fail;
    }
    return SDC_OK;
fail:
    sdc_grid_free(g);
    return st;
}

sdc_status sdc_grid_read_sdf_mem(sdc_grid *g, const void *data, size_t size, sdc_diag *diag)
{
    sdc_status st = sdc__grid_read_begin(g, data, size, diag);
    if (st) return st;
    if (size == 0) return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "empty .sdf input");
    const unsigned char *b = data;
    sdf_cursor c = { b, b + size, b, 1, diag };
    if (size >= 4 && memcmp(b, "#sdf", 4) == 0) return read_ndc(g, &c);
    return read_sdfgen(g, &c);
}

/* ---- writer (NDC binary) ----------------------------------------------------------------- */

sdc_status sdc_grid_write_sdf_sink(const sdc_grid *g, sdc_sink *sink)
{
    sdc_status st = sdc__grid_write_begin(g, sink);
    if (st) return st;
    char hdr[128];
    int n = snprintf(hdr, sizeof hdr, "#sdf 1\ndim %zu %zu %zu\ndata\n", g->nx, g->ny, g->nz);
    if (n < 0 || (size_t)n >= sizeof hdr) return SDC_ERR_INVALID;
    st = sink->write(sink->ctx, hdr, (size_t)n);
    if (st) return st;
    return sdc__grid_write_f32le(g, sink);
}

sdc_status sdc_grid_write_sdf(const sdc_grid *g, const char *path, sdc_diag *diag)
{
    return sdc__grid_write_path(g, path, sdc_grid_write_sdf_sink, diag);
}
