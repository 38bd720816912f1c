/* The renderer's options and camera: the view basis from azimuth / elevation around the up
 * axis, and the fit of the frame to a box (orthographic or perspective). */
#include <math.h>
#include <string.h>
#include "render/render_internal.h"

static const double PI = 3.14159265358979323846;

void sdc_render_options_init(sdc_render_options *o)
{
    static const unsigned char white[3] = { 255, 255, 255 }, grey[3] = { 212, 212, 206 },
                               blue[3] = { 92, 134, 218 }, wire[3] = { 40, 40, 46 },
                               red[3] = { 222, 38, 32 }, green[3] = { 40, 170, 60 };
    memset(o, 0, sizeof *o);
    o->width = o->height = 512;
    o->ss = 2;
    o->azimuth = 30;
    o->elevation = 20;
    o->up = 1;
    o->fov = 30;
    o->margin = 0.04;
    o->wire_width = 1;
    memcpy(o->background, white, 3);
    memcpy(o->front, grey, 3);
    memcpy(o->back, blue, 3);
    memcpy(o->wire_rgb, wire, 3);
    memcpy(o->flag_rgb[0], red, 3);
    memcpy(o->flag_rgb[1], red, 3);
    memcpy(o->flag_rgb[2], green, 3);
}

sdc_status sdc__camera_fit(sdc__camera *cam, const sdc_render_options *o, const double lo[3],
                           const double hi[3])
{
    if (o->width < 1 || o->height < 1 || o->width > SDC_RENDER_MAX_SIDE ||
        o->height > SDC_RENDER_MAX_SIDE || o->ss < 1 || o->ss > SDC_RENDER_MAX_SS ||
        o->up < 0 || o->up > 2 || !isfinite(o->azimuth) || !isfinite(o->elevation) ||
        !(o->margin >= 0 && o->margin <= 0.45) || (o->perspective != 0 && o->perspective != 1) ||
        (o->perspective && !(o->fov > 0 && o->fov <= 120)))
        return SDC_ERR_INVALID;
    for (int a = 0; a < 3; a++)
        if (!isfinite(lo[a]) || !isfinite(hi[a]) || lo[a] > hi[a]) return SDC_ERR_INVALID;
    /* R, U, F: right, up and front axes with R x U = F (right-handed) */
    double R[3] = { 0, 0, 0 }, U[3] = { 0, 0, 0 }, F[3] = { 0, 0, 0 };
    U[o->up] = 1;
    if (o->up == 1) R[0] = 1, F[2] = 1;
    else if (o->up == 2) R[0] = 1, F[1] = -1;
    else R[1] = 1, F[2] = -1;
    double az = o->azimuth * PI / 180, el = o->elevation * PI / 180;
    double ca = cos(az), sa = sin(az), ce = cos(el), se = sin(el);
    for (int a = 0; a < 3; a++) {
        cam->c[a] = 0.5 * (lo[a] + hi[a]);
        cam->d[a] = ce * (sa * R[a] + ca * F[a]) + se * U[a];
        cam->right[a] = ca * R[a] - sa * F[a];
    }
    /* up = d x right */
    const double *d = cam->d, *r = cam->right;
    cam->up[0] = d[1] * r[2] - d[2] * r[1];
    cam->up[1] = d[2] * r[0] - d[0] * r[2];
    cam->up[2] = d[0] * r[1] - d[1] * r[0];
    cam->cx = 0.5 * o->width;
    cam->cy = 0.5 * o->height;
    cam->perspective = o->perspective;
    double hw = 0.5 * o->width * (1 - 2 * o->margin), hh = 0.5 * o->height * (1 - 2 * o->margin);
    double h[3] = { 0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.5 * (hi[2] - lo[2]) };
    if (!o->perspective) {
        /* the box corners c +- h project to at most sum |h_a r_a| from the image centre */
        double mx = 0, my = 0;
        for (int a = 0; a < 3; a++) {
            mx += h[a] * fabs(cam->right[a]);
            my += h[a] * fabs(cam->up[a]);
        }
        double s = INFINITY;
        if (mx > 0) s = hw / mx;
        if (my > 0 && hh / my < s) s = hh / my;
        cam->scale = isfinite(s) ? s : 1;
        cam->dist = 0;
    } else {
        double rad = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
        if (!(rad > 0)) rad = 1;
        double half = 0.5 * o->fov * PI / 180;
        cam->dist = rad / sin(half);
        cam->scale = (hw < hh ? hw : hh) / tan(half);
    }
    return SDC_OK;
}

int sdc__camera_project(const sdc__camera *cam, const double p[3], double *x, double *y,
                        double *key)
{
    double q[3] = { p[0] - cam->c[0], p[1] - cam->c[1], p[2] - cam->c[2] };
    double xc = q[0] * cam->right[0] + q[1] * cam->right[1] + q[2] * cam->right[2];
    double yc = q[0] * cam->up[0] + q[1] * cam->up[1] + q[2] * cam->up[2];
    double zc = q[0] * cam->d[0] + q[1] * cam->d[1] + q[2] * cam->d[2];
    if (!cam->perspective) {
        *x = cam->cx + cam->scale * xc;
        *y = cam->cy - cam->scale * yc;
        *key = zc;
        return 1;
    }
    double w = cam->dist - zc; /* distance along the view axis */
    if (!(w > 1e-9 * cam->dist)) return 0;
    *x = cam->cx + cam->scale * xc / w;
    *y = cam->cy - cam->scale * yc / w;
    *key = 1 / w;
    return 1;
}

void sdc_render_options_default(sdc_render_options *o)
{
    sdc_render_options_init(o);
}
