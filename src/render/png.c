/* PNG front ends of the renderer: the shared encoder (core/png.c) with a palette for images of
 * at most 256 colours and adaptive row filters otherwise; the file front end is atomic. */
#include "sdc/render.h"
#include "core/diag.h"
#include "core/png.h"

sdc_status sdc_render_png_write_sink(const unsigned char *rgb, int w, int h, sdc_sink *sink)
{
    return sdc__png_write_sink(rgb, w, h, SDC__PNG_PALETTE | SDC__PNG_FILTER, sink);
}

typedef struct png_job {
    const unsigned char *rgb;
    int w, h;
} png_job;

static sdc_status emit_png(sdc_sink *sink, const void *ctx)
{
    const png_job *j = ctx;
    return sdc_render_png_write_sink(j->rgb, j->w, j->h, sink);
}

sdc_status sdc_render_png_write(const char *path, const unsigned char *rgb, int w, int h,
                                sdc_diag *diag)
{
    if (!path || !rgb || w < 1 || h < 1 || w > 16384 || h > 16384)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "bad image arguments");
    png_job j = { rgb, w, h };
    return sdc_write_atomic(path, emit_png, &j, diag);
}
