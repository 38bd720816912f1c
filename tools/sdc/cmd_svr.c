/* sdc svr: single-view reconstruction. `sdc svr views`: the input views of a set of shapes. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/din.h"
#include "sdc/enc.h"
#include "sdc/sdf.h"
#include "sdc/svr.h"
#include "cmd_svr.h"

static void svr_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc svr views MESH... -o OUT.sdcv [--views K] [--size S] [--seed N]\n"
            "                [--threads T]\n"
            "\n"
            "Renders every mesh (.obj .ply .stl .off, in the normalised frame of 'sdc sdf':\n"
            "[-0.5, 0.5]^3, y up) from K seeded random viewpoints (azimuth 0..360, elevation\n"
            "10..40 degrees) into S x S greyscale images with one perspective camera fitted to the\n"
            "frame, and writes them with each view's shape id (the file name without its\n"
            "extension) and viewpoint to OUT.sdcv (docs/svr.md). A shape's viewpoints depend only\n"
            "on its id and the seed.\n"
            "  --views K    views per shape, 1..64 [default: 3]\n"
            "  --size S     image side in pixels, 8..%d [default: 64]\n"
            "  --seed N     viewpoint seed [default: 0]\n"
            "\n"
            "usage: sdc svr train VIEWS.sdcv DECODER.sdcdin SAMPLES.sdcs... -o ENC.sdcenc\n"
            "                [--steps N] [--batch B] [--points P] [--lr R] [--clamp D]\n"
            "                [--width W] [--stages S] [--blocks K] [--seed N] [--threads T]\n"
            "                [--checkpoint-steps N] [--resume] [--log LOG.csv]\n"
            "\n"
            "Stage 1 of single-view reconstruction (docs/svr.md): trains an image encoder\n"
            "(ResNet-18's structure with group norm, greyscale input) to give the codes with\n"
            "which the frozen DECODER ('sdc din train') fits each view's shape: L_SDF at the\n"
            "shape's samples (the SAMPLES file named as the view's id), Adam. Every\n"
            "--checkpoint-steps steps and at the end the run is saved to ENC.sdcenc.ckpt;\n"
            "--resume continues it to --steps with the same options (the bytes of an\n"
            "uninterrupted run). --log appends 'step,l_sdf' (the mean of every 10 steps)\n"
            "and plots it beside the log (LOG.png, log scale).\n"
            "  --steps N    Adam steps in all [default: 1000]\n"
            "  --batch B    views per step [default: 8]\n"
            "  --points P   samples per view per step [default: 1024]\n"
            "  --lr R       Adam's rate [default: 1e-4]\n"
            "  --clamp D    L_SDF's clamp, grid-frame units (0: none) [default: 0.1]\n"
            "  --width W    the encoder's first-stage channels (ResNet-18: 64) [default: 32]\n"
            "  --stages S   1..4 [default: 4];  --blocks K  blocks per stage [default: 2]\n"
            "\n"
            "usage: sdc svr predict VIEWS.sdcv ENC.sdcenc DECODER.sdcdin --view K -o OUT --res N\n"
            "                [--model SDC.sdcnn] [--threads T]\n"
            "       sdc svr predict IMAGE.png ENC.sdcenc DECODER.sdcdin -o OUT --res N [--size S]\n"
            "                [--model SDC.sdcnn] [--threads T]\n"
            "\n"
            "The shape seen in view K (0-based) of VIEWS, or in a picture of one's own: the\n"
            "encoder's code, the decoder's SDF on the (N+1)^3 nodes of [-0.5, 0.5]^3, written as a\n"
            "grid (OUT .npy or .sdf) or meshed by SDC (OUT .obj .ply .stl .off) with the built-in\n"
            "model or --model (a fine-tuned one). A picture (PNG, any colour type) is made into a\n"
            "view as the training views were: greyscale luma, transparency on white, padded to a\n"
            "square with white and resampled to S x S pixels, S the views' size [default: 64]. It\n"
            "should show the object as they do: centred on a white background, lit from the front.\n"
            "\n%s",
            SDC_SVR_MAX_SIDE, svr_finetune_usage);
}


typedef struct train_args {
    const char *views, *decoder, *out, *log;
    const char **samples;
    int nsamples, resume;
    long steps, width, stages, blocks, ck_steps;
    sdc_svr_train_options o;
} train_args;

static int parse_train_args(int argc, char **argv, train_args *A)
{
    long v;
    double x;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            svr_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0 || strcmp(a, "--out") == 0) {
            if (cli_output("svr train", argc, argv, &i, &A->out)) return 2;
        } else if (strcmp(a, "--steps") == 0 || strcmp(a, "--batch") == 0 ||
                   strcmp(a, "--points") == 0 || strcmp(a, "--width") == 0 ||
                   strcmp(a, "--stages") == 0 || strcmp(a, "--blocks") == 0 ||
                   strcmp(a, "--seed") == 0 || strcmp(a, "--threads") == 0 ||
                   strcmp(a, "--checkpoint-steps") == 0) {
            long hi = strcmp(a, "--stages") == 0 ? 4 : strcmp(a, "--blocks") == 0 ? 4
                      : strcmp(a, "--batch") == 0 ? 4096 : strcmp(a, "--points") == 0 ? 65536
                      : strcmp(a, "--width") == 0 ? 512 : strcmp(a, "--threads") == 0 ? 1024
                      : 2147483647L;
            long lo = strcmp(a, "--seed") == 0 ? 0 : strcmp(a, "--width") == 0 ? 2 : 1;
            if (++i >= argc || cli_parse_long(argv[i], lo, hi, &v)) {
                cli_error("%s needs an integer in %ld..%ld", a, lo, hi);
                return 2;
            }
            if (!strcmp(a, "--steps")) A->steps = v;
            else if (!strcmp(a, "--batch")) A->o.batch = (int)v;
            else if (!strcmp(a, "--points")) A->o.points = (int)v;
            else if (!strcmp(a, "--width")) A->width = v;
            else if (!strcmp(a, "--stages")) A->stages = v;
            else if (!strcmp(a, "--blocks")) A->blocks = v;
            else if (!strcmp(a, "--seed")) A->o.seed = (uint64_t)v;
            else if (!strcmp(a, "--threads")) A->o.threads = (int)v;
            else A->ck_steps = v;
        } else if (strcmp(a, "--lr") == 0 || strcmp(a, "--clamp") == 0) {
            int lr = strcmp(a, "--lr") == 0;
            if (++i >= argc || cli_parse_double(argv[i], &x) || !(lr ? x > 0 && x <= 1 : x >= 0 && x <= 1)) {
                cli_error(lr ? "--lr needs a rate in (0, 1]" : "--clamp needs a distance in [0, 1]");
                return 2;
            }
            if (lr) A->o.lr = (float)x;
            else A->o.delta = (float)x;
        } else if (strcmp(a, "--resume") == 0) {
            A->resume = 1;
        } else if (strcmp(a, "--log") == 0) {
            if (++i >= argc) {
                cli_error("--log needs a file");
                return 2;
            }
            A->log = argv[i];
        } else if (a[0] == '-' && a[1]) {
            cli_error("svr train: unknown option '%s' (see 'sdc svr --help')", a);
            return 2;
        } else if (!A->views) {
            A->views = a;
        } else if (!A->decoder) {
            A->decoder = a;
        } else {
            A->samples[A->nsamples++] = a;
        }
    }
    if (!A->views || !A->decoder || !A->nsamples || !A->out) {
        cli_error("svr train: %s (see 'sdc svr --help')",
                  !A->out ? "no output given (-o ENC.sdcenc)"
                          : "VIEWS.sdcv, DECODER.sdcdin and at least one SAMPLES.sdcs are needed");
        return 2;
    }
    size_t n = strlen(A->out);
    if (n < 7 || strcmp(A->out + n - 7, ".sdcenc") != 0) {
        cli_error("svr train: the output must end in .sdcenc (got '%s')", A->out);
        return 2;
    }
    if (A->width % 2) {
        cli_error("--width must be even (group norm uses width / 2 groups, at most 32)");
        return 2;
    }
    return -1;
}

/* The run once its inputs are read: create (or resume), step, checkpoint, write. */
static int train_run(const train_args *A, sdc_encoder *enc, const sdc_din_model *dec,
                     const sdc_svr_views *views, const sdc_din_samples *smp, const char **ids)
{
    char ck[4096];
    if (snprintf(ck, sizeof ck, "%s.ckpt", A->out) >= (int)sizeof ck) {
        cli_error("svr train: output path too long");
        return 2;
    }
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_svr_trainer *t = NULL;
    if (sdc_svr_trainer_create(&t, &A->o, enc, dec, views, smp, ids, (size_t)A->nsamples, &d)) {
        cli_error("svr train: %s", d.msg);
        return 1;
    }
    int rc = 1;
    FILE *log = NULL;
    if (A->resume) {
        sdc_status st = sdc_svr_trainer_resume(t, ck, &d);
        if (st) {
            cli_error_status(ck, st, &d);
            goto done;
        }
    }
    if (A->log) {
        log = fopen(A->log, A->resume ? "a" : "w");
        if (!log) {
            cli_error("%s: cannot open the log", A->log);
            goto done;
        }
        if (!A->resume) fprintf(log, "step,l_sdf\n");
    }
    double acc = 0;
    int nacc = 0;
    while (sdc_svr_trainer_steps(t) < A->steps) {
        double l;
        sdc_status st = sdc_svr_trainer_step(t, &l);
        if (st) {
            cli_error("svr train: step %lld failed: %s", sdc_svr_trainer_steps(t) + 1,
                      st == SDC_ERR_NUMERIC ? "the loss is not finite" : sdc_status_str(st));
            goto done;
        }
        acc += l;
        long long k = sdc_svr_trainer_steps(t);
        if (++nacc == 10 || k == A->steps) {
            if (log) fprintf(log, "%lld,%.9g\n", k, acc / nacc);
            fprintf(stderr, "sdc: svr train: step %lld/%ld  L_SDF %.6f\n", k, A->steps, acc / nacc);
            acc = 0, nacc = 0;
        }
        if (k % A->ck_steps == 0 || k == A->steps) {
            if (log) fflush(log);
            if ((st = sdc_svr_trainer_save(t, ck, &d))) {
                cli_error_status(ck, st, &d);
                goto done;
            }
        }
    }
    sdc_status st = sdc_encoder_write(enc, A->out, &d);
    if (st) {
        cli_error_status(A->out, st, &d);
        goto done;
    }
    rc = 0;
done:
    if (log) fclose(log);
    if (A->log) {
        static const char *const labels[1] = { "sample loss" };
        if (svr_plot_log(A->log, 1, labels))
            fprintf(stderr, "sdc: warning: svr train: could not plot %s\n", A->log);
    }
    sdc_svr_trainer_free(t);
    return rc;
}

static int svr_train(int argc, char **argv)
{
    train_args A;
    memset(&A, 0, sizeof A);
    A.steps = 1000;
    A.width = 32;
    A.stages = 4;
    A.blocks = 2;
    A.ck_steps = 200;
    sdc_svr_train_options_default(&A.o);
    A.samples = calloc((size_t)argc, sizeof *A.samples);
    if (!A.samples) {
        cli_error("svr train: out of memory");
        return 1;
    }
    int rc = parse_train_args(argc, argv, &A);
    if (rc >= 0) {
        free(A.samples);
        return rc;
    }
    rc = 1;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_svr_views views;
    sdc_din_model dec;
    sdc_encoder enc;
    memset(&enc, 0, sizeof enc);
    memset(&dec, 0, sizeof dec);
    sdc_din_samples *smp = calloc((size_t)A.nsamples, sizeof *smp);
    char (*idbuf)[SDC_SVR_MAX_ID + 1] = calloc((size_t)A.nsamples, sizeof *idbuf);
    const char **ids = calloc((size_t)A.nsamples, sizeof *ids);
    sdc_status st = sdc_svr_views_read(&views, A.views, &d);
    if (st) {
        cli_error_status(A.views, st, &d);
        goto done;
    }
    if (!smp || !idbuf || !ids) {
        cli_error("svr train: out of memory");
        goto done;
    }
    if ((st = sdc_din_model_read(&dec, A.decoder, &d))) {
        cli_error_status(A.decoder, st, &d);
        goto done;
    }
    if (svr_read_samples(A.samples, A.nsamples, smp, idbuf, ids)) goto done;
    int groups = A.width / 2 < 32 ? (int)A.width / 2 : 32;
    sdc_enc_config c = { 1, (int)A.width, (int)A.stages, (int)A.blocks, groups, dec.cfg.latent,
                         1e-5f };
    if (sdc_enc_config_check(&c) || sdc_encoder_init(&enc, &c, A.o.seed)) {
        cli_error("svr train: cannot make an encoder of width %ld, %ld stages of %ld blocks, "
                  "code %d (group norm of %d groups must divide the width)", A.width, A.stages,
                  A.blocks, dec.cfg.latent, groups);
        goto done;
    }
    rc = train_run(&A, &enc, &dec, &views, smp, ids);
done:
    for (int k = 0; smp && k < A.nsamples; k++) sdc_din_samples_free(&smp[k]);
    free(smp);
    free(idbuf);
    free(ids);
    sdc_encoder_free(&enc);
    sdc_din_free(&dec);
    sdc_svr_views_free(&views);
    free(A.samples);
    return rc;
}

int svr_read_samples(const char *const *paths, int n, sdc_din_samples *smp,
                     char (*idbuf)[SDC_SVR_MAX_ID + 1], const char **ids)
{
    sdc_diag d = { { 0 }, 0, -1 };
    for (int k = 0; k < n; k++) {
        if (svr_stem_of(paths[k], idbuf[k])) {
            cli_error("%s: the file name does not make a shape id", paths[k]);
            return 1;
        }
        ids[k] = idbuf[k];
        sdc_status st = sdc_din_samples_read(&smp[k], paths[k], &d);
        if (st) {
            cli_error_status(paths[k], st, &d);
            return 1;
        }
    }
    return 0;
}

int svr_stem_of(const char *path, char *id)
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    const char *dot = strrchr(b, '.');
    size_t n = dot && dot > b ? (size_t)(dot - b) : strlen(b);
    if (n < 1 || n > SDC_SVR_MAX_ID) return -1;
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)b[i] < 0x20 || (unsigned char)b[i] > 0x7e) return -1;
    memcpy(id, b, n);
    id[n] = 0;
    return 0;
}

static int svr_views(int argc, char **argv)
{
    const char *out = NULL;
    long K = 3, S = 64, seed = 0, threads = cli_default_threads();
    const char **meshes = calloc((size_t)argc, sizeof *meshes);
    int nm = 0, rc = 2;
    if (!meshes) {
        cli_error("svr views: out of memory");
        return 1;
    }
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            svr_usage(stdout);
            rc = 0;
            goto done;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0 || strcmp(a, "--out") == 0) {
            if (cli_output("svr views", argc, argv, &i, &out)) goto done;
        } else if (strcmp(a, "--views") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 64, &K)) {
                cli_error("--views needs an integer in 1..64");
                goto done;
            }
        } else if (strcmp(a, "--size") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 8, SDC_SVR_MAX_SIDE, &S)) {
                cli_error("--size needs an integer in 8..%d", SDC_SVR_MAX_SIDE);
                goto done;
            }
        } else if (strcmp(a, "--seed") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 0, 2147483647L, &seed)) {
                cli_error("--seed needs an integer in 0..2147483647");
                goto done;
            }
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &threads)) {
                cli_error("--threads needs an integer in 1..1024");
                goto done;
            }
        } else if (a[0] == '-' && a[1]) {
            cli_error("svr views: unknown option '%s' (see 'sdc svr --help')", a);
            goto done;
        } else {
            meshes[nm++] = a;
        }
    }
    if (!nm || !out) {
        cli_error("svr views: %s (see 'sdc svr --help')", !nm ? "no mesh given" : "no output given (-o OUT.sdcv)");
        goto done;
    }
    size_t n = strlen(out);
    if (n < 5 || strcmp(out + n - 5, ".sdcv") != 0) {
        cli_error("svr views: the output must end in .sdcv (got '%s')", out);
        goto done;
    }
    if ((size_t)nm * (size_t)K > SDC_SVR_MAX_VIEWS) {
        cli_error("svr views: %d meshes x %ld views is more than %u views", nm, K, SDC_SVR_MAX_VIEWS);
        goto done;
    }
    rc = 1;
    sdc_svr_views v;
    if (sdc_svr_views_alloc(&v, (size_t)nm * (size_t)K, (int)S)) {
        cli_error("svr views: out of memory for %d x %ld views of %ld pixels", nm, K, S);
        goto done;
    }
    size_t px = (size_t)S * (size_t)S;
    for (int s = 0; s < nm; s++) {
        char id[SDC_SVR_MAX_ID + 1];
        if (svr_stem_of(meshes[s], id)) {
            cli_error("%s: the file name does not make a shape id (1..%d printable characters)",
                      meshes[s], SDC_SVR_MAX_ID);
            goto fail;
        }
        sdc_mesh m = { 0 };
        if (cli_read_mesh(meshes[s], &m)) goto fail;
        if (m.nt == 0) {
            cli_error("%s: the mesh is empty (no triangles)", meshes[s]);
            sdc_mesh_free(&m);
            goto fail;
        }
        for (int k = 0; k < K; k++) {
            size_t i = (size_t)s * (size_t)K + (size_t)k;
            memcpy(v.id[i], id, strlen(id) + 1);
            sdc_svr_viewpoint(id, (uint64_t)seed, k, &v.az[i], &v.el[i]);
            sdc_status st = sdc_svr_render(&m, v.az[i], v.el[i], (int)S, (int)threads,
                                           v.pixels + i * px);
            if (st) {
                cli_error("%s: rendering failed: %s", meshes[s],
                          st == SDC_ERR_NUMERIC ? "a coordinate is not finite" : sdc_status_str(st));
                sdc_mesh_free(&m);
                goto fail;
            }
        }
        sdc_mesh_free(&m);
    }
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_svr_views_write(&v, out, &d);
    if (st) {
        cli_error_status(out, st, &d);
        goto fail;
    }
    fprintf(stderr, "sdc: svr views: %zu views (%d shapes x %ld) of %ld x %ld px -> %s\n", v.count,
            nm, K, S, S, out);
    rc = 0;
fail:
    sdc_svr_views_free(&v);
done:
    free(meshes);
    return rc;
}

/* A user's picture as a one-view set: read (PNG), greyscale, fitted to size x size
 * (sdc_svr_image_fit); its id is the file name. SDC_OK, or an error already reported. */
static sdc_status picture_view(const char *path, int size, sdc_svr_views *v)
{
    uint8_t *grey = NULL;
    int w, h;
    memset(v, 0, sizeof *v);
    if (cli_read_png_grey(path, &grey, &w, &h)) return SDC_ERR_FORMAT;
    sdc_status st = sdc_svr_views_alloc(v, 1, size);
    if (!st) st = sdc_svr_image_fit(grey, w, h, size, v->pixels);
    free(grey);
    if (st) {
        cli_error("%s: %s", path, sdc_status_str(st));
        sdc_svr_views_free(v);
        return st;
    }
    if (svr_stem_of(path, v->id[0])) strcpy(v->id[0], "picture");
    return SDC_OK;
}

static int svr_predict(int argc, char **argv)
{
    const char *pos[3] = { NULL, NULL, NULL }, *out = NULL, *model = NULL;
    int npos = 0;
    long view = -1, res = -1, size = 64, threads = cli_default_threads();
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            svr_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0 || strcmp(a, "--out") == 0) {
            if (cli_output("svr predict", argc, argv, &i, &out)) return 2;
        } else if (strcmp(a, "--model") == 0) {
            if (++i >= argc) {
                cli_error("--model needs an SDC model file (.sdcnn)");
                return 2;
            }
            model = argv[i];
        } else if (strcmp(a, "--view") == 0 || strcmp(a, "--res") == 0 ||
                   strcmp(a, "--threads") == 0 || strcmp(a, "--size") == 0) {
            long lo = strcmp(a, "--view") == 0 ? 0 : strcmp(a, "--res") == 0 ? 2
                      : strcmp(a, "--size") == 0 ? 8 : 1;
            long hi = strcmp(a, "--view") == 0 ? (long)SDC_SVR_MAX_VIEWS - 1
                      : strcmp(a, "--size") == 0 ? SDC_SVR_MAX_SIDE : 1024;
            long v;
            if (++i >= argc || cli_parse_long(argv[i], lo, hi, &v)) {
                cli_error("%s needs an integer in %ld..%ld", a, lo, hi);
                return 2;
            }
            if (!strcmp(a, "--view")) view = v;
            else if (!strcmp(a, "--res")) res = v;
            else if (!strcmp(a, "--size")) size = v;
            else threads = v;
        } else if (a[0] == '-' && a[1]) {
            cli_error("svr predict: unknown option '%s' (see 'sdc svr --help')", a);
            return 2;
        } else if (npos < 3) {
            pos[npos++] = a;
        } else {
            cli_error("svr predict: more than VIEWS, ENC and DECODER given");
            return 2;
        }
    }
    size_t n0 = npos ? strlen(pos[0]) : 0;
    const int picture = n0 >= 4 && (strcmp(pos[0] + n0 - 4, ".png") == 0 ||
                                    strcmp(pos[0] + n0 - 4, ".PNG") == 0);
    if (npos != 3 || !out || (view < 0 && !picture) || res < 0) {
        cli_error("svr predict: VIEWS.sdcv (or IMAGE.png) ENC.sdcenc DECODER.sdcdin, --view (with "
                  "views), --res and -o are needed (see 'sdc svr --help')");
        return 2;
    }
    if (picture && view >= 0) {
        cli_error("svr predict: --view picks a view of a .sdcv file, not of a picture");
        return 2;
    }
    int as_sdf = 0, as_mesh = sdc_mesh_format_from_path(out) != SDC_MESH_FORMAT_UNKNOWN;
    if (!as_mesh && cli_grid_output("svr predict", out, &as_sdf)) return 2;
    if (model && !as_mesh) {
        cli_error("svr predict: --model meshes the grid: give a mesh output (.obj .ply .stl .off)");
        return 2;
    }
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_svr_views v;
    sdc_encoder e;
    sdc_din_model m;
    sdc_grid g;
    memset(&e, 0, sizeof e);
    memset(&m, 0, sizeof m);
    memset(&g, 0, sizeof g);
    float *code = NULL, *img = NULL;
    int rc = 1;
    sdc_status st = picture ? picture_view(pos[0], (int)size, &v) : sdc_svr_views_read(&v, pos[0], &d);
    if (picture && st) goto done; /* reported */
    if (picture) view = 0;
    if (st) {
        cli_error_status(pos[0], st, &d);
        goto done;
    }
    if ((size_t)view >= v.count) {
        cli_error("svr predict: --view %ld: %s has %zu views", view, pos[0], v.count);
        rc = 2;
        goto done;
    }
    if ((st = sdc_encoder_read(&e, pos[1], &d))) {
        cli_error_status(pos[1], st, &d);
        goto done;
    }
    if ((st = sdc_din_model_read(&m, pos[2], &d))) {
        cli_error_status(pos[2], st, &d);
        goto done;
    }
    if (e.cfg.in_channels != 1 || e.cfg.code != m.cfg.latent ||
        sdc_enc_input_check(&e.cfg, v.size, v.size)) {
        cli_error("svr predict: the encoder (%d channels, code %d) does not fit these %d-pixel "
                  "greyscale views and this decoder (code %d)", e.cfg.in_channels, e.cfg.code,
                  v.size, m.cfg.latent);
        goto done;
    }
    size_t px = (size_t)v.size * (size_t)v.size;
    code = malloc((size_t)e.cfg.code * sizeof *code);
    img = malloc(px * sizeof *img);
    if (!code || !img) {
        cli_error("svr predict: out of memory");
        goto done;
    }
    for (size_t i = 0; i < px; i++) img[i] = ((float)v.pixels[(size_t)view * px + i] - 127.5f) / 127.5f;
    sdc_sdf_domain dom;
    st = sdc_encoder_forward(&e, img, 1, v.size, v.size, NULL, code, (int)threads);
    if (!st) st = sdc_sdf_domain_ndc(&dom, (size_t)res);
    if (!st) st = sdc_din_predict_grid(&m, code, &dom, (int)threads, &g);
    if (st) {
        cli_error("svr predict: %s", st == SDC_ERR_NUMERIC ? "the predicted SDF is not finite"
                                                            : sdc_status_str(st));
        goto done;
    }
    if (as_mesh) {
        rc = cli_write_sdc_mesh(&g, out, "svr predict", v.id[view], res, (int)threads, model);
        goto done;
    }
    if ((st = cli_write_grid(&g, out, as_sdf, &d))) {
        cli_error_status(out, st, &d);
        goto done;
    }
    printf("%s: %zu^3 nodes (view %ld, shape %s)\n", out, g.nx, view, v.id[view]);
    rc = 0;
done:
    free(code);
    free(img);
    sdc_grid_free(&g);
    sdc_din_free(&m);
    sdc_encoder_free(&e);
    sdc_svr_views_free(&v);
    return rc;
}

int cmd_svr(int argc, char **argv)
{
    if (argc < 2 || cli_is_help(argv[1])) {
        svr_usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (strcmp(argv[1], "views") == 0) return svr_views(argc - 1, argv + 1);
    if (strcmp(argv[1], "train") == 0) return svr_train(argc - 1, argv + 1);
    if (strcmp(argv[1], "predict") == 0) return svr_predict(argc - 1, argv + 1);
    if (strcmp(argv[1], "finetune") == 0) return svr_finetune(argc - 1, argv + 1);
    cli_error("svr: unknown subcommand '%s' (use views, train, finetune or predict; see 'sdc svr "
              "--help')",
              argv[1]);
    return 2;
}
