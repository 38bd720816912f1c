/* sdc svr: single-view reconstruction. `sdc svr views`: the input views of a set of shapes. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/svr.h"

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
            "  --seed N     viewpoint seed [default: 0]\n",
            SDC_SVR_MAX_SIDE);
}

/* the file name without its directory and extension */
static int stem_of(const char *path, char *id)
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
        if (stem_of(meshes[s], id)) {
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

int cmd_svr(int argc, char **argv)
{
    if (argc < 2 || cli_is_help(argv[1])) {
        svr_usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (strcmp(argv[1], "views") == 0) return svr_views(argc - 1, argv + 1);
    cli_error("svr: unknown subcommand '%s' (use views; see 'sdc svr --help')", argv[1]);
    return 2;
}
