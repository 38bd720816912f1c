/* sdc noise IN -o OUT --std S: a Gaussian-noise SDF, IN + N(0, (S cells)^2) per node (the
 * noise of training augmentation, sdc_train_add_noise), with IN's sidecar copied beside OUT. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"

static void noise_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc noise IN -o OUT --std S [--seed N] [--threads T] [-v]\n"
            "\n"
            "Adds zero-mean Gaussian noise of standard deviation S cells (S times the mean grid\n"
            "spacing) to every node of the grid IN (.npy, .sdf). The noise of node t depends only\n"
            "on the seed and t (the stream of training augmentation, sdc_train_add_noise). The\n"
            "grid's geometry comes from IN's file or its IN.json sidecar ('sdc sdf', 'sdc field'),\n"
            "which is copied to OUT.json, so the noisy grid keeps the frame of the clean one.\n"
            "  -o OUT           .npy or .sdf (NDC binary), written atomically\n"
            "  --std S          noise in cells, [0, 100] (the paper's augmentation: 1/3)\n"
            "  --seed N         noise seed [default: 1]\n"
            "  --threads T      OpenMP threads (the output does not depend on it) [default: all]\n"
            "  -v               print a summary line\n");
}

typedef struct bytes { const unsigned char *data; size_t size; } bytes;

static sdc_status emit_bytes(sdc_sink *sink, const void *ctx)
{
    const bytes *b = ctx;
    return b->size ? sink->write(sink->ctx, b->data, b->size) : SDC_OK;
}

int cmd_noise(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    double sd = -1;
    long seed = 1, threads = cli_default_threads();
    int verbose = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            noise_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0) {
            if (cli_output("noise", argc, argv, &i, &out)) return 2;
        } else if (strcmp(a, "--std") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &sd) || !(sd >= 0 && sd <= 100)) {
                cli_error("noise: --std needs a number of cells in [0, 100]");
                return 2;
            }
        } else if (strcmp(a, "--seed") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 0, 0x7fffffffL, &seed)) {
                cli_error("noise: --seed needs an integer in 0..2147483647");
                return 2;
            }
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &threads)) {
                cli_error("noise: --threads needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            verbose = 1;
        } else if (cli_argument("noise", a, &in)) {
            return 2;
        }
    }
    if (!in || !out || sd < 0) {
        cli_error("noise: %s", !in ? "no input grid given" : !out ? "-o OUT is required" : "--std S is required");
        return 2;
    }
    int as_sdf;
    if (cli_grid_output("noise", out, &as_sdf)) return 2;
    char *json = cli_sidecar_path(out), *ijson = cli_sidecar_path(in);
    if (!json || !ijson) {
        free(json);
        free(ijson);
        cli_error("noise: out of memory");
        return 1;
    }

    int rc = 1;
    sdc_grid g = { 0 };
    unsigned char *side = NULL;
    size_t side_n = 0;
    sdc_diag d = { { 0 }, 0, -1 };
    int from_sidecar = 0;
    if (cli_read_grid(in, &g, NULL, NULL, &from_sidecar)) goto done;
    /* the sidecar is read before anything is written, so OUT may be IN */
    FILE *probe = fopen(ijson, "rb");
    if (probe) {
        fclose(probe);
        sdc_status st = sdc_read_file(ijson, (size_t)1 << 24, &side, &side_n, &d);
        if (st) {
            cli_error_status(ijson, st, &d);
            goto done;
        }
    }
    double h = (g.spacing[0] + g.spacing[1] + g.spacing[2]) / 3.0;
    sdc_train_add_noise(&g, sd * h, (uint64_t)seed, (int)threads);
    sdc_status st = cli_write_grid(&g, out, as_sdf, &d);
    if (st) {
        cli_error_status(out, st, &d);
        goto done;
    }
    if (side) {
        bytes b = { side, side_n };
        st = sdc_write_atomic(json, emit_bytes, &b, &d);
        if (st) {
            cli_error_status(json, st, &d);
            goto done;
        }
    }
    if (verbose)
        printf("%s: %zu x %zu x %zu nodes, noise std %g cells (%g units, cell %g%s), seed %ld -> %s%s%s\n",
               in, g.nx, g.ny, g.nz, sd, sd * h, h, from_sidecar ? " from the sidecar" : "", seed,
               out, side ? " + " : "", side ? json : "");
    rc = 0;
done:
    sdc_grid_free(&g);
    free(side);
    free(json);
    free(ijson);
    return rc;
}
