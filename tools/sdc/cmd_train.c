/* sdc train --data MANIFEST --out DIR: self-supervised training of the SDC network, or with
 * --supervised the supervised NDC baseline (docs/ndc.md). The loop lives in the library
 * (sdc_train_run, with the library's own loss); this file parses options, prints progress and
 * handles the time limit and SIGINT/SIGTERM. */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include "cli.h"
#ifdef SDC_WITH_MPI
#include <mpi.h>
#endif
#include "sdc/train.h"

static void train_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc train --data MANIFEST --out DIR [--config FILE] [--resume]\n"
            "                 [--epochs E] [--threads T] [--seed S] [--width W]\n"
            "                 [--max-shapes N] [--time-limit SECONDS] [--set KEY=VALUE]...\n"
            "                 [--supervised] [--init MODEL] [--quiet]\n"
            "\n"
            "Trains the SDC vertex network on the train split of a dataset manifest\n"
            "(docs/dataset.md), validating on its val split after every epoch. docs/training.md\n"
            "describes the configuration keys, the files written and resuming.\n"
            "  --data MANIFEST   tab-separated manifest (data/dataset/manifest.tsv)\n"
            "  --out DIR         run folder (created): config.txt checkpoint.sdct model.sdcnn\n"
            "                    log.csv val.csv loss.png\n"
            "  --config FILE     key = value configuration (defaults: docs/training.md)\n"
            "  --resume          continue DIR's run exactly from its last checkpoint (its\n"
            "                    config.txt is used; --epochs, --threads, --time-limit and\n"
            "                    --set of epochs/max_steps/checkpoint_*/val_* may be given)\n"
            "  --epochs E        epochs in all (overrides the config)\n"
            "  --threads T       worker threads [default: all processors]\n"
            "  --seed S          random seed (initialisation, order, augmentation, noise)\n"
            "  --width W         hidden channels of the network [config default: 64]\n"
            "  --max-shapes N    use only the first N training shapes\n"
            "  --time-limit S    stop cleanly (checkpoint) after S seconds; resume later\n"
            "  --set KEY=VALUE   any configuration key (repeatable)\n"
            "  --supervised      the supervised NDC baseline (config key supervised = 1):\n"
            "                    linear head, masked MSE against ground-truth DC vertices of\n"
            "                    the manifest's meshes (docs/ndc.md); writes gt_times.csv\n"
            "  --init MODEL      start from MODEL's weights (a .sdcnn file, or builtin:NAME such\n"
            "                    as builtin:sdc-default): fine-tuning; same width and head\n"
            "  --quiet           no progress lines (warnings and errors only)\n"
            "SIGINT/SIGTERM also stop cleanly at the next step. The same data, seed and config\n"
            "give the same model bytes, with or without interruptions.\n");
}

static volatile sig_atomic_t g_signal = 0;
static void on_signal(int sig) { g_signal = sig; }

typedef struct cli_ctx {
    double t_start, time_limit, last_print;
    int quiet;
    long epochs;
    int stopped_by;  /* 1: time limit, 2: signal */
    int supervised;
    size_t gt_count; /* ground-truth computations and their total time */
    double gt_seconds;
} cli_ctx;

static void fmt_duration(char *buf, size_t n, double s)
{
    if (!isfinite(s) || s < 0) snprintf(buf, n, "?");
    else if (s < 90) snprintf(buf, n, "%.0fs", s);
    else if (s < 5400) snprintf(buf, n, "%.0fm%02.0fs", floor(s / 60), fmod(s, 60));
    else snprintf(buf, n, "%.0fh%02.0fm", floor(s / 3600), floor(fmod(s, 3600) / 60));
}

static void on_event(void *vctx, const sdc_train_event *ev)
{
    cli_ctx *c = vctx;
    double now = cli_now();
    switch (ev->kind) {
    case SDC_TRAIN_EVENT_WARNING:
        fprintf(stderr, "sdc: warning: %s\n", ev->message);
        break;
    case SDC_TRAIN_EVENT_START:
        if (!c->quiet)
            fprintf(stderr, "train: %zu items per epoch (shape x resolution), %zu val items, "
                            "%lld steps in all, starting at step %lld (epoch %ld)\n",
                    ev->items, ev->val_items, ev->steps_total, ev->step, ev->epoch + 1);
        break;
    case SDC_TRAIN_EVENT_GT:
        c->gt_count++;
        c->gt_seconds += ev->gt_seconds;
        if (!c->quiet)
            fprintf(stderr, "gt: %s at %d^3: %zu of %zu cells with a target, %.3f s (mesh and "
                            "BVH %.3f s)\n",
                    ev->shape_id, ev->res, ev->gt_targets, ev->cells, ev->gt_seconds,
                    ev->gt_mesh_seconds);
        break;
    case SDC_TRAIN_EVENT_STEP:
        if (!c->quiet && (now - c->last_print >= 5.0 || ev->step == ev->steps_total ||
                          ev->step % (long long)ev->items == 0)) {
            char eta[32];
            double left = (double)(ev->steps_total - ev->step) / ev->steps_per_s;
            fmt_duration(eta, sizeof eta, left);
            if (c->supervised)
                fprintf(stderr,
                        "epoch %ld/%ld step %lld/%lld  L_sup %.6f  lr %.3g  cells %zu  "
                        "targets %zu  %.2f shapes/s  ETA %s\n",
                        ev->epoch + 1, c->epochs, ev->step, ev->steps_total, ev->loss.total,
                        ev->lr, ev->cells, ev->loss.band_nodes, ev->steps_per_s, eta);
            else
                fprintf(stderr,
                        "epoch %ld/%ld step %lld/%lld  L %.5f  L_D %.5f  L_N %.4f  lr %.3g  "
                        "cells %zu  %.2f shapes/s  ETA %s\n",
                        ev->epoch + 1, c->epochs, ev->step, ev->steps_total, ev->loss.total,
                        ev->loss.dist, ev->loss.normal, ev->lr, ev->cells, ev->steps_per_s,
                        eta);
            c->last_print = now;
        }
        break;
    case SDC_TRAIN_EVENT_VALIDATION:
        if (!c->quiet) {
            fprintf(stderr, "val epoch %ld: L %.5f  L_D %.5f  L_N %.4f (DC: L %.5f L_D %.5f L_N %.4f; "
                            "%zu grids)", ev->epoch + 1, ev->loss.total, ev->loss.dist,
                    ev->loss.normal, ev->val_loss_dc.total, ev->val_loss_dc.dist,
                    ev->val_loss_dc.normal, ev->val_items);
            if (c->supervised) fprintf(stderr, "  L_sup %.6f", ev->val_loss_sup);
            if (ev->val_measured && isfinite(ev->val_cd_dc))
                fprintf(stderr, "  vs GT: CD %.3f NC %.2f%% (DC: CD %.3f NC %.2f%%; CD x1e3, "
                                "%zu shapes)",
                        1e3 * ev->val_cd, 100 * ev->val_nc, 1e3 * ev->val_cd_dc,
                        100 * ev->val_nc_dc, ev->val_measured);
            else if (ev->val_measured)
                fprintf(stderr, "  vs the DC mesh (no GT mesh): CD %.3f NC %.2f%% (CD x1e3, "
                                "%zu shapes)",
                        1e3 * ev->val_cd, 100 * ev->val_nc, ev->val_measured);
            fputc('\n', stderr);
        }
        break;
    case SDC_TRAIN_EVENT_CHECKPOINT:
        break;
    }
}

static int should_stop(void *vctx, long long step)
{
    cli_ctx *c = vctx;
    (void)step;
    if (g_signal) {
        c->stopped_by = 2;
        return SDC_TRAIN_STOP;
    }
    if (c->time_limit > 0 && cli_now() - c->t_start >= c->time_limit) {
        c->stopped_by = 1;
        return SDC_TRAIN_STOP;
    }
    return SDC_TRAIN_CONTINUE;
}

/* Reads a config file into cfg (on top of its current values); prints errors. */
static int load_config(const char *path, sdc_train_config *cfg)
{
    unsigned char *data = NULL;
    size_t size = 0;
    sdc_diag d;
    memset(&d, 0, sizeof d);
    sdc_status st = sdc_read_file(path, (size_t)1 << 20, &data, &size, &d);
    if (st) {
        cli_error_status(path, st, &d);
        return -1;
    }
    memset(&d, 0, sizeof d);
    st = sdc_train_config_parse(cfg, (const char *)data, size, &d);
    free(data);
    if (st) {
        cli_error("%s:%ld: %s", path, d.line, d.msg);
        return -1;
    }
    return 0;
}

#define MAX_SETS 64

/* The command line. */
typedef struct train_args {
    const char *data, *out, *config, *seed, *init;
    const char *sets[MAX_SETS];
    int nsets, resume, quiet, supervised;
    long threads, epochs, width, max_shapes;
    double time_limit;
} train_args;

/* Parses and checks the options. Returns -1 to go on, else the exit status (0 after --help,
 * 2 a usage error, already reported). */
static int parse_train_args(int argc, char **argv, train_args *A)
{
    memset(A, 0, sizeof *A);
    A->threads = cli_default_threads();
    A->epochs = A->width = A->max_shapes = -1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int more = i + 1 < argc;
        if (cli_is_help(a)) {
            train_usage(stdout);
            return 0;
        } else if (strcmp(a, "--data") == 0 && more) {
            A->data = argv[++i];
        } else if ((strcmp(a, "--out") == 0 || strcmp(a, "-o") == 0) && more) {
            if (cli_output("train", argc, argv, &i, &A->out)) return 2;
        } else if (strcmp(a, "--config") == 0 && more) {
            A->config = argv[++i];
        } else if (strcmp(a, "--supervised") == 0) {
            A->supervised = 1;
        } else if (strcmp(a, "--init") == 0 && more) {
            A->init = argv[++i];
        } else if (strcmp(a, "--resume") == 0) {
            A->resume = 1;
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            A->quiet = 1;
        } else if (strcmp(a, "--epochs") == 0) {
            if (!more || cli_parse_long(argv[++i], 0, 1000000000L, &A->epochs)) {
                cli_error("--epochs needs an integer >= 0");
                return 2;
            }
        } else if (strcmp(a, "--threads") == 0) {
            if (!more || cli_parse_long(argv[++i], 1, 1024, &A->threads)) {
                cli_error("--threads needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "--width") == 0) {
            if (!more || cli_parse_long(argv[++i], 1, 1024, &A->width)) {
                cli_error("--width needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "--max-shapes") == 0) {
            if (!more || cli_parse_long(argv[++i], 1, 1000000000L, &A->max_shapes)) {
                cli_error("--max-shapes needs an integer >= 1");
                return 2;
            }
        } else if (strcmp(a, "--seed") == 0 && more) {
            A->seed = argv[++i];
        } else if (strcmp(a, "--time-limit") == 0) {
            if (!more || cli_parse_double(argv[++i], &A->time_limit) || A->time_limit <= 0) {
                cli_error("--time-limit needs a positive number of seconds");
                return 2;
            }
        } else if (strcmp(a, "--set") == 0 && more) {
            if (A->nsets == MAX_SETS) {
                cli_error("too many --set options");
                return 2;
            }
            A->sets[A->nsets++] = argv[++i];
        } else if (a[0] == '-' && a[1]) {
            if (!more && (strcmp(a, "--data") == 0 || strcmp(a, "--out") == 0 ||
                          strcmp(a, "-o") == 0 || strcmp(a, "--config") == 0 ||
                          strcmp(a, "--seed") == 0 || strcmp(a, "--set") == 0 ||
                          strcmp(a, "--init") == 0))
                cli_error("%s needs a value", a);
            else
                cli_error("unknown option '%s' (run 'sdc train --help')", a);
            return 2;
        } else {
            cli_error("unexpected argument '%s' (run 'sdc train --help')", a);
            return 2;
        }
    }
    if (!A->data) {
        cli_error("no manifest given (--data MANIFEST)");
        return 2;
    }
    if (!A->out) {
        cli_error("no run folder given (--out DIR)");
        return 2;
    }
    if (A->resume && (A->config || A->width >= 0 || A->max_shapes >= 0 || A->seed ||
                      A->supervised || A->init)) {
        cli_error("--resume continues the run in %s with its config.txt: --config, --width, "
                  "--seed, --max-shapes, --supervised and --init cannot change it", A->out);
        return 2;
    }
    return -1;
}

/* The run folder: a checkpoint to resume from, or none to start afresh. Returns -1 to go on,
 * else the exit status (reported). */
static int check_run_folder(const train_args *A)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/checkpoint.sdct", A->out);
    struct stat sb;
    int have_ckpt = stat(path, &sb) == 0;
    if (A->resume && !have_ckpt) {
        cli_error("%s: no checkpoint to resume from", path);
        return 1;
    }
    if (!A->resume && have_ckpt) {
        cli_error("%s already holds a run (checkpoint.sdct): pass --resume to continue it, or "
                  "choose a new --out", A->out);
        return 2;
    }
    return -1;
}

/* The configuration: the defaults, the run's config.txt on resume or --config, then the
 * options and --set. Returns -1 to go on, else the exit status (reported). */
static int build_config(const train_args *A, sdc_train_config *cfg)
{
    char path[4096];
    sdc_train_config_default(cfg);
    if (A->resume) {
        snprintf(path, sizeof path, "%s/config.txt", A->out);
        if (load_config(path, cfg)) return 1;
    } else if (A->config && load_config(A->config, cfg)) {
        return 2;
    }
    sdc_diag d;
    memset(&d, 0, sizeof d);
    char num[32];
    if (A->epochs >= 0) cfg->epochs = A->epochs;
    if (A->width >= 0) cfg->width = (int)A->width;
    if (A->max_shapes >= 0) cfg->max_shapes = A->max_shapes;
    if (A->supervised) cfg->supervised = 1;
    if (A->seed && sdc_train_config_set(cfg, "seed", A->seed, &d)) {
        cli_error("--seed: %s", d.msg);
        return 2;
    }
    for (int s = 0; s < A->nsets; s++) {
        const char *eq = strchr(A->sets[s], '=');
        if (!eq || eq == A->sets[s] || (size_t)(eq - A->sets[s]) >= sizeof num) {
            cli_error("--set needs KEY=VALUE, not '%s'", A->sets[s]);
            return 2;
        }
        memcpy(num, A->sets[s], (size_t)(eq - A->sets[s]));
        num[eq - A->sets[s]] = 0;
        if (sdc_train_config_set(cfg, num, eq + 1, &d)) {
            cli_error("--set %s", d.msg);
            return 2;
        }
    }
    if (sdc_train_config_check(cfg, &d)) {
        cli_error("configuration: %s", d.msg);
        return 2;
    }
    return -1;
}

/* ---- across processes (sdc-mpi, built by `make mpi`; docs/training.md) ---------------------
 * Under MPI every rank runs this same command; rank 0 owns --out, rank r > 0 works in
 * OUT/.rank-r (on --resume it starts from copies of rank 0's checkpoint and logs, so any rank
 * count can continue any run), prints nothing but errors, and an error on any rank aborts the
 * job (the others would wait in the allreduce forever). */
typedef struct ranks_ctx {
    int rank, size;
    char dir[4096];
} ranks_ctx;

#ifdef SDC_WITH_MPI
static sdc_status mpi_allreduce(void *comm, float *data, size_t n)
{
    (void)comm;
    while (n) {
        int c = n > (size_t)1 << 28 ? 1 << 28 : (int)n;
        if (MPI_Allreduce(MPI_IN_PLACE, data, c, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD) != MPI_SUCCESS)
            return SDC_ERR_IO;
        data += c;
        n -= (size_t)c;
    }
    return SDC_OK;
}

/* copies OUT/name into the rank's folder (missing files are fine) */
static int copy_file(const char *from_dir, const char *to_dir, const char *name)
{
    char a[4096], b[4096];
    snprintf(a, sizeof a, "%s/%s", from_dir, name);
    snprintf(b, sizeof b, "%s/%s", to_dir, name);
    FILE *in = fopen(a, "rb");
    if (!in) return 0;
    FILE *out = fopen(b, "wb");
    if (!out) {
        fclose(in);
        return -1;
    }
    char buf[65536];
    size_t k;
    int bad = 0;
    while ((k = fread(buf, 1, sizeof buf, in)) > 0)
        if (fwrite(buf, 1, k, out) != k) bad = 1;
    fclose(in);
    if (fclose(out) != 0) bad = 1;
    return bad ? -1 : 0;
}
#endif

/* The rank's run folder (rank 0: --out). 0, or the exit status (reported). */
static int rank_folder(const train_args *A, ranks_ctx *R)
{
    snprintf(R->dir, sizeof R->dir, "%s", A->out);
#ifdef SDC_WITH_MPI
    if (R->rank > 0) {
        snprintf(R->dir, sizeof R->dir, "%s/.rank-%d", A->out, R->rank);
        if (mkdir(R->dir, 0777) != 0 && errno != EEXIST) {
            cli_error("rank %d: cannot create %s: %s", R->rank, R->dir, strerror(errno));
            return 1;
        }
        static const char *const files[] = { "checkpoint.sdct", "config.txt", "log.csv",
                                             "val.csv", "gt_times.csv" };
        for (size_t k = 0; A->resume && k < sizeof files / sizeof files[0]; k++)
            if (copy_file(A->out, R->dir, files[k])) {
                cli_error("rank %d: cannot copy %s/%s to %s", R->rank, A->out, files[k], R->dir);
                return 1;
            }
    }
#else
    (void)A;
#endif
    return 0;
}

static int train_main(int argc, char **argv, ranks_ctx *R);

int cmd_train(int argc, char **argv)
{
    ranks_ctx R;
    memset(&R, 0, sizeof R);
    R.size = 1;
#ifdef SDC_WITH_MPI
    int provided;
    if (MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
        cli_error("train: MPI_Init failed");
        return 1;
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &R.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &R.size);
    int rc = train_main(argc, argv, &R);
    if (R.size > 1) {
        /* a rank that failed takes the others down with it */
        int worst = rc, any = 0;
        MPI_Allreduce(&worst, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
        if (any && !rc) rc = any;
    }
    MPI_Finalize();
    return rc;
#else
    return train_main(argc, argv, &R);
#endif
}

static int train_main(int argc, char **argv, ranks_ctx *R)
{
    train_args Av, *A = &Av;
    int rc = parse_train_args(argc, argv, A);
    if (rc >= 0) return rc;
    if ((rc = check_run_folder(A)) >= 0) return rc;
    sdc_train_config cfg;
    if ((rc = build_config(A, &cfg)) >= 0) return rc;
    sdc_diag d;
    sdc_nn_model init_model = { 0 };
    if (A->init) {
        sdc_diag md = { { 0 }, 0, -1 };
        sdc_status ms = strncmp(A->init, "builtin:", 8) == 0
                            ? sdc_nn_model_builtin(&init_model, A->init + 8, &md)
                            : sdc_nn_model_read(&init_model, A->init, &md);
        if (ms) {
            cli_error_status(A->init, ms, &md);
            return 1;
        }
    }
    if (mkdir(A->out, 0777) != 0 && errno != EEXIST) {
        sdc_nn_model_free(&init_model);
        cli_error("cannot create %s: %s", A->out, strerror(errno));
        return 1;
    }
    if ((rc = rank_folder(A, R))) {
        sdc_nn_model_free(&init_model);
        return rc;
    }
    cli_ctx c;
    memset(&c, 0, sizeof c);
    c.t_start = cli_now();
    c.last_print = c.t_start;
    c.time_limit = A->time_limit;
    c.quiet = A->quiet || R->rank > 0;
    c.epochs = cfg.epochs;
    c.supervised = cfg.supervised;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sdc_train_hooks hooks = { NULL, NULL, on_event, should_stop, &c,
                              A->init ? &init_model : NULL, 0, 1, NULL, NULL };
#ifdef SDC_WITH_MPI
    hooks.rank = R->rank;
    hooks.ranks = R->size;
    hooks.allreduce = mpi_allreduce;
#endif
    sdc_train_result res;
    memset(&d, 0, sizeof d);
    sdc_status st =
        sdc_train_run(A->data, R->dir, &cfg, A->resume, (int)A->threads, &hooks, &res, &d);
    sdc_nn_model_free(&init_model);
    if (st) {
        if (R->size > 1) {
            char who[64];
            snprintf(who, sizeof who, "train (rank %d of %d)", R->rank, R->size);
            cli_error_status(who, st, &d);
#ifdef SDC_WITH_MPI
            MPI_Abort(MPI_COMM_WORLD, 1);
#endif
        }
        cli_error_status("train", st, &d);
        return 1;
    }
    if (R->rank > 0) return 0;
    double el = cli_now() - c.t_start;
    if (c.gt_count && !A->quiet)
        fprintf(stderr, "train: ground truth computed %zu times, %.3f s per (shape, resolution) "
                        "on average (%s/gt_times.csv)\n",
                c.gt_count, c.gt_seconds / (double)c.gt_count, A->out);
    if (res.finished) {
        if (!A->quiet)
            fprintf(stderr, "train: done, %lld steps in all (%.1f s in this run); model: %s/model.sdcnn\n",
                    res.steps, el, A->out);
    } else {
        fprintf(stderr, "train: stopped at step %lld (%s) after %.1f s; checkpoint written: "
                        "continue with 'sdc train --data %s --out %s --resume'\n",
                res.steps, c.stopped_by == 2 ? "signal" : "time limit", el, A->data, A->out);
    }
    return 0;
}
