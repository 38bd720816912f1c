/* The training loop's hashes (train/session.h): FNV-1a, the run-defining configuration,
 * grid file contents (a resume with a changed grid file is refused, naming it). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "train/session.h"
#include "core/endian.h"

uint64_t sdc__train_fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *c = p;
    for (size_t i = 0; i < n; i++) h = (h ^ c[i]) * 0x100000001b3ull;
    return h;
}

/* ---- a hash of the run-defining configuration -------------------------------------------- */

typedef struct hash_sink { uint64_t h; } hash_sink;
static sdc_status hash_write(void *ctx, const void *data, size_t n)
{
    hash_sink *h = ctx;
    h->h = sdc__train_fnv(h->h, data, n);
    return SDC_OK;
}

uint64_t sdc__train_run_hash(const sdc_train_config *cfg)
{
    sdc_train_config c = *cfg, d;
    sdc_train_config_default(&d);
    c.epochs = d.epochs;
    c.max_steps = d.max_steps;
    c.checkpoint_steps = d.checkpoint_steps;
    c.checkpoint_seconds = d.checkpoint_seconds;
    c.val_every = d.val_every;
    c.val_max = d.val_max;
    c.val_metric_shapes = d.val_metric_shapes;
    c.val_samples = d.val_samples;
    c.cache_mb = d.cache_mb;
    hash_sink h = { SDC__TRAIN_FNV_BASIS };
    sdc_sink s = { hash_write, &h };
    sdc_train_config_write_sink(&c, &s);
    return h.h;
}

/* The content of a grid file: its size and a 64-bit hash of all its bytes (4 lanes of 64-bit
 * multiply-rotate over little-endian words, the tail zero-padded, then the lanes and the size
 * mixed by splitmix64). Not cryptographic: it detects a file that was rewritten, not an
 * adversary. A file that cannot be read gets size UINT64_MAX and hash 0 (it is skipped later,
 * with a warning, when the loop reads it). SDC_ERR_NOMEM if the read buffer cannot be had (a
 * hash of 0 would then make the checkpoint differ), else SDC_OK. */
sdc_status sdc__train_file_hash(const char *path, uint64_t *size, uint64_t *hash)
{
    *size = UINT64_MAX;
    *hash = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return SDC_OK;
    enum { BUF = 1 << 16 };
    unsigned char *buf = malloc(BUF + 32);
    if (!buf) {
        fclose(f);
        return SDC_ERR_NOMEM;
    }
    const uint64_t P1 = 0x9e3779b185ebca87ull, P2 = 0xc2b2ae3d27d4eb4full;
    uint64_t h[4] = { P1, P2, ~P1, ~P2 }, total = 0;
    size_t got;
    int err = 0;
    while ((got = fread(buf, 1, BUF, f)) > 0) {
        total += got;
        size_t padded = (got + 31) & ~(size_t)31;
        memset(buf + got, 0, padded - got);
        for (size_t o = 0; o < padded; o += 32)
            for (int l = 0; l < 4; l++) {
                const unsigned char *q = buf + o + 8 * l;
                uint64_t x = h[l] ^ (sdc__le64(q) * P2);
                h[l] = ((x << 31) | (x >> 33)) * P1;
            }
        if (got < BUF) break;
    }
    if (ferror(f)) err = 1;
    fclose(f);
    free(buf);
    if (err) return SDC_OK;
    uint64_t r = sdc__splitmix64(total);
    for (int l = 0; l < 4; l++) r = sdc__splitmix64(r ^ h[l]);
    *size = total;
    *hash = r;
    return SDC_OK;
}
