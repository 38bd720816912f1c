/* Internal: the camera of the renderer (sdc/render.h states the conventions). */
#ifndef SDC__RENDER_INTERNAL_H
#define SDC__RENDER_INTERNAL_H

#include "sdc/render.h"

typedef struct sdc__camera {
    double c[3];            /* the box centre, looked at */
    double d[3];            /* unit vector from c towards the camera */
    double right[3], up[3]; /* unit image right and image up */
    int perspective;
    double dist;            /* perspective: camera distance from c */
    double scale;           /* orthographic: pixels per unit; perspective: focal length (px) */
    double cx, cy;          /* image centre in pixels */
} sdc__camera;

/* Checks the camera options and fits the frame to the box lo..hi. SDC_ERR_INVALID. */
sdc_status sdc__camera_fit(sdc__camera *cam, const sdc_render_options *o, const double lo[3],
                           const double hi[3]);

/* Projects p to image pixels (x right, y down, pixel centres at +0.5) and a depth key that
 * grows towards the camera and is affine in image space (camera-axis distance for
 * orthographic, its inverse distance for perspective). Returns 0 for a point not in front of
 * a perspective camera. */
int sdc__camera_project(const sdc__camera *cam, const double p[3], double *x, double *y,
                        double *key);

#endif
