/* Training augmentation: NDC's 96 grid symmetries, input noise, crops. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/train.h"
#include "train/train_internal.h"
#include "core/rng.h"

/* Output axis a reads input axis perm[p][a]. */
static const int perm[6][3] = { { 0, 1, 2 }, { 0, 2, 1 }, { 1, 0, 2 },
                                { 1, 2, 0 }, { 2, 0, 1 }, { 2, 1, 0 } };

static void decode(int code, const int **p, int flip[3], int *invert)
{
    *p = perm[code % 6];
    int f = (code / 6) % 8;
    for (int a = 0; a < 3; a++) flip[a] = (f >> a) & 1;
    *invert = code / 48;
}

sdc_status sdc_train_augment(sdc_grid *out, const sdc_grid *in, int code, int threads)
{
    if (!out || !in || !in->values || code < 0 || code >= SDC_TRAIN_SYMMETRIES || out == in)
        return SDC_ERR_INVALID;
    const int *p;
    int flip[3], invert;
    decode(code, &p, flip, &invert);
    size_t ni[3] = { in->nx, in->ny, in->nz };
    size_t stride[3] = { in->ny * in->nz, in->nz, 1 };
    size_t no[3] = { ni[p[0]], ni[p[1]], ni[p[2]] };
    sdc_grid_free(out);
    sdc_status st = sdc_grid_init(out, no[0], no[1], no[2]);
    if (st) return st;
    for (int a = 0; a < 3; a++) {
        double sp = in->spacing[p[a]], o = in->origin[p[a]];
        out->spacing[a] = sp;
        /* a flipped axis is mirrored through 0: x' = -x, so node 0 sits at -(last node) */
        out->origin[a] = flip[a] ? -(o + sp * (double)(ni[p[a]] - 1)) : o;
    }
    out->has_geometry = in->has_geometry;
    /* Input linear index of output node (o0, o1, o2) = base + sum_a o_a * step_a. */
    ptrdiff_t step[3];
    size_t base = 0;
    for (int a = 0; a < 3; a++) {
        step[a] = flip[a] ? -(ptrdiff_t)stride[p[a]] : (ptrdiff_t)stride[p[a]];
        if (flip[a]) base += (no[a] - 1) * stride[p[a]];
    }
    const float sign = invert ? -1.0f : 1.0f;
    const float *src = in->values;
    float *dst = out->values;
    long long n0 = (long long)no[0];
    int nt = threads > 0 ? threads : 1;
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long i = 0; i < n0; i++) {
        float *row = dst + (size_t)i * no[1] * no[2];
        for (size_t j = 0; j < no[1]; j++) {
            ptrdiff_t s = (ptrdiff_t)base + (ptrdiff_t)i * step[0] + (ptrdiff_t)j * step[1];
            for (size_t k = 0; k < no[2]; k++) row[j * no[2] + k] = sign * src[s + (ptrdiff_t)k * step[2]];
        }
    }
    return SDC_OK;
}

void sdc_train_augment_cell(int code, const size_t n[3], const uint32_t in[3], uint32_t out[3])
{
    const int *p;
    int flip[3], invert;
    decode(code, &p, flip, &invert);
    for (int a = 0; a < 3; a++)
        out[a] = flip[a] ? (uint32_t)(n[p[a]] - 2 - in[p[a]]) : in[p[a]];
}

void sdc__train_augment_cell_inverse(int code, const size_t n[3], const uint32_t out[3],
                                     uint32_t in[3])
{
    const int *p;
    int flip[3], invert;
    decode(code, &p, flip, &invert);
    /* forward: out[a] = flip[a] ? n[p[a]] - 2 - in[p[a]] : in[p[a]] */
    for (int a = 0; a < 3; a++)
        in[p[a]] = flip[a] ? (uint32_t)(n[p[a]] - 2 - out[a]) : out[a];
}

void sdc_train_augment_offset(int code, const float in[3], float out[3])
{
    const int *p;
    int flip[3], invert;
    decode(code, &p, flip, &invert);
    for (int a = 0; a < 3; a++) out[a] = flip[a] ? 1.0f - in[p[a]] : in[p[a]];
}

void sdc_train_add_noise(sdc_grid *g, double std, uint64_t key, int threads)
{
    if (!g || !g->values || !(std > 0)) return;
    size_t n = g->nx * g->ny * g->nz;
    float *v = g->values;
    const double two_pi = 6.283185307179586476925286766559;
    int nt = threads > 0 ? threads : 1;
    uint64_t k = sdc__splitmix64(key);
#pragma omp parallel for num_threads(nt) schedule(static)
    for (long long t = 0; t < (long long)n; t++) {
        uint64_t h1 = sdc__splitmix64(k ^ (2 * (uint64_t)t));
        uint64_t h2 = sdc__splitmix64(k ^ (2 * (uint64_t)t + 1));
        double u1 = ((double)(h1 >> 11) + 1.0) * (1.0 / 9007199254740992.0); /* (0, 1] */
        double u2 = (double)(h2 >> 11) * (1.0 / 9007199254740992.0);         /* [0, 1) */
        double z = sqrt(-2.0 * log(u1)) * cos(two_pi * u2);
        v[t] = (float)((double)v[t] + std * z);
    }
}

sdc_status sdc__train_crop(sdc_grid *out, const sdc_grid *in, const size_t lo[3],
                           const size_t hi[3])
{
    size_t n[3];
    for (int a = 0; a < 3; a++) n[a] = hi[a] - lo[a] + 1;
    sdc_grid_free(out);
    sdc_status st = sdc_grid_init(out, n[0], n[1], n[2]);
    if (st) return st;
    for (int a = 0; a < 3; a++) {
        out->spacing[a] = in->spacing[a];
        out->origin[a] = in->origin[a] + in->spacing[a] * (double)lo[a];
    }
    out->has_geometry = in->has_geometry;
    for (size_t i = 0; i < n[0]; i++)
        for (size_t j = 0; j < n[1]; j++)
            memcpy(out->values + (i * n[1] + j) * n[2],
                   in->values + sdc_grid_index(in, lo[0] + i, lo[1] + j, lo[2]),
                   n[2] * sizeof(float));
    return SDC_OK;
}

sdc_status sdc__train_grid_copy(sdc_grid *out, const sdc_grid *in)
{
    size_t lo[3] = { 0, 0, 0 }, hi[3] = { in->nx - 1, in->ny - 1, in->nz - 1 };
    sdc_status st = sdc__train_crop(out, in, lo, hi);
    if (!st) memcpy(out->origin, in->origin, sizeof out->origin);
    return st;
}
