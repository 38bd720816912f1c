/* Single-view reconstruction, stage 1 (sdc/svr.h): on two shapes (a sphere and a box, two
 * views each, a frozen decoder fitted to them as an auto-decoder) the L_SDF of the training
 * steps falls; the same bytes for
 * 1 and 2 threads; a run saved at step 6 and resumed gives the encoder of an uninterrupted run;
 * checkpoints of another run, truncated or corrupted refused; bad arguments. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/svr.h"
#include "sdc/din.h"
#include "sdc/enc.h"
#include "support/check.h"
#include "support/fixtures.h"
#include "support/svr_world.h"

#ifndef STEPS
#define STEPS 60
#endif

static sdc_svr_trainer *trainer(svr_world *w, sdc_encoder *e, int threads)
{
    sdc_svr_train_options o;
    sdc_svr_train_options_default(&o);
    o.batch = 3;
    o.points = 256;
    o.lr = 3e-3f;
    o.delta = 0.05f;
    o.threads = threads;
    sdc_svr_trainer *t = NULL;
    sdc_diag d;
    CHECKF(sdc_svr_trainer_create(&t, &o, e, &w->dec, &w->views, w->samples, w->ids, 2, &d) ==
               SDC_OK,
           "%s", d.msg);
    return t;
}

static void test_learns_threads_resume(void)
{
    svr_world w;
    svr_world_make(&w);
    sdc_encoder a, b, c;
    svr_enc_make(&a);
    svr_enc_make(&b);
    svr_enc_make(&c);
    sdc_svr_trainer *ta = trainer(&w, &a, 1), *tb = trainer(&w, &b, 2), *tc = trainer(&w, &c, 1);
    double first = 0, last = 0, l;
    for (int s = 0; s < STEPS; s++) {
        CHECK(sdc_svr_trainer_step(ta, &l) == SDC_OK);
        if (s < 10) first += l / 10;
        if (s >= STEPS - 10) last += l / 10;
        CHECK(sdc_svr_trainer_step(tb, NULL) == SDC_OK);
    }
    CHECKF(last < 0.9 * first, "L_SDF %g -> %g", first, last);
    if (getenv("SDC_SVR_TRAIN_VERBOSE")) printf("L_SDF %g -> %g\n", first, last);
    CHECK(sdc_svr_trainer_steps(ta) == STEPS);
    CHECK(memcmp(a.params, b.params, a.nparams * 4) == 0);
    /* resume: c runs 6 steps, is saved, a fresh trainer resumes it and runs to 60 */
    for (int s = 0; s < 6; s++) CHECK(sdc_svr_trainer_step(tc, NULL) == SDC_OK);
    sdc_membuf mb = { 0 };
    sdc_sink sink = sdc_membuf_sink(&mb);
    CHECK(sdc_svr_trainer_save_sink(tc, &sink) == SDC_OK);
    sdc_svr_trainer_free(tc);
    sdc_encoder_free(&c);
    svr_enc_make(&c);
    tc = trainer(&w, &c, 2);
    sdc_diag d;
    CHECKF(sdc_svr_trainer_resume_mem(tc, mb.data, mb.size, &d) == SDC_OK, "%s", d.msg);
    CHECK(sdc_svr_trainer_steps(tc) == 6);
    while (sdc_svr_trainer_steps(tc) < STEPS) CHECK(sdc_svr_trainer_step(tc, NULL) == SDC_OK);
    CHECK(memcmp(a.params, c.params, a.nparams * 4) == 0);
    /* truncations and corruptions refused, the state untouched */
    float keep = c.params[0];
    int all = 1;
    for (size_t n = 0; n < mb.size; n += (n < 80 ? 1 : 331))
        all &= sdc_svr_trainer_resume_mem(tc, mb.data, n, &d) != SDC_OK;
    unsigned char *x = malloc(mb.size);
    for (size_t i = 0; i < mb.size; i += (i < 80 ? 1 : 173)) {
        memcpy(x, mb.data, mb.size);
        x[i] ^= 0x08;
        all &= sdc_svr_trainer_resume_mem(tc, x, mb.size, &d) != SDC_OK;
    }
    CHECK(all && c.params[0] == keep && sdc_svr_trainer_steps(tc) == STEPS);
    free(x);
    /* another run's options */
    sdc_svr_train_options o2;
    sdc_svr_train_options_default(&o2);
    o2.batch = 2;
    sdc_svr_trainer *t2 = NULL;
    CHECK(sdc_svr_trainer_create(&t2, &o2, &b, &w.dec, &w.views, w.samples, w.ids, 2, &d) == SDC_OK);
    CHECK(sdc_svr_trainer_resume_mem(t2, mb.data, mb.size, &d) == SDC_ERR_INVALID);
    sdc_svr_trainer_free(t2);
    sdc_membuf_free(&mb);
    sdc_svr_trainer_free(ta);
    sdc_svr_trainer_free(tb);
    sdc_svr_trainer_free(tc);
    sdc_encoder_free(&a);
    sdc_encoder_free(&b);
    sdc_encoder_free(&c);
    svr_world_free(&w);
}

static void test_bad_args(void)
{
    svr_world w;
    svr_world_make(&w);
    sdc_encoder e;
    svr_enc_make(&e);
    sdc_svr_train_options o;
    sdc_svr_train_options_default(&o);
    sdc_svr_trainer *t = NULL;
    sdc_diag d;
    const char *one[1] = { "ball" };
    CHECK(sdc_svr_trainer_create(&t, &o, &e, &w.dec, &w.views, w.samples, one, 1, &d) ==
              SDC_ERR_INVALID && t == NULL);
    CHECK(strstr(d.msg, "brick") != NULL);
    o.batch = 0;
    CHECK(sdc_svr_trainer_create(&t, &o, &e, &w.dec, &w.views, w.samples, w.ids, 2, &d) ==
          SDC_ERR_INVALID);
    sdc_svr_train_options_default(&o);
    sdc_encoder big;
    sdc_enc_config c = { 1, 4, 2, 1, 2, 7, 1e-5f }; /* code 7, the decoder's latent is 8 */
    CHECK(sdc_encoder_init(&big, &c, 1) == SDC_OK);
    CHECK(sdc_svr_trainer_create(&t, &o, &big, &w.dec, &w.views, w.samples, w.ids, 2, &d) ==
          SDC_ERR_INVALID);
    sdc_encoder_free(&big);
    sdc_encoder_free(&e);
    svr_world_free(&w);
}

int main(void)
{
    RUN(test_learns_threads_resume);
    RUN(test_bad_args);
    return check_report();
}
