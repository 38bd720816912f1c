/* A minimal PNG encoder (see core/png.h): palette or truecolour, optional adaptive row
 * filters, a run-length fixed-Huffman deflate block, CRC-32 and Adler-32. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "core/png.h"
#include "core/checksum.h"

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
 * byte (distance 1): run-length coding, which is what long runs of one palette index (or of
 * filtered zeros) need. Returns the bytes written to z (header + block; the Adler-32 is the
 * caller's). */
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

/* PNG filter types 0..4 (None, Sub, Up, Average, Paeth); we use all but Average. */
static int paeth(int a, int b, int c)
{
    int p = a + b - c, pa = abs(p - a), pb = abs(p - b), pc = abs(p - c);
    return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

/* Filters one row of n bytes (bpp bytes per pixel; prev is the row above or NULL) with type
 * t into out; returns the heuristic cost, the sum of the bytes read as signed. */
static unsigned long filter_row(int t, const unsigned char *cur, const unsigned char *prev,
                                size_t n, size_t bpp, unsigned char *out)
{
    unsigned long cost = 0;
    for (size_t i = 0; i < n; i++) {
        int a = i >= bpp ? cur[i - bpp] : 0, b = prev ? prev[i] : 0;
        int c = prev && i >= bpp ? prev[i - bpp] : 0, pred = 0;
        if (t == 1) pred = a;
        else if (t == 2) pred = b;
        else if (t == 4) pred = paeth(a, b, c);
        unsigned char v = (unsigned char)(cur[i] - pred);
        out[i] = v;
        cost += v < 128 ? v : 256u - v;
    }
    return cost;
}

sdc_status sdc__png_write_sink(const unsigned char *rgb, int w, int h, unsigned flags,
                               sdc_sink *sink)
{
    if (!rgb || !sink || w <= 0 || h <= 0 || w > SDC__PNG_MAX_SIDE || h > SDC__PNG_MAX_SIDE)
        return SDC_ERR_INVALID;
    size_t npx = (size_t)w * (size_t)h;
    unsigned char pal[768];
    int ncol = 0, paletted = 0;
    unsigned char *idx = NULL;
    if (flags & SDC__PNG_PALETTE) {
        idx = malloc(npx);
        if (!idx) return SDC_ERR_NOMEM;
        paletted = palettize(rgb, npx, pal, idx, &ncol);
    }
    const unsigned char *px = paletted ? idx : rgb;
    size_t bpp = paletted ? 1 : 3;
    size_t row = (size_t)w * bpp + 1, raw = row * (size_t)h;
    int filter = !paletted && (flags & SDC__PNG_FILTER);
    unsigned char *r = malloc(raw);
    /* worst case of the fixed-code block: 9 bits per literal, plus headers */
    size_t zcap = 2 + raw + raw / 8 + 64 + 4;
    unsigned char *z = r ? malloc(zcap) : NULL;
    unsigned char *tmp = z && filter ? malloc(row - 1) : NULL;
    if (!z || (filter && !tmp)) {
        free(z);
        free(r);
        free(idx);
        return SDC_ERR_NOMEM;
    }
    for (size_t y = 0; y < (size_t)h; y++) {
        const unsigned char *cur = px + y * (size_t)w * bpp;
        unsigned char *dst = r + y * row;
        dst[0] = 0; /* filter: none */
        memcpy(dst + 1, cur, row - 1);
        if (!filter) continue;
        const unsigned char *prev = y ? cur - (size_t)w * bpp : NULL;
        unsigned long best = filter_row(0, cur, prev, row - 1, bpp, tmp);
        static const int types[3] = { 1, 2, 4 };
        for (int k = 0; k < 3; k++) {
            unsigned long c = filter_row(types[k], cur, prev, row - 1, bpp, tmp);
            if (c < best) {
                best = c;
                dst[0] = (unsigned char)types[k];
                memcpy(dst + 1, tmp, row - 1);
            }
        }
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
    free(tmp);
    free(z);
    free(r);
    free(idx);
    return st;
}
