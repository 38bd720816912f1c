/* Training checkpoints (train/session.h; the layout is in docs/training.md): the format,
 * writing one, and resuming from one (parse, then the checks against the run). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "train/session.h"
#include "core/checksum.h"
#include "core/endian.h"

#define CKPT_MAGIC "SDCTRAIN"
#define CKPT_VERSION 2u /* 2: + the grid files table; 1 is still read */

/* The fixed header, in file order, every field little-endian: magic "SDCTRAIN" (8 bytes),
 * version u32, flags u32 (0), then the thirteen u64 fields from step to plotted, then the
 * model's length u64; CKPT_HEAD bytes in all. The model file (with its optimiser state)
 * follows, then (version 2) the grid table: u64 count, then per item (the training items in
 * order, then the val items) u64 key (sdc__train_item_key), u64 file size, u64 content hash;
 * last the CRC-32 of everything before it (u32). */
typedef struct sdc__ckpt_header {
    uint32_t version, flags;
    uint64_t step;               /* steps done in all */
    uint64_t epoch;              /* current epoch, 0-based */
    uint64_t position;           /* items done in this epoch's order */
    uint64_t rng_state, rng_inc; /* the step RNG (PCG32) */
    uint64_t seconds_bits;       /* training seconds so far: the double's bits */
    uint64_t log_bytes, val_bytes; /* lengths of log.csv and val.csv */
    uint64_t items_hash, items;  /* hash and count of the training items */
    uint64_t run_hash, seed;     /* hash of the run-defining configuration; its seed */
    uint64_t plotted;            /* training steps in the loss plot */
    uint64_t model_size;         /* bytes of the model that follows */
} sdc__ckpt_header;

#define CKPT_HEAD (8 + 4 + 4 + 8 * 13 + 8)
#define CKPT_ENTRY 24

static void header_put(unsigned char *b, const sdc__ckpt_header *h)
{
    const uint64_t f[14] = { h->step, h->epoch, h->position, h->rng_state, h->rng_inc,
                             h->seconds_bits, h->log_bytes, h->val_bytes, h->items_hash,
                             h->items, h->run_hash, h->seed, h->plotted, h->model_size };
    memcpy(b, CKPT_MAGIC, 8);
    sdc__put_le32(b + 8, h->version);
    sdc__put_le32(b + 12, h->flags);
    for (int i = 0; i < 14; i++) sdc__put_le64(b + 16 + 8 * i, f[i]);
}

/* b: at least CKPT_HEAD bytes (the magic is not checked here). */
static void header_get(sdc__ckpt_header *h, const unsigned char *b)
{
    uint64_t f[14];
    for (int i = 0; i < 14; i++) f[i] = sdc__le64(b + 16 + 8 * i);
    h->version = sdc__le32(b + 8);
    h->flags = sdc__le32(b + 12);
    h->step = f[0];
    h->epoch = f[1];
    h->position = f[2];
    h->rng_state = f[3];
    h->rng_inc = f[4];
    h->seconds_bits = f[5];
    h->log_bytes = f[6];
    h->val_bytes = f[7];
    h->items_hash = f[8];
    h->items = f[9];
    h->run_hash = f[10];
    h->seed = f[11];
    h->plotted = f[12];
    h->model_size = f[13];
}

typedef struct ckpt_emit {
    const unsigned char *data;
    size_t n;
} ckpt_emit;
static sdc_status emit_bytes(sdc_sink *sink, const void *ctx)
{
    const ckpt_emit *c = ctx;
    return sink->write(sink->ctx, c->data, c->n);
}

static sdc_status emit_model(sdc_sink *sink, const void *ctx)
{
    return sdc_nn_model_write_sink((const sdc_nn_model *)ctx, 0, sink);
}

sdc_status sdc__train_checkpoint_write(session *S)
{
    if (fflush(S->log) || fflush(S->valf))
        return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot write the logs in the run folder");
    long lb = ftell(S->log), vb = ftell(S->valf);
    if (lb < 0 || vb < 0) return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot tell log size");
    sdc_membuf mb = { 0 };
    sdc_sink ms = sdc_membuf_sink(&mb);
    sdc_status st = sdc_nn_model_write_sink(&S->model, 1, &ms);
    if (st) {
        sdc_membuf_free(&mb);
        return sdc__fail(S->diag, st, 0, -1, "cannot serialise the model");
    }
    size_t nent = S->ntrain + S->nval, tab = 8 + CKPT_ENTRY * nent;
    size_t total = CKPT_HEAD + mb.size + tab + 4;
    unsigned char *b = malloc(total);
    if (!b) {
        sdc_membuf_free(&mb);
        return sdc__fail(S->diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    }
    double secs = S->seconds_before + (sdc__train_now() - S->t0);
    sdc__ckpt_header h;
    memset(&h, 0, sizeof h);
    h.version = CKPT_VERSION;
    h.step = (uint64_t)S->step;
    h.epoch = (uint64_t)S->epoch;
    h.position = (uint64_t)S->pos;
    h.rng_state = S->rng.state;
    h.rng_inc = S->rng.inc;
    memcpy(&h.seconds_bits, &secs, 8);
    h.log_bytes = (uint64_t)lb;
    h.val_bytes = (uint64_t)vb;
    h.items_hash = S->items_hash;
    h.items = (uint64_t)S->ntrain;
    h.run_hash = S->run_hash;
    h.seed = S->cfg.seed;
    h.plotted = (uint64_t)S->tr.n;
    h.model_size = mb.size;
    header_put(b, &h);
    memcpy(b + CKPT_HEAD, mb.data, mb.size);
    unsigned char *t = b + CKPT_HEAD + mb.size;
    sdc__put_le64(t, nent);
    for (size_t i = 0; i < nent; i++) {
        const item *it = i < S->ntrain ? &S->train[i] : &S->val[i - S->ntrain];
        unsigned char *e = t + 8 + CKPT_ENTRY * i;
        sdc__put_le64(e, sdc__train_item_key(S, it, i >= S->ntrain));
        sdc__put_le64(e + 8, it->fsize);
        sdc__put_le64(e + 16, it->fhash);
    }
    sdc__put_le32(t + tab, sdc__crc32(0, b, CKPT_HEAD + mb.size + tab));
    sdc_membuf_free(&mb);
    ckpt_emit ce = { b, total };
    st = sdc_write_atomic(S->path_ckpt, emit_bytes, &ce, S->diag);
    free(b);
    if (!st) st = sdc_write_atomic(S->path_model, emit_model, &S->model, S->diag);
    S->t_ckpt = sdc__train_now();
    if (!st) {
        sdc_train_event ev;
        memset(&ev, 0, sizeof ev);
        ev.kind = SDC_TRAIN_EVENT_CHECKPOINT;
        ev.step = S->step;
        ev.epoch = S->epoch;
        ev.seconds = secs;
        sdc__train_emit(S, &ev);
    }
    return st;
}

/* Checks the grid files against the checkpoint's table (t: its m entries): every training
 * item at its index, every val item found by key (a val item the checkpoint did not have,
 * e.g. a larger val_max, is not checked). */
static sdc_status check_grid_table(session *S, const unsigned char *t, uint64_t m)
{
    for (size_t i = 0; i < S->ntrain + S->nval; i++) {
        int is_val = i >= S->ntrain;
        const item *it = is_val ? &S->val[i - S->ntrain] : &S->train[i];
        uint64_t key = sdc__train_item_key(S, it, is_val);
        const unsigned char *e = NULL;
        if (!is_val) {
            if (i < m && sdc__le64(t + CKPT_ENTRY * i) == key) e = t + CKPT_ENTRY * i;
        } else {
            for (uint64_t j = S->ntrain; j < m && !e; j++)
                if (sdc__le64(t + CKPT_ENTRY * j) == key) e = t + CKPT_ENTRY * j;
            if (!e) continue;
        }
        const char *id = S->man.shapes[it->shape].id;
        if (!e)
            return sdc__fail(S->diag, SDC_ERR_INVALID, 0, -1,
                             "training item %zu (%s at %d^3) is not the checkpoint's: resume "
                             "needs the same manifest, files and max_shapes", i, id, it->res);
        uint64_t size = sdc__le64(e + 8), hash = sdc__le64(e + 16);
        if (size != it->fsize || hash != it->fhash) {
            char what[96];
            if (size != it->fsize)
                snprintf(what, sizeof what, "%llu bytes then, %llu now",
                         (unsigned long long)size, (unsigned long long)it->fsize);
            else
                snprintf(what, sizeof what, "same size, different content");
            return sdc__fail(S->diag, SDC_ERR_INVALID, 0, -1,
                             "%s grid %s (%s at %d^3) changed since the checkpoint (%s): resume "
                             "needs the same grid files", is_val ? "validation" : "training",
                             it->path, id, it->res, what);
        }
    }
    return SDC_OK;
}

/* A checkpoint field out of range: a clear message even when the CRC is valid. */
static sdc_status bad_field(session *S, const char *name, uint64_t v, const char *why)
{
    return sdc__fail(S->diag, SDC_ERR_FORMAT, 0, -1,
                     "%s: checkpoint field %s = %llu (as signed: %lld) is out of range: %s",
                     S->path_ckpt, name, (unsigned long long)v, (long long)v, why);
}

/* The range checks of the header fields (after the CRC, the items and configuration checks,
 * before any is used). step = epoch * ceil(items / B) + ceil(position / B) always holds (B the
 * batch, 1 by default: step = epoch * items + position): the loop advances the step by one and
 * the position by a batch, and the position returns to 0 when the epoch advances. */
static sdc_status check_fields(session *S, const sdc_train_checkpoint *ck)
{
    char why[160];
    const uint64_t smax = (uint64_t)INT64_MAX, items = (uint64_t)S->ntrain;
    if (ck->epoch > (uint64_t)S->cfg.epochs) {
        snprintf(why, sizeof why, "the epoch must be 0..%ld (epochs)%s", S->cfg.epochs,
                 ck->epoch <= smax ? "; raise --epochs to continue past the checkpoint" : "");
        return bad_field(S, "epoch", ck->epoch, why);
    }
    if (ck->position > items) {
        snprintf(why, sizeof why, "the position in the epoch must be 0..%llu (items per epoch)",
                 (unsigned long long)items);
        return bad_field(S, "position", ck->position, why);
    }
    if (ck->step > smax) return bad_field(S, "step", ck->step, "negative or beyond 2^63-1");
    /* with batches of B items: ceil(items / B) steps an epoch, the position a multiple of B
     * (or the epoch's end) */
    const uint64_t B = S->cfg.batch > 1 ? (uint64_t)S->cfg.batch : 1, spe = (items + B - 1) / B;
    if (ck->position % B && ck->position != items) {
        snprintf(why, sizeof why, "the position must be a multiple of the batch (%llu)",
                 (unsigned long long)B);
        return bad_field(S, "position", ck->position, why);
    }
    uint64_t pstep = (ck->position + B - 1) / B;
    int overflow = spe && ck->epoch > (smax - pstep) / spe;
    uint64_t want = overflow ? 0 : ck->epoch * spe + pstep;
    if (overflow || ck->step != want) {
        snprintf(why, sizeof why, "epoch %llu x %llu items + position %llu gives step %llu",
                 (unsigned long long)ck->epoch, (unsigned long long)items,
                 (unsigned long long)ck->position, (unsigned long long)want);
        return bad_field(S, "step", ck->step, why);
    }
    if (!(ck->rng_inc & 1))
        return bad_field(S, "rng increment", ck->rng_inc, "a PCG32 increment is odd");
    if (!isfinite(ck->seconds) || ck->seconds < 0) {
        uint64_t bits;
        memcpy(&bits, &ck->seconds, 8);
        snprintf(why, sizeof why, "%g s is not a finite non-negative time", ck->seconds);
        return bad_field(S, "seconds", bits, why);
    }
    if (ck->log_bytes > smax)
        return bad_field(S, "log.csv length", ck->log_bytes, "beyond 2^63-1");
    if (ck->val_bytes > smax)
        return bad_field(S, "val.csv length", ck->val_bytes, "beyond 2^63-1");
    if (ck->plotted > ck->step)
        return bad_field(S, "plotted steps", ck->plotted, "more than the steps done");
    return SDC_OK;
}

sdc_status sdc_train_checkpoint_parse(sdc_train_checkpoint *ck, const void *data, size_t size,
                                      sdc_diag *diag)
{
    if (!ck) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    memset(ck, 0, sizeof *ck);
    if (!data && size) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    const unsigned char *b = data;
    size_t n = size;
    if (n < CKPT_HEAD + 4 || memcmp(b, CKPT_MAGIC, 8) != 0)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, 0, "not an sdc training checkpoint");
    sdc__ckpt_header h;
    header_get(&h, b);
    const uint32_t version = h.version;
    if ((version != 1 && version != CKPT_VERSION) || h.flags != 0)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "checkpoint version %u", version);
    uint64_t mlen = h.model_size;
    size_t body = n - CKPT_HEAD - 4; /* the model, then (version 2) the grid table */
    int sized = mlen <= body;
    if (sized && version == 1) sized = mlen == body;
    if (sized && version >= 2) {
        size_t rest = body - (size_t)mlen;
        sized = rest >= 8 && (rest - 8) % CKPT_ENTRY == 0 &&
                sdc__le64(b + CKPT_HEAD + mlen) == (rest - 8) / CKPT_ENTRY;
    }
    if (!sized)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)n,
                         "truncated or padded checkpoint");
    if (sdc__crc32(0, b, n - 4) != sdc__le32(b + n - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)n - 4, "checkpoint CRC mismatch");
    ck->version = version;
    ck->step = h.step;
    ck->epoch = h.epoch;
    ck->position = h.position;
    ck->rng_state = h.rng_state;
    ck->rng_inc = h.rng_inc;
    memcpy(&ck->seconds, &h.seconds_bits, 8);
    ck->log_bytes = h.log_bytes;
    ck->val_bytes = h.val_bytes;
    ck->items_hash = h.items_hash;
    ck->items = h.items;
    ck->run_hash = h.run_hash;
    ck->seed = h.seed;
    ck->plotted = h.plotted;
    ck->model = b + CKPT_HEAD;
    ck->model_size = (size_t)mlen;
    if (version >= 2) {
        ck->grid_table = b + CKPT_HEAD + mlen + 8;
        ck->grid_entries = (size_t)sdc__le64(b + CKPT_HEAD + mlen);
    }
    return SDC_OK;
}

sdc_status sdc__train_checkpoint_read(session *S, uint64_t *log_bytes, uint64_t *val_bytes)
{
    unsigned char *b = NULL;
    size_t n = 0;
    sdc_status st = sdc_read_file(S->path_ckpt, (size_t)1 << 31, &b, &n, S->diag);
    if (st) return st;
    sdc_train_checkpoint ck;
    sdc_diag d = { { 0 }, 0, -1 };
    st = sdc_train_checkpoint_parse(&ck, b, n, &d);
    if (st) {
        sdc__fail(S->diag, st, d.line, d.offset, "%s: %s", S->path_ckpt, d.msg);
        goto out;
    }
    if (ck.items_hash != S->items_hash || ck.items != (uint64_t)S->ntrain) {
        st = sdc__fail(S->diag, SDC_ERR_INVALID, 0, -1,
                       "the training set differs from the checkpoint's (%llu items then, %zu "
                       "now): resume needs the same manifest, files and max_shapes",
                       (unsigned long long)ck.items, S->ntrain);
        goto out;
    }
    if (ck.run_hash != S->run_hash || ck.seed != S->cfg.seed) {
        st = sdc__fail(S->diag, SDC_ERR_INVALID, 0, -1,
                       "the configuration differs from the checkpoint's run (only epochs, "
                       "max_steps, checkpoint_*, val_* and cache_mb may change on resume)");
        goto out;
    }
    if ((st = check_fields(S, &ck))) goto out;
    if (ck.version >= 2) {
        if ((st = check_grid_table(S, ck.grid_table, ck.grid_entries))) goto out;
    } else {
        sdc__train_warn(S, "%s: a version 1 checkpoint has no grid file hashes: changed grid "
                           "files are not detected on this resume (the next checkpoint has them)",
                        S->path_ckpt);
    }
    sdc_nn_model_free(&S->model);
    st = sdc_nn_model_read_mem(&S->model, ck.model, ck.model_size, S->diag);
    if (st) goto out;
    if (!S->model.m) {
        st = sdc__fail(S->diag, SDC_ERR_FORMAT, 0, -1, "checkpoint model lacks Adam state");
        goto out;
    }
    S->step = (long long)ck.step;
    S->epoch = (long)ck.epoch;
    S->pos = (size_t)ck.position;
    S->rng.state = ck.rng_state;
    S->rng.inc = ck.rng_inc;
    S->seconds_before = ck.seconds;
    *log_bytes = ck.log_bytes;
    *val_bytes = ck.val_bytes;
    st = SDC_OK;
out:
    free(b);
    return st;
}
