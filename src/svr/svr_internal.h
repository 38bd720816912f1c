/* Internal to src/svr: the batch sequence both trainers share (sdc/svr.h's stage 1 and the
 * joint fine-tuning): step k takes the views at positions kB .. kB + B - 1 of the endless
 * sequence of passes, pass e a Fisher-Yates permutation of the views from (seed, e); point p of
 * slot b takes sample splitmix64(seed, k, b, p) mod n of the view's shape. */
#ifndef SDC_SVR_INTERNAL_H
#define SDC_SVR_INTERNAL_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/svr.h"
#include "sdc/din.h"

typedef struct sdc__svr_seq {
    const sdc_svr_views *views;
    const sdc_din_samples *samples;
    const uint32_t *shape; /* [V]: each view's index into samples */
    uint64_t seed;
    uint32_t *perm;        /* [V]: the permutation of pass `pass` */
    long long pass;
} sdc__svr_seq;

uint64_t sdc__svr_mix(uint64_t a, uint64_t b);
/* The view at position q of the sequence (advances seq's permutation as needed). */
size_t sdc__svr_view_at(sdc__svr_seq *seq, long long q);
/* Step `step`'s batch: img [B][S*S] ((pixel - 127.5) / 127.5), pts [B*P][3], target [B*P],
 * slot [B*P] (b of each point). */
void sdc__svr_batch(sdc__svr_seq *seq, long long step, int B, int P, float *img, float *pts,
                    float *target, uint32_t *slot);
/* Each view's shape among ids[0..nshapes) by id: 0, or 1 with *bad the first view without. */
int sdc__svr_match_shapes(const sdc_svr_views *views, const char *const *ids, size_t nshapes,
                          uint32_t *shape, size_t *bad);

#endif
