/* A PNG picture read as the views' greyscale (cli.h: cli_read_png_grey), with Debian's libpng
 * (libpng-dev) where the build found it (SDC_WITH_LIBPNG); without it, a clear error. Only the
 * command line reads PNG: the library itself stays free of it. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/svr.h"
#ifdef SDC_WITH_LIBPNG
#include <png.h>
#endif

#define PNG_MAX_SIDE 16384

int cli_read_png_grey(const char *path, uint8_t **grey, int *w, int *h)
{
    *grey = NULL;
    *w = *h = 0;
#ifndef SDC_WITH_LIBPNG
    cli_error("%s: this sdc was built without libpng, so it cannot read PNG pictures (install "
              "libpng-dev and rebuild: make)", path);
    return 1;
#else
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&img, path)) {
        cli_error("%s: not a readable PNG picture: %s", path, img.message);
        return 1;
    }
    if (img.width < 1 || img.height < 1 || img.width > PNG_MAX_SIDE || img.height > PNG_MAX_SIDE) {
        cli_error("%s: a %u x %u picture; sdc reads pictures of 1 to %d pixels a side", path,
                  img.width, img.height, PNG_MAX_SIDE);
        png_image_free(&img);
        return 1;
    }
    /* 8-bit sRGB, any transparency composited onto white (the views' background) */
    img.format = PNG_FORMAT_RGB;
    size_t n = (size_t)img.width * (size_t)img.height;
    uint8_t *rgb = malloc(PNG_IMAGE_SIZE(img));
    uint8_t *g = malloc(n);
    png_color white = { 255, 255, 255 };
    if (!rgb || !g) {
        cli_error("%s: out of memory for a %u x %u picture", path, img.width, img.height);
        png_image_free(&img);
        free(rgb);
        free(g);
        return 1;
    }
    if (!png_image_finish_read(&img, &white, rgb, 0, NULL)) {
        cli_error("%s: the PNG picture is damaged: %s", path, img.message);
        png_image_free(&img);
        free(rgb);
        free(g);
        return 1;
    }
    sdc_svr_luma(rgb, n, g);
    free(rgb);
    *grey = g;
    *w = (int)img.width;
    *h = (int)img.height;
    return 0;
#endif
}
