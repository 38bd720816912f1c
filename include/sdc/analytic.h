/* sdc/analytic.h - analytic signed distance functions, for tests, benchmarks and examples.
 *
 * Shapes are defined in the unit cube [-0.5, 0.5]^3 and shifted by `center`:
 *  SPHERE  radius 0.35 (exact SDF, genus 0)
 *  TORUS   major radius 0.28, minor 0.12, axis z (exact SDF, genus 1)
 *  BOX     half extents 0.30, 0.25, 0.20 (exact SDF, sharp edges and corners)
 *  CSG     (box of half extent 0.3) intersected with (sphere of radius 0.4), minus a cylinder of
 *          radius 0.12 along x: sharp edges, genus 1; a max/min composition, so a signed
 *          bound rather than an exact distance away from the surface.
 * Negative inside. */
#ifndef SDC_ANALYTIC_H
#define SDC_ANALYTIC_H

#include "sdc/grid.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sdc_shape {
    SDC_SHAPE_SPHERE = 0,
    SDC_SHAPE_TORUS,
    SDC_SHAPE_BOX,
    SDC_SHAPE_CSG,
    SDC_SHAPE_COUNT
} sdc_shape;

/* "sphere", "torus", "box", "csg"; NULL for an unknown value. */
const char *sdc_shape_name(sdc_shape s);
/* Parses a name as above; returns SDC_ERR_INVALID for an unknown one. */
sdc_status sdc_shape_parse(const char *name, sdc_shape *out);

/* Signed distance of shape s (shifted by center) at point p. */
double sdc_shape_eval(sdc_shape s, const double center[3], const double p[3]);

/* Fills every node of g (using g's geometry) with the shape's SDF. center may be NULL (0,0,0). */
sdc_status sdc_grid_fill_shape(sdc_grid *g, sdc_shape s, const double center[3]);

#ifdef __cplusplus
}
#endif
#endif
