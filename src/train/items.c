/* The training items (train/session.h): the (shape, resolution) pairs of the manifest, their
 * caches (grids, supervised targets, within cache_mb) and the order of each epoch. */
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include "train/session.h"

int sdc__train_file_exists(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

/* The key of an item in the checkpoint's grid table: its split, id and resolution. */
uint64_t sdc__train_item_key(const session *S, const item *it, int is_val)
{
    const char *id = S->man.shapes[it->shape].id;
    unsigned char sp = (unsigned char)is_val;
    uint64_t h = sdc__train_fnv(SDC__TRAIN_FNV_BASIS, &sp, 1);
    h = sdc__train_fnv(h, id, strlen(id) + 1);
    return sdc__train_fnv(h, &it->res, sizeof(int));
}

sdc_status sdc__train_build_items(session *S)
{
    const sdc_train_manifest *m = &S->man;
    int ridx[SDC_TRAIN_MAX_RES];
    for (int r = 0; r < S->cfg.nres; r++) {
        ridx[r] = -1;
        for (int q = 0; q < m->nres; q++)
            if (m->res[q] == S->cfg.res[r]) ridx[r] = q;
        if (ridx[r] < 0)
            sdc__train_warn(S, "the manifest has no grid_%d column: resolution %d is not used",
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
        if (is_train && S->cfg.supervised && (!sh->mesh || !sdc__train_file_exists(sh->mesh))) {
            if (no_mesh++ < 5)
                sdc__train_warn(S, "%s: %s, needed for supervised training: shape skipped", sh->id,
                                sh->mesh ? "missing mesh file" : "no mesh in the manifest");
            continue;
        }
        int any = 0;
        for (int r = 0; r < S->cfg.nres; r++) {
            if (ridx[r] < 0 || !sh->grid[ridx[r]]) continue;
            listed++;
            if (!sdc__train_file_exists(sh->grid[ridx[r]])) {
                if (missing++ < 5)
                    sdc__train_warn(S, "%s: missing grid file, skipped", sh->grid[ridx[r]]);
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
        sdc__train_warn(S, "%zu of %zu listed grid files are missing (first: %s); training on "
                           "the rest", missing, listed, first_missing);
    if (no_mesh)
        sdc__train_warn(S, "%zu training shapes have no usable mesh and are skipped "
                           "(supervised mode)", no_mesh);
    if (S->ntrain == 0)
        return sdc__fail(S->diag, SDC_ERR_INVALID, 0, -1,
                         "no usable training grid in the manifest (split 'train', columns "
                         "grid_N for resolutions in the config, files present)");
    uint64_t h = SDC__TRAIN_FNV_BASIS;
    for (size_t i = 0; i < S->ntrain; i++) {
        const char *id = m->shapes[S->train[i].shape].id;
        h = sdc__train_fnv(h, id, strlen(id) + 1);
        h = sdc__train_fnv(h, &S->train[i].res, sizeof(int));
    }
    S->items_hash = h;
    /* every grid file's content, once, for the checkpoint's table (a resume with a changed
     * grid is refused, naming it) */
    for (size_t i = 0; i < S->ntrain + S->nval; i++) {
        item *it = i < S->ntrain ? &S->train[i] : &S->val[i - S->ntrain];
        if (sdc__train_file_hash(it->path, &it->fsize, &it->fhash))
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
const sdc_grid *sdc__train_item_grid(session *S, item *it, sdc_grid *tmp, sdc_status *err)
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
        sdc__train_warn(S, "%s: %s; skipped from now on", it->path,
                        d.msg[0] ? d.msg : sdc_status_str(st));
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
const sdc__train_gt *sdc__train_item_gt(session *S, item *it, int is_val, const sdc_grid *g,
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
        sdc__train_warn(S, "%s: ground-truth targets failed (%s); skipped from now on", sh->mesh,
                        d.msg[0] ? d.msg : sdc_status_str(st));
        return NULL;
    }
    if (tmp->cells.ncells >= 16 && 2 * tmp->targets < tmp->cells.ncells)
        sdc__train_warn(S, "%s at %d^3: only %zu of %zu sign-change cells meet the mesh: are the "
                           "grid and the mesh in the same frame (sdc sdf's normalisation)?",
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
    sdc__train_emit(S, &ev);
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
void sdc__train_epoch_order(session *S, long e)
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
