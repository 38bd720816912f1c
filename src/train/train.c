/* The training loop: data, steps, validation, checkpoints, logs (sdc/train.h, docs/training.md). */
#include <errno.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include "sdc/train.h"
#include "sdc/nn.h"
#include "sdc/mesh.h"
#include "sdc/metrics.h"
#include "sdc/sdcmesh.h"
#include "sdc/ndc.h"
#include "core/diag.h"
#include "core/checksum.h"
#include "core/rng.h"
#include "train/train_internal.h"

#define CKPT_MAGIC "SDCTRAIN"
#define CKPT_VERSION 2u /* 2: + the grid files table; 1 is still read */
#define LOG_HEADER "step,epoch,lr,loss,loss_d,loss_n,cells,seconds\n"
#define VAL_COLUMNS \
    "epoch,step,loss,loss_d,loss_n,loss_dc,loss_d_dc,loss_n_dc,cd,nc,cd_dc,nc_dc,measured"
#define VAL_HEADER VAL_COLUMNS "\n"
#define VAL_HEADER_SUP VAL_COLUMNS ",loss_sup\n"
#define GT_HEADER "id,split,res,seconds,mesh_seconds,cells,targets\n"

/* One (shape, resolution) pair. */
typedef struct item {
    size_t shape;
    int res;
    const char *path;   /* owned by the manifest */
    sdc_grid grid;      /* cached grid (values NULL if not cached) */
    int bad;            /* the file failed to read once: skipped from then on */
    sdc__train_gt gt;   /* supervised: cached targets (gt.offsets NULL if not cached) */
    int gt_bad;         /* supervised: the targets could not be computed: skipped */
    uint64_t fsize;     /* the grid file's size and content hash at start (file_hash) */
    uint64_t fhash;
} item;

typedef struct series {
    double *x, *y[3];
    size_t n, cap;
} series;

typedef struct session {
    sdc_train_config cfg;
    int threads;
    const sdc_train_hooks *hooks;
    sdc_diag *diag;
    sdc_train_manifest man;
    item *train, *val;
    size_t ntrain, nval;
    size_t *order;
    long order_epoch;           /* the epoch `order` was drawn for (-1: none) */
    size_t cache_left;          /* bytes */
    sdc_nn_model model;
    sdc_nn_adam adam;
    int K;
    sdc__pcg32 rng;
    long long step;
    long epoch;
    size_t pos;
    double seconds_before, t0, t_ckpt;
    long long steps_this_run;
    uint64_t items_hash, run_hash;
    char *path_ckpt, *path_model, *path_log, *path_val, *path_png, *path_cfg, *path_gt;
    FILE *log, *valf, *gtf;
    series tr, va;              /* va.y[0] = val loss */
    /* CD/NC cache per metric shape: GT mesh and DC's numbers */
    size_t nmetric;
    size_t *metric_item;        /* index into val */
    sdc_mesh *gt;               /* GT mesh per metric shape (empty: none) */
    double *dc_cd, *dc_nc;
    int dc_done;
    double *dc_loss;            /* [nval][3]: the loss of DC's vertices per val item (NaN: none) */
    int dc_loss_done;
} session;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void emit(session *S, sdc_train_event *ev)
{
    if (S->hooks->event) S->hooks->event(S->hooks->ctx, ev);
}

static void warn(session *S, const char *fmt, ...) SDC__PRINTF(2, 3);
static void warn(session *S, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    sdc_train_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = SDC_TRAIN_EVENT_WARNING;
    ev.step = S->step;
    ev.epoch = S->epoch;
    ev.message = msg;
    emit(S, &ev);
}

static char *join(const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    char *s = malloc(a + b + 2);
    if (!s) return NULL;
    memcpy(s, dir, a);
    s[a] = '/';
    memcpy(s + a + 1, name, b + 1);
    return s;
}

static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *c = p;
    for (size_t i = 0; i < n; i++) h = (h ^ c[i]) * 0x100000001b3ull;
    return h;
}

/* ---- series ------------------------------------------------------------------------------ */

static int series_push(series *s, double x, double a, double b, double c)
{
    if (s->n == s->cap) {
        size_t nc = s->cap ? 2 * s->cap : 1024;
        double *p[4];
        p[0] = realloc(s->x, nc * sizeof(double));
        if (p[0]) s->x = p[0];
        for (int i = 0; i < 3; i++) {
            p[i + 1] = realloc(s->y[i], nc * sizeof(double));
            if (p[i + 1]) s->y[i] = p[i + 1];
        }
        if (!p[0] || !p[1] || !p[2] || !p[3]) return -1;
        s->cap = nc;
    }
    s->x[s->n] = x;
    s->y[0][s->n] = a;
    s->y[1][s->n] = b;
    s->y[2][s->n] = c;
    s->n++;
    return 0;
}

static void series_free(series *s)
{
    free(s->x);
    for (int i = 0; i < 3; i++) free(s->y[i]);
    memset(s, 0, sizeof *s);
}

/* ---- a hash of the run-defining configuration -------------------------------------------- */

typedef struct hash_sink { uint64_t h; } hash_sink;
static sdc_status hash_write(void *ctx, const void *data, size_t n)
{
    hash_sink *h = ctx;
    h->h = fnv(h->h, data, n);
    return SDC_OK;
}

/* The keys that may change on resume are reset to defaults before hashing. */
static uint64_t run_hash(const sdc_train_config *cfg)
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
    hash_sink h = { 0xcbf29ce484222325ull };
    sdc_sink s = { hash_write, &h };
    sdc_train_config_write_sink(&c, &s);
    return h.h;
}

/* ---- data -------------------------------------------------------------------------------- */

static int file_exists(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

/* The content of a grid file: its size and a 64-bit hash of all its bytes (4 lanes of 64-bit
 * multiply-rotate over little-endian words, the tail zero-padded, then the lanes and the size
 * mixed by splitmix64). Not cryptographic: it detects a file that was rewritten, not an
 * adversary. A file that cannot be read gets size UINT64_MAX and hash 0 (it is skipped later,
 * with a warning, when the loop reads it). SDC_ERR_NOMEM if the read buffer cannot be had (a
 * hash of 0 would then make the checkpoint differ), else SDC_OK. */
static sdc_status file_hash(const char *path, uint64_t *size, uint64_t *hash)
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
                uint64_t w = 0;
                for (int i = 0; i < 8; i++) w |= (uint64_t)q[i] << (8 * i);
                uint64_t x = h[l] ^ (w * P2);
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

/* The key of an item in the checkpoint's grid table: its split, id and resolution. */
static uint64_t item_key(const session *S, const item *it, int is_val)
{
    const char *id = S->man.shapes[it->shape].id;
    unsigned char sp = (unsigned char)is_val;
    uint64_t h = fnv(0xcbf29ce484222325ull, &sp, 1);
    h = fnv(h, id, strlen(id) + 1);
    return fnv(h, &it->res, sizeof(int));
}

static sdc_status build_items(session *S)
{
    const sdc_train_manifest *m = &S->man;
    int ridx[SDC_TRAIN_MAX_RES];
    for (int r = 0; r < S->cfg.nres; r++) {
        ridx[r] = -1;
        for (int q = 0; q < m->nres; q++)
            if (m->res[q] == S->cfg.res[r]) ridx[r] = q;
        if (ridx[r] < 0)
            warn(S, "the manifest has no grid_%d column: resolution %d is not used",
                 S->cfg.res[r], S->cfg.res[r]);
    }
    size_t cap = m->nshapes * (size_t)S->cfg.nres + 1;
    S->train = calloc(cap, sizeof(item));
    S->val = calloc(cap, sizeof(item));
    if (!S->train || !S->val) return sdc__fail(S->diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    size_t missing = 0, listed = 0, ntrain_shapes = 0, nval_shapes = 0, no_mesh = 0;
    const char *first_missing = NULL;
    for (size_t s = 0; s < m->nshapes; s++) {
        const sdc_train_shape *sh = &m->shapes[s];
        int is_train = sh->split == SDC_TRAIN_SPLIT_TRAIN, is_val = sh->split == SDC_TRAIN_SPLIT_VAL;
        if (!is_train && !is_val) continue;
        if (is_train && S->cfg.max_shapes && ntrain_shapes >= (size_t)S->cfg.max_shapes) continue;
        if (is_val && S->cfg.val_max && nval_shapes >= (size_t)S->cfg.val_max) continue;
        if (is_train && S->cfg.supervised && (!sh->mesh || !file_exists(sh->mesh))) {
            if (no_mesh++ < 5)
                warn(S, "%s: %s, needed for supervised training: shape skipped", sh->id,
                     sh->mesh ? "missing mesh file" : "no mesh in the manifest");
            continue;
        }
        int any = 0;
        for (int r = 0; r < S->cfg.nres; r++) {
            if (ridx[r] < 0 || !sh->grid[ridx[r]]) continue;
            listed++;
            if (!file_exists(sh->grid[ridx[r]])) {
                if (missing++ < 5) warn(S, "%s: missing grid file, skipped", sh->grid[ridx[r]]);
                if (!first_missing) first_missing = sh->grid[ridx[r]];
                continue;
            }
            item *it = is_train ? &S->train[S->ntrain++] : &S->val[S->nval++];
            it->shape = s;
            it->res = S->cfg.res[r];
            it->path = sh->grid[ridx[r]];
            any = 1;
        }
        if (any) {
            if (is_train) ntrain_shapes++;
            else nval_shapes++;
        }
    }
    if (missing)
        warn(S, "%zu of %zu listed grid files are missing (first: %s); training on the rest",
             missing, listed, first_missing);
    if (no_mesh)
        warn(S, "%zu training shapes have no usable mesh and are skipped (supervised mode)",
             no_mesh);
    if (S->ntrain == 0)
        return sdc__fail(S->diag, SDC_ERR_INVALID, 0, -1,
                         "no usable training grid in the manifest (split 'train', columns "
                         "grid_N for resolutions in the config, files present)");
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < S->ntrain; i++) {
        const char *id = m->shapes[S->train[i].shape].id;
        h = fnv(h, id, strlen(id) + 1);
        h = fnv(h, &S->train[i].res, sizeof(int));
    }
    S->items_hash = h;
    /* every grid file's content, once, for the checkpoint's table (a resume with a changed
     * grid is refused, naming it) */
    for (size_t i = 0; i < S->ntrain + S->nval; i++) {
        item *it = i < S->ntrain ? &S->train[i] : &S->val[i - S->ntrain];
        if (file_hash(it->path, &it->fsize, &it->fhash))
            return sdc__fail(S->diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    }
    S->order = malloc(S->ntrain * sizeof(size_t));
    if (!S->order) return sdc__fail(S->diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    S->cache_left = (size_t)S->cfg.cache_mb << 20;
    return SDC_OK;
}

/* The grid of an item: the cached one, or read into *tmp (then *tmp owns it). NULL if the
 * file cannot be read (a warning, once per item), or with *err = SDC_ERR_NOMEM (the run fails:
 * skipping the item would change the result) if memory ran out. */
static const sdc_grid *item_grid(session *S, item *it, sdc_grid *tmp, sdc_status *err)
{
    if (it->grid.values) return &it->grid;
    if (it->bad) return NULL;
    sdc_diag d;
    memset(&d, 0, sizeof d);
    sdc_status st = sdc_grid_read(tmp, it->path, &d);
    if (st == SDC_ERR_NOMEM) {
        *err = st;
        return NULL;
    }
    if (st) {
        it->bad = 1;
        warn(S, "%s: %s; skipped from now on", it->path, d.msg[0] ? d.msg : sdc_status_str(st));
        return NULL;
    }
    size_t bytes = tmp->nx * tmp->ny * tmp->nz * sizeof(float);
    if (bytes <= S->cache_left) {
        S->cache_left -= bytes;
        it->grid = *tmp;
        memset(tmp, 0, sizeof *tmp);
        return &it->grid;
    }
    return tmp;
}

/* Supervised mode: the targets of an item whose clean grid is g: the cached ones, or computed
 * into *tmp (then *tmp owns them). Every computation is timed, reported (a GT event) and
 * logged in gt_times.csv. NULL if the item has no mesh or the computation failed (a warning,
 * once per item), or with *err = SDC_ERR_NOMEM if memory ran out (as item_grid). */
static const sdc__train_gt *item_gt(session *S, item *it, int is_val, const sdc_grid *g,
                                    sdc__train_gt *tmp, sdc_status *err)
{
    if (it->gt.offsets) return &it->gt;
    if (it->gt_bad) return NULL;
    const sdc_train_shape *sh = &S->man.shapes[it->shape];
    if (!sh->mesh) {
        it->gt_bad = 1;
        return NULL;
    }
    sdc_diag d;
    memset(&d, 0, sizeof d);
    sdc_status st = sdc__train_gt_compute(tmp, g, sh->mesh, S->threads, &d);
    if (st == SDC_ERR_NOMEM) {
        *err = st;
        return NULL;
    }
    if (st) {
        it->gt_bad = 1;
        warn(S, "%s: ground-truth targets failed (%s); skipped from now on", sh->mesh,
             d.msg[0] ? d.msg : sdc_status_str(st));
        return NULL;
    }
    if (tmp->cells.ncells >= 16 && 2 * tmp->targets < tmp->cells.ncells)
        warn(S, "%s at %d^3: only %zu of %zu sign-change cells meet the mesh: are the grid and "
                "the mesh in the same frame (sdc sdf's normalisation)?",
             sh->id, it->res, tmp->targets, tmp->cells.ncells);
    sdc_train_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = SDC_TRAIN_EVENT_GT;
    ev.step = S->step;
    ev.epoch = S->epoch;
    ev.shape_id = sh->id;
    ev.res = it->res;
    ev.cells = tmp->cells.ncells;
    ev.gt_targets = tmp->targets;
    ev.gt_seconds = tmp->seconds;
    ev.gt_mesh_seconds = tmp->mesh_seconds;
    emit(S, &ev);
    if (S->gtf) {
        fprintf(S->gtf, "%s,%s,%d,%.6f,%.6f,%zu,%zu\n", sh->id, is_val ? "val" : "train",
                it->res, tmp->seconds, tmp->mesh_seconds, tmp->cells.ncells, tmp->targets);
        fflush(S->gtf);
    }
    size_t bytes = sdc__train_gt_bytes(tmp);
    if (bytes <= S->cache_left) {
        S->cache_left -= bytes;
        it->gt = *tmp;
        memset(tmp, 0, sizeof *tmp);
        return &it->gt;
    }
    return tmp;
}

/* The order of epoch e: a Fisher-Yates shuffle from PCG32 seeded by (seed, e). */
static void epoch_order(session *S, long e)
{
    sdc__pcg32 r;
    sdc__pcg32_seed(&r, sdc__splitmix64(S->cfg.seed ^ 0x5dc0e90c4ull), (uint64_t)e);
    for (size_t i = 0; i < S->ntrain; i++) S->order[i] = i;
    for (size_t i = S->ntrain; i > 1; i--) {
        uint64_t x = ((uint64_t)sdc__pcg32_next(&r) << 32) | sdc__pcg32_next(&r);
        size_t j = (size_t)(x % i);
        size_t t = S->order[i - 1];
        S->order[i - 1] = S->order[j];
        S->order[j] = t;
    }
}

static uint32_t rng_below(sdc__pcg32 *r, uint32_t n)
{
    return (uint32_t)(((uint64_t)sdc__pcg32_next(r) * n) >> 32);
}

/* ---- network evaluation on a dual ------------------------------------------------------- */

/* offsets [ncells][3] of the network on grid `in` at the dual's cells shifted by off (the
 * dual's grid sits at node off of `in`). With train, ws/plan stay alive for backward. */
static sdc_status net_forward(session *S, const sdc_grid *in, const sdc_dual *d,
                              const size_t off[3], int train, sdc_nn_plan *plan, sdc_nn_ws *ws,
                              float *offsets)
{
    uint32_t *cells = malloc(d->ncells * 3 * sizeof(uint32_t));
    if (!cells) return SDC_ERR_NOMEM;
    for (size_t c = 0; c < d->ncells; c++)
        for (int a = 0; a < 3; a++) cells[3 * c + a] = d->cells[3 * c + a] + (uint32_t)off[a];
    sdc_status st = sdc_nn_plan_build(plan, S->K, in->nx, in->ny, in->nz, cells, d->ncells,
                                      train, S->threads);
    free(cells);
    if (st) return st;
    if (plan->n[S->K] != d->ncells) return SDC_ERR_INVALID; /* our contract violated */
    st = sdc_nn_ws_init(ws, &S->model, plan, train);
    if (st) return st;
    return sdc_nn_forward(&S->model, plan, ws, in, sdc_nn_grid_scale(in), offsets, S->threads);
}

static void loss_options(const session *S, sdc_loss_options *o)
{
    memset(o, 0, sizeof *o);
    o->band = S->cfg.band;
    o->alpha_normal = S->cfg.alpha_normal;
    o->threads = S->threads;
}

static double mean_spacing(const sdc_grid *g)
{
    return (g->spacing[0] + g->spacing[1] + g->spacing[2]) / 3.0;
}

/* The step's noise std in cells, from bits of its noise key (no extra draws, so a run with
 * the default fixed level draws exactly what it always did): clean with probability
 * noise_clean (the low 24 bits), else noise_std, times u in [0,1) (the high 32 bits) when
 * noise_uniform. */
static double step_noise_std(const sdc_train_config *c, uint64_t key)
{
    if (c->noise_clean > 0.0 && (double)(key & 0xffffffu) * 0x1p-24 < c->noise_clean) return 0.0;
    if (c->noise_uniform) return c->noise_std * (double)(key >> 32) * 0x1p-32;
    return c->noise_std;
}

/* residual head: base offsets of the dual's cells on grid g, then offsets = the head of the
 * raw outputs x (in place); base is scratch [ncells*3] */
static sdc_status residual_head(const session *S, const sdc_grid *g, const sdc_dual *d,
                                float *x, float *base)
{
    sdc_status st = sdc_sdc_base_offsets(g, d, S->threads, base);
    if (st) return st;
    sdc_sdc_residual_forward(base, x, S->model.cfg.head_scale, d->ncells, x);
    return SDC_OK;
}

/* One training step on item `it`. *cells_out = active cells (0: nothing to learn, skipped). */
static sdc_status train_step(session *S, item *it, double lr, sdc_loss_terms *terms,
                             size_t *cells_out)
{
    memset(terms, 0, sizeof *terms);
    *cells_out = 0;
    /* the step's random draws, always the same number of them */
    uint32_t code = S->cfg.augment ? rng_below(&S->rng, SDC_TRAIN_SYMMETRIES) : 0;
    uint64_t noise_key = ((uint64_t)sdc__pcg32_next(&S->rng) << 32) | sdc__pcg32_next(&S->rng);
    uint32_t crop_u[3];
    for (int a = 0; a < 3; a++) crop_u[a] = sdc__pcg32_next(&S->rng);

    sdc_grid tmp = { 0 }, target = { 0 }, input = { 0 }, tc = { 0 }, ic = { 0 }, io = { 0 };
    sdc_dual d = { 0 };
    sdc_nn_plan plan = { 0 };
    sdc_nn_ws ws = { 0 };
    sdc__train_gt gtmp;
    memset(&gtmp, 0, sizeof gtmp);
    float *buf = NULL;
    uint8_t *tmask = NULL;
    double *gw = NULL; /* gate = 1: the network's weight per cell */
    uint32_t *sc = NULL;
    sdc_status st = SDC_OK;
    const sdc_grid *clean = item_grid(S, it, &tmp, &st);
    if (!clean) goto done;
    const sdc__train_gt *gt = NULL;
    if (S->cfg.supervised && !(gt = item_gt(S, it, 0, clean, &gtmp, &st))) goto done;
    const size_t clean_n[3] = { clean->nx, clean->ny, clean->nz };
    /* 1. augmentation: the target */
    st = sdc_train_augment(&target, clean, (int)code, S->threads);
    if (st) goto done;
    /* 2. noise on a copy: the input */
    st = sdc__train_grid_copy(&input, &target);
    if (st) goto done;
    sdc_train_add_noise(&input, step_noise_std(&S->cfg, noise_key) * mean_spacing(&input),
                        noise_key, S->threads);
    /* 3. crop */
    const sdc_grid *tg = &target, *ig = &input, *og = &input;
    size_t off[3] = { 0, 0, 0 }, clo[3] = { 0, 0, 0 };
    if (S->cfg.crop > 0 && it->res >= S->cfg.crop_min_res) {
        size_t nc = 0;
        st = sdc_nn_surface_cells(&input, &sc, &nc);
        if (st) goto done;
        if (nc == 0) goto done;
        size_t lo[3], hi[3], n[3] = { input.nx, input.ny, input.nz }, olo[3], ohi[3];
        for (int a = 0; a < 3; a++) lo[a] = (size_t)-1, hi[a] = 0;
        for (size_t c = 0; c < nc; c++)
            for (int a = 0; a < 3; a++) {
                if (sc[3 * c + a] < lo[a]) lo[a] = sc[3 * c + a];
                if (sc[3 * c + a] > hi[a]) hi[a] = sc[3 * c + a];
            }
        for (int a = 0; a < 3; a++) {
            size_t ext = hi[a] - lo[a] + 1, C = (size_t)S->cfg.crop;
            if (ext > C) {
                lo[a] += (size_t)(((uint64_t)crop_u[a] * (ext - C + 1)) >> 32);
                hi[a] = lo[a] + C - 1;
            }
            hi[a] += 1; /* cells lo..hi span nodes lo..hi+1 */
            olo[a] = lo[a] >= (size_t)S->K ? lo[a] - (size_t)S->K : 0;
            ohi[a] = hi[a] + (size_t)S->K <= n[a] - 1 ? hi[a] + (size_t)S->K : n[a] - 1;
            off[a] = lo[a] - olo[a];
            clo[a] = lo[a];
        }
        if ((st = sdc__train_crop(&tc, &target, lo, hi)) || (st = sdc__train_crop(&ic, &input, lo, hi)) ||
            (st = sdc__train_crop(&io, &input, olo, ohi)))
            goto done;
        tg = &tc;
        ig = &ic;
        og = &io;
    }
    /* 4. connectivity from the noisy signs */
    st = sdc_dual_build(ig, 0.0f, S->threads, &d);
    if (st) goto done;
    if (d.ncells == 0) goto done;
    /* 5. network: vertex = cell + offset */
    size_t n3 = d.ncells * 3;
    buf = malloc(4 * n3 * sizeof(float));
    tmask = malloc(d.ncells);
    if (!buf || !tmask) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    float *verts = buf, *grad = buf + n3, *toff = buf + 2 * n3, *rbase = buf + 3 * n3;
    st = net_forward(S, og, &d, off, 1, &plan, &ws, verts);
    if (st) goto done;
    const int residual = S->model.cfg.head == SDC_NN_HEAD_RESIDUAL;
    if (residual) {
        /* offsets = sigmoid(logit(clamped QEF point of the noisy input) + s x); kept in toff
         * for the backward pass */
        if ((st = residual_head(S, ig, &d, verts, rbase))) goto done;
        memcpy(toff, verts, n3 * sizeof(float));
    }
    if (S->cfg.gate) {
        /* 5'. the gate on the noisy input, as `sdc mesh` applies it; rbase is scratch */
        gw = malloc(d.ncells * sizeof(double));
        if (!gw) {
            st = SDC_ERR_NOMEM;
            goto done;
        }
        st = sdc_sdc_gate_weights(ig, &d, SDC_SDC_GATE_LO, SDC_SDC_GATE_HI,
                                  SDC_SDC_GATE_DEFECT_LO, SDC_SDC_GATE_DEFECT_HI, S->threads,
                                  gw, rbase);
        if (st) goto done;
        sdc_sdc_gate_apply(gw, rbase, d.ncells, verts);
    }
    if (S->cfg.supervised) {
        /* 6'. NDC: masked MSE of the raw offsets against the ground truth under the same
         * symmetry and crop; cells of the noisy connectivity without a clean target are out */
        size_t nt = sdc__train_gt_gather(gt, (int)code, clean_n, &d, clo, toff, tmask);
        if (nt == 0) goto done; /* nothing to learn: no Adam step */
        sdc_ndc_loss_terms lt;
        st = sdc_ndc_loss_forward(&lt, verts, toff, tmask, d.ncells, S->threads);
        if (st) goto done;
        memset(grad, 0, n3 * sizeof(float));
        sdc_ndc_loss_backward(grad, 1.0, verts, toff, tmask, d.ncells, lt.count, S->threads);
        terms->total = lt.loss;
        terms->dist = terms->normal = NAN;
        terms->band_nodes = lt.count;
    } else {
        for (size_t t = 0; t < n3; t++) verts[t] += (float)d.cells[t];
        /* 6. loss against the clean target, backward, Adam */
        sdc_loss_options lo_;
        loss_options(S, &lo_);
        st = S->hooks->loss(S->hooks->loss_ctx, ig, tg, &d, verts, &lo_, terms, grad);
        if (st) goto done;
        if (gw)
            for (size_t t = 0; t < n3; t++) grad[t] = (float)((double)grad[t] * gw[t / 3]);
        if (residual)
            sdc_sdc_residual_backward(toff, grad, S->model.cfg.head_scale, d.ncells, grad);
    }
    sdc_nn_model_zero_grad(&S->model);
    st = sdc_nn_backward(&S->model, &plan, &ws, og, sdc_nn_grid_scale(og), grad, NULL,
                         S->threads);
    if (st) goto done;
    st = sdc_nn_adam_step(&S->model, &S->adam, (float)lr);
    if (st) goto done;
    *cells_out = d.ncells;
done:
    free(gw);
    free(sc);
    free(buf);
    free(tmask);
    sdc__train_gt_free(&gtmp);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&plan);
    sdc_dual_free(&d);
    sdc_grid_free(&tc);
    sdc_grid_free(&ic);
    sdc_grid_free(&io);
    sdc_grid_free(&input);
    sdc_grid_free(&target);
    sdc_grid_free(&tmp);
    return st;
}

/* ---- validation -------------------------------------------------------------------------- */

/* Network vertices of a clean grid: *d and *verts (cell units; malloc'ed) are the caller's.
 * offsets (may be NULL) receives a malloc'ed copy of the raw offsets (verts - cells, exact). */
static sdc_status infer(session *S, const sdc_grid *g, sdc_dual *d, float **verts,
                        float **offsets)
{
    *verts = NULL;
    if (offsets) *offsets = NULL;
    sdc_status st = sdc_dual_build(g, 0.0f, S->threads, d);
    if (st || d->ncells == 0) return st;
    sdc_nn_plan plan = { 0 };
    sdc_nn_ws ws = { 0 };
    size_t off[3] = { 0, 0, 0 };
    float *v = malloc(d->ncells * 3 * sizeof(float));
    if (!v) return SDC_ERR_NOMEM;
    st = net_forward(S, g, d, off, 0, &plan, &ws, v);
    sdc_nn_ws_free(&ws);
    sdc_nn_plan_free(&plan);
    if (!st && S->model.cfg.head == SDC_NN_HEAD_RESIDUAL) {
        float *base = malloc(d->ncells * 3 * sizeof(float));
        st = base ? residual_head(S, g, d, v, base) : SDC_ERR_NOMEM;
        free(base);
    }
    if (!st && S->cfg.gate)
        st = sdc_sdc_smooth_blend(g, d, SDC_SDC_GATE_LO, SDC_SDC_GATE_HI, SDC_SDC_GATE_DEFECT_LO,
                                  SDC_SDC_GATE_DEFECT_HI, S->threads, v, NULL);
    if (!st && offsets) {
        *offsets = malloc(d->ncells * 3 * sizeof(float));
        if (!*offsets) st = SDC_ERR_NOMEM;
        else memcpy(*offsets, v, d->ncells * 3 * sizeof(float));
    }
    if (st) {
        free(v);
        return st;
    }
    for (size_t t = 0; t < d->ncells * 3; t++) v[t] += (float)d->cells[t];
    *verts = v;
    return SDC_OK;
}

static void eval_opts(const session *S, sdc_eval_options *o, int gt)
{
    memset(o, 0, sizeof *o);
    o->samples = (size_t)S->cfg.val_samples;
    o->seed = 12345;
    o->threads = S->threads;
    o->normalize = gt ? SDC_EVAL_NORMALIZE_GT_SDF : SDC_EVAL_NORMALIZE_NONE;
    o->skip = SDC_EVAL_SKIP_SI | SDC_EVAL_SKIP_GT_SI | SDC_EVAL_SKIP_IOU | SDC_EVAL_SKIP_LSDP;
}

/* Picks the metric shapes: the first val_metric_shapes val shapes, each at its highest
 * configured resolution; reads their GT meshes. */
static sdc_status metric_setup(session *S)
{
    size_t want = (size_t)S->cfg.val_metric_shapes;
    S->metric_item = calloc(want + 1, sizeof(size_t));
    S->gt = calloc(want + 1, sizeof(sdc_mesh));
    S->dc_cd = calloc(want + 1, sizeof(double));
    S->dc_nc = calloc(want + 1, sizeof(double));
    S->dc_loss = malloc((3 * S->nval + 1) * sizeof(double));
    if (!S->metric_item || !S->gt || !S->dc_cd || !S->dc_nc || !S->dc_loss) return SDC_ERR_NOMEM;
    for (size_t i = 0; i < S->nval && S->nmetric < want; i++) {
        size_t best = i;
        for (size_t j = i + 1; j < S->nval && S->val[j].shape == S->val[i].shape; j++)
            if (S->val[j].res > S->val[best].res) best = j;
        if (i > 0 && S->val[i - 1].shape == S->val[i].shape) continue;
        size_t k = S->nmetric++;
        S->metric_item[k] = best;
        const char *mp = S->man.shapes[S->val[best].shape].mesh;
        if (mp) {
            sdc_diag d;
            memset(&d, 0, sizeof d);
            sdc_status ms = file_exists(mp) ? sdc_mesh_read(&S->gt[k], mp, &d) : SDC_ERR_IO;
            if (ms == SDC_ERR_NOMEM) return ms; /* not "unreadable": the run fails */
            if (ms) {
                sdc_mesh_free(&S->gt[k]);
                memset(&S->gt[k], 0, sizeof S->gt[k]);
                warn(S, "%s: ground-truth mesh unreadable (%s)", mp, d.msg[0] ? d.msg : "missing");
            }
        }
    }
    /* One reference for all: the GT meshes when some shape has one (the others are left out),
     * else the DC mesh of each grid. */
    size_t with_gt = 0;
    for (size_t k = 0; k < S->nmetric; k++) with_gt += S->gt[k].nt > 0;
    if (with_gt && with_gt < S->nmetric) {
        size_t o = 0;
        for (size_t k = 0; k < S->nmetric; k++) {
            if (S->gt[k].nt == 0) {
                sdc_mesh_free(&S->gt[k]);
                continue;
            }
            S->metric_item[o] = S->metric_item[k];
            S->gt[o] = S->gt[k];
            if (o != k) memset(&S->gt[k], 0, sizeof S->gt[k]);
            o++;
        }
        S->nmetric = o;
    }
    return SDC_OK;
}

/* Supervised mode: the masked MSE of the raw offsets `off` of val item it (clean grid g, dual
 * d) against its targets; NaN when it has none. */
static sdc_status val_sup_loss(session *S, item *it, const sdc_grid *g, const sdc_dual *d,
                               const float *off, double *loss)
{
    *loss = NAN;
    sdc__train_gt tmp;
    memset(&tmp, 0, sizeof tmp);
    sdc_status st = SDC_OK;
    const sdc__train_gt *gt = item_gt(S, it, 1, g, &tmp, &st);
    if (!gt) return st;
    float *t = malloc((d->ncells * 3 + 1) * sizeof(float));
    uint8_t *mask = malloc(d->ncells + 1);
    if (!t || !mask) {
        st = SDC_ERR_NOMEM;
    } else {
        const size_t n[3] = { g->nx, g->ny, g->nz }, lo[3] = { 0, 0, 0 };
        if (sdc__train_gt_gather(gt, 0, n, d, lo, t, mask)) {
            sdc_ndc_loss_terms lt;
            st = sdc_ndc_loss_forward(&lt, off, t, mask, d->ncells, S->threads);
            if (!st) *loss = lt.loss;
        }
    }
    free(t);
    free(mask);
    sdc__train_gt_free(&tmp);
    return st;
}

static sdc_status validate(session *S, sdc_train_event *ev)
{
    double sum[3] = { 0, 0, 0 }, sdc[3] = { 0, 0, 0 }, sup = 0;
    size_t n = 0, ndc = 0, nsup = 0;
    sdc_status st = SDC_OK;
    sdc_loss_options lo;
    loss_options(S, &lo);
    for (size_t i = 0; i < S->nval; i++) {
        sdc_grid tmp = { 0 };
        const sdc_grid *g = item_grid(S, &S->val[i], &tmp, &st);
        if (st) return st;
        if (!g) continue;
        sdc_dual d = { 0 };
        float *v = NULL, *off = NULL;
        st = infer(S, g, &d, &v, S->cfg.supervised ? &off : NULL);
        if (!st && d.ncells && S->cfg.supervised) {
            double ls;
            st = val_sup_loss(S, &S->val[i], g, &d, off, &ls);
            if (!st && isfinite(ls)) {
                sup += ls;
                nsup++;
            }
        }
        free(off);
        if (!st && d.ncells) {
            sdc_loss_terms t;
            st = S->hooks->loss(S->hooks->loss_ctx, g, g, &d, v, &lo, &t, NULL);
            if (!st) {
                sum[0] += t.total;
                sum[1] += t.dist;
                sum[2] += t.normal;
                n++;
            }
            /* the same loss for DC's vertices (unclamped), once: the bar to beat */
            double *dl = S->dc_loss + 3 * i;
            if (!st && !S->dc_loss_done) {
                dl[0] = dl[1] = dl[2] = NAN;
                sdc_dc_options dco;
                memset(&dco, 0, sizeof dco);
                dco.threads = S->threads;
                if (sdc_dc_solve(g, &d, &dco, v, NULL) == SDC_OK) {
                    for (size_t c = 0; c < d.ncells; c++)
                        for (int a = 0; a < 3; a++)
                            v[3 * c + a] = (float)((v[3 * c + a] - g->origin[a]) / g->spacing[a]);
                    sdc_status ls = S->hooks->loss(S->hooks->loss_ctx, g, g, &d, v, &lo, &t, NULL);
                    if (ls == SDC_OK)
                        dl[0] = t.total, dl[1] = t.dist, dl[2] = t.normal;
                    else if (ls == SDC_ERR_NOMEM) /* not a NaN for the whole run: fail */
                        st = ls;
                }
            }
            if (!st && isfinite(dl[0])) {
                sdc[0] += dl[0];
                sdc[1] += dl[1];
                sdc[2] += dl[2];
                ndc++;
            }
        }
        free(v);
        sdc_dual_free(&d);
        sdc_grid_free(&tmp);
        if (st) return st;
    }
    S->dc_loss_done = 1;
    ev->val_items = n;
    ev->val_loss_sup = nsup ? sup / (double)nsup : NAN;
    ev->loss.total = n ? sum[0] / (double)n : NAN;
    ev->loss.dist = n ? sum[1] / (double)n : NAN;
    ev->loss.normal = n ? sum[2] / (double)n : NAN;
    ev->val_loss_dc.total = ndc ? sdc[0] / (double)ndc : NAN;
    ev->val_loss_dc.dist = ndc ? sdc[1] / (double)ndc : NAN;
    ev->val_loss_dc.normal = ndc ? sdc[2] / (double)ndc : NAN;
    /* CD / NC of a few shapes against their GT mesh (or DC's mesh when there is none) */
    double cd = 0, nc = 0, cdd = 0, ncd = 0;
    size_t m = 0, md = 0;
    for (size_t k = 0; k < S->nmetric; k++) {
        item *it = &S->val[S->metric_item[k]];
        sdc_grid tmp = { 0 };
        const sdc_grid *g = item_grid(S, it, &tmp, &st);
        if (st) return st;
        if (!g) continue;
        sdc_dual d = { 0 };
        float *v = NULL;
        sdc_mesh pred = { 0 }, dcm = { 0 };
        int have_gt = S->gt[k].nt > 0;
        sdc_eval_options eo;
        eval_opts(S, &eo, have_gt);
        sdc_eval_result r;
        sdc_sdc_options so;
        sdc_sdc_options_default(&so);
        so.threads = S->threads;
        if (!S->cfg.gate) so.gate_hi = 0.0; /* the network alone, as trained */
        st = sdc_dual_build(g, 0.0f, S->threads, &d);
        /* the mesh `sdc mesh --model` would give (the test-time eps margin included) */
        if (!st && d.nquads) st = sdc_sdc_extract(g, &S->model, &so, &pred, NULL);
        if (!st && d.nquads) {
            if (!have_gt || !S->dc_done) {
                sdc_dc_options dco;
                memset(&dco, 0, sizeof dco);
                dco.threads = S->threads;
                st = sdc_dc_extract(g, &dco, &dcm, NULL);
            }
            const sdc_mesh *ref = have_gt ? &S->gt[k] : &dcm;
            /* an unmeasurable mesh is left out of the means, but out of memory fails the
             * run (leaving it out would change val.csv) */
            sdc_status es = st ? st : sdc_eval(&pred, ref, &eo, &r, NULL);
            if (!st && es == SDC_OK) {
                cd += r.cd;
                nc += r.nc;
                m++;
            }
            if (es == SDC_ERR_NOMEM) st = es;
            if (!st && have_gt && !S->dc_done) {
                S->dc_cd[k] = NAN;
                S->dc_nc[k] = NAN;
                es = sdc_eval(&dcm, ref, &eo, &r, NULL);
                if (es == SDC_OK) {
                    S->dc_cd[k] = r.cd;
                    S->dc_nc[k] = r.nc;
                }
                if (es == SDC_ERR_NOMEM) st = es;
            }
            if (have_gt && isfinite(S->dc_cd[k])) {
                cdd += S->dc_cd[k];
                ncd += S->dc_nc[k];
                md++;
            }
        }
        sdc_mesh_free(&pred);
        sdc_mesh_free(&dcm);
        free(v);
        sdc_dual_free(&d);
        sdc_grid_free(&tmp);
        if (st) return st;
    }
    S->dc_done = 1;
    ev->val_measured = m;
    ev->val_cd = m ? cd / (double)m : NAN;
    ev->val_nc = m ? nc / (double)m : NAN;
    ev->val_cd_dc = md ? cdd / (double)md : NAN;
    ev->val_nc_dc = md ? ncd / (double)md : NAN;
    return SDC_OK;
}

/* ---- checkpoints ------------------------------------------------------------------------- */

static void put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) p[i] = (unsigned char)(v >> (8 * i));
}
static void put_u64(unsigned char *p, uint64_t v)
{
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(v >> (8 * i));
}
static uint32_t get_u32(const unsigned char *p)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++) v |= (uint32_t)p[i] << (8 * i);
    return v;
}
static uint64_t get_u64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int i = 0; i < 8; i++) v |= (uint64_t)p[i] << (8 * i);
    return v;
}

/* Fixed header: magic 8, version 4, flags 4, then 13 u64 fields, then the model length.
 * Version 2 adds, after the model, the grid table: u64 count, then per item (the training
 * items in order, then the val items) u64 key (item_key), u64 file size, u64 content hash. */
#define CKPT_FIELDS 13
#define CKPT_HEAD (8 + 4 + 4 + 8 * CKPT_FIELDS + 8)
#define CKPT_ENTRY 24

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

static sdc_status write_checkpoint(session *S)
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
    double secs = S->seconds_before + (now_s() - S->t0);
    uint64_t secs_bits;
    memcpy(&secs_bits, &secs, 8);
    uint64_t f[CKPT_FIELDS] = { (uint64_t)S->step, (uint64_t)S->epoch, (uint64_t)S->pos,
                                S->rng.state, S->rng.inc, secs_bits, (uint64_t)lb,
                                (uint64_t)vb, S->items_hash, (uint64_t)S->ntrain,
                                S->run_hash, S->cfg.seed, (uint64_t)S->tr.n };
    memcpy(b, CKPT_MAGIC, 8);
    put_u32(b + 8, CKPT_VERSION);
    put_u32(b + 12, 0);
    for (int i = 0; i < CKPT_FIELDS; i++) put_u64(b + 16 + 8 * i, f[i]);
    put_u64(b + 16 + 8 * CKPT_FIELDS, mb.size);
    memcpy(b + CKPT_HEAD, mb.data, mb.size);
    unsigned char *t = b + CKPT_HEAD + mb.size;
    put_u64(t, nent);
    for (size_t i = 0; i < nent; i++) {
        const item *it = i < S->ntrain ? &S->train[i] : &S->val[i - S->ntrain];
        unsigned char *e = t + 8 + CKPT_ENTRY * i;
        put_u64(e, item_key(S, it, i >= S->ntrain));
        put_u64(e + 8, it->fsize);
        put_u64(e + 16, it->fhash);
    }
    put_u32(t + tab, sdc__crc32(0, b, CKPT_HEAD + mb.size + tab));
    sdc_membuf_free(&mb);
    ckpt_emit ce = { b, total };
    st = sdc_write_atomic(S->path_ckpt, emit_bytes, &ce, S->diag);
    free(b);
    if (!st) st = sdc_write_atomic(S->path_model, emit_model, &S->model, S->diag);
    S->t_ckpt = now_s();
    if (!st) {
        sdc_train_event ev;
        memset(&ev, 0, sizeof ev);
        ev.kind = SDC_TRAIN_EVENT_CHECKPOINT;
        ev.step = S->step;
        ev.epoch = S->epoch;
        ev.seconds = secs;
        emit(S, &ev);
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
        uint64_t key = item_key(S, it, is_val);
        const unsigned char *e = NULL;
        if (!is_val) {
            if (i < m && get_u64(t + CKPT_ENTRY * i) == key) e = t + CKPT_ENTRY * i;
        } else {
            for (uint64_t j = S->ntrain; j < m && !e; j++)
                if (get_u64(t + CKPT_ENTRY * j) == key) e = t + CKPT_ENTRY * j;
            if (!e) continue;
        }
        const char *id = S->man.shapes[it->shape].id;
        if (!e)
            return sdc__fail(S->diag, SDC_ERR_INVALID, 0, -1,
                             "training item %zu (%s at %d^3) is not the checkpoint's: resume "
                             "needs the same manifest, files and max_shapes", i, id, it->res);
        uint64_t size = get_u64(e + 8), hash = get_u64(e + 16);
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
 * before any is used). step = epoch * items + position always holds: the loop advances step
 * and position together and the position returns to 0 when the epoch advances. */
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
    int overflow = items && ck->epoch > (smax - ck->position) / items;
    uint64_t want = overflow ? 0 : ck->epoch * items + ck->position;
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
    uint32_t version = get_u32(b + 8);
    if ((version != 1 && version != CKPT_VERSION) || get_u32(b + 12) != 0)
        return sdc__fail(diag, SDC_ERR_UNSUPPORTED, 0, 8, "checkpoint version %u", version);
    uint64_t mlen = get_u64(b + 16 + 8 * CKPT_FIELDS);
    size_t body = n - CKPT_HEAD - 4; /* the model, then (version 2) the grid table */
    int sized = mlen <= body;
    if (sized && version == 1) sized = mlen == body;
    if (sized && version >= 2) {
        size_t rest = body - (size_t)mlen;
        sized = rest >= 8 && (rest - 8) % CKPT_ENTRY == 0 &&
                get_u64(b + CKPT_HEAD + mlen) == (rest - 8) / CKPT_ENTRY;
    }
    if (!sized)
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)n,
                         "truncated or padded checkpoint");
    if (sdc__crc32(0, b, n - 4) != get_u32(b + n - 4))
        return sdc__fail(diag, SDC_ERR_FORMAT, 0, (long long)n - 4, "checkpoint CRC mismatch");
    uint64_t f[CKPT_FIELDS];
    for (int i = 0; i < CKPT_FIELDS; i++) f[i] = get_u64(b + 16 + 8 * i);
    ck->version = version;
    ck->step = f[0];
    ck->epoch = f[1];
    ck->position = f[2];
    ck->rng_state = f[3];
    ck->rng_inc = f[4];
    memcpy(&ck->seconds, &f[5], 8);
    ck->log_bytes = f[6];
    ck->val_bytes = f[7];
    ck->items_hash = f[8];
    ck->items = f[9];
    ck->run_hash = f[10];
    ck->seed = f[11];
    ck->plotted = f[12];
    ck->model = b + CKPT_HEAD;
    ck->model_size = (size_t)mlen;
    if (version >= 2) {
        ck->grid_table = b + CKPT_HEAD + mlen + 8;
        ck->grid_entries = (size_t)get_u64(b + CKPT_HEAD + mlen);
    }
    return SDC_OK;
}

static sdc_status read_checkpoint(session *S, uint64_t *log_bytes, uint64_t *val_bytes)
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
        warn(S, "%s: a version 1 checkpoint has no grid file hashes: changed grid files are not "
                "detected on this resume (the next checkpoint has them)", S->path_ckpt);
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

/* Truncates a log to `bytes` and opens it for appending. */
static sdc_status reopen_log(session *S, const char *path, uint64_t bytes, FILE **f)
{
    struct stat sb;
    if (stat(path, &sb) != 0 || (uint64_t)sb.st_size < bytes)
        return sdc__fail(S->diag, SDC_ERR_IO, 0, -1,
                         "%s is missing or shorter than the checkpoint recorded", path);
    if (truncate(path, (off_t)bytes) != 0)
        return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot truncate %s: %s", path,
                         strerror(errno));
    *f = fopen(path, "a");
    if (!*f) return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot open %s", path);
    return SDC_OK;
}

/* Rebuilds the plot series from the (truncated) logs. SDC_ERR_NOMEM if a series cannot grow
 * (its length goes into the checkpoint: a point dropped would change the run's bytes). */
static sdc_status reload_series(session *S)
{
    int err = 0;
    FILE *f = fopen(S->path_log, "r");
    char line[512];
    if (f) {
        while (fgets(line, sizeof line, f)) {
            long long step;
            long ep;
            double lr, l, ld, ln;
            if (sscanf(line, "%lld,%ld,%lf,%lf,%lf,%lf", &step, &ep, &lr, &l, &ld, &ln) == 6)
                err |= series_push(&S->tr, (double)step, l, ld, ln);
        }
        fclose(f);
    }
    f = fopen(S->path_val, "r");
    if (f) {
        while (fgets(line, sizeof line, f)) {
            long ep;
            long long step;
            double l, ld, ln;
            if (sscanf(line, "%ld,%lld,%lf,%lf,%lf", &ep, &step, &l, &ld, &ln) != 5) continue;
            if (S->cfg.supervised) {
                /* the last column, loss_sup */
                const char *c = strrchr(line, ',');
                if (!c || sscanf(c + 1, "%lf", &l) != 1) continue;
            }
            err |= series_push(&S->va, (double)step, l, ld, ln);
        }
        fclose(f);
    }
    return err ? SDC_ERR_NOMEM : SDC_OK;
}

static sdc_status write_plot(session *S)
{
    sdc_train_plot_series s[4];
    memset(s, 0, sizeof s);
    const char *labels[3] = { "L", "L_D", "L_N" };
    const unsigned char cols[4][3] = { { 31, 90, 180 }, { 230, 130, 20 }, { 40, 160, 60 },
                                       { 210, 30, 30 } };
    for (int i = 0; i < 3; i++) {
        s[i].x = S->tr.x;
        s[i].y = S->tr.y[i];
        s[i].n = S->tr.n;
        memcpy(s[i].rgb, cols[i], 3);
        s[i].label = labels[i];
    }
    s[3].x = S->va.x;
    s[3].y = S->va.y[0];
    s[3].n = S->va.n;
    memcpy(s[3].rgb, cols[3], 3);
    s[3].label = "val L";
    s[3].points = 1;
    return sdc_train_plot_png(S->path_png, s, 4, 800, 480, S->diag);
}

typedef struct cfg_emit { const sdc_train_config *c; } cfg_emit;
static sdc_status emit_cfg(sdc_sink *sink, const void *ctx)
{
    return sdc_train_config_write_sink(((const cfg_emit *)ctx)->c, sink);
}

/* ---- the loop ---------------------------------------------------------------------------- */

static void session_free(session *S)
{
    if (S->log) fclose(S->log);
    if (S->valf) fclose(S->valf);
    if (S->gtf) fclose(S->gtf);
    for (size_t i = 0; i < S->ntrain; i++) {
        sdc_grid_free(&S->train[i].grid);
        sdc__train_gt_free(&S->train[i].gt);
    }
    for (size_t i = 0; i < S->nval; i++) {
        sdc_grid_free(&S->val[i].grid);
        sdc__train_gt_free(&S->val[i].gt);
    }
    free(S->train);
    free(S->val);
    free(S->order);
    if (S->gt)
        for (size_t k = 0; k < S->nmetric; k++) sdc_mesh_free(&S->gt[k]);
    free(S->gt);
    free(S->metric_item);
    free(S->dc_cd);
    free(S->dc_nc);
    free(S->dc_loss);
    sdc_nn_model_free(&S->model);
    sdc_train_manifest_free(&S->man);
    series_free(&S->tr);
    series_free(&S->va);
    free(S->path_ckpt);
    free(S->path_model);
    free(S->path_log);
    free(S->path_val);
    free(S->path_png);
    free(S->path_cfg);
    free(S->path_gt);
}

sdc_status sdc_train_run(const char *manifest_path, const char *dir,
                         const sdc_train_config *cfg, int resume, int threads,
                         const sdc_train_hooks *hooks, sdc_train_result *result,
                         sdc_diag *diag)
{
    if (!manifest_path || !dir || !cfg || !hooks || !hooks->loss)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument (a loss hook is required)");
    sdc_status st = sdc_train_config_check(cfg, diag);
    if (st) return st;
    session *S = calloc(1, sizeof *S);
    if (!S) return sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
    S->cfg = *cfg;
    S->threads = threads > 0 ? threads : 1;
    S->hooks = hooks;
    S->diag = diag;
    S->t0 = now_s();
    S->t_ckpt = S->t0;
    S->order_epoch = -1;
    S->run_hash = run_hash(cfg);
    if (result) memset(result, 0, sizeof *result);
    S->path_ckpt = join(dir, "checkpoint.sdct");
    S->path_model = join(dir, "model.sdcnn");
    S->path_log = join(dir, "log.csv");
    S->path_val = join(dir, "val.csv");
    S->path_png = join(dir, "loss.png");
    S->path_cfg = join(dir, "config.txt");
    S->path_gt = join(dir, "gt_times.csv");
    if (!S->path_ckpt || !S->path_model || !S->path_log || !S->path_val || !S->path_png ||
        !S->path_cfg || !S->path_gt) {
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
        goto fail;
    }
    st = sdc_train_manifest_read(&S->man, manifest_path, diag);
    if (st) goto fail;
    st = build_items(S);
    if (st) goto fail;
    if ((st = metric_setup(S))) {
        sdc__fail(diag, st, 0, -1, "out of memory");
        goto fail;
    }
    sdc_nn_config nc;
    const sdc_nn_head head = cfg->supervised ? SDC_NN_HEAD_LINEAR
                             : cfg->residual ? SDC_NN_HEAD_RESIDUAL : SDC_NN_HEAD_SIGMOID;
    sdc_nn_config_ndc(&nc, cfg->width, head);
    nc.head_scale = (float)cfg->head_scale;
    S->K = sdc_nn_config_conv3_count(&nc);
    sdc_nn_adam_default(&S->adam);
    uint64_t log_bytes = 0, val_bytes = 0;
    if (resume) {
        st = read_checkpoint(S, &log_bytes, &val_bytes);
        if (st) goto fail;
        if (S->model.cfg.channels[1] != cfg->width || S->model.cfg.head != head) {
            st = sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "checkpoint width or head differs");
            goto fail;
        }
        if ((st = reopen_log(S, S->path_log, log_bytes, &S->log)) ||
            (st = reopen_log(S, S->path_val, val_bytes, &S->valf)))
            goto fail;
        if ((st = reload_series(S))) {
            sdc__fail(diag, st, 0, -1, "out of memory");
            goto fail;
        }
    } else {
        if ((st = sdc_nn_model_init(&S->model, &nc)) || (st = sdc_nn_model_alloc_train(&S->model))) {
            sdc__fail(diag, st, 0, -1, "cannot allocate the model");
            goto fail;
        }
        sdc_nn_model_init_params(&S->model, cfg->seed);
        if (hooks->init) {
            /* fine-tuning: the given weights, same architecture */
            const sdc_nn_model *im = hooks->init;
            int same = im->params && im->nparams == S->model.nparams &&
                       im->cfg.nlayers == nc.nlayers && im->cfg.head == nc.head &&
                       im->cfg.head_scale == nc.head_scale;
            for (int i = 0; same && i <= nc.nlayers; i++)
                same = im->cfg.channels[i] == nc.channels[i];
            if (!same) {
                st = sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                               "the initial model's network differs from the configuration's "
                               "(width %d, %s head, head_scale %g)", cfg->width,
                               head == SDC_NN_HEAD_RESIDUAL ? "residual" : "sigmoid",
                               cfg->head_scale);
                goto fail;
            }
            memcpy(S->model.params, im->params, S->model.nparams * sizeof(float));
        } else if (cfg->residual) {
            /* the residual head starts at the classical vertex: x = 0 gives the base */
            int L = nc.nlayers;
            size_t a = S->model.w_off[L - 1], b = S->model.b_off[L - 1] + (size_t)nc.channels[L];
            memset(S->model.params + a, 0, (b - a) * sizeof(float));
        }
        sdc__pcg32_seed(&S->rng, sdc__splitmix64(cfg->seed ^ 0x57e9ull), 0x5dc7);
        S->log = fopen(S->path_log, "w");
        S->valf = fopen(S->path_val, "w");
        if (!S->log || !S->valf || fputs(LOG_HEADER, S->log) < 0 ||
            fputs(cfg->supervised ? VAL_HEADER_SUP : VAL_HEADER, S->valf) < 0) {
            st = sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot create the logs in '%s': %s", dir,
                           strerror(errno));
            goto fail;
        }
    }
    if (cfg->supervised) {
        /* the timing log: new with a new run, appended to on resume */
        S->gtf = fopen(S->path_gt, resume ? "a" : "w");
        if (!S->gtf || (!resume && fputs(GT_HEADER, S->gtf) < 0)) {
            st = sdc__fail(diag, SDC_ERR_IO, 0, -1, "cannot create %s: %s", S->path_gt,
                           strerror(errno));
            goto fail;
        }
    }
    cfg_emit ce = { cfg };
    if ((st = sdc_write_atomic(S->path_cfg, emit_cfg, &ce, diag))) goto fail;
    if (!resume && (st = write_checkpoint(S))) goto fail;
    if (result) result->resumed = resume ? 1 : 0;

    long long total = (long long)cfg->epochs * (long long)S->ntrain;
    if (cfg->max_steps && cfg->max_steps < total) total = cfg->max_steps;
    sdc_train_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = SDC_TRAIN_EVENT_START;
    ev.items = S->ntrain;
    ev.val_items = S->nval;
    ev.steps_total = total;
    ev.step = S->step;
    ev.epoch = S->epoch;
    emit(S, &ev);

    int finished = 0;
    for (;;) {
        if (S->epoch >= cfg->epochs || (cfg->max_steps && S->step >= cfg->max_steps)) {
            finished = 1;
            break;
        }
        if (S->pos == S->ntrain) {
            /* end of the epoch: validation, plot, then the next epoch */
            if (cfg->val_every && (S->epoch + 1) % cfg->val_every == 0 && S->nval) {
                memset(&ev, 0, sizeof ev);
                st = validate(S, &ev);
                if (st) {
                    sdc__fail(diag, st, 0, -1, "validation failed: %s", sdc_status_str(st));
                    goto fail;
                }
                ev.kind = SDC_TRAIN_EVENT_VALIDATION;
                ev.step = S->step;
                ev.epoch = S->epoch;
                ev.seconds = S->seconds_before + (now_s() - S->t0);
                fprintf(S->valf, "%ld,%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%zu",
                        S->epoch, S->step, ev.loss.total, ev.loss.dist, ev.loss.normal,
                        ev.val_loss_dc.total, ev.val_loss_dc.dist, ev.val_loss_dc.normal,
                        ev.val_cd, ev.val_nc, ev.val_cd_dc, ev.val_nc_dc, ev.val_measured);
                if (cfg->supervised) fprintf(S->valf, ",%.9g", ev.val_loss_sup);
                fputc('\n', S->valf);
                /* the plot's val points: the loss being trained */
                if (series_push(&S->va, (double)S->step,
                                cfg->supervised ? ev.val_loss_sup : ev.loss.total, ev.loss.dist,
                                ev.loss.normal)) {
                    st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
                    goto fail;
                }
                emit(S, &ev);
            }
            S->epoch++;
            S->pos = 0;
            if ((st = write_plot(S))) goto fail;
            if ((st = write_checkpoint(S))) goto fail;
            continue;
        }
        int stop = hooks->stop ? hooks->stop(hooks->ctx, S->step) : SDC_TRAIN_CONTINUE;
        if (stop == SDC_TRAIN_ABORT) goto aborted;
        if (stop == SDC_TRAIN_STOP) break;
        if (S->order_epoch != S->epoch) {
            epoch_order(S, S->epoch);
            S->order_epoch = S->epoch;
        }
        item *it = &S->train[S->order[S->pos]];
        double lr = cfg->lr_cosine
                        ? sdc_nn_lr_cosine(cfg->lr, cfg->lr_min, S->step, cfg->max_steps)
                        : sdc_nn_lr_step((float)cfg->lr, S->epoch, cfg->lr_every, (float)cfg->lr_factor);
        sdc_loss_terms terms;
        size_t cells = 0;
        st = train_step(S, it, lr, &terms, &cells);
        if (st) {
            sdc__fail(diag, st, 0, -1, "step %lld (%s at %d^3): %s", S->step,
                      S->man.shapes[it->shape].id, it->res, sdc_status_str(st));
            goto fail;
        }
        S->step++;
        S->pos++;
        S->steps_this_run++;
        double secs = S->seconds_before + (now_s() - S->t0);
        fprintf(S->log, "%lld,%ld,%.9g,%.9g,%.9g,%.9g,%zu,%.3f\n", S->step, S->epoch, lr,
                terms.total, terms.dist, terms.normal, cells, secs);
        if (cells && series_push(&S->tr, (double)S->step, terms.total, terms.dist, terms.normal)) {
            st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory");
            goto fail;
        }
        memset(&ev, 0, sizeof ev);
        ev.kind = SDC_TRAIN_EVENT_STEP;
        ev.step = S->step;
        ev.steps_total = total;
        ev.epoch = S->epoch;
        ev.items = S->ntrain;
        ev.lr = lr;
        ev.loss = terms;
        ev.cells = cells;
        ev.seconds = secs;
        ev.steps_per_s = (double)S->steps_this_run / fmax(now_s() - S->t0, 1e-9);
        emit(S, &ev);
        if ((cfg->checkpoint_steps && S->step % cfg->checkpoint_steps == 0) ||
            (cfg->checkpoint_seconds > 0 && now_s() - S->t_ckpt >= cfg->checkpoint_seconds))
            if ((st = write_checkpoint(S))) goto fail;
    }
    if ((st = write_plot(S)) || (st = write_checkpoint(S))) goto fail;
    if (result) {
        result->steps = S->step;
        result->epochs_done = S->epoch;
        result->finished = finished;
    }
    session_free(S);
    free(S);
    return SDC_OK;
aborted:
    if (result) {
        result->steps = S->step;
        result->epochs_done = S->epoch;
    }
    session_free(S);
    free(S);
    return SDC_OK;
fail:
    session_free(S);
    free(S);
    return st;
}
