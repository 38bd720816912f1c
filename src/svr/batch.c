/* The batch sequence of the single-view trainers (svr_internal.h). */
#include <string.h>
#include "svr/svr_internal.h"
#include "core/rng.h"

uint64_t sdc__svr_mix(uint64_t a, uint64_t b) { return sdc__splitmix64(a ^ sdc__splitmix64(b)); }

size_t sdc__svr_view_at(sdc__svr_seq *seq, long long q)
{
    size_t V = seq->views->count;
    long long pass = q / (long long)V;
    if (pass != seq->pass) {
        for (size_t i = 0; i < V; i++) seq->perm[i] = (uint32_t)i;
        uint64_t r = sdc__svr_mix(seq->seed, 0x5e5e0000ull + (uint64_t)pass);
        for (size_t i = V; i > 1; i--) {
            r = sdc__splitmix64(r);
            size_t j = (size_t)(r % i);
            uint32_t x = seq->perm[i - 1];
            seq->perm[i - 1] = seq->perm[j];
            seq->perm[j] = x;
        }
        seq->pass = pass;
    }
    return seq->perm[q % (long long)V];
}

void sdc__svr_batch(sdc__svr_seq *seq, long long step, int B, int P, float *img, float *pts,
                    float *target, uint32_t *slot)
{
    const size_t px = (size_t)seq->views->size * (size_t)seq->views->size;
    uint64_t key = sdc__svr_mix(seq->seed, (uint64_t)step);
    for (int b = 0; b < B; b++) {
        size_t v = sdc__svr_view_at(seq, step * B + b);
        const uint8_t *pix = seq->views->pixels + v * px;
        for (size_t i = 0; i < px; i++)
            img[(size_t)b * px + i] = ((float)pix[i] - 127.5f) / 127.5f;
        const sdc_din_samples *s = &seq->samples[seq->shape[v]];
        for (int p = 0; p < P; p++) {
            size_t q = (size_t)b * (size_t)P + (size_t)p;
            size_t i = (size_t)(sdc__svr_mix(key, ((uint64_t)b << 32) | (uint64_t)p) % s->n);
            memcpy(pts + 3 * q, s->pts + 3 * i, 3 * sizeof *pts);
            target[q] = s->sdf[i];
            slot[q] = (uint32_t)b;
        }
    }
}

int sdc__svr_match_shapes(const sdc_svr_views *views, const char *const *ids, size_t nshapes,
                          uint32_t *shape, size_t *bad)
{
    for (size_t v = 0; v < views->count; v++) {
        size_t k = 0;
        while (k < nshapes && strcmp(ids[k], views->id[v]) != 0) k++;
        if (k == nshapes) {
            *bad = v;
            return 1;
        }
        shape[v] = (uint32_t)k;
    }
    return 0;
}
