/* Internal to src/mesh: a bounded text scanner shared by the text readers (OBJ, OFF, ascii PLY,
 * ascii STL) (text_scan.c), the readers' front-end checks and polygon fans and a buffered byte
 * writer shared by the writers (mesh_io.c), the welder (weld.c).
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
#include "core/endian.h"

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
/* Consumes the tokens left on the current line (extra columns), stopping before the newline. */
void sdc__text_skip_rest(sdc__text *t);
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

/* Shared by the readers' _mem front ends: fails (SDC_ERR_INVALID, diag filled) without a mesh
 * or with size > 0 and no data; otherwise zeroes *out and returns SDC_OK. */
sdc_status sdc__mesh_read_begin(sdc_mesh *out, const void *data, size_t size, sdc_diag *diag);
/* The readers' exit: with st == SDC_OK hands the mesh read, *m, over to *out, else frees it (so
 * *out stays as sdc__mesh_read_begin left it). Returns st. */
sdc_status sdc__mesh_read_end(sdc_status st, sdc_mesh *m, sdc_mesh *out);
/* Grows the polygon index buffer *poly (capacity *cap) to hold n indices: when n > *cap it is
 * reallocated to exactly n. Returns 0 when out of memory (*poly and *cap unchanged), else 1. */
int sdc__poly_reserve(uint32_t **poly, size_t *cap, size_t n);
/* Fan-triangulates the polygon poly[0..n) (n >= 3) into m: (p0, p1, p2), (p0, p2, p3), ...
 * Returns the first failing sdc_mesh_push_triangle status (the triangles before it stay). */
sdc_status sdc__mesh_push_fan(sdc_mesh *m, const uint32_t *poly, size_t n);

/* Buffered output to a sink: errors are sticky and reported by sdc__out_finish. */
typedef struct sdc__out {
    sdc_sink *sink;
    sdc_status st;
    size_t n;
    unsigned char buf[1 << 15];
} sdc__out;

void sdc__out_init(sdc__out *o, sdc_sink *sink);
/* Shared by the writers' _sink front ends: a malloc'ed, initialised output buffer for sink (it
 * is large), to be closed by sdc__out_close; or NULL with *st set to SDC_ERR_INVALID without a
 * sink or its write function, else to sdc_mesh_validate(m)'s status (without a diag), to
 * SDC_ERR_RANGE beyond the format's max_nv vertices or max_nt triangles, to SDC_ERR_NOMEM. */
sdc__out *sdc__mesh_write_open(const sdc_mesh *m, sdc_sink *sink, size_t max_nv, size_t max_nt,
                               sdc_status *st);
/* sdc__out_finish's status, after which o is freed. */
sdc_status sdc__out_close(sdc__out *o);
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
/* Text records: "x y z\n" (sdc__out_float each) and "a b c\n" (decimals). */
void sdc__out_float3(sdc__out *o, const float *p);
void sdc__out_uint3(sdc__out *o, unsigned long long a, unsigned long long b, unsigned long long c);
/* The records of the text formats (OBJ, OFF): vprefix "x y z\n" for each vertex, then fprefix
 * "a b c\n" for each triangle, its indices plus base (OBJ's are 1-based). */
void sdc__out_text_records(sdc__out *o, const sdc_mesh *m, const char *vprefix,
                           const char *fprefix, unsigned base);
sdc_status sdc__out_finish(sdc__out *o);

/* Exact-position vertex welder (weld.c): an open-addressing table of (canonical position,
 * vertex id), kept at most half full (doubled by rehashing); positions are compared bitwise,
 * except that -0 and +0 are the same. The key lives in the slot, so a lookup touches one cache
 * line, not the vertex array too. */
typedef struct sdc__weld_slot {
    uint32_t k[3];
    uint32_t id; /* UINT32_MAX: empty */
} sdc__weld_slot;

typedef struct sdc__welder {
    sdc__weld_slot *table;
    size_t mask, used;
} sdc__welder;

/* Sizes the table for about `expect` vertices. Returns 0 when out of memory (table NULL). */
int sdc__welder_init(sdc__welder *w, size_t expect);
/* The id of the vertex at p, appending it to m if new. Returns 0 when out of memory or when
 * there would be 2^32-1 vertices. Free w->table when done. */
int sdc__welder_add(sdc__welder *w, sdc_mesh *m, const float *p, uint32_t *id);

#endif
