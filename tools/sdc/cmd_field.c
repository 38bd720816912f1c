/* sdc field MESH -o OUT --res N: a neural field fitted to one mesh, sampled on the grid of
 * 'sdc sdf MESH -o OUT --res N' (same normalisation, nodes and sidecar; sdc/field.h). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/field.h"

static void field_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc field MESH -o OUT --res N [--iters N] [--stop-at K] [--width W]\n"
            "                 [--depth D] [--bands L] [--batch B] [--samples S] [--lr LR]\n"
            "                 [--clamp D] [--seed S] [--threads T] [--quiet] [-v]\n"
            "\n"
            "Fits a small neural field (MLP on a Fourier encoding of the position) to the exact\n"
            "signed distance of MESH, then samples it at the (N+1)^3 nodes of the grid that\n"
            "'sdc sdf MESH -o OUT --res N' fills: the same normalisation (margin 1/32), the same\n"
            "node positions and the same OUT.json sidecar. docs/field.md has the details.\n"
            "  --res N          cells per axis, 1..1289\n"
            "  -o OUT           .npy (or .sdf, NDC binary); OUT.json gets the transform\n"
            "  --iters N        Adam steps of the learning-rate schedule [default: 2000]\n"
            "  --stop-at K      stop after K steps (an early-stopped, noisier field) [default: N]\n"
            "  --width W        hidden units per layer, 1..512 [default: 64]\n"
            "  --depth D        hidden layers, 1..8 [default: 3]\n"
            "  --bands L        Fourier bands of the encoding, 0..12 [default: 6]\n"
            "  --batch B        samples per step [default: 4096]\n"
            "  --samples S      size of the sample pool [default: 262144]\n"
            "  --lr LR          peak learning rate (cosine decay to LR/20) [default: 0.002]\n"
            "  --clamp D        DeepSDF loss clamp, grid units (0: plain L1) [default: 0.1]\n"
            "  --seed S         random seed (samples, initialisation, order) [default: 1]\n"
            "  --threads T      OpenMP threads (the output does not depend on it) [default: all]\n"
            "  --quiet          no summary, no progress line (and no comparison with the exact SDF)\n"
            "  -v               also print the loss every 100 steps\n"
            "Unless --quiet, the field is compared with the exact SDF on the same grid: the mean\n"
            "|field - exact| over the nodes within 2 cells of the surface, in cells.\n");
}

static void report(void *ctx, int step, double loss)
{
    (void)ctx;
    printf("  step %5d  loss %.6f\n", step, loss);
    fflush(stdout);
}

/* The fit's progress line (not -v): its steps against the steps it will take. */
typedef struct fit_progress {
    cli_progress bar;
    int steps;
} fit_progress;

static void fit_report(void *ctx, int step, double loss)
{
    (void)loss;
    fit_progress *fp = ctx;
    cli_progress_cb(&fp->bar, "fit", (size_t)step, (size_t)fp->steps);
}

/* Parses an integer option value in [lo, hi] into *out; prints the error. */
static int opt_long(char **argv, int argc, int *i, long lo, long hi, long *out)
{
    const char *name = argv[*i];
    if (++*i >= argc || cli_parse_long(argv[*i], lo, hi, out)) {
        cli_error("field: %s needs an integer in %ld..%ld", name, lo, hi);
        return -1;
    }
    return 0;
}

/* The command line. */
typedef struct field_args {
    const char *in, *out;
    long res, threads;
    int quiet, verbose;
    sdc_field_options fo;
} field_args;

/* Parses and checks the options. Returns -1 to go on, else the exit status (0 after --help,
 * 2 a usage error, already reported). */
static int parse_field_args(int argc, char **argv, field_args *A)
{
    memset(A, 0, sizeof *A);
    A->res = -1;
    A->threads = cli_default_threads();
    sdc_field_options_default(&A->fo);
    long v;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            field_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0) {
            if (cli_output("field", argc, argv, &i, &A->out)) return 2;
        } else if (strcmp(a, "--res") == 0) {
            if (opt_long(argv, argc, &i, 1, 1289, &A->res)) return 2;
        } else if (strcmp(a, "--iters") == 0) {
            if (opt_long(argv, argc, &i, 1, 10000000L, &v)) return 2;
            A->fo.iters = (int)v;
        } else if (strcmp(a, "--stop-at") == 0) {
            if (opt_long(argv, argc, &i, 1, 10000000L, &v)) return 2;
            A->fo.stop_at = (int)v;
        } else if (strcmp(a, "--width") == 0) {
            if (opt_long(argv, argc, &i, 1, SDC_FIELD_MAX_WIDTH, &v)) return 2;
            A->fo.cfg.width = (int)v;
        } else if (strcmp(a, "--depth") == 0) {
            if (opt_long(argv, argc, &i, 1, SDC_FIELD_MAX_DEPTH, &v)) return 2;
            A->fo.cfg.depth = (int)v;
        } else if (strcmp(a, "--bands") == 0) {
            if (opt_long(argv, argc, &i, 0, SDC_FIELD_MAX_BANDS, &v)) return 2;
            A->fo.cfg.bands = (int)v;
        } else if (strcmp(a, "--batch") == 0) {
            if (opt_long(argv, argc, &i, 1, 1L << 20, &v)) return 2;
            A->fo.batch = (int)v;
        } else if (strcmp(a, "--samples") == 0) {
            if (opt_long(argv, argc, &i, 1, 1L << 26, &v)) return 2;
            A->fo.samples = (size_t)v;
        } else if (strcmp(a, "--seed") == 0) {
            if (opt_long(argv, argc, &i, 0, 0x7fffffffL, &v)) return 2;
            A->fo.seed = (uint64_t)v;
        } else if (strcmp(a, "--threads") == 0) {
            if (opt_long(argv, argc, &i, 1, 1024, &A->threads)) return 2;
        } else if (strcmp(a, "--lr") == 0) {
            double d;
            if (++i >= argc || cli_parse_double(argv[i], &d) || !(d > 0 && d <= 1)) {
                cli_error("field: --lr needs a number in (0, 1]");
                return 2;
            }
            A->fo.lr = (float)d;
        } else if (strcmp(a, "--clamp") == 0) {
            double d;
            if (++i >= argc || cli_parse_double(argv[i], &d) || !(d >= 0 && d <= 10)) {
                cli_error("field: --clamp needs a number in [0, 10]");
                return 2;
            }
            A->fo.clamp = (float)d;
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            A->quiet = 1;
        } else if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            A->verbose = 1;
        } else if (cli_argument("field", a, &A->in)) {
            return 2;
        }
    }
    if (!A->in || !A->out || A->res < 0) {
        cli_error("field: %s", !A->in ? "no input mesh given" : !A->out ? "-o OUT is required" : "--res N is required");
        return 2;
    }
    return -1;
}

/* The fit's report: the field against the exact SDF of the mesh on the same nodes (mean,
 * rms and max within 2 cells of the surface, mean within 1, sign flips). 0, or 1 (reported). */
static int compare_exact(const field_args *A, const sdc_mesh *m, const sdc_sdf_meta *meta,
                         const sdc_grid *g, const sdc_field *f, const sdc_field_stats *fs,
                         double t_fit, double t_sample, const char *json)
{
    int rc = 1;
    sdc_grid ex = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st;
    sdc_sdf_options so;
    sdc_sdf_options_default(&so);
    so.threads = (int)A->threads;
    cli_progress bar;
    cli_progress_init(&bar, "field: exact SDF", A->verbose);
    so.progress = cli_progress_cb;
    so.progress_user = &bar;
    st = sdc_sdf_from_mesh(m, &meta->transform, &meta->domain, &so, &ex, NULL, &d);
    cli_progress_end(&bar);
    sdc_field_error e2, e1;
    if (!st) st = sdc_field_compare(g, &ex, 2.0, &e2);
    if (!st) st = sdc_field_compare(g, &ex, 1.0, &e1);
    if (st) {
        cli_error_status("comparing with the exact SDF", st, &d);
        goto done;
    }
    printf("%s: %zu triangles, field %d x %d (%d bands, %zu params), %d steps of %d, "
           "%zu samples, loss %.5f -> %.5f; fit %.2f s, sample %.2f s -> %s (+ %s)\n",
           A->in, m->nt, A->fo.cfg.depth, A->fo.cfg.width, A->fo.cfg.bands, f->nparams, fs->steps,
           A->fo.iters, fs->samples, fs->loss_first, fs->loss_last, t_fit, t_sample, A->out, json);
    printf("vs exact SDF: mean |field - exact| %.4f cells within 2 cells of the surface "
           "(%zu nodes; rms %.4f, max %.3f), %.4f within 1 cell; %zu of %zu nodes "
           "change sign\n",
           e2.mean_abs, e2.nodes, e2.rms, e2.max_abs, e1.mean_abs, e2.sign_flips,
           g->nx * g->ny * g->nz);
    rc = 0;
done:
    sdc_grid_free(&ex);
    return rc;
}

int cmd_field(int argc, char **argv)
{
    field_args A;
    int prc = parse_field_args(argc, argv, &A);
    if (prc >= 0) return prc;
    int as_sdf;
    if (cli_grid_output("field", A.out, &as_sdf)) return 2;
    char *json = cli_sidecar_path(A.out);
    if (!json) { cli_error("field: out of memory"); return 1; }
    A.fo.threads = (int)A.threads;
    fit_progress fp;
    cli_progress_init(&fp.bar, "field", A.quiet || A.verbose);
    fp.steps = A.fo.stop_at > 0 && A.fo.stop_at < A.fo.iters ? A.fo.stop_at : A.fo.iters;
    if (A.verbose && !A.quiet) {
        A.fo.report = report;
        A.fo.report_every = 100;
    } else if (fp.bar.on) {
        A.fo.report = fit_report;
        A.fo.report_ctx = &fp;
        A.fo.report_every = 10;
    }

    int rc = 1;
    sdc_mesh m = { 0 };
    sdc_grid g = { 0 };
    sdc_field f = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    if (cli_read_mesh(A.in, &m)) goto done;
    /* exactly the frame of 'sdc sdf': default normalisation and the NDC domain */
    sdc_sdf_meta meta;
    memset(&meta, 0, sizeof meta);
    sdc_status st = sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &meta.transform, &d);
    if (st) {
        cli_error_status(A.in, st, &d);
        goto done;
    }
    st = sdc_sdf_domain_ndc(&meta.domain, (size_t)A.res);
    if (st) {
        cli_error("field: --res %ld: %s", A.res, sdc_status_str(st));
        rc = 2;
        goto done;
    }
    sdc_field_stats fs;
    double t0 = cli_now();
    st = sdc_field_fit(&f, &m, &meta.transform, &meta.domain, &A.fo, &fs, &d);
    double t1 = cli_now();
    cli_progress_end(&fp.bar);
    if (st) {
        cli_error_status(A.in, st, &d);
        goto done;
    }
    st = sdc_field_sample(&f, &meta.domain, (int)A.threads, &g);
    double t2 = cli_now();
    if (st) {
        cli_error("field: %s: sampling the field: %s", A.in, sdc_status_str(st));
        goto done;
    }
    /* the sidecar of 'sdc sdf': the sign is that of the targets, the inside count the field's */
    meta.stats = fs.targets;
    meta.stats.sign_used = fs.targets.sign_used == SDC_SDF_SIGN_NONE ? SDC_SDF_SIGN_NONE : SDC_SDF_SIGN_WINDING;
    meta.stats.components = 0;
    meta.stats.inside = 0;
    for (size_t x = 0; x < g.nx * g.ny * g.nz; x++) meta.stats.inside += g.values[x] < 0;
    meta.normalized = 1;
    meta.margin = SDC_SDF_DEFAULT_MARGIN;
    if (cli_write_sdf_outputs(&g, A.out, as_sdf, &meta, json, A.in, &m, (size_t)A.res)) goto done;
    if (!A.quiet && compare_exact(&A, &m, &meta, &g, &f, &fs, t1 - t0, t2 - t1, json)) goto done;
    rc = 0;
done:
    sdc_grid_free(&g);
    sdc_field_free(&f);
    sdc_mesh_free(&m);
    free(json);
    return rc;
}
