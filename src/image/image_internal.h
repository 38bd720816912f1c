/* Internal to src/image: the naive reference of sdc_ssim. */
#ifndef SDC__IMAGE_INTERNAL_H
#define SDC__IMAGE_INTERNAL_H

#include "sdc/image.h"

/* The 11 x 11 Gaussian weights (normalised) of SSIM, w[dy * 11 + dx]. */
void sdc__ssim_weights(double *w);
/* SSIM by the definition: every valid window summed directly, in double. Same arguments and
 * checks as sdc_ssim (single-threaded). */
sdc_status sdc__ssim_ref(const float *a, const float *b, int w, int h, double L, double *out);

#endif
