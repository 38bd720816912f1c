/* sdc/render.h - a small software renderer: triangle meshes to RGB images and PNG files, to
 * see how meshing methods differ (docs/render.md).
 *
 * Images are 8-bit RGB, h rows of w*3 bytes, top row first, in caller buffers.
 *
 * Camera. The view direction is given by an azimuth and an elevation (degrees) around the
 * mesh's up axis U (options.up: 0 x, 1 y, 2 z). With the right axis R and front axis F of
 * that up axis (up y: R = +x, F = +z; up z: R = +x, F = -y; up x: R = +y, F = -z), the
 * camera sits in the direction
 *     d = cos(el) (sin(az) R + cos(az) F) + sin(el) U
 * from the centre of the bounding box and looks back at it; az = el = 0 is the front view,
 * positive az moves the camera towards +R, positive el raises it. Image right is
 * cos(az) R - sin(az) F, image up is d x right. The frame is fitted to a box (the mesh's
 * bounding box, or options.lo/hi so that several meshes share one camera):
 *  - orthographic: the 8 projected box corners fill the frame less the margin;
 *  - perspective: the camera is at distance r / sin(fov/2) from the centre (r = half the box
 *    diagonal), so the box's bounding sphere fills the smaller image side less the margin.
 *
 * Rasterisation. Every one of the ss x ss samples of a pixel (sample centres at
 * ((i + 0.5) / ss, (j + 0.5) / ss)) is covered by the nearest triangle; vertices are snapped
 * to 1/256 of a sample and the edge functions are exact integers, with a tie rule that gives
 * a sample on an edge shared by two triangles to exactly one of them, so closed meshes show
 * no cracks. Equal depths go to the lower triangle index. A pixel is the rounded mean of its
 * samples. Triangles of zero projected area, and triangles with a vertex more than 2^20
 * samples from the image centre or (perspective) behind the camera, are not drawn.
 *
 * Shading. Flat per face: colour = base * min(1, 0.22 + 0.62 max(0, n.d) + 0.30 max(0, n.f))
 * with n the unit face normal (right-hand rule) turned to face the camera, d the headlight and
 * f a fill light from the upper left of the camera. The base colour is options.front for a
 * face whose vertices appear counter-clockwise (its outside faces the camera), options.back
 * otherwise (so holes, inside surfaces and flipped faces show in another tint), and
 * options.flag_rgb[k - 1] for a face with flag k (1..3; larger values use flag_rgb[2]).
 * Wireframe: samples within wire_width/2 pixels of an edge of their visible triangle take
 * wire_rgb (hidden edges are not drawn).
 *
 * Determinism: the image depends only on the mesh, the flags and the options; it is bitwise
 * identical for any thread count (each thread owns whole bands of image rows and visits the
 * triangles in index order). */
#ifndef SDC_RENDER_H
#define SDC_RENDER_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/io.h"
#include "sdc/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_RENDER_MAX_SIDE 8192 /* largest width or height of a render */
#define SDC_RENDER_MAX_SS 8      /* largest supersampling factor */

typedef struct sdc_render_options {
    int width, height;           /* image size in pixels, 1..SDC_RENDER_MAX_SIDE */
    int ss;                      /* samples per pixel along each axis, 1..SDC_RENDER_MAX_SS */
    double azimuth, elevation;   /* view direction in degrees (see above) */
    int up;                      /* up axis: 0 x, 1 y, 2 z */
    int perspective;             /* 0 orthographic, 1 perspective */
    double fov;                  /* perspective: full field of view in degrees, in (0, 120] */
    double margin;               /* fraction of the frame left free on each side, [0, 0.45] */
    int fit_bounds;              /* 1: fit the frame to lo/hi instead of the mesh's box */
    double lo[3], hi[3];         /* the box when fit_bounds (lo <= hi, finite) */
    int wire;                    /* 1: draw the visible triangle edges */
    double wire_width;           /* wireframe line width in pixels, (0, 16] */
    unsigned char background[3]; /* pixels no triangle covers */
    unsigned char front[3];      /* base colour of faces seen from outside */
    unsigned char back[3];       /* base colour of faces seen from inside */
    unsigned char wire_rgb[3];   /* wireframe colour */
    unsigned char flag_rgb[3][3]; /* base colours of flags 1, 2, 3 */
} sdc_render_options;

/* The defaults: 512 x 512, ss 2, az 30, el 20, up y, orthographic, fov 30, margin 0.04, no
 * fit box, no wire (width 1), white background, light grey front, blue back, dark grey wire,
 * flags 1 and 2 red (sdc_si_count's intersecting and degenerate faces), flag 3 green. */
void sdc_render_options_init(sdc_render_options *o);
/* The same as sdc_render_options_init, under the name every other options struct uses. */
void sdc_render_options_default(sdc_render_options *o);

/* Renders m into rgb (o->width * o->height * 3 bytes, caller-owned) with up to `threads`
 * OpenMP threads (<= 0 means 1). flags: NULL, or m->nt bytes (0 = base colour, k > 0 = flag
 * colour; sdc_si_count's flags fit as they are). An empty mesh gives the background, unless
 * the frame has no box (no fit_bounds and no vertices): SDC_ERR_INVALID.
 * Errors: SDC_ERR_INVALID (NULL m, o or rgb, an option out of range, an index >= nv),
 * SDC_ERR_NUMERIC (a non-finite coordinate), SDC_ERR_RANGE (nt >= 2^32 - 1), SDC_ERR_NOMEM.
 * rgb is unspecified on failure. Memory: O(nv + nt) plus a band of samples per thread. */
sdc_status sdc_render_mesh(const sdc_mesh *m, const uint8_t *flags,
                           const sdc_render_options *o, int threads, unsigned char *rgb);

/* ---- comparing two meshes by their renderings (SSIM, sdc/image.h) ------------------------- */

/* The views and image of sdc_render_ssim. az/el NULL: `views` azimuths evenly spaced from
 * azimuth0 (degrees) at elevation `elevation`; else views pairs (az[k], el[k]). */
typedef struct sdc_render_ssim_options {
    int views;           /* 1..64 (8) */
    int size;            /* pixels per side, 11..SDC_RENDER_MAX_SIDE (256) */
    int ss;              /* supersampling, 1..SDC_RENDER_MAX_SS (2) */
    double azimuth0;     /* (30) */
    double elevation;    /* (20) */
    int up;              /* up axis (1: y) */
    const double *az, *el; /* explicit views, or NULL */
} sdc_render_ssim_options;

/* views 8, size 256, ss 2, azimuth0 30, elevation 20, up y, no explicit views. */
void sdc_render_ssim_options_default(sdc_render_ssim_options *o);

/* Mean SSIM (on luma, sdc_ssim_rgb) over the views between renderings of pred and gt with
 * the same camera, orthographic and fitted to gt's bounding box (so a prediction of another
 * extent is framed like the truth and is penalised for it), the default shading and colours.
 * per_view (may be NULL): views values. Both meshes in the same coordinates. Errors: those of
 * sdc_render_mesh and sdc_ssim; SDC_ERR_INVALID for an empty gt or options out of range. */
sdc_status sdc_render_ssim(const sdc_mesh *pred, const sdc_mesh *gt,
                           const sdc_render_ssim_options *o, int threads, double *mean,
                           double *per_view);

/* ---- text and layout -------------------------------------------------------------------- */

/* Built-in 5x7 font, printable ASCII (other bytes draw as '?'); each glyph is drawn scale x
 * scale pixels per dot in a cell of 6 x 9 dots. */
#define SDC_RENDER_GLYPH_W 6
#define SDC_RENDER_GLYPH_H 9

/* Width and height in pixels of s drawn at scale (lines end at '\n'; the widest counts). */
int sdc_render_text_width(const char *s, int scale);
int sdc_render_text_height(const char *s, int scale);

/* Draws s with the top-left corner of its first cell at (x, y) in a w x h image, clipped to
 * the image; '\n' starts a new line at x. Draws nothing for scale outside 1..64. */
void sdc_render_text(unsigned char *rgb, int w, int h, int x, int y, int scale, const char *s,
                     const unsigned char colour[3]);

/* A grid of n tiles of tw x th pixels in `cols` columns (<= 0 means n: one row), each with its
 * label (labels or labels[i] may be NULL; '\n' starts a new line; lines are cut at 255
 * characters) centred below it, drawn at
 * `scale` in fg on bg. Tiles are separated and surrounded by a gap of max(4, 4 scale) pixels;
 * the label band under each row is as tall as the most lines of a label in the grid.
 * sdc_render_grid_size gives the image size; sdc_render_grid fills out (ow * oh * 3 bytes).
 * Errors: SDC_ERR_INVALID (NULL, n < 1, tw or th < 1, scale < 1), SDC_ERR_RANGE (a side would
 * exceed 16384). scale is 1..64. */
sdc_status sdc_render_grid_size(int n, int cols, int tw, int th, const char *const *labels,
                                int scale, int *ow, int *oh);
sdc_status sdc_render_grid(const unsigned char *const *tiles, const char *const *labels, int n,
                           int cols, int tw, int th, int scale, const unsigned char bg[3],
                           const unsigned char fg[3], unsigned char *out);

/* ---- PNG -------------------------------------------------------------------------------- */

/* Writes a w x h RGB image as a PNG (w, h in 1..16384): 8-bit palette when it has at most
 * 256 colours, else 8-bit truecolour with an adaptive filter per row; a zlib stream of one
 * fixed-Huffman deflate block (run-length matches), no compression library. The bytes depend
 * only on the pixels. sdc_render_png_write writes `path` atomically (sdc_write_atomic).
 * Errors: SDC_ERR_INVALID, SDC_ERR_NOMEM, SDC_ERR_IO (with diag naming the path). */
sdc_status sdc_render_png_write_sink(const unsigned char *rgb, int w, int h, sdc_sink *sink);
sdc_status sdc_render_png_write(const char *path, const unsigned char *rgb, int w, int h,
                                sdc_diag *diag);

#ifdef __cplusplus
}
#endif
#endif
