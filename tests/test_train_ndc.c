/* Supervised (NDC) training: the targets follow the 96 symmetries exactly as the grid does, and
 * the loop in supervised mode on a tiny dataset of meshes and their `sdc sdf`-normalised grids:
 * byte-identical models for 1 and 2 threads and after a stop or a simulated kill and resume,
 * a falling supervised loss, the linear head, the timing log, shapes without a mesh skipped. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include "sdc/sdc.h"
#include "sdc/ndc.h"
#include "train/train_internal.h"
#include "support/check.h"
#include "support/fixtures.h"

static char g_dir[256];

/* ---- helpers ---------------------------------------------------------------------------- */

static void path_in(char *out, size_t n, const char *run, const char *name)
{
    snprintf(out, n, "%s/%s/%s", g_dir, run, name);
}

/* The grid `sdc sdf MESH --res res` writes: the normalised mesh on [-0.5, 0.5]^3. */
static void normalised_grid(const sdc_mesh *m, size_t res, sdc_grid *g, sdc_sdf_transform *xf)
{
    CHECK(sdc_sdf_normalize(m, SDC_SDF_DEFAULT_MARGIN, xf, NULL) == SDC_OK);
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, res) == SDC_OK);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    CHECK(sdc_sdf_from_mesh(m, xf, &dom, &o, g, NULL, NULL) == SDC_OK);
}

/* The tiny dataset: 3 train shapes with meshes, 1 without (skipped), 1 val shape. */
static void make_dataset(void)
{
    char p[512];
    const char *names[4] = { "ball", "brick", "pebble", "bead" };
    for (int i = 0; i < 4; i++) {
        sdc_mesh m;
        if (i == 1) {
            const double lo[3] = { -1.3, -0.4, -0.75 }, hi[3] = { 1.1, 0.55, 0.6 };
            fixture_box_mesh(&m, lo, hi);
        } else {
            double c[3] = { 0.3 * i, -0.1, 0.2 };
            fixture_icosphere_mesh(&m, i == 3 ? 1 : 2, 1.0 + 0.5 * i, c);
        }
        sdc_grid g = { 0 };
        sdc_sdf_transform xf;
        normalised_grid(&m, 16, &g, &xf);
        snprintf(p, sizeof p, "%s/%s.npy", g_dir, names[i]);
        CHECK(sdc_grid_write_npy(&g, p, NULL) == SDC_OK);
        snprintf(p, sizeof p, "%s/%s.off", g_dir, names[i]);
        CHECK(sdc_mesh_write(&m, p, NULL) == SDC_OK);
        sdc_grid_free(&g);
        sdc_mesh_free(&m);
    }
    snprintf(p, sizeof p, "%s/m.tsv", g_dir);
    FILE *f = fopen(p, "w");
    CHECK(f != NULL);
    if (!f) return;
    fprintf(f, "id\tsplit\tgrid_16\tmesh\n"
               "ball\ttrain\tball.npy\tball.off\n"
               "brick\ttrain\tbrick.npy\tbrick.off\n"
               "loose\ttrain\tball.npy\t\n"
               "pebble\ttrain\tpebble.npy\tpebble.off\n"
               "bead\tval\tbead.npy\tbead.off\n");
    fclose(f);
}

typedef struct run_ctx {
    long long stop_at, abort_at; /* -1: never */
    int warnings, gt_events;
    long long last_ckpt_step;
    double gt_seconds;
} run_ctx;

static void on_event(void *vctx, const sdc_train_event *ev)
{
    run_ctx *c = vctx;
    if (ev->kind == SDC_TRAIN_EVENT_WARNING) c->warnings++;
    if (ev->kind == SDC_TRAIN_EVENT_CHECKPOINT) c->last_ckpt_step = ev->step;
    if (ev->kind == SDC_TRAIN_EVENT_GT) {
        c->gt_events++;
        c->gt_seconds += ev->gt_seconds;
        CHECK(ev->shape_id && ev->res == 16 && ev->gt_targets > 0 && ev->gt_targets <= ev->cells &&
              ev->gt_seconds >= ev->gt_mesh_seconds && ev->gt_mesh_seconds >= 0);
    }
}

static int on_stop(void *vctx, long long step)
{
    run_ctx *c = vctx;
    if (c->abort_at >= 0 && step >= c->abort_at) return SDC_TRAIN_ABORT;
    if (c->stop_at >= 0 && step >= c->stop_at) return SDC_TRAIN_STOP;
    return SDC_TRAIN_CONTINUE;
}

static sdc_status real_loss(void *ctx, const sdc_grid *input, const sdc_grid *target,
                            const sdc_dual *d, const float *verts, const sdc_loss_options *opt,
                            sdc_loss_terms *out, float *grad)
{
    (void)ctx;
    return sdc_loss_eval(input, target, d, verts, opt, out, grad);
}

static void sup_config(sdc_train_config *cfg)
{
    sdc_train_config_default(cfg);
    cfg->supervised = 1;
    cfg->width = 8;
    cfg->nres = 1;
    cfg->res[0] = 16;
    cfg->res[1] = 0;
    cfg->epochs = 2; /* 3 items per epoch */
    cfg->lr = 1e-2;
    cfg->val_every = 1;
    cfg->val_metric_shapes = 1;
    cfg->val_samples = 500;
    cfg->checkpoint_steps = 0;
    cfg->checkpoint_seconds = 0;
    cfg->seed = 11;
}

static sdc_status run(const char *name, const sdc_train_config *cfg, int resume, int threads,
                      run_ctx *rc, sdc_train_result *res)
{
    char dir[512], man[512];
    snprintf(dir, sizeof dir, "%s/%s", g_dir, name);
    snprintf(man, sizeof man, "%s/m.tsv", g_dir);
    mkdir(dir, 0777);
    run_ctx local = { -1, -1, 0, 0, -1, 0 };
    if (!rc) rc = &local;
    sdc_train_hooks h = { real_loss, NULL, on_event, on_stop, rc, NULL, 0, 0, NULL, NULL };
    sdc_diag d;
    memset(&d, 0, sizeof d);
    sdc_status st = sdc_train_run(man, dir, cfg, resume, threads, &h, res, &d);
    if (st) fprintf(stderr, "  (train %s: %s)\n", name, d.msg);
    return st;
}

static int count_lines(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    int n = 0, c;
    while ((c = fgetc(f)) != EOF) n += c == '\n';
    fclose(f);
    return n;
}

/* ---- targets under the symmetries ------------------------------------------------------- */

/* For every symmetry: the targets computed directly on the augmented grid against the mesh
 * moved by the same symmetry (x'_a = +-x_{P[a]}, exact in floating point) equal the clean
 * targets gathered through the inverse cell map and the offset map. */
static void test_targets_follow_symmetries(void)
{
    static const int perm[6][3] = { { 0, 1, 2 }, { 0, 2, 1 }, { 1, 0, 2 },
                                    { 1, 2, 0 }, { 2, 0, 1 }, { 2, 1, 0 } };
    char p[512];
    snprintf(p, sizeof p, "%s/brick.off", g_dir);
    sdc_mesh m = { 0 };
    CHECK(sdc_mesh_read(&m, p, NULL) == SDC_OK);
    sdc_grid g = { 0 };
    sdc_sdf_transform xf;
    normalised_grid(&m, 16, &g, &xf);
    sdc__train_gt gt;
    CHECK(sdc__train_gt_compute(&gt, &g, p, 1, NULL) == SDC_OK);
    CHECK(gt.cells.ncells > 100 && gt.targets == gt.cells.ncells && gt.seconds > 0);
    double *v = malloc(m.nv * 3 * sizeof(double)), *w = malloc(m.nv * 3 * sizeof(double));
    for (size_t i = 0; i < 3 * m.nv; i++)
        v[i] = xf.scale * (double)m.verts[i] + xf.translate[i % 3];
    const size_t n[3] = { g.nx, g.ny, g.nz }, lo[3] = { 0, 0, 0 };
    int bad_mask = 0;
    double worst = 0;
    for (int code = 0; code < SDC_TRAIN_SYMMETRIES; code++) {
        const int *P = perm[code % 6];
        int flips = (code / 6) % 8;
        for (size_t i = 0; i < m.nv; i++)
            for (int a = 0; a < 3; a++) {
                double x = v[3 * i + P[a]];
                w[3 * i + a] = ((flips >> a) & 1) ? -x : x;
            }
        sdc_bvh bvh;
        CHECK(sdc_bvh_build(&bvh, w, m.nv, m.tris, m.nt, NULL, NULL) == SDC_OK);
        sdc_grid a = { 0 };
        CHECK(sdc_train_augment(&a, &g, code, 1) == SDC_OK);
        sdc_dual d;
        CHECK(sdc_dual_build(&a, 0.0f, 1, &d) == SDC_OK);
        float *direct = malloc(d.ncells * 3 * sizeof(float)), *mapped = malloc(d.ncells * 3 * sizeof(float));
        uint8_t *md = malloc(d.ncells), *mm = malloc(d.ncells);
        CHECK(sdc_ndc_targets(&a, &d, &bvh, NULL, direct, md, NULL) == SDC_OK);
        size_t cnt = sdc__train_gt_gather(&gt, code, n, &d, lo, mapped, mm);
        CHECK(cnt == gt.targets);
        for (size_t c = 0; c < d.ncells; c++) {
            bad_mask += md[c] != mm[c];
            for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(direct[3 * c + k] - mapped[3 * c + k]));
        }
        free(direct), free(mapped), free(md), free(mm);
        sdc_dual_free(&d);
        sdc_grid_free(&a);
        sdc_bvh_free(&bvh);
    }
    CHECK(bad_mask == 0);
    CHECKF(worst < 1e-5, "worst target difference %.3g cells", worst);
    /* the inverse cell map inverts the forward one */
    int inv_ok = 1;
    for (int code = 0; code < SDC_TRAIN_SYMMETRIES; code++) {
        const size_t dims[3] = { 5, 7, 9 };
        uint32_t c[3] = { 3, 1, 6 }, o[3], back[3];
        sdc_train_augment_cell(code, dims, c, o);
        sdc__train_augment_cell_inverse(code, dims, o, back);
        inv_ok &= back[0] == c[0] && back[1] == c[1] && back[2] == c[2];
    }
    CHECK(inv_ok);
    free(v);
    free(w);
    sdc__train_gt_free(&gt);
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
}

/* ---- the loop --------------------------------------------------------------------------- */

static void test_supervised_run(void)
{
    sdc_train_config cfg;
    sup_config(&cfg);
    sdc_train_result r;
    run_ctx rc = { -1, -1, 0, 0, -1, 0 };
    CHECK(run("a", &cfg, 0, 1, &rc, &r) == SDC_OK);
    CHECK(r.finished && r.steps == 6);
    CHECK(rc.warnings >= 1);   /* "loose" has no mesh */
    CHECK(rc.gt_events == 4);  /* 3 train + 1 val item, each once (cached) */
    fprintf(stderr, "  ground truth: %.4f s per (shape, 16^3) on average\n", rc.gt_seconds / 4);
    CHECK(run("b", &cfg, 0, 2, NULL, &r) == SDC_OK);
    char pa[512], pb[512];
    path_in(pa, sizeof pa, "a", "model.sdcnn");
    path_in(pb, sizeof pb, "b", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    /* the model has the linear head */
    sdc_nn_model mdl;
    CHECK(sdc_nn_model_read(&mdl, pa, NULL) == SDC_OK && mdl.cfg.head == SDC_NN_HEAD_LINEAR);
    sdc_nn_model_free(&mdl);
    /* the timing log: header + one row per computation; val.csv ends with a finite loss_sup */
    path_in(pa, sizeof pa, "a", "gt_times.csv");
    CHECK(count_lines(pa) == 5);
    path_in(pa, sizeof pa, "a", "val.csv");
    FILE *f = fopen(pa, "r");
    char line[1024];
    int rows = 0, finite = 1, header_ok = 0;
    if (f) {
        while (fgets(line, sizeof line, f)) {
            if (rows++ == 0) {
                header_ok = strstr(line, ",loss_sup\n") != NULL;
                continue;
            }
            const char *c = strrchr(line, ',');
            double x = c ? atof(c + 1) : NAN;
            finite &= isfinite(x) && x > 0;
        }
        fclose(f);
    }
    CHECK(rows == 3 && finite && header_ok);
    /* a cache too small for anything: targets recomputed every step, same bytes */
    sdc_train_config small = cfg;
    small.cache_mb = 0;
    run_ctx rs = { -1, -1, 0, 0, -1, 0 };
    CHECK(run("c", &small, 0, 1, &rs, &r) == SDC_OK);
    CHECK(rs.gt_events == 6 + 2);
    path_in(pa, sizeof pa, "a", "model.sdcnn");
    path_in(pb, sizeof pb, "c", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
}

static void test_supervised_resume(void)
{
    sdc_train_config cfg;
    sup_config(&cfg);
    sdc_train_result r;
    /* stop at step 2, resume with 2 threads */
    run_ctx rc = { 2, -1, 0, 0, -1, 0 };
    CHECK(run("s", &cfg, 0, 1, &rc, &r) == SDC_OK && !r.finished && r.steps == 2);
    CHECK(run("s", &cfg, 1, 2, NULL, &r) == SDC_OK && r.finished && r.steps == 6);
    char pa[512], pb[512];
    path_in(pa, sizeof pa, "a", "model.sdcnn");
    path_in(pb, sizeof pb, "s", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    /* a kill after step 5 with checkpoints every 4 steps */
    cfg.checkpoint_steps = 4;
    run_ctx rk = { -1, 5, 0, 0, -1, 0 };
    CHECK(run("k", &cfg, 0, 1, &rk, &r) == SDC_OK && !r.finished && rk.last_ckpt_step == 4);
    CHECK(run("k", &cfg, 1, 1, NULL, &r) == SDC_OK && r.finished && r.steps == 6);
    path_in(pb, sizeof pb, "k", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    path_in(pb, sizeof pb, "k", "log.csv");
    CHECK(count_lines(pb) == 7);
    path_in(pb, sizeof pb, "k", "val.csv");
    CHECK(count_lines(pb) == 3);
    /* supervised is run-defining: resuming it as an SDC run is refused */
    cfg.supervised = 0;
    CHECK(run("k", &cfg, 1, 1, NULL, &r) == SDC_ERR_INVALID);
}

/* The supervised loss falls: the mean of the last epoch's steps is well below the first's. */
static void test_supervised_loss_falls(void)
{
    sdc_train_config cfg;
    sup_config(&cfg);
    cfg.epochs = 10;
    cfg.val_every = 0;
    sdc_train_result r;
    CHECK(run("f", &cfg, 0, 2, NULL, &r) == SDC_OK && r.steps == 30);
    char p[512];
    path_in(p, sizeof p, "f", "log.csv");
    FILE *f = fopen(p, "r");
    char line[512];
    double first = 0, last = 0;
    int rows = 0;
    if (f) {
        while (fgets(line, sizeof line, f)) {
            long long step;
            long ep;
            double lr, l;
            if (sscanf(line, "%lld,%ld,%lf,%lf", &step, &ep, &lr, &l) != 4) continue;
            rows++;
            if (ep == 0) first += l / 3;
            if (ep == 9) last += l / 3;
        }
        fclose(f);
    }
    fprintf(stderr, "  supervised loss: epoch 1 %.4f, epoch 10 %.4f\n", first, last);
    CHECK(rows == 30 && isfinite(first) && isfinite(last) && last < 0.5 * first);
}

int main(void)
{
    if (fixture_temp_dir(g_dir, sizeof g_dir, "train-ndc")) return 1;
    make_dataset();
    RUN(test_targets_follow_symmetries);
    RUN(test_supervised_run);
    RUN(test_supervised_resume);
    RUN(test_supervised_loss_falls);
    fixture_rm_rf(g_dir);
    return check_report();
}
