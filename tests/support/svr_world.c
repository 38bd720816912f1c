/* The small single-view world of the SVR tests (svr_world.h). */
#include <string.h>
#include "svr_world.h"
#include "check.h"
#include "fixtures.h"

void svr_world_make(svr_world *w)
{
    memset(w, 0, sizeof *w);
    sdc_mesh m[2] = { { 0 }, { 0 } };
    double c[3] = { 0.02, -0.01, 0.0 }, lo[3] = { -0.3, -0.2, -0.25 }, hi[3] = { 0.3, 0.2, 0.25 };
    fixture_icosphere_mesh(&m[0], 3, 0.35, c);
    fixture_box_mesh(&m[1], lo, hi);
    w->ids[0] = "ball";
    w->ids[1] = "brick";
    CHECK(sdc_svr_views_alloc(&w->views, 4, 32) == SDC_OK);
    sdc_din_sample_options so;
    sdc_din_sample_options_default(&so);
    so.count = 2000;
    for (int s = 0; s < 2; s++) {
        sdc_diag d;
        CHECK(sdc_din_sample_mesh(&m[s], NULL, &so, &w->samples[s], &d) == SDC_OK);
        for (int k = 0; k < 2; k++) {
            size_t i = (size_t)(2 * s + k);
            strcpy(w->views.id[i], w->ids[s]);
            sdc_svr_viewpoint(w->ids[s], 0, k, &w->views.az[i], &w->views.el[i]);
            CHECK(sdc_svr_render(&m[s], w->views.az[i], w->views.el[i], 32, 1,
                                 w->views.pixels + i * 32 * 32) == SDC_OK);
        }
        sdc_mesh_free(&m[s]);
    }
    /* the decoder: an auto-decoder fitted to the two shapes, so that the code matters */
    sdc_din_train_options to;
    sdc_din_train_options_default(&to);
    to.cfg.latent = 8;
    to.cfg.width = 32;
    to.cfg.depth = 3;
    to.cfg.skip = 1;
    to.epochs = 150;
    to.shapes_per_batch = 2;
    to.points_per_shape = 512;
    to.lr_net = 3e-3f;
    to.lr_code = 3e-3f;
    sdc_din_trainer *dt = NULL;
    sdc_diag d;
    CHECKF(sdc_din_trainer_create(&dt, &to, w->samples, 2, &d) == SDC_OK, "%s", d.msg);
    for (int e = 0; e < to.epochs; e++) CHECK(sdc_din_trainer_epoch(dt, NULL) == SDC_OK);
    const sdc_din_model *fit = sdc_din_trainer_model(dt);
    CHECK(sdc_din_init(&w->dec, &fit->cfg, 0) == SDC_OK);
    memcpy(w->dec.params, fit->params, fit->nparams * sizeof *fit->params);
    sdc_din_trainer_free(dt);
}

void svr_world_free(svr_world *w)
{
    sdc_din_free(&w->dec);
    sdc_svr_views_free(&w->views);
    for (int s = 0; s < 2; s++) sdc_din_samples_free(&w->samples[s]);
}

void svr_enc_make(sdc_encoder *e)
{
    sdc_enc_config c = { 1, 4, 2, 1, 2, 8, 1e-5f };
    CHECK(sdc_encoder_init(e, &c, 3) == SDC_OK);
}

