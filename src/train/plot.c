/* Loss-curve plots as PNG files: a minimal PNG writer (a fixed-Huffman deflate block with
 * run-length matches, no compression library) and a line-plot renderer with a 5x7 font. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/train.h"
#include "core/diag.h"
#include "nn/nn_internal.h" /* sdc__crc32 */

/* ---- PNG --------------------------------------------------------------------------------- */

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24);
    p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8);
    p[3] = (unsigned char)v;
}

/* One chunk: length, type, data, CRC-32 of type + data. */
static sdc_status chunk(sdc_sink *s, const char type[4], const unsigned char *data, size_t n)
{
    unsigned char hdr[8], crc[4];
    put_be32(hdr, (uint32_t)n);
    memcpy(hdr + 4, type, 4);
    uint32_t c = sdc__crc32(0, type, 4);
    c = sdc__crc32(c, data, n);
    put_be32(crc, c);
    sdc_status st = s->write(s->ctx, hdr, 8);
    if (!st && n) st = s->write(s->ctx, data, n);
    if (!st) st = s->write(s->ctx, crc, 4);
    return st;
}

/* Adler-32 of n bytes (zlib's checksum). */
static uint32_t adler32(const unsigned char *p, size_t n)
{
    uint32_t a = 1, b = 0;
    for (size_t i = 0; i < n; i++) {
        a = (a + p[i]) % 65521u;
        b = (b + a) % 65521u;
    }
    return (b << 16) | a;
}

/* LSB-first bit writer (deflate's bit order). */
typedef struct bits {
    unsigned char *p;
    size_t n;
    uint32_t acc;
    int nacc;
} bits;
static void put_bits(bits *b, uint32_t v, int n)
{
    b->acc |= v << b->nacc;
    b->nacc += n;
    while (b->nacc >= 8) {
        b->p[b->n++] = (unsigned char)b->acc;
        b->acc >>= 8;
        b->nacc -= 8;
    }
}
/* A Huffman code goes out most significant bit first. */
static void put_code(bits *b, uint32_t code, int len)
{
    uint32_t r = 0;
    for (int i = 0; i < len; i++) r |= ((code >> i) & 1u) << (len - 1 - i);
    put_bits(b, r, len);
}
/* Fixed literal/length code of symbol s (RFC 1951, 3.2.6). */
static void put_sym(bits *b, int s)
{
    if (s < 144) put_code(b, 0x30u + (uint32_t)s, 8);
    else if (s < 256) put_code(b, 0x190u + (uint32_t)(s - 144), 9);
    else if (s < 280) put_code(b, (uint32_t)(s - 256), 7);
    else put_code(b, 0xC0u + (uint32_t)(s - 280), 8);
}

/* A zlib stream of one fixed-Huffman deflate block whose only matches repeat the previous
 * byte (distance 1): run-length coding, which is what a plot's long runs of one palette
 * index need. Returns the bytes written to z (header + block; the Adler-32 is the caller's). */
static size_t deflate_rle(const unsigned char *r, size_t n, unsigned char *z)
{
    static const int len_base[29] = { 3,  4,  5,  6,  7,  8,  9,  10, 11,  13,
                                      15, 17, 19, 23, 27, 31, 35, 43, 51,  59,
                                      67, 83, 99, 115, 131, 163, 195, 227, 258 };
    static const int len_extra[29] = { 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                       2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0 };
    /* zlib header: deflate, 32 KiB window, no dictionary, (CMF*256 + FLG) % 31 == 0 */
    z[0] = 0x78;
    z[1] = 0x01;
    bits b = { z, 2, 0, 0 };
    put_bits(&b, 1, 1); /* BFINAL */
    put_bits(&b, 1, 2); /* BTYPE = 01: fixed Huffman codes */
    size_t i = 0;
    while (i < n) {
        size_t run = 0;
        if (i > 0)
            while (run < 258 && i + run < n && r[i + run] == r[i - 1]) run++;
        if (run >= 3) {
            int c = 28;
            while (len_base[c] > (int)run) c--;
            put_sym(&b, 257 + c);
            put_bits(&b, (uint32_t)((int)run - len_base[c]), len_extra[c]);
            put_code(&b, 0, 5); /* distance code 0: distance 1 */
            i += run;
        } else {
            put_sym(&b, r[i]);
            i++;
        }
    }
    put_sym(&b, 256); /* end of block */
    if (b.nacc) put_bits(&b, 0, 8 - b.nacc);
    return b.n;
}

/* Palette of up to 256 colours of an RGB image and its index image, or 0 if it has more. */
static int palettize(const unsigned char *rgb, size_t npx, unsigned char pal[768],
                     unsigned char *idx, int *ncol)
{
    int n = 0, last = -1;
    for (size_t i = 0; i < npx; i++) {
        const unsigned char *c = rgb + 3 * i;
        int k = -1;
        if (last >= 0 && memcmp(pal + 3 * last, c, 3) == 0) k = last;
        for (int j = 0; j < n && k < 0; j++)
            if (memcmp(pal + 3 * j, c, 3) == 0) k = j;
        if (k < 0) {
            if (n == 256) return 0;
            memcpy(pal + 3 * n, c, 3);
            k = n++;
        }
        idx[i] = (unsigned char)k;
        last = k;
    }
    *ncol = n;
    return 1;
}

sdc_status sdc_train_png_write_sink(const unsigned char *rgb, int w, int h, sdc_sink *sink)
{
    if (!rgb || !sink || w <= 0 || h <= 0 || w > 16384 || h > 16384) return SDC_ERR_INVALID;
    size_t npx = (size_t)w * (size_t)h;
    /* An image of <= 256 colours (every plot) is written with a palette: 1 byte per pixel. */
    unsigned char pal[768];
    int ncol = 0;
    unsigned char *idx = malloc(npx);
    if (!idx) return SDC_ERR_NOMEM;
    int paletted = palettize(rgb, npx, pal, idx, &ncol);
    const unsigned char *px = paletted ? idx : rgb;
    size_t bpp = paletted ? 1 : 3;
    size_t row = (size_t)w * bpp + 1, raw = row * (size_t)h;
    unsigned char *r = malloc(raw);
    /* worst case of the fixed-code block: 9 bits per literal, plus headers */
    size_t zcap = 2 + raw + raw / 8 + 64 + 4;
    unsigned char *z = r ? malloc(zcap) : NULL;
    if (!z) {
        free(r);
        free(idx);
        return SDC_ERR_NOMEM;
    }
    for (size_t y = 0; y < (size_t)h; y++) {
        r[y * row] = 0; /* filter: none */
        memcpy(r + y * row + 1, px + y * (size_t)w * bpp, row - 1);
    }
    size_t o = deflate_rle(r, raw, z);
    put_be32(z + o, adler32(r, raw));
    o += 4;
    static const unsigned char sig[8] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };
    unsigned char ihdr[13];
    put_be32(ihdr, (uint32_t)w);
    put_be32(ihdr + 4, (uint32_t)h);
    ihdr[8] = 8;                   /* bit depth */
    ihdr[9] = paletted ? 3 : 2;    /* colour type: palette / truecolour */
    ihdr[10] = 0;                  /* compression: deflate */
    ihdr[11] = 0;                  /* filter method 0 */
    ihdr[12] = 0;                  /* no interlace */
    sdc_status st = sink->write(sink->ctx, sig, 8);
    if (!st) st = chunk(sink, "IHDR", ihdr, 13);
    if (!st && paletted) st = chunk(sink, "PLTE", pal, (size_t)ncol * 3);
    if (!st) st = chunk(sink, "IDAT", z, o);
    if (!st) st = chunk(sink, "IEND", NULL, 0);
    free(z);
    free(r);
    free(idx);
    return st;
}

/* ---- drawing ----------------------------------------------------------------------------- */

typedef struct canvas {
    unsigned char *p;
    int w, h;
} canvas;

static void px(canvas *c, int x, int y, const unsigned char col[3])
{
    if (x < 0 || y < 0 || x >= c->w || y >= c->h) return;
    memcpy(c->p + ((size_t)y * (size_t)c->w + (size_t)x) * 3, col, 3);
}

static void line(canvas *c, double x0, double y0, double x1, double y1,
                 const unsigned char col[3])
{
    double dx = x1 - x0, dy = y1 - y0;
    int n = (int)ceil(fmax(fabs(dx), fabs(dy))) + 1;
    if (n > 100000) n = 100000;
    for (int i = 0; i <= n; i++) {
        double t = (double)i / n;
        px(c, (int)lround(x0 + t * dx), (int)lround(y0 + t * dy), col);
    }
}

/* 5x7 glyphs, rows top to bottom, bit 4 = leftmost column. */
static const char glyph_chars[] = "0123456789.-+_ ealostrinpvcdhmLDNC()xg";
static const unsigned char glyphs[][7] = {
    { 0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E }, { 0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E },
    { 0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F }, { 0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E },
    { 0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02 }, { 0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E },
    { 0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E }, { 0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08 },
    { 0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E }, { 0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C },
    { 0, 0, 0, 0, 0, 0x0C, 0x0C },               { 0, 0, 0, 0x1F, 0, 0, 0 },
    { 0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0 },       { 0, 0, 0, 0, 0, 0, 0x1F },
    { 0, 0, 0, 0, 0, 0, 0 },                      { 0, 0, 0x0E, 0x11, 0x1F, 0x10, 0x0E },
    { 0, 0, 0x0E, 0x01, 0x0F, 0x11, 0x0F },       { 0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E },
    { 0, 0, 0x0E, 0x11, 0x11, 0x11, 0x0E },       { 0, 0, 0x0F, 0x10, 0x0E, 0x01, 0x1E },
    { 0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06 }, { 0, 0, 0x16, 0x19, 0x10, 0x10, 0x10 },
    { 0x04, 0, 0x0C, 0x04, 0x04, 0x04, 0x0E },    { 0, 0, 0x16, 0x19, 0x11, 0x11, 0x11 },
    { 0, 0, 0x1E, 0x11, 0x1E, 0x10, 0x10 },       { 0, 0, 0x11, 0x11, 0x11, 0x0A, 0x04 },
    { 0, 0, 0x0E, 0x10, 0x10, 0x11, 0x0E },       { 0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F },
    { 0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11 }, { 0, 0, 0x1A, 0x15, 0x15, 0x11, 0x11 },
    { 0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F }, { 0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C },
    { 0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11 }, { 0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E },
    { 0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02 }, { 0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08 },
    { 0, 0, 0x11, 0x0A, 0x04, 0x0A, 0x11 },       { 0, 0, 0x0F, 0x11, 0x0F, 0x01, 0x0E },
};

/* Draws s with its top-left corner at (x, y); returns the width in pixels. */
static int text(canvas *c, int x, int y, const char *s, const unsigned char col[3])
{
    int x0 = x;
    for (; *s; s++, x += 6) {
        const char *g = strchr(glyph_chars, *s);
        if (!g || !*s) continue;
        const unsigned char *rows = glyphs[g - glyph_chars];
        for (int r = 0; r < 7; r++)
            for (int q = 0; q < 5; q++)
                if (rows[r] & (0x10 >> q)) px(c, x + q, y + r, col);
    }
    return x - x0;
}

/* The plot is rewritten after every epoch and can always be regenerated, so it is renamed
 * into place (atomic: readers never see half a file) without the fsync of sdc_write_atomic. */
static sdc_status write_png_file(const char *path, const canvas *c, sdc_diag *diag)
{
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    sdc_status st = sdc_train_png_write_sink(c->p, c->w, c->h, &s);
    if (st) {
        sdc_membuf_free(&mb);
        return sdc__fail(diag, st, 0, -1, "cannot encode %s", path);
    }
    size_t n = strlen(path);
    char *tmp = malloc(n + 8);
    if (!tmp) {
        sdc_membuf_free(&mb);
        return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    }
    memcpy(tmp, path, n);
    memcpy(tmp + n, ".tmp", 5);
    FILE *f = fopen(tmp, "wb");
    int ok = f && fwrite(mb.data, 1, mb.size, f) == mb.size;
    if (f && fclose(f) != 0) ok = 0;
    if (ok && rename(tmp, path) != 0) ok = 0;
    if (!ok) {
        remove(tmp);
        st = sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot write %s", path);
    }
    free(tmp);
    sdc_membuf_free(&mb);
    return st;
}

/* A "nice" tick step near range / 6 (1, 2 or 5 times a power of ten). */
static double nice_step(double range)
{
    double raw = range / 6.0, p = pow(10.0, floor(log10(raw))), m = raw / p;
    return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}

sdc_status sdc_train_plot_png(const char *path, const sdc_train_plot_series *series,
                              int nseries, int w, int h, sdc_diag *diag)
{
    if (!path || (nseries && !series) || nseries < 0 || w < 200 || h < 120 || w > 8192 ||
        h > 8192)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "bad plot arguments");
    canvas c = { malloc((size_t)w * (size_t)h * 3), w, h };
    if (!c.p) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    memset(c.p, 255, (size_t)w * (size_t)h * 3);
    static const unsigned char black[3] = { 0, 0, 0 }, grey[3] = { 220, 220, 220 },
                               dark[3] = { 90, 90, 90 };
    const int L = 64, R = 16, T = 26, B = 34;
    int pw = w - L - R, ph = h - T - B;
    /* ranges: x from 0, y in log10 over the positive finite values */
    double xmax = 1.0, ylo = INFINITY, yhi = -INFINITY;
    for (int s = 0; s < nseries; s++)
        for (size_t i = 0; i < series[s].n; i++) {
            double x = series[s].x[i], y = series[s].y[i];
            if (isfinite(x) && x > xmax) xmax = x;
            if (isfinite(y) && y > 0) {
                ylo = fmin(ylo, log10(y));
                yhi = fmax(yhi, log10(y));
            }
        }
    if (!(ylo <= yhi)) ylo = -3, yhi = 0;
    ylo = floor(ylo);
    yhi = ceil(yhi);
    if (yhi <= ylo) yhi = ylo + 1;
#define XP(x) (L + (x) / xmax * pw)
#define YP(ly) (T + ph - ((ly) - ylo) / (yhi - ylo) * ph)
    /* grid: decades (and 2, 5 within them when there are few decades) */
    char buf[32];
    for (int d = (int)ylo; d <= (int)yhi; d++) {
        for (int m = 1; m < 10 && d + log10((double)m) <= yhi; m++) {
            if (m > 1 && (yhi - ylo > 4 || (m != 2 && m != 5))) continue;
            double ly = d + log10((double)m);
            line(&c, L, YP(ly), L + pw, YP(ly), grey);
            if (m == 1) {
                snprintf(buf, sizeof buf, "1e%d", d);
                text(&c, L - 6 - 6 * (int)strlen(buf), (int)YP(ly) - 3, buf, black);
            }
        }
    }
    double xs = nice_step(xmax);
    for (double x = 0; x <= xmax * 1.0001; x += xs) {
        line(&c, XP(x), T, XP(x), T + ph, grey);
        snprintf(buf, sizeof buf, "%.6g", x);
        text(&c, (int)XP(x) - 3 * (int)strlen(buf), T + ph + 6, buf, black);
    }
    text(&c, L + pw / 2 - 12, h - 12, "step", black);
    line(&c, L, T, L, T + ph, dark);
    line(&c, L, T + ph, L + pw, T + ph, dark);
    /* series */
    int legend_x = L + 8;
    for (int s = 0; s < nseries; s++) {
        const sdc_train_plot_series *S = &series[s];
        if (S->points) {
            for (size_t i = 0; i < S->n; i++) {
                if (!(S->y[i] > 0) || !isfinite(S->y[i])) continue;
                int X = (int)lround(XP(S->x[i])), Y = (int)lround(YP(log10(S->y[i])));
                for (int a = -2; a <= 2; a++)
                    for (int b = -2; b <= 2; b++) px(&c, X + a, Y + b, S->rgb);
            }
        } else {
            /* smoothing: the mean of log10(y) over each pixel column */
            double prev_x = NAN, prev_y = NAN;
            size_t i = 0;
            for (int col = 0; col < pw && i < S->n; col++) {
                double xe = (col + 1) * xmax / pw, sum = 0;
                size_t cnt = 0;
                while (i < S->n && S->x[i] <= xe) {
                    if (S->y[i] > 0 && isfinite(S->y[i])) {
                        sum += log10(S->y[i]);
                        cnt++;
                    }
                    i++;
                }
                if (!cnt) continue;
                double X = L + col + 0.5, Y = YP(sum / (double)cnt);
                if (isfinite(prev_x)) line(&c, prev_x, prev_y, X, Y, S->rgb);
                else px(&c, (int)X, (int)Y, S->rgb);
                prev_x = X;
                prev_y = Y;
            }
        }
        if (S->label) {
            for (int a = 0; a < 12; a++)
                for (int b = -1; b <= 1; b++) px(&c, legend_x + a, 12 + b, S->rgb);
            legend_x += 16 + text(&c, legend_x + 16, 9, S->label, black) + 12;
        }
    }
#undef XP
#undef YP
    sdc_status st = write_png_file(path, &c, diag);
    free(c.p);
    return st;
}
