/* The small single-view world of the SVR tests: a ball and a brick, two 32-pixel views each,
 * 2,000 SDF samples each, and a small decoder fitted to them as an auto-decoder (so that the
 * code matters); and a small greyscale encoder for its code length. */
#ifndef SDC_TEST_SVR_WORLD_H
#define SDC_TEST_SVR_WORLD_H

#include "sdc/svr.h"
#include "sdc/din.h"
#include "sdc/enc.h"

typedef struct svr_world {
    sdc_din_model dec;
    sdc_svr_views views;
    sdc_din_samples samples[2];
    const char *ids[2];
} svr_world;

void svr_world_make(svr_world *w);
void svr_world_free(svr_world *w);
/* width 4, 2 stages of 1 block, code 8 (the decoder's latent), seed 3 */
void svr_enc_make(sdc_encoder *e);

#endif
