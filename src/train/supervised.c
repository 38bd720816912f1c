/* Supervised (NDC) mode of the training loop: ground-truth targets of a training item from its
 * mesh, and their lookup under the step's symmetry and crop (docs/ndc.md, docs/training.md). */
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "sdc/ndc.h"
#include "sdc/sdf.h"
#include "sdc/mesh.h"
#include "sdc/geom.h"
#include "core/diag.h"
#include "train/train_internal.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void sdc__train_gt_free(sdc__train_gt *gt)
{
    if (!gt) return;
    sdc_dual_free(&gt->cells);
    free(gt->offsets);
    free(gt->mask);
    memset(gt, 0, sizeof *gt);
}

size_t sdc__train_gt_bytes(const sdc__train_gt *gt)
{
    return gt->cells.ncells * (3 * sizeof(uint32_t) + 3 * sizeof(float) + 1);
}

sdc_status sdc__train_gt_compute(sdc__train_gt *gt, const sdc_grid *g, const char *mesh_path,
                                 int threads, sdc_diag *diag)
{
    memset(gt, 0, sizeof *gt);
    double t0 = now_s();
    sdc_mesh m;
    memset(&m, 0, sizeof m);
    sdc_bvh bvh;
    memset(&bvh, 0, sizeof bvh);
    sdc_status st = sdc_mesh_read(&m, mesh_path, diag);
    if (st) goto fail;
    /* the frame of the dataset's grids: `sdc sdf`'s normalisation (docs/sdf.md) */
    sdc_sdf_transform xf;
    if ((st = sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, diag))) goto fail;
    if ((st = sdc_bvh_build_mesh(&bvh, &m, xf.scale, xf.translate, NULL, diag))) goto fail;
    sdc_mesh_free(&m);
    gt->mesh_seconds = now_s() - t0;
    if ((st = sdc_dual_build(g, 0.0f, threads, &gt->cells))) {
        sdc__fail(diag, st, 0, -1, "dual connectivity: %s", sdc_status_str(st));
        goto fail;
    }
    /* keep the cells only */
    free(gt->cells.quads);
    gt->cells.quads = NULL;
    gt->cells.nquads = 0;
    size_t n = gt->cells.ncells;
    gt->offsets = malloc((3 * n + 1) * sizeof(float));
    gt->mask = malloc(n + 1);
    if (!gt->offsets || !gt->mask) {
        st = sdc__fail(diag, SDC_ERR_NOMEM, 0, -1, "out of memory (%zu cells)", n);
        goto fail;
    }
    sdc_ndc_options o = { 0, threads };
    sdc_ndc_stats ns;
    if ((st = sdc_ndc_targets(g, &gt->cells, &bvh, &o, gt->offsets, gt->mask, &ns))) {
        sdc__fail(diag, st, 0, -1, "ground-truth targets: %s", sdc_status_str(st));
        goto fail;
    }
    sdc_bvh_free(&bvh);
    gt->targets = ns.targets;
    gt->seconds = now_s() - t0;
    return SDC_OK;
fail:
    sdc_mesh_free(&m);
    sdc_bvh_free(&bvh);
    sdc__train_gt_free(gt);
    return st;
}

size_t sdc__train_gt_gather(const sdc__train_gt *gt, int code, const size_t n[3],
                            const sdc_dual *d, const size_t lo[3], float *target, uint8_t *mask)
{
    size_t count = 0;
    for (size_t c = 0; c < d->ncells; c++) {
        uint32_t aug[3], orig[3];
        for (int a = 0; a < 3; a++) aug[a] = d->cells[3 * c + a] + (uint32_t)lo[a];
        sdc__train_augment_cell_inverse(code, n, aug, orig);
        long long k = sdc_dual_find_cell(&gt->cells, orig[0], orig[1], orig[2]);
        if (k < 0 || !gt->mask[k]) {
            mask[c] = 0;
            target[3 * c] = target[3 * c + 1] = target[3 * c + 2] = 0.5f;
            continue;
        }
        /* vertices move with the grid: the same permutation and flips; an inversion of the
         * values does not move the surface */
        sdc_train_augment_offset(code, gt->offsets + 3 * (size_t)k, target + 3 * c);
        mask[c] = 1;
        count++;
    }
    return count;
}
