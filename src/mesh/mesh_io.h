/* Internal to src/mesh: a bounded text scanner shared by the text readers (OBJ, OFF, ascii PLY,
 * ascii STL) and a buffered byte writer shared by the writers. Defined in mesh_read.c.
 *
 * The scanner never reads outside [begin, end): the _mem readers accept buffers without a
 * trailing NUL, so numbers are copied into a small local buffer before strtof. (strtof is
 * locale dependent; the library never calls setlocale and neither does the sdc CLI, so the C
 * locale's '.' applies.) */
#ifndef SDC__MESH_IO_H
#define SDC__MESH_IO_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/mesh.h"
#include "core/diag.h"

typedef struct sdc__text {
    const char *begin, *p, *end;
    long line;         /* 1-based line of p */
    char comment;      /* '#' for OBJ/OFF: comment to end of line; 0 for none */
    int continuation;  /* OBJ: a '\' right before a newline joins the lines */
} sdc__text;

void sdc__text_init(sdc__text *t, const void *data, size_t size, char comment, int continuation);
/* Skips blanks (space, tab, CR, FF, VT), continuations and a trailing comment, never crossing
 * a newline. */
void sdc__text_skip_blank(sdc__text *t);
/* Skips blanks, comments and newlines. Returns 0 at the end of the input. */
int sdc__text_skip_space(sdc__text *t);
/* Moves past the next newline (or to the end). */
void sdc__text_next_line(sdc__text *t);
/* The next token on the current line (maximal run of non-blank bytes); length 0 at the end of
 * the line or input. */
size_t sdc__text_token(sdc__text *t, const char **tok);
/* Case-insensitive comparison of a token with a keyword. */
int sdc__text_is(const char *tok, size_t len, const char *kw);
/* Fails with "line N: <message>" and the offset of p. */
sdc_status sdc__text_fail(const sdc__text *t, sdc_diag *diag, sdc_status st, const char *fmt,
                          ...) SDC__PRINTF(4, 5);
/* Parse one token as a number: returns SDC_ERR_FORMAT (malformed/missing) or SDC_ERR_NUMERIC
 * (non-finite, or not representable as float) with diag filled. `what` names the field. */
sdc_status sdc__parse_float(const sdc__text *t, const char *tok, size_t len, const char *what,
                            float *out, sdc_diag *diag);
sdc_status sdc__parse_int(const sdc__text *t, const char *tok, size_t len, const char *what,
                          long long *out, sdc_diag *diag);
/* Token + parse on the current line. */
sdc_status sdc__text_float(sdc__text *t, const char *what, float *out, sdc_diag *diag);
sdc_status sdc__text_int(sdc__text *t, const char *what, long long *out, sdc_diag *diag);

/* Buffered output to a sink: errors are sticky and reported by sdc__out_finish. */
typedef struct sdc__out {
    sdc_sink *sink;
    sdc_status st;
    size_t n;
    unsigned char buf[1 << 15];
} sdc__out;

void sdc__out_init(sdc__out *o, sdc_sink *sink);
void sdc__out_bytes(sdc__out *o, const void *p, size_t n);
void sdc__out_str(sdc__out *o, const char *s);
void sdc__out_u8(sdc__out *o, unsigned v);
void sdc__out_u16le(sdc__out *o, unsigned v);
void sdc__out_u32le(sdc__out *o, uint32_t v);
void sdc__out_f32le(sdc__out *o, float v);
/* Appends a float with the fewest of 7, 8 or 9 significant digits ("%.Ng") that reads back
 * (strtof) to the same float; 9 always does. */
void sdc__out_float(sdc__out *o, float v);
/* Appends an unsigned decimal. */
void sdc__out_uint(sdc__out *o, unsigned long long v);
sdc_status sdc__out_finish(sdc__out *o);

/* Byte-order helpers for the binary readers. */
static inline uint32_t sdc__le32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline float sdc__f32_bits(uint32_t u)
{
    union { uint32_t u; float f; } c;
    c.u = u;
    return c.f;
}
static inline uint32_t sdc__bits_f32(float f)
{
    union { uint32_t u; float f; } c;
    c.f = f;
    return c.u;
}

#endif
