/* Allocation-failure injection for the DIN (sdc/din.h), as tests/fault/test_alloc_fail.c does
 * for the rest of the library (docs/fuzzing.md "Allocation failures"): linked with the
 * allocator wrapped, each operation runs once unarmed, counting its N allocations, then once
 * per n in 1..N with the n-th allocation failing (one-shot) and once with every allocation from
 * the n-th on failing (persistent). Every run must return SDC_ERR_NOMEM or SDC_OK with the
 * unarmed result's bytes, leave its outputs zeroed on failure, and leak nothing (the count of
 * live blocks is back where it was once the caller freed what it got). One thread throughout,
 * so the allocation order is fixed. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdc.h"
#include "sdc/din.h"
#include "../support/check.h"
#include "../support/fixtures.h"
#include "alloc_wrap.h"

/* ---- fixtures, made unarmed ------------------------------------------------------------- */

static sdc_mesh g_mesh;
static sdc_din_samples g_sh[2];
static sdc_din_train_options g_opt;
static sdc_din_model g_model;
static sdc_membuf g_model_file, g_samples_file, g_ck_file;

static void setup(void)
{
    const double c[3] = { 0, 0, 0 };
    fixture_icosphere_mesh(&g_mesh, 2, 0.3, c);
    sdc_din_sample_options so;
    sdc_din_sample_options_default(&so);
    so.count = 300;
    sdc_sdf_transform id = { 1, { 0, 0, 0 } };
    CHECK(sdc_din_sample_mesh(&g_mesh, &id, &so, &g_sh[0], NULL) == SDC_OK);
    so.seed = 2;
    CHECK(sdc_din_sample_mesh(&g_mesh, NULL, &so, &g_sh[1], NULL) == SDC_OK);
    sdc_din_train_options_default(&g_opt);
    sdc_din_config cfg = { 3, 6, 2, 1, 1, 1 };
    g_opt.cfg = cfg;
    g_opt.epochs = 2;
    g_opt.shapes_per_batch = 2;
    g_opt.points_per_shape = 40;
    g_opt.micro_batch = 32;
    sdc_din_trainer *t = NULL;
    CHECK(sdc_din_trainer_create(&t, &g_opt, g_sh, 2, NULL) == SDC_OK);
    CHECK(sdc_din_trainer_epoch(t, NULL) == SDC_OK);
    sdc_sink s = sdc_membuf_sink(&g_ck_file);
    CHECK(sdc_din_trainer_save_sink(t, &s) == SDC_OK);
    s = sdc_membuf_sink(&g_model_file);
    CHECK(sdc_din_model_write_sink(sdc_din_trainer_model(t), &s) == SDC_OK);
    CHECK(sdc_din_model_read_mem(&g_model, g_model_file.data, g_model_file.size, NULL) == SDC_OK);
    sdc_din_trainer_free(t);
    s = sdc_membuf_sink(&g_samples_file);
    CHECK(sdc_din_samples_write_sink(&g_sh[0], &s) == SDC_OK);
}

/* ---- operations: each returns its status and a hash of its result ------------------------ */

typedef sdc_status (*op_fn)(uint64_t *hash);

static void hash(uint64_t *h, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) *h = (*h ^ p[i]) * 1099511628211ull;
}

static sdc_status op_model_read(uint64_t *h)
{
    sdc_din_model m;
    sdc_status st = sdc_din_model_read_mem(&m, g_model_file.data, g_model_file.size, NULL);
    if (st) {
        if (m.params || m.codes) *h = 1;
        return st;
    }
    hash(h, m.params, m.nparams * 4);
    sdc_din_free(&m);
    return st;
}

static sdc_status op_samples_read(uint64_t *h)
{
    sdc_din_samples s;
    sdc_status st = sdc_din_samples_read_mem(&s, g_samples_file.data, g_samples_file.size, NULL);
    if (st) {
        if (s.pts || s.sdf) *h = 1;
        return st;
    }
    hash(h, s.pts, s.n * 12);
    sdc_din_samples_free(&s);
    return st;
}

static sdc_status op_sample_mesh(uint64_t *h)
{
    sdc_din_sample_options so;
    sdc_din_sample_options_default(&so);
    so.count = 200;
    sdc_din_samples s;
    sdc_status st = sdc_din_sample_mesh(&g_mesh, NULL, &so, &s, NULL);
    if (st) {
        if (s.pts || s.sdf) *h = 1;
        return st;
    }
    hash(h, s.pts, s.n * 12);
    hash(h, s.sdf, s.n * 4);
    sdc_din_samples_free(&s);
    return st;
}

static sdc_status op_model_write(uint64_t *h)
{
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    sdc_status st = sdc_din_model_write_sink(&g_model, &s);
    if (!st) hash(h, mb.data, mb.size);
    sdc_membuf_free(&mb);
    return st;
}

static sdc_status op_train_resume(uint64_t *h)
{
    sdc_din_trainer *t = NULL;
    sdc_status st = sdc_din_trainer_create(&t, &g_opt, g_sh, 2, NULL);
    if (st) {
        if (t) *h = 1;
        return st;
    }
    st = sdc_din_trainer_resume_mem(t, g_ck_file.data, g_ck_file.size, NULL);
    if (!st) st = sdc_din_trainer_epoch(t, NULL);
    if (!st) {
        const sdc_din_model *m = sdc_din_trainer_model(t);
        hash(h, m->params, m->nparams * 4);
        hash(h, m->codes, m->nshapes * (size_t)m->cfg.latent * 4);
    }
    sdc_din_trainer_free(t);
    return st;
}

static sdc_status op_infer(uint64_t *h)
{
    sdc_din_infer_options io;
    sdc_din_infer_options_default(&io);
    io.iters = 3;
    io.points = 50;
    float code[3];
    double loss;
    sdc_status st = sdc_din_infer_code(&g_model, &g_sh[1], &io, code, &loss);
    if (!st) hash(h, code, sizeof code);
    return st;
}

static sdc_status op_predict_grid(uint64_t *h)
{
    sdc_sdf_domain dom;
    sdc_sdf_domain_ndc(&dom, 6);
    sdc_grid g;
    sdc_status st = sdc_din_predict_grid(&g_model, g_model.codes, &dom, 1, &g);
    if (st) {
        if (g.values) *h = 1;
        return st;
    }
    hash(h, g.values, g.nx * g.ny * g.nz * 4);
    sdc_grid_free(&g);
    return st;
}


static const char *g_op;

static void run_op(op_fn fn)
{
    uint64_t want = 14695981039346656037ull;
    long live0 = af_live;
    af_calls = 0;
    af_fail_at = 0;
    CHECKF(fn(&want) == SDC_OK, "%s fails unarmed", g_op);
    long N = af_calls;
    CHECKF(af_live == live0, "%s leaks unarmed", g_op);
    for (int sticky = 0; sticky < 2; sticky++)
        for (long n = 1; n <= N; n++) {
            uint64_t got = 14695981039346656037ull;
            af_calls = 0;
            af_sticky = sticky;
            af_fail_at = n;
            sdc_status st = fn(&got);
            af_fail_at = 0;
            CHECKF(st == SDC_ERR_NOMEM || (st == SDC_OK && got == want),
                   "%s with allocation %ld of %ld failing%s: status %d", g_op, n, N,
                   sticky ? " (and after)" : "", (int)st);
            CHECKF(st == SDC_OK || got == 14695981039346656037ull,
                   "%s left an output on failure (allocation %ld)", g_op, n);
            CHECKF(af_live == live0, "%s leaks %ld blocks with allocation %ld failing", g_op,
                   af_live - live0, n);
        }
    af_sticky = 0;
}

#define OP_TEST(NAME)                                                                          \
    static void test_##NAME(void)                                                              \
    {                                                                                          \
        g_op = #NAME;                                                                          \
        run_op(op_##NAME);                                                                     \
    }
OP_TEST(model_read)
OP_TEST(samples_read)
OP_TEST(sample_mesh)
OP_TEST(model_write)
OP_TEST(train_resume)
OP_TEST(infer)
OP_TEST(predict_grid)

int main(void)
{
    setup();
    RUN(test_model_read);
    RUN(test_samples_read);
    RUN(test_sample_mesh);
    RUN(test_model_write);
    RUN(test_train_resume);
    RUN(test_infer);
    RUN(test_predict_grid);
    sdc_din_free(&g_model);
    sdc_din_samples_free(&g_sh[0]);
    sdc_din_samples_free(&g_sh[1]);
    sdc_membuf_free(&g_model_file);
    sdc_membuf_free(&g_samples_file);
    sdc_membuf_free(&g_ck_file);
    sdc_mesh_free(&g_mesh);
    return check_report();
}
