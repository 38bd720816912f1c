/* The bounded text scanner of the text readers (OBJ, OFF, ascii PLY, ascii STL): tokens,
 * numbers and line-numbered failures (mesh/mesh_io.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/mesh.h"
#include "mesh/mesh_io.h"

void sdc__text_init(sdc__text *t, const void *data, size_t size, char comment, int continuation)
{
    t->begin = t->p = data;
    t->end = t->begin + size;
    t->line = 1;
    t->comment = comment;
    t->continuation = continuation;
}

static int is_blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

void sdc__text_skip_blank(sdc__text *t)
{
    const char *p = t->p, *e = t->end;
    for (;;) {
        while (p < e && is_blank(*p)) p++;
        if (p == e) break;
        if (*p == t->comment && t->comment) {
            while (p < e && *p != '\n') p++;
            break;
        }
        if (*p == '\\' && t->continuation) {
            const char *q = p + 1;
            while (q < e && *q == '\r') q++;
            if (q < e && *q == '\n') {
                p = q + 1;
                t->line++;
                continue;
            }
        }
        break;
    }
    t->p = p;
}

int sdc__text_skip_space(sdc__text *t)
{
    for (;;) {
        sdc__text_skip_blank(t);
        if (t->p == t->end) return 0;
        if (*t->p != '\n') return 1;
        t->p++;
        t->line++;
    }
}

void sdc__text_next_line(sdc__text *t)
{
    const char *q = memchr(t->p, '\n', (size_t)(t->end - t->p));
    if (!q) {
        t->p = t->end;
        return;
    }
    t->p = q + 1;
    t->line++;
}

void sdc__text_skip_rest(sdc__text *t)
{
    const char *tok;
    while (sdc__text_token(t, &tok)) {
    }
}

size_t sdc__text_token(sdc__text *t, const char **tok)
{
    sdc__text_skip_blank(t);
    const char *p = t->p, *e = t->end;
    *tok = p;
    while (p < e && *p != '\n' && !is_blank(*p) && !(t->comment && *p == t->comment)) p++;
    t->p = p;
    return (size_t)(p - *tok);
}

int sdc__text_is(const char *tok, size_t len, const char *kw)
{
    size_t n = strlen(kw);
    if (n != len) return 0;
    for (size_t i = 0; i < n; i++) {
        char a = tok[i], b = kw[i];
        if (a >= 'A' && a <= 'Z') a = (char)(a - 'A' + 'a');
        if (b >= 'A' && b <= 'Z') b = (char)(b - 'A' + 'a');
        if (a != b) return 0;
    }
    return 1;
}

sdc_status sdc__text_fail(const sdc__text *t, sdc_diag *diag, sdc_status st, const char *fmt, ...)
{
    if (diag) {
        char msg[200];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        sdc__fail(diag, st, t->line, (long long)(t->p - t->begin), "line %ld: %s", t->line, msg);
    }
    return st;
}

/* Copies a token into a NUL-terminated buffer for strtof/strtoll, showing a short excerpt of
 * it in error messages. */
static void show_token(char *out, size_t cap, const char *tok, size_t len)
{
    size_t n = len < cap - 4 ? len : cap - 4;
    size_t j = 0;
    for (size_t i = 0; i < n; i++) out[j++] = (tok[i] >= 32 && tok[i] < 127) ? tok[i] : '?';
    if (n < len) {
        out[j++] = '.';
        out[j++] = '.';
        out[j++] = '.';
    }
    out[j] = 0;
}

sdc_status sdc__parse_float(const sdc__text *t, const char *tok, size_t len, const char *what,
                            float *out, sdc_diag *diag)
{
    char buf[128], shown[40];
    if (len == 0) return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "missing %s", what);
    if (len >= sizeof buf) {
        show_token(shown, sizeof shown, tok, len);
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "malformed %s '%s'", what, shown);
    }
    memcpy(buf, tok, len);
    buf[len] = 0;
    char *endp;
    /* strtof rounds the decimal once, directly to float. */
    float v = strtof(buf, &endp);
    if (endp != buf + len || buf[0] == ' ') {
        show_token(shown, sizeof shown, tok, len);
        return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "malformed %s '%s'", what, shown);
    }
    if (!isfinite(v)) {
        show_token(shown, sizeof shown, tok, len);
        return sdc__text_fail(t, diag, SDC_ERR_NUMERIC, "%s '%s' is not a finite float", what,
                              shown);
    }
    *out = v;
    return SDC_OK;
}

sdc_status sdc__parse_int(const sdc__text *t, const char *tok, size_t len, const char *what,
                          long long *out, sdc_diag *diag)
{
    char shown[40];
    size_t i = 0;
    int neg = 0;
    if (len == 0) return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "missing %s", what);
    if (tok[0] == '+' || tok[0] == '-') {
        neg = tok[0] == '-';
        i = 1;
    }
    if (i == len) goto bad;
    /* Values beyond 2^62 are errors: no index or count we accept is that large. */
    unsigned long long v = 0;
    for (; i < len; i++) {
        if (tok[i] < '0' || tok[i] > '9') goto bad;
        if (v > ((1ull << 62) - 9) / 10) {
            show_token(shown, sizeof shown, tok, len);
            return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "%s '%s' is out of range", what, shown);
        }
        v = v * 10 + (unsigned)(tok[i] - '0');
    }
    *out = neg ? -(long long)v : (long long)v;
    return SDC_OK;
bad:
    show_token(shown, sizeof shown, tok, len);
    return sdc__text_fail(t, diag, SDC_ERR_FORMAT, "malformed %s '%s'", what, shown);
}

sdc_status sdc__text_float(sdc__text *t, const char *what, float *out, sdc_diag *diag)
{
    const char *tok;
    size_t len = sdc__text_token(t, &tok);
    return sdc__parse_float(t, tok, len, what, out, diag);
}

sdc_status sdc__text_int(sdc__text *t, const char *what, long long *out, sdc_diag *diag)
{
    const char *tok;
    size_t len = sdc__text_token(t, &tok);
    return sdc__parse_int(t, tok, len, what, out, diag);
}
