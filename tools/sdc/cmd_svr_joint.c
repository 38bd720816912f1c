/* sdc svr finetune: stage 3 of single-view reconstruction, the joint fine-tuning of encoder,
 * decoder and SDC network with L_SVR (sdc/svr.h, docs/svr.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "cmd_svr.h"
#include "sdc/din.h"
#include "sdc/enc.h"
#include "sdc/nn.h"
#include "sdc/svr.h"
#include "sdc/train.h"

const char svr_finetune_usage[] =
    "usage: sdc svr finetune VIEWS.sdcv ENC.sdcenc DECODER.sdcdin SAMPLES.sdcs... -o PREFIX\n"
    "                [--mesher SDC.sdcnn] [--steps N] [--batch B] [--points P]\n"
    "                [--reg-views R] [--res N] [--lr R] [--lr-enc R] [--lr-dec R] [--lr-sdc R]\n"
    "                [--alpha-sdr A] [--alpha-d A] [--clamp D] [--seed N] [--threads T]\n"
    "                [--checkpoint-steps N] [--resume] [--log LOG.csv]\n"
    "\n"
    "Stage 3 (docs/svr.md): fine-tunes the stage-1 encoder ENC, the decoder and an SDC network\n"
    "(--mesher, default the built-in one) together on L_SVR = L_SDF + alpha_sdr L_SDR +\n"
    "alpha_d L_D: L_SDF as stage 1 (now also training the decoder); for the first R views\n"
    "of each step the predicted grid at N cells is meshed by the SDC network, L_SDR's\n"
    "gradient goes back through the mesh and the decoder into the encoder, and L_D trains the\n"
    "SDC network. Writes PREFIX.sdcenc, PREFIX.sdcdin and PREFIX.sdcnn; every\n"
    "--checkpoint-steps steps and at the end the run is saved to PREFIX.ckpt, which --resume\n"
    "continues to --steps (the bytes of an uninterrupted run). --log appends\n"
    "'step,l_sdf,l_sdr,l_d,total' (means of every 10 steps) and plots the three terms\n"
    "(log scale: 'sample loss', 'mesh reg', 'sdc distance') beside it, LOG.png.\n"
    "  --steps N      Adam steps in all [default: 500]\n"
    "  --batch B      views per step [default: 8];  --points P  samples per view [default: 1024]\n"
    "  --reg-views R  views of a step meshed, 0..B [default: 1]\n"
    "  --res N        cells per axis of their grids, 4..128 [default: 32]\n"
    "  --lr R         the three networks' Adam rate [default: 1e-5]; --lr-enc, --lr-dec,\n"
    "                 --lr-sdc set one each\n"
    "  --alpha-sdr A  L_SDR's weight, cells^2 [default: 1e-3];  --alpha-d A  L_D's [1e-3]\n"
    "  --clamp D      L_SDF's clamp, grid-frame units [default: 0.1]\n";

int svr_plot_log(const char *log, int ncols, const char *const *labels)
{
    char png[4096];
    size_t n = strlen(log);
    const char *dot = strrchr(log, '.');
    size_t stem = dot && !strchr(dot, '/') ? (size_t)(dot - log) : n;
    if (stem + 5 > sizeof png) return 1;
    memcpy(png, log, stem);
    memcpy(png + stem, ".png", 5);
    FILE *f = fopen(log, "r");
    if (!f) return 1;
    size_t cap = 0, rows = 0;
    double *x = NULL, *y = NULL; /* y: ncols values per row */
    char line[1024];
    int bad = 0;
    while (fgets(line, sizeof line, f)) {
        double v[5] = { 0, 0, 0, 0, 0 };
        char *p = line, *e;
        int k = 0;
        for (; k <= ncols && k < 5; k++) {
            v[k] = strtod(p, &e);
            if (e == p || !isfinite(v[k])) break;
            p = *e == ',' ? e + 1 : e;
        }
        if (k <= ncols) continue; /* the header, or a damaged row */
        if (rows == cap) {
            cap = cap ? 2 * cap : 256;
            double *nx = realloc(x, cap * sizeof *x), *ny = realloc(y, cap * (size_t)ncols * sizeof *y);
            if (nx) x = nx;
            if (ny) y = ny;
            if (!nx || !ny) {
                bad = 1;
                break;
            }
        }
        x[rows] = v[0];
        for (int c = 0; c < ncols; c++) y[rows * (size_t)ncols + (size_t)c] = v[c + 1];
        rows++;
    }
    fclose(f);
    sdc_train_plot_series sr[4];
    double *col = bad || !rows ? NULL : malloc(rows * (size_t)ncols * sizeof *col);
    static const unsigned char rgb[4][3] = { { 30, 90, 200 }, { 200, 60, 40 }, { 40, 150, 60 },
                                             { 120, 60, 160 } };
    int rc = 1;
    if (col && ncols <= 4) {
        for (int c = 0; c < ncols; c++) {
            for (size_t r = 0; r < rows; r++) col[(size_t)c * rows + r] = y[r * (size_t)ncols + (size_t)c];
            sr[c] = (sdc_train_plot_series){ x, col + (size_t)c * rows, rows,
                                            { rgb[c][0], rgb[c][1], rgb[c][2] }, labels[c], 0 };
        }
        sdc_diag d = { { 0 }, 0, -1 };
        rc = sdc_train_plot_png(png, sr, ncols, 800, 400, &d) != SDC_OK;
    }
    free(col);
    free(x);
    free(y);
    return rc;
}

typedef struct ft_args {
    const char *views, *enc, *dec, *mesher, *prefix, *log;
    const char **samples;
    int nsamples, resume;
    long steps, ck_steps;
    sdc_svr_joint_options o;
} ft_args;

/* one value option: 1 consumed, 0 not this option, -1 a bad value (reported) */
static int ft_value(ft_args *A, int argc, char **argv, int *i)
{
    static const char *ints[] = { "--steps", "--batch", "--points", "--reg-views", "--res",
                                  "--seed", "--threads", "--checkpoint-steps" };
    static const long lo[] = { 1, 1, 1, 0, 4, 0, 1, 1 };
    static const long hi[] = { 2147483647L, 4096, 65536, 4096, 128, 2147483647L, 1024,
                               2147483647L };
    static const char *reals[] = { "--lr", "--lr-enc", "--lr-dec", "--lr-sdc", "--alpha-sdr",
                                   "--alpha-d", "--clamp" };
    const char *a = argv[*i];
    for (int k = 0; k < 8; k++) {
        if (strcmp(a, ints[k]) != 0) continue;
        long v;
        if (++*i >= argc || cli_parse_long(argv[*i], lo[k], hi[k], &v)) {
            cli_error("%s needs an integer in %ld..%ld", a, lo[k], hi[k]);
            return -1;
        }
        long *dst[] = { &A->steps, NULL, NULL, NULL, NULL, NULL, NULL, &A->ck_steps };
        if (dst[k]) *dst[k] = v;
        else if (k == 1) A->o.batch = (int)v;
        else if (k == 2) A->o.points = (int)v;
        else if (k == 3) A->o.reg_views = (int)v;
        else if (k == 4) A->o.res = (int)v;
        else if (k == 5) A->o.seed = (uint64_t)v;
        else A->o.threads = (int)v;
        return 1;
    }
    for (int k = 0; k < 7; k++) {
        if (strcmp(a, reals[k]) != 0) continue;
        double x;
        double top = k == 6 ? 1.0 : k >= 4 ? 1e6 : 1.0;
        if (++*i >= argc || cli_parse_double(argv[*i], &x) || !(x >= 0 && x <= top)) {
            cli_error("%s needs a number in [0, %g]", a, top);
            return -1;
        }
        float f = (float)x;
        if (k == 0) A->o.lr_enc = A->o.lr_dec = A->o.lr_sdc = f;
        else if (k == 1) A->o.lr_enc = f;
        else if (k == 2) A->o.lr_dec = f;
        else if (k == 3) A->o.lr_sdc = f;
        else if (k == 4) A->o.alpha_sdr = f;
        else if (k == 5) A->o.alpha_d = f;
        else A->o.delta = f;
        return 1;
    }
    return 0;
}

static int ft_parse(int argc, char **argv, ft_args *A)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int r;
        if (cli_is_help(a)) {
            fputs(svr_finetune_usage, stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0 || strcmp(a, "--out") == 0) {
            if (cli_output("svr finetune", argc, argv, &i, &A->prefix)) return 2;
        } else if ((r = ft_value(A, argc, argv, &i)) != 0) {
            if (r < 0) return 2;
        } else if (strcmp(a, "--mesher") == 0 || strcmp(a, "--log") == 0) {
            if (++i >= argc) {
                cli_error("%s needs a file", a);
                return 2;
            }
            if (a[2] == 'm') A->mesher = argv[i];
            else A->log = argv[i];
        } else if (strcmp(a, "--resume") == 0) {
            A->resume = 1;
        } else if (a[0] == '-' && a[1]) {
            cli_error("svr finetune: unknown option '%s' (see 'sdc svr --help')", a);
            return 2;
        } else if (!A->views) {
            A->views = a;
        } else if (!A->enc) {
            A->enc = a;
        } else if (!A->dec) {
            A->dec = a;
        } else {
            A->samples[A->nsamples++] = a;
        }
    }
    if (!A->views || !A->enc || !A->dec || !A->nsamples || !A->prefix) {
        cli_error("svr finetune: %s (see 'sdc svr --help')",
                  !A->prefix ? "no output given (-o PREFIX)"
                             : "VIEWS.sdcv, ENC.sdcenc, DECODER.sdcdin and at least one "
                               "SAMPLES.sdcs are needed");
        return 2;
    }
    if (A->o.reg_views > A->o.batch) {
        cli_error("--reg-views (%d) cannot exceed --batch (%d)", A->o.reg_views, A->o.batch);
        return 2;
    }
    if (strlen(A->prefix) > 4000) {
        cli_error("svr finetune: output prefix too long");
        return 2;
    }
    return -1;
}

/* The three networks to PREFIX.sdcenc / .sdcdin / .sdcnn (each atomically). */
static int ft_write(const ft_args *A, const sdc_encoder *e, const sdc_din_model *dec,
                    const sdc_nn_model *m)
{
    char p[4096];
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    snprintf(p, sizeof p, "%s.sdcenc", A->prefix);
    if ((st = sdc_encoder_write(e, p, &d))) goto fail;
    snprintf(p, sizeof p, "%s.sdcdin", A->prefix);
    if ((st = sdc_din_model_write(dec, p, &d))) goto fail;
    snprintf(p, sizeof p, "%s.sdcnn", A->prefix);
    if ((st = sdc_nn_model_write(m, 0, p, &d))) goto fail;
    return 0;
fail:
    cli_error_status(p, st, &d);
    return 1;
}

static int ft_run(const ft_args *A, sdc_svr_joint *t, const sdc_encoder *e,
                  const sdc_din_model *dec, const sdc_nn_model *m)
{
    char ck[4096];
    snprintf(ck, sizeof ck, "%s.ckpt", A->prefix);
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    if (A->resume && (st = sdc_svr_joint_resume(t, ck, &d))) {
        cli_error_status(ck, st, &d);
        return 1;
    }
    FILE *log = NULL;
    if (A->log) {
        log = fopen(A->log, A->resume ? "a" : "w");
        if (!log) {
            cli_error("%s: cannot open the log", A->log);
            return 1;
        }
        if (!A->resume) fprintf(log, "step,l_sdf,l_sdr,l_d,total\n");
    }
    double acc[4] = { 0, 0, 0, 0 };
    int nacc = 0, rc = 1;
    while (sdc_svr_joint_steps(t) < A->steps) {
        sdc_svr_joint_terms tr;
        if ((st = sdc_svr_joint_step(t, &tr))) {
            cli_error("svr finetune: step %lld failed: %s", sdc_svr_joint_steps(t) + 1,
                      st == SDC_ERR_NUMERIC ? "a loss is not finite" : sdc_status_str(st));
            goto done;
        }
        acc[0] += tr.sdf, acc[1] += tr.sdr, acc[2] += tr.d, acc[3] += tr.total;
        long long k = sdc_svr_joint_steps(t);
        if (++nacc == 10 || k == A->steps) {
            for (int j = 0; j < 4; j++) acc[j] /= nacc;
            if (log) fprintf(log, "%lld,%.9g,%.9g,%.9g,%.9g\n", k, acc[0], acc[1], acc[2], acc[3]);
            fprintf(stderr, "sdc: svr finetune: step %lld/%ld  L_SDF %.6f  L_SDR %.5f  L_D %.5f\n",
                    k, A->steps, acc[0], acc[1], acc[2]);
            memset(acc, 0, sizeof acc);
            nacc = 0;
        }
        if (k % A->ck_steps == 0 || k == A->steps) {
            if (log) fflush(log);
            if ((st = sdc_svr_joint_save(t, ck, &d))) {
                cli_error_status(ck, st, &d);
                goto done;
            }
        }
    }
    rc = ft_write(A, e, dec, m);
done:
    if (log) fclose(log);
    if (A->log) {
        static const char *const labels[3] = { "sample loss", "mesh reg", "sdc distance" };
        if (svr_plot_log(A->log, 3, labels))
            fprintf(stderr, "sdc: warning: svr finetune: could not plot %s\n", A->log);
    }
    return rc;
}

int svr_finetune(int argc, char **argv)
{
    ft_args A;
    memset(&A, 0, sizeof A);
    A.steps = 500;
    A.ck_steps = 100;
    sdc_svr_joint_options_default(&A.o);
    A.samples = calloc((size_t)argc, sizeof *A.samples);
    if (!A.samples) {
        cli_error("svr finetune: out of memory");
        return 1;
    }
    int rc = ft_parse(argc, argv, &A);
    if (rc >= 0) {
        free(A.samples);
        return rc;
    }
    rc = 1;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_svr_views views;
    sdc_encoder enc;
    sdc_din_model dec;
    sdc_nn_model m;
    memset(&views, 0, sizeof views);
    memset(&enc, 0, sizeof enc);
    memset(&dec, 0, sizeof dec);
    memset(&m, 0, sizeof m);
    sdc_svr_joint *t = NULL;
    sdc_din_samples *smp = calloc((size_t)A.nsamples, sizeof *smp);
    char (*idbuf)[SDC_SVR_MAX_ID + 1] = calloc((size_t)A.nsamples, sizeof *idbuf);
    const char **ids = calloc((size_t)A.nsamples, sizeof *ids);
    sdc_status st;
    if (!smp || !idbuf || !ids) {
        cli_error("svr finetune: out of memory");
        goto done;
    }
    if ((st = sdc_svr_views_read(&views, A.views, &d))) {
        cli_error_status(A.views, st, &d);
        goto done;
    }
    if ((st = sdc_encoder_read(&enc, A.enc, &d))) {
        cli_error_status(A.enc, st, &d);
        goto done;
    }
    if ((st = sdc_din_model_read(&dec, A.dec, &d))) {
        cli_error_status(A.dec, st, &d);
        goto done;
    }
    st = A.mesher ? sdc_nn_model_read(&m, A.mesher, &d) : sdc_nn_model_builtin(&m, "sdc-default", &d);
    if (st) {
        cli_error_status(A.mesher ? A.mesher : "the built-in SDC model", st, &d);
        goto done;
    }
    if (svr_read_samples(A.samples, A.nsamples, smp, idbuf, ids)) goto done;
    if (sdc_svr_joint_create(&t, &A.o, &enc, &dec, &m, &views, smp, ids, (size_t)A.nsamples, &d)) {
        cli_error("svr finetune: %s", d.msg);
        goto done;
    }
    rc = ft_run(&A, t, &enc, &dec, &m);
done:
    sdc_svr_joint_free(t);
    for (int k = 0; smp && k < A.nsamples; k++) sdc_din_samples_free(&smp[k]);
    free(smp);
    free(idbuf);
    free(ids);
    sdc_nn_model_free(&m);
    sdc_din_free(&dec);
    sdc_encoder_free(&enc);
    sdc_svr_views_free(&views);
    free(A.samples);
    return rc;
}
