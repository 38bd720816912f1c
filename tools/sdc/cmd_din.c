/* sdc din sample|train|infer|grid: the deep implicit network of sdc/din.h from the command
 * line (docs/din.md): DeepSDF samples of a mesh, auto-decoder training over sample files with
 * checkpoints, code recovery for an unseen shape and the grid of f(z, .) for the meshers. */
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <errno.h>
#include "cli.h"
#include "sdc/din.h"
#include "sdc/nn.h"
#include "sdc/untangle.h"
#include "sdc/sdcmesh.h"
#include "sdc/train.h"

static void din_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc din sample MESH -o OUT.sdcs [--count N] [--seed S] [--threads T]\n"
            "       sdc din train SAMPLES... -o MODEL.sdcdin [--epochs E] [--latent L] [--width W]\n"
            "                 [--depth D] [--skip K] [--no-weight-norm] [--shapes-per-batch k]\n"
            "                 [--points K] [--lr-net LR] [--lr-code LR] [--halve-every E]\n"
            "                 [--clamp D] [--code-reg X] [--csdf] [--checkpoint CK]\n"
            "                 [--resume CK] [--stop-at E] [--log LOG.csv] [--seed S] [--threads T]\n"
            "                 [--reg eikonal|sdc|ndc|MESHER.sdcnn] [--reg-weight A] [--reg-from E]\n"
            "                 [--reg-shapes k] [--reg-res R] [--reg-points n]\n"
            "                 [--reg-sampling grid|surface|near] [--reg-sigma S] [--plot PNG]\n"
            "                 [--quiet]\n"
            "       sdc din infer MODEL SAMPLES -o OUT.npy --res N [--iters N] [--points K] [--seed S]\n"
            "                 [--threads T]\n"
            "       sdc din grid MODEL --shape J -o OUT.npy --res N [--threads T]\n"
            "       sdc din reconstruct MODEL SAMPLES -o MESH.obj --res N [--iters N] [--points K]\n"
            "                 [--seed S] [--threads T]\n"
            "\n"
            "sample: DeepSDF's training points of MESH in the frame of 'sdc sdf' (normalised,\n"
            "  margin 1/32): surface points with Gaussian offsets (std 0.025 and 0.0079) and 6%%\n"
            "  uniform in the box, exact signed distances [--count default: 100000].\n"
            "train: the auto-decoder over the sample files, one code per file in the given order\n"
            "  [defaults: 200 epochs, latent 64, width 256, depth 5, skip 3, weight norm, 8 shapes x\n"
            "  2048 points a step, lr 5e-4 / 1e-3, clamp 0.05, code-reg 1e-4]; --csdf uses Curriculum\n"
            "  DeepSDF's 5 stages of clamp and hard-sample weight; --checkpoint CK saves the run\n"
            "  after every epoch (atomically), --resume CK continues it (same options and files);\n"
            "  --stop-at E ends the run after epoch E (the schedule is still that of --epochs);\n"
            "  --log appends one CSV row per epoch (a fresh run starts the file, a resumed one\n"
            "  appends; a new file gets the header); --plot draws each epoch's L_SDF and\n"
            "  regulariser term against the step into a PNG (with --log, its earlier rows too).\n"
            "  --reg adds a regulariser from epoch --reg-from (0-based) on, weight --reg-weight\n"
            "  [1], to the first --reg-shapes shapes [1] of every step: eikonal = mean\n"
            "  (|grad f| - 1)^2 at --reg-points [512] of their points (central differences);\n"
            "  sdc / ndc / a model file = L_SDR, the distance of f on a --reg-res^3 grid [32] to\n"
            "  the mesh that frozen mesher extracts from it (cell units), at the grid nodes near\n"
            "  it, or at --reg-points points drawn on it (surface) or moved off it along the\n"
            "  normal by N(0, S^2) cells (near, --reg-sigma [0.5]). A checkpoint saved\n"
            "  before --reg-from resumes with any regulariser: one plain run branches into all.\n"
            "infer: recovers the code of SAMPLES with the decoder frozen (800 Adam steps of 4096\n"
            "  points by default), then\n"
            "  writes f(z, .) on the (N+1)^3 nodes of [-0.5, 0.5]^3, ready for 'sdc mesh'.\n"
            "grid: the same for training shape J's learnt code.\n"
            "reconstruct: infer's code and grid, meshed as 'sdc mesh' does by default (SDC with\n"
            "  the built-in model, the smooth-region gate, no self-intersections).\n");
}

static int opt_long(const char *cmd, char **argv, int argc, int *i, long lo, long hi, long *out)
{
    const char *name = argv[*i];
    if (++*i >= argc || cli_parse_long(argv[*i], lo, hi, out)) {
        cli_error("din %s: %s needs an integer in %ld..%ld", cmd, name, lo, hi);
        return -1;
    }
    return 0;
}

static int opt_double(const char *cmd, char **argv, int argc, int *i, double lo, double hi,
                      double *out)
{
    const char *name = argv[*i];
    if (++*i >= argc || cli_parse_double(argv[*i], out) || !(*out >= lo && *out <= hi)) {
        cli_error("din %s: %s needs a number in [%g, %g]", cmd, name, lo, hi);
        return -1;
    }
    return 0;
}

static int din_sample(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    long v, threads = cli_default_threads();
    sdc_din_sample_options so;
    sdc_din_sample_options_default(&so);
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-o") == 0) {
            if (cli_output("din sample", argc, argv, &i, &out)) return 2;
        } else if (strcmp(a, "--count") == 0) {
            if (opt_long("sample", argv, argc, &i, 1, 1L << 28, &v)) return 2;
            so.count = (size_t)v;
        } else if (strcmp(a, "--seed") == 0) {
            if (opt_long("sample", argv, argc, &i, 0, 0x7fffffffL, &v)) return 2;
            so.seed = (uint64_t)v;
        } else if (strcmp(a, "--threads") == 0) {
            if (opt_long("sample", argv, argc, &i, 1, 1024, &threads)) return 2;
        } else if (cli_argument("din sample", a, &in)) {
            return 2;
        }
    }
    if (!in || !out) {
        cli_error("din sample: %s", !in ? "no input mesh given" : "-o OUT is required");
        return 2;
    }
    so.threads = (int)threads;
    sdc_mesh m = { 0 };
    sdc_din_samples s = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    int rc = 1;
    if (cli_read_mesh(in, &m)) goto done;
    double t0 = cli_now();
    sdc_status st = sdc_din_sample_mesh(&m, NULL, &so, &s, &d);
    if (st) {
        cli_error_status(in, st, &d);
        goto done;
    }
    st = sdc_din_samples_write(&s, out, &d);
    if (st) {
        cli_error_status(out, st, &d);
        goto done;
    }
    printf("%s: %zu samples (%zu inside) in %.2f s\n", out, s.n, s.nneg, cli_now() - t0);
    rc = 0;
done:
    sdc_mesh_free(&m);
    sdc_din_samples_free(&s);
    return rc;
}

/* The loss curve of --plot: L_SDF ("train loss": the plot's font has no f) and the
 * regulariser's term at the end of each epoch, against the Adam step. */
typedef struct loss_curve {
    double *x, *sdf, *reg;
    size_t n, cap;
} loss_curve;

static int curve_push(loss_curve *c, double epoch, double sdf, double reg)
{
    if (c->n == c->cap) {
        size_t cap = c->cap ? 2 * c->cap : 256;
        double *x = realloc(c->x, cap * sizeof *x);
        if (x) c->x = x;
        double *a = realloc(c->sdf, cap * sizeof *a);
        if (a) c->sdf = a;
        double *b = realloc(c->reg, cap * sizeof *b);
        if (b) c->reg = b;
        if (!x || !a || !b) return -1;
        c->cap = cap;
    }
    c->x[c->n] = epoch;
    c->sdf[c->n] = sdf;
    c->reg[c->n] = reg;
    c->n++;
    return 0;
}

static void curve_free(loss_curve *c)
{
    free(c->x);
    free(c->sdf);
    free(c->reg);
}

/* the rows of an existing --log (epoch, ..., sdf_loss, reg_loss, ...); bad rows are skipped */
static void curve_load(loss_curve *c, const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return;
    char line[512];
    while (fgets(line, sizeof line, f)) {
        double e, sdf, reg, loss;
        long long step;
        if (sscanf(line, "%lf,%lld,%lf,%lf,%lf", &e, &step, &loss, &sdf, &reg) == 5 &&
            isfinite(sdf) && isfinite(reg))
            if (curve_push(c, (double)step, sdf, reg)) break;
    }
    fclose(f);
}

/* L_SDF (and the regulariser's term where it acted) against the step, log scale */
static int curve_plot(const loss_curve *c, const char *path)
{
    size_t first = c->n;
    for (size_t i = 0; i < c->n; i++)
        if (c->reg[i] > 0) {
            first = i;
            break;
        }
    sdc_train_plot_series s[2] = {
        { c->x, c->sdf, c->n, { 30, 90, 200 }, "train loss", 0 },
        { c->x + first, c->reg + first, c->n - first, { 200, 60, 40 }, "reg", 0 },
    };
    sdc_diag d = { { 0 }, 0, -1 };
    return sdc_train_plot_png(path, s, first < c->n ? 2 : 1, 800, 400, &d) != SDC_OK;
}

/* The command line of `sdc din train`. */
typedef struct din_train_args {
    const char *out, *ck, *resume, *reg, *log_path, *plot_path;
    const char **files;   /* the sample files, nf of them (argv's strings) */
    size_t nf;
    long threads;
    int quiet, csdf, stop_at, skip_given;
    double clamp;
} din_train_args;

/* Parses argv into *A and *o (files: argc slots, the caller frees). -1 to go on, else the exit
 * status (reported). */
static int parse_din_train(int argc, char **argv, din_train_args *A, sdc_din_train_options *o)
{
    long v;
    double dv;
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-o") == 0) {
            if (cli_output("din train", argc, argv, &i, &A->out)) return 2;
        } else if (strcmp(a, "--epochs") == 0) {
            if (opt_long("train", argv, argc, &i, 1, 1000000, &v)) return 2;
            o->epochs = (int)v;
        } else if (strcmp(a, "--latent") == 0) {
            if (opt_long("train", argv, argc, &i, 1, SDC_DIN_MAX_LATENT, &v)) return 2;
            o->cfg.latent = (int)v;
        } else if (strcmp(a, "--width") == 0) {
            if (opt_long("train", argv, argc, &i, 1, SDC_DIN_MAX_WIDTH, &v)) return 2;
            o->cfg.width = (int)v;
        } else if (strcmp(a, "--depth") == 0) {
            if (opt_long("train", argv, argc, &i, 2, SDC_DIN_MAX_DEPTH, &v)) return 2;
            o->cfg.depth = (int)v;
        } else if (strcmp(a, "--skip") == 0) {
            if (opt_long("train", argv, argc, &i, 0, SDC_DIN_MAX_DEPTH, &v)) return 2;
            o->cfg.skip = (int)v;
            A->skip_given = 1;
        } else if (strcmp(a, "--no-weight-norm") == 0) {
            o->cfg.weight_norm = 0;
        } else if (strcmp(a, "--shapes-per-batch") == 0) {
            if (opt_long("train", argv, argc, &i, 1, 1 << 16, &v)) return 2;
            o->shapes_per_batch = (int)v;
        } else if (strcmp(a, "--points") == 0) {
            if (opt_long("train", argv, argc, &i, 1, 1 << 20, &v)) return 2;
            o->points_per_shape = (int)v;
        } else if (strcmp(a, "--halve-every") == 0) {
            if (opt_long("train", argv, argc, &i, 0, 1000000, &v)) return 2;
            o->lr_halve_every = (int)v;
        } else if (strcmp(a, "--lr-net") == 0) {
            if (opt_double("train", argv, argc, &i, 1e-9, 1, &dv)) return 2;
            o->lr_net = (float)dv;
        } else if (strcmp(a, "--lr-code") == 0) {
            if (opt_double("train", argv, argc, &i, 0, 1, &dv)) return 2;
            o->lr_code = (float)dv;
        } else if (strcmp(a, "--clamp") == 0) {
            if (opt_double("train", argv, argc, &i, 0, 10, &A->clamp)) return 2;
        } else if (strcmp(a, "--code-reg") == 0) {
            if (opt_double("train", argv, argc, &i, 0, 1e6, &dv)) return 2;
            o->code_reg = (float)dv;
        } else if (strcmp(a, "--stop-at") == 0) {
            if (opt_long("train", argv, argc, &i, 1, 1000000, &v)) return 2;
            A->stop_at = (int)v;
        } else if (strcmp(a, "--csdf") == 0) {
            A->csdf = 1;
        } else if (strcmp(a, "--checkpoint") == 0) {
            if (++i >= argc) return 2;
            A->ck = argv[i];
        } else if (strcmp(a, "--resume") == 0) {
            if (++i >= argc) return 2;
            A->resume = argv[i];
        } else if (strcmp(a, "--seed") == 0) {
            if (opt_long("train", argv, argc, &i, 0, 0x7fffffffL, &v)) return 2;
            o->seed = (uint64_t)v;
        } else if (strcmp(a, "--threads") == 0) {
            if (opt_long("train", argv, argc, &i, 1, 1024, &A->threads)) return 2;
        } else if (strcmp(a, "--reg") == 0) {
            if (++i >= argc) return 2;
            A->reg = argv[i];
        } else if (strcmp(a, "--reg-weight") == 0) {
            if (opt_double("train", argv, argc, &i, 1e-12, 1e12, &dv)) return 2;
            o->reg_weight = (float)dv;
        } else if (strcmp(a, "--reg-from") == 0) {
            if (opt_long("train", argv, argc, &i, 0, 1000000, &v)) return 2;
            o->reg_from = (int)v;
        } else if (strcmp(a, "--reg-shapes") == 0) {
            if (opt_long("train", argv, argc, &i, 1, 1 << 16, &v)) return 2;
            o->reg_shapes = (int)v;
        } else if (strcmp(a, "--reg-res") == 0) {
            if (opt_long("train", argv, argc, &i, 4, 256, &v)) return 2;
            o->reg_res = (int)v;
        } else if (strcmp(a, "--reg-points") == 0) {
            if (opt_long("train", argv, argc, &i, 1, 1 << 24, &v)) return 2;
            o->reg_points = (int)v;
        } else if (strcmp(a, "--reg-sampling") == 0) {
            if (++i >= argc || (strcmp(argv[i], "grid") && strcmp(argv[i], "surface") &&
                                strcmp(argv[i], "near"))) {
                cli_error("din train: --reg-sampling needs grid, surface or near");
                return 2;
            }
            o->reg_sampling = argv[i][0] == 'g' ? SDC_DIN_SDR_GRID
                             : argv[i][0] == 's' ? SDC_DIN_SDR_SURFACE : SDC_DIN_SDR_NEAR;
        } else if (strcmp(a, "--reg-sigma") == 0) {
            if (opt_double("train", argv, argc, &i, 0, 100, &dv)) return 2;
            o->reg_sigma = (float)dv;
        } else if (strcmp(a, "--log") == 0) {
            if (++i >= argc) return 2;
            A->log_path = argv[i];
        } else if (strcmp(a, "--plot") == 0) {
            if (++i >= argc) return 2;
            A->plot_path = argv[i];
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            A->quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            cli_error("din train: unknown option '%s'", a);
            return 2;
        } else {
            A->files[A->nf++] = a;
        }
    }
    if (A->nf == 0 || !A->out) {
        cli_error("din train: %s", A->nf == 0 ? "no sample files given" : "-o MODEL is required");
        return 2;
    }
    /* the default skip layer (3) follows a shallower --depth; a given --skip is checked */
    if (!A->skip_given && o->cfg.skip > o->cfg.depth) o->cfg.skip = o->cfg.depth / 2 + 1;
    if (A->csdf) sdc_din_curriculum_csdf(o);
    if (A->clamp >= 0)
        for (int k = 0; k < o->nstages; k++) o->stage[k].delta = (float)A->clamp;
    o->threads = (int)A->threads;
    return -1;
}

/* --reg: eikonal, or the mesh regulariser through a built-in model (sdc, ndc) or a model file
 * into *mesher. -1 to go on, else the exit status (reported). */
static int din_train_reg(const char *reg, sdc_din_train_options *o, sdc_nn_model *mesher)
{
    if (!reg) return -1;
    if (strcmp(reg, "eikonal") == 0) {
        o->reg = SDC_DIN_REG_EIKONAL;
        return -1;
    }
    sdc_diag md = { { 0 }, 0, -1 };
    int builtin = strcmp(reg, "sdc") == 0 || strcmp(reg, "ndc") == 0;
    sdc_status ms = builtin ? sdc_nn_model_builtin(mesher, strcmp(reg, "sdc") == 0
                                                               ? "sdc-default"
                                                               : "ndc-default", &md)
                            : sdc_nn_model_read(mesher, reg, &md);
    if (ms) {
        cli_error_status(builtin ? "built-in model" : reg, ms, &md);
        return 1;
    }
    o->reg = SDC_DIN_REG_MESH;
    o->reg_mesher = mesher;
    return -1;
}

static int din_train_run(const din_train_args *A, const sdc_din_train_options *opt);

static int din_train(int argc, char **argv)
{
    din_train_args A;
    memset(&A, 0, sizeof A);
    A.threads = cli_default_threads();
    A.clamp = -1;
    A.files = calloc((size_t)argc, sizeof *A.files);
    if (!A.files) {
        cli_error("din train: out of memory");
        return 1;
    }
    sdc_din_train_options o;
    sdc_din_train_options_default(&o);
    sdc_nn_model mesher;
    memset(&mesher, 0, sizeof mesher);
    int rc = parse_din_train(argc, argv, &A, &o);
    if (rc < 0) rc = din_train_reg(A.reg, &o, &mesher);
    if (rc < 0) {
        sdc_diag od = { { 0 }, 0, -1 };
        if (sdc_din_train_options_check(&o, &od)) {
            cli_error("din train: %s", od.msg);
            rc = 2;
        }
    }
    if (rc < 0) rc = din_train_run(&A, &o);
    sdc_nn_model_free(&mesher);
    free(A.files);
    return rc;
}

/* The run: samples, trainer, resume, the epochs with their log, plot and checkpoints, the
 * model. Returns the exit status. */
static int din_train_run(const din_train_args *A, const sdc_din_train_options *opt)
{
    const sdc_din_train_options o = *opt;
    const char *out = A->out, *ck = A->ck, *resume = A->resume, *log_path = A->log_path,
               *plot_path = A->plot_path;
    const char **files = A->files;
    const size_t nf = A->nf;
    const int quiet = A->quiet, stop_at = A->stop_at;
    loss_curve curve = { NULL, NULL, NULL, 0, 0 };
    FILE *logf = NULL;
    int rc;
    rc = 1;
    sdc_din_samples *sh = calloc(nf, sizeof *sh);
    sdc_din_trainer *t = NULL;
    sdc_diag d = { { 0 }, 0, -1 };
    if (!sh) {
        cli_error("din train: out of memory");
        goto done;
    }
    for (size_t k = 0; k < nf; k++) {
        sdc_status st = sdc_din_samples_read(&sh[k], files[k], &d);
        if (st) {
            cli_error_status(files[k], st, &d);
            goto done;
        }
    }
    sdc_status st = sdc_din_trainer_create(&t, &o, sh, nf, &d);
    if (st) {
        cli_error_status("din train", st, &d);
        rc = st == SDC_ERR_INVALID ? 2 : 1;
        goto done;
    }
    if (resume) {
        st = sdc_din_trainer_resume(t, resume, &d);
        if (st) {
            cli_error_status(resume, st, &d);
            goto done;
        }
    }
    if (log_path) {
        /* a fresh run starts the log; a resumed one appends to it (a header when it is new) */
        logf = fopen(log_path, resume ? "a" : "w");
        if (!logf) {
            cli_error("%s: cannot open the log: %s", log_path, strerror(errno));
            goto done;
        }
        if (fseek(logf, 0, SEEK_END) == 0 && ftell(logf) == 0)
            fprintf(logf, "epoch,step,loss,sdf_loss,reg_loss,lr_net,lr_code,delta,eps,seconds\n");
        else if (plot_path)
            curve_load(&curve, log_path); /* the epochs before this run, for the plot */
    }
    if (!quiet)
        printf("din: %zu shapes, %zu parameters, epochs %d..%d\n", nf,
               sdc_din_trainer_model(t)->nparams, sdc_din_trainer_epochs_done(t) + 1, o.epochs);
    double t0 = cli_now();
    const int last = stop_at > 0 && stop_at < o.epochs ? stop_at : o.epochs;
    while (sdc_din_trainer_epochs_done(t) < last) {
        sdc_din_epoch_stats es;
        st = sdc_din_trainer_epoch(t, &es);
        if (st) {
            cli_error("din train: epoch %d: %s", sdc_din_trainer_epochs_done(t) + 1, sdc_status_str(st));
            goto done;
        }
        if (!quiet && (es.epoch % 10 == 0 || es.epoch + 1 == last))
            printf("  epoch %5d  loss %.6f  sdf %.6f  reg %.6f  lr %.2e/%.2e  delta %.4f eps %.2f  %.1f s\n",
                   es.epoch + 1, es.loss, es.sdf_loss, es.reg_loss, es.lr_net, es.lr_code,
                   es.delta, es.eps, cli_now() - t0);
        if (plot_path) {
            if (curve_push(&curve, (double)es.step, es.sdf_loss, es.reg_loss) ||
                curve_plot(&curve, plot_path)) {
                cli_error("%s: cannot write the loss plot", plot_path);
                goto done;
            }
        }
        if (logf) {
            fprintf(logf, "%d,%lld,%.9g,%.9g,%.9g,%.6g,%.6g,%.6g,%.3g,%.3f\n", es.epoch + 1,
                    es.step, es.loss, es.sdf_loss, es.reg_loss, es.lr_net, es.lr_code,
                    (double)es.delta, (double)es.eps, cli_now() - t0);
            fflush(logf);
        }
        if (ck) {
            st = sdc_din_trainer_save(t, ck, &d);
            if (st) {
                cli_error_status(ck, st, &d);
                goto done;
            }
        }
    }
    st = sdc_din_model_write(sdc_din_trainer_model(t), out, &d);
    if (st) {
        cli_error_status(out, st, &d);
        goto done;
    }
    if (!quiet) printf("%s: written\n", out);
    rc = 0;
done:
    if (logf && fclose(logf) != 0 && rc == 0) {
        cli_error("%s: cannot write the log", log_path);
        rc = 1;
    }
    sdc_din_trainer_free(t);
    curve_free(&curve);
    if (sh)
        for (size_t k = 0; k < nf; k++) sdc_din_samples_free(&sh[k]);
    free(sh);
    return rc;
}

/* din reconstruct's mesh of the predicted grid g, as `sdc mesh` meshes it by default (SDC with
 * the built-in model, the gate, untangled), written to out. Returns the exit status. */
/* mode: 0 grid (--shape J), 1 infer (a grid from SAMPLES), 2 reconstruct (a mesh from SAMPLES) */
static int din_grid(int argc, char **argv, int mode)
{
    const int infer = mode != 0, mesh_out = mode == 2;
    const char *cmd = mesh_out ? "reconstruct" : infer ? "infer" : "grid";
    const char *model = NULL, *samples = NULL, *out = NULL;
    long v, res = -1, shape = -1, threads = cli_default_threads();
    sdc_din_infer_options io;
    sdc_din_infer_options_default(&io);
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-o") == 0) {
            if (cli_output(mesh_out ? "din reconstruct" : infer ? "din infer" : "din grid", argc,
                           argv, &i, &out))
                return 2;
        } else if (strcmp(a, "--res") == 0) {
            if (opt_long(cmd, argv, argc, &i, 1, 1289, &res)) return 2;
        } else if (!infer && strcmp(a, "--shape") == 0) {
            if (opt_long(cmd, argv, argc, &i, 0, SDC_DIN_MAX_SHAPES, &shape)) return 2;
        } else if (infer && strcmp(a, "--iters") == 0) {
            if (opt_long(cmd, argv, argc, &i, 1, 1000000, &v)) return 2;
            io.iters = (int)v;
        } else if (infer && strcmp(a, "--points") == 0) {
            if (opt_long(cmd, argv, argc, &i, 1, 1 << 20, &v)) return 2;
            io.points = (int)v;
        } else if (infer && strcmp(a, "--seed") == 0) {
            if (opt_long(cmd, argv, argc, &i, 0, 0x7fffffffL, &v)) return 2;
            io.seed = (uint64_t)v;
        } else if (strcmp(a, "--threads") == 0) {
            if (opt_long(cmd, argv, argc, &i, 1, 1024, &threads)) return 2;
        } else if (a[0] == '-' && a[1]) {
            cli_error("din %s: unknown option '%s'", cmd, a);
            return 2;
        } else if (!model) {
            model = a;
        } else if (infer && !samples) {
            samples = a;
        } else {
            cli_error("din %s: unexpected argument '%s'", cmd, a);
            return 2;
        }
    }
    if (!model || !out || res < 0 || (infer && !samples) || (!infer && shape < 0)) {
        cli_error("din %s: MODEL%s, -o OUT and --res N are required", cmd,
                  infer ? ", SAMPLES" : ", --shape J");
        return 2;
    }
    int as_sdf = 0;
    if (mesh_out) {
        const char *dot = strrchr(out, '.');
        if (!dot || (strcmp(dot, ".obj") && strcmp(dot, ".ply") && strcmp(dot, ".stl") &&
                     strcmp(dot, ".off"))) {
            cli_error("din reconstruct: -o needs a mesh file (.obj, .ply, .stl or .off), not '%s'",
                      out);
            return 2;
        }
    } else if (cli_grid_output(infer ? "din infer" : "din grid", out, &as_sdf)) {
        return 2;
    }
    io.threads = (int)threads;
    sdc_din_model m = { 0 };
    sdc_din_samples s = { 0 };
    sdc_grid g = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    float *code = NULL;
    int rc = 1;
    sdc_status st = sdc_din_model_read(&m, model, &d);
    if (st) {
        cli_error_status(model, st, &d);
        goto done;
    }
    const int L = m.cfg.latent;
    code = calloc((size_t)(L > 0 ? L : 1), sizeof *code);
    if (!code) {
        cli_error("din %s: out of memory", cmd);
        goto done;
    }
    if (infer) {
        st = sdc_din_samples_read(&s, samples, &d);
        if (st) {
            cli_error_status(samples, st, &d);
            goto done;
        }
        double loss = 0, t0 = cli_now();
        st = sdc_din_infer_code(&m, &s, &io, code, &loss);
        if (st) {
            cli_error("din infer: recovering the code of %s: %s", samples, sdc_status_str(st));
            goto done;
        }
        printf("%s: code recovered in %d steps (%.2f s), L_SDF %.6f\n", samples, io.iters,
               cli_now() - t0, loss);
    } else {
        if ((size_t)shape >= m.nshapes) {
            cli_error("din grid: --shape %ld: the model has %zu shapes", shape, m.nshapes);
            rc = 2;
            goto done;
        }
        if (L > 0) memcpy(code, m.codes + (size_t)shape * (size_t)L, (size_t)L * sizeof *code);
    }
    sdc_sdf_domain dom;
    st = sdc_sdf_domain_ndc(&dom, (size_t)res);
    if (!st) st = sdc_din_predict_grid(&m, code, &dom, (int)threads, &g);
    if (st) {
        cli_error("din %s: predicting the grid: %s", cmd, sdc_status_str(st));
        goto done;
    }
    if (mesh_out) {
        rc = cli_write_sdc_mesh(&g, out, "din reconstruct", samples, res, (int)threads, NULL);
        goto done;
    }
    st = cli_write_grid(&g, out, as_sdf, &d);
    if (st) {
        cli_error_status(out, st, &d);
        goto done;
    }
    printf("%s: %zu^3 nodes\n", out, g.nx);
    rc = 0;
done:
    sdc_din_free(&m);
    sdc_din_samples_free(&s);
    sdc_grid_free(&g);
    free(code);
    return rc;
}

int cmd_din(int argc, char **argv)
{
    if (argc < 2 || cli_is_help(argv[1])) {
        din_usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    for (int i = 2; i < argc; i++)
        if (cli_is_help(argv[i])) {
            din_usage(stdout);
            return 0;
        }
    if (strcmp(argv[1], "sample") == 0) return din_sample(argc, argv);
    if (strcmp(argv[1], "train") == 0) return din_train(argc, argv);
    if (strcmp(argv[1], "infer") == 0) return din_grid(argc, argv, 1);
    if (strcmp(argv[1], "reconstruct") == 0) return din_grid(argc, argv, 2);
    if (strcmp(argv[1], "grid") == 0) return din_grid(argc, argv, 0);
    cli_error("din: unknown step '%s' (sample, train, infer or grid)", argv[1]);
    return 2;
}
