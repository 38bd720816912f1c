/* Internal: a minimal PNG encoder shared by the loss plots (src/train/plot.c) and the mesh
 * renderer (src/render). No compression library: the zlib stream is one fixed-Huffman deflate
 * block whose only matches repeat the previous byte (distance 1, i.e. run-length coding), then
 * its Adler-32; every chunk carries its CRC-32. */
#ifndef SDC__PNG_H
#define SDC__PNG_H

#include "sdc/io.h"

/* Flags of sdc__png_write_sink. */
enum {
    /* An image of at most 256 colours is written with an 8-bit palette (1 byte per pixel,
     * filter None). Without it (or with more colours) the image is 8-bit RGB truecolour. */
    SDC__PNG_PALETTE = 1u << 0,
    /* Truecolour rows get an adaptive filter (per row, the one of None, Sub, Up, Paeth with
     * the smallest sum of |byte as signed|), which turns flat-shaded areas into runs of zeros
     * for the run-length coder. Without it every row uses filter None. */
    SDC__PNG_FILTER = 1u << 1
};

/* Largest width and height accepted. */
#define SDC__PNG_MAX_SIDE 16384

/* Writes a w*h RGB image (rgb: h rows of w*3 bytes, top row first) as a PNG to sink.
 * flags = SDC__PNG_PALETTE gives the bytes src/train/plot.c always wrote. The output depends
 * only on the pixels and flags. SDC_ERR_INVALID (NULL, w or h outside 1..SDC__PNG_MAX_SIDE),
 * SDC_ERR_NOMEM, or the sink's error. */
sdc_status sdc__png_write_sink(const unsigned char *rgb, int w, int h, unsigned flags,
                               sdc_sink *sink);

#endif
