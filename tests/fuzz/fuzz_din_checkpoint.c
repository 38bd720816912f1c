/* libFuzzer harness: the DIN checkpoint reader (sdc_din_trainer_resume_mem) against a fixed
 * small run (latent 2, width 4, depth 2, skip 1, 2 shapes, seed 1: the run the corpus was
 * written from). A refused input leaves the run at epoch 0 with its parameters; an accepted
 * one saves back to the same bytes and the run can take its next epoch. */
#include <stdlib.h>
#include <string.h>
#include "sdc/din.h"
#include "fuzz.h"

static float pts[2][12] = { { 0, 0, 0, 0.1f, 0, 0, 0.4f, 0.4f, 0, 0.3f, -0.2f, 0.1f },
                            { 0, 0.1f, 0, 0.2f, 0, 0, -0.4f, 0.4f, 0, 0.3f, 0.2f, 0.1f } };
static float sdf[2][4] = { { -0.2f, -0.1f, 0.3f, 0.2f }, { -0.15f, 0.05f, 0.3f, 0.2f } };

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sdc_din_samples sh[2];
    for (int k = 0; k < 2; k++) {
        memset(&sh[k], 0, sizeof sh[k]);
        sh[k].n = 4;
        sh[k].nneg = k == 0 ? 2 : 1;
        sh[k].pts = pts[k];
        sh[k].sdf = sdf[k];
        sh[k].xf.scale = 1;
    }
    sdc_din_train_options o;
    sdc_din_train_options_default(&o);
    sdc_din_config c = { 2, 4, 2, 1, 1, 1 };
    o.cfg = c;
    o.epochs = 3;
    o.shapes_per_batch = 2;
    o.points_per_shape = 4;
    sdc_din_trainer *t = NULL;
    if (sdc_din_trainer_create(&t, &o, sh, 2, NULL) != SDC_OK) abort();
    const sdc_din_model *m = sdc_din_trainer_model(t);
    float *p0 = malloc(m->nparams * sizeof *p0);
    if (!p0) abort();
    memcpy(p0, m->params, m->nparams * sizeof *p0);
    sdc_diag diag;
    if (sdc_din_trainer_resume_mem(t, data, size, &diag) != SDC_OK) {
        if (sdc_din_trainer_epochs_done(t) != 0 || memcmp(p0, m->params, m->nparams * 4) != 0)
            abort();
    } else {
        sdc_membuf mb = { 0 };
        sdc_sink sink = sdc_membuf_sink(&mb);
        if (sdc_din_trainer_save_sink(t, &sink) != SDC_OK || mb.size != size ||
            memcmp(mb.data, data, size) != 0)
            abort();
        sdc_membuf_free(&mb);
        sdc_status st = sdc_din_trainer_epoch(t, NULL);
        if (st != SDC_OK && st != SDC_ERR_RANGE && st != SDC_ERR_NUMERIC) abort();
    }
    free(p0);
    sdc_din_trainer_free(t);
    return 0;
}
