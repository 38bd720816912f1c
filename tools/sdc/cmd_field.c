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

int cmd_field(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    long res = -1, threads = cli_default_threads(), v;
    int quiet = 0, verbose = 0;
    sdc_field_options fo;
    sdc_field_options_default(&fo);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            field_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0) {
            if (cli_output("field", argc, argv, &i, &out)) return 2;
        } else if (strcmp(a, "--res") == 0) {
            if (opt_long(argv, argc, &i, 1, 1289, &res)) return 2;
        } else if (strcmp(a, "--iters") == 0) {
            if (opt_long(argv, argc, &i, 1, 10000000L, &v)) return 2;
            fo.iters = (int)v;
        } else if (strcmp(a, "--stop-at") == 0) {
            if (opt_long(argv, argc, &i, 1, 10000000L, &v)) return 2;
            fo.stop_at = (int)v;
        } else if (strcmp(a, "--width") == 0) {
            if (opt_long(argv, argc, &i, 1, SDC_FIELD_MAX_WIDTH, &v)) return 2;
            fo.cfg.width = (int)v;
        } else if (strcmp(a, "--depth") == 0) {
            if (opt_long(argv, argc, &i, 1, SDC_FIELD_MAX_DEPTH, &v)) return 2;
            fo.cfg.depth = (int)v;
        } else if (strcmp(a, "--bands") == 0) {
            if (opt_long(argv, argc, &i, 0, SDC_FIELD_MAX_BANDS, &v)) return 2;
            fo.cfg.bands = (int)v;
        } else if (strcmp(a, "--batch") == 0) {
            if (opt_long(argv, argc, &i, 1, 1L << 20, &v)) return 2;
            fo.batch = (int)v;
        } else if (strcmp(a, "--samples") == 0) {
            if (opt_long(argv, argc, &i, 1, 1L << 26, &v)) return 2;
            fo.samples = (size_t)v;
        } else if (strcmp(a, "--seed") == 0) {
            if (opt_long(argv, argc, &i, 0, 0x7fffffffL, &v)) return 2;
            fo.seed = (uint64_t)v;
        } else if (strcmp(a, "--threads") == 0) {
            if (opt_long(argv, argc, &i, 1, 1024, &threads)) return 2;
        } else if (strcmp(a, "--lr") == 0) {
            double d;
            if (++i >= argc || cli_parse_double(argv[i], &d) || !(d > 0 && d <= 1)) {
                cli_error("field: --lr needs a number in (0, 1]");
                return 2;
            }
            fo.lr = (float)d;
        } else if (strcmp(a, "--clamp") == 0) {
            double d;
            if (++i >= argc || cli_parse_double(argv[i], &d) || !(d >= 0 && d <= 10)) {
                cli_error("field: --clamp needs a number in [0, 10]");
                return 2;
            }
            fo.clamp = (float)d;
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            quiet = 1;
        } else if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            verbose = 1;
        } else if (cli_argument("field", a, &in)) {
            return 2;
        }
    }
    if (!in || !out || res < 0) {
        cli_error("field: %s", !in ? "no input mesh given" : !out ? "-o OUT is required" : "--res N is required");
        return 2;
    }
    int as_sdf;
    if (cli_grid_output("field", out, &as_sdf)) return 2;
    char *json = cli_sidecar_path(out);
    if (!json) { cli_error("field: out of memory"); return 1; }
    fo.threads = (int)threads;
    fit_progress fp;
    cli_progress_init(&fp.bar, "field", quiet || verbose);
    fp.steps = fo.stop_at > 0 && fo.stop_at < fo.iters ? fo.stop_at : fo.iters;
    if (verbose && !quiet) {
        fo.report = report;
        fo.report_every = 100;
    } else if (fp.bar.on) {
        fo.report = fit_report;
        fo.report_ctx = &fp;
        fo.report_every = 10;
    }

    int rc = 1;
    sdc_mesh m = { 0 };
    sdc_grid g = { 0 }, ex = { 0 };
    sdc_field f = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    if (cli_read_mesh(in, &m)) goto done;
    /* exactly the frame of 'sdc sdf': default normalisation and the NDC domain */
    sdc_sdf_meta meta;
    memset(&meta, 0, sizeof meta);
    sdc_status st = sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &meta.transform, &d);
    if (st) {
        cli_error_status(in, st, &d);
        goto done;
    }
    st = sdc_sdf_domain_ndc(&meta.domain, (size_t)res);
    if (st) {
        cli_error("field: --res %ld: %s", res, sdc_status_str(st));
        rc = 2;
        goto done;
    }
    sdc_field_stats fs;
    double t0 = cli_now();
    st = sdc_field_fit(&f, &m, &meta.transform, &meta.domain, &fo, &fs, &d);
    double t1 = cli_now();
    cli_progress_end(&fp.bar);
    if (st) {
        cli_error_status(in, st, &d);
        goto done;
    }
    st = sdc_field_sample(&f, &meta.domain, (int)threads, &g);
    double t2 = cli_now();
    if (st) {
        cli_error("field: %s: sampling the field: %s", in, sdc_status_str(st));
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
    if (cli_write_sdf_outputs(&g, out, as_sdf, &meta, json, in, &m, (size_t)res)) goto done;
    if (!quiet) {
        sdc_sdf_options so;
        sdc_sdf_options_default(&so);
        so.threads = (int)threads;
        cli_progress bar;
        cli_progress_init(&bar, "field: exact SDF", verbose);
        so.progress = cli_progress_cb;
        so.progress_user = &bar;
        st = sdc_sdf_from_mesh(&m, &meta.transform, &meta.domain, &so, &ex, NULL, &d);
        cli_progress_end(&bar);
        sdc_field_error e2, e1;
        if (!st) st = sdc_field_compare(&g, &ex, 2.0, &e2);
        if (!st) st = sdc_field_compare(&g, &ex, 1.0, &e1);
        if (st) {
            cli_error_status("comparing with the exact SDF", st, &d);
            goto done;
        }
        printf("%s: %zu triangles, field %d x %d (%d bands, %zu params), %d steps of %d, "
               "%zu samples, loss %.5f -> %.5f; fit %.2f s, sample %.2f s -> %s (+ %s)\n",
               in, m.nt, fo.cfg.depth, fo.cfg.width, fo.cfg.bands, f.nparams, fs.steps, fo.iters,
               fs.samples, fs.loss_first, fs.loss_last, t1 - t0, t2 - t1, out, json);
        printf("vs exact SDF: mean |field - exact| %.4f cells within 2 cells of the surface "
               "(%zu nodes; rms %.4f, max %.3f), %.4f within 1 cell; %zu of %zu nodes "
               "change sign\n",
               e2.mean_abs, e2.nodes, e2.rms, e2.max_abs, e1.mean_abs, e2.sign_flips,
               g.nx * g.ny * g.nz);
    }
    rc = 0;
done:
    sdc_grid_free(&g);
    sdc_grid_free(&ex);
    sdc_field_free(&f);
    sdc_mesh_free(&m);
    free(json);
    return rc;
}
