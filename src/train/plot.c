/* Loss-curve plots as PNG files (the encoder is core/png.c: palette, run-length deflate, no
 * compression library) and a line-plot renderer with a 5x7 font. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/train.h"
#include "core/diag.h"
#include "core/png.h"
#include "core/file.h"

/* ---- PNG --------------------------------------------------------------------------------- */

sdc_status sdc_train_png_write_sink(const unsigned char *rgb, int w, int h, sdc_sink *sink)
{
    return sdc__png_write_sink(rgb, w, h, SDC__PNG_PALETTE, sink);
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
 * into place (sdc__write_replace: readers never see half a file) without the fsync of
 * sdc_write_atomic. */
static sdc_status write_png_file(const char *path, const canvas *c, sdc_diag *diag)
{
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    sdc_status st = sdc_train_png_write_sink(c->p, c->w, c->h, &s);
    if (st) {
        sdc_membuf_free(&mb);
        return sdc__fail(diag, st, 0, -1, "cannot encode %s", path);
    }
    st = sdc__write_replace(path, mb.data, mb.size);
    sdc_membuf_free(&mb);
    if (st == SDC_ERR_NOMEM) return sdc__fail(diag, st, 0, -1, "out of memory");
    if (st) return sdc__fail(diag, st, 0, -1, "cannot write %s", path);
    return SDC_OK;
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
