/* sdc/image.h - image comparison: the structural similarity index (SSIM) of Wang, Bovik,
 * Sheikh and Simoncelli (IEEE TIP 2004), the measure the SDC paper reports for single-view
 * reconstruction (renderings of the predicted and the ground-truth mesh from the same views).
 *
 * SSIM of two greyscale images x, y (the same size, values in [0, L]) is the mean over every
 * position of an 11 x 11 window that lies inside the image ("valid" positions: (w - 10) x
 * (h - 10) of them) of
 *
 *   ((2 mu_x mu_y + C1) (2 s_xy + C2)) / ((mu_x^2 + mu_y^2 + C1) (s_x^2 + s_y^2 + C2)),
 *
 * mu, s^2 and s_xy the window's Gaussian-weighted means, variances and covariance (weights
 * exp(-r^2 / (2 * 1.5^2)) at the integer offsets r of the window, normalised to sum 1),
 * C1 = (0.01 L)^2, C2 = (0.03 L)^2: the paper's constants. These are also scikit-image's
 * `structural_similarity(x, y, gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
 * data_range=L)`, which pads, filters and then averages over the same interior
 * (tests/cli/test_ssim.sh compares the two where scikit-image is installed). RGB images are
 * compared on their luma, Y = 0.299 R + 0.587 G + 0.114 B (ITU-R BT.601, MATLAB's rgb2gray,
 * which the paper's reference code used). 1 means identical; it can be negative.
 *
 * Computed in double by separable filtering (each of the five maps is filtered along rows, then
 * columns); sdc__ssim_ref (src/image/image_internal.h) is the naive per-window reference the
 * tests compare it with. Results do not depend on the thread count. */
#ifndef SDC_IMAGE_H
#define SDC_IMAGE_H

#include <stddef.h>
#include "sdc/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SDC_SSIM_WINDOW 11
#define SDC_SSIM_SIGMA 1.5

/* SSIM of greyscale images a and b (w x h values each, rows of w, any finite values), dynamic
 * range L (> 0; 255 for 8-bit images). Errors: SDC_ERR_INVALID (NULL, w or h below 11, L not
 * positive and finite, a non-finite value), SDC_ERR_RANGE (w * h beyond 2^31), SDC_ERR_NOMEM. */
sdc_status sdc_ssim(const float *a, const float *b, int w, int h, double L, int threads,
                    double *out);

/* The luma of an 8-bit RGB image (h rows of w*3 bytes) into gray (w * h floats, 0..255). */
void sdc_image_luma(const unsigned char *rgb, int w, int h, float *gray);

/* SSIM of two 8-bit RGB images on their luma (L = 255). Errors as sdc_ssim. */
sdc_status sdc_ssim_rgb(const unsigned char *a, const unsigned char *b, int w, int h, int threads,
                        double *out);

#ifdef __cplusplus
}
#endif
#endif
