/* sdc gen SHAPE --res N -o OUT: analytic SDF grids for examples, tests and benchmarks. */
#include <stdio.h>
#include <string.h>
#include "cli.h"

static void gen_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc gen SHAPE --res N -o OUT [--center X Y Z]\n"
            "\n"
            "Writes the exact (or, for csg, bounding) signed distance of an analytic shape on a grid\n"
            "of N cells per axis ((N+1)^3 nodes) spanning [-0.5,0.5]^3 (NDC's convention).\n"
            "  SHAPE        sphere | torus | box | csg   (see include/sdc/analytic.h)\n"
            "  --res N      cells per axis, 1..1024\n"
            "  -o OUT       .npy or .sdf (NDC binary)\n"
            "  --center ... shift the shape [default: 0 0 0]\n");
}

int cmd_gen(int argc, char **argv)
{
    const char *name = NULL, *out = NULL;
    long res = -1;
    double c[3] = { 0, 0, 0 };
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            gen_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0) {
            if (cli_output("gen", argc, argv, &i, &out)) return 2;
        } else if (strcmp(a, "--res") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &res)) {
                cli_error("--res needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "--center") == 0) {
            if (i + 3 >= argc || cli_parse_double(argv[i + 1], &c[0]) ||
                cli_parse_double(argv[i + 2], &c[1]) || cli_parse_double(argv[i + 3], &c[2])) {
                cli_error("--center needs three finite numbers");
                return 2;
            }
            i += 3;
        } else if (cli_argument("gen", a, &name)) {
            return 2;
        }
    }
    sdc_shape s;
    if (!name || sdc_shape_parse(name, &s)) {
        cli_error("gen: %s%s%s (use sphere, torus, box or csg)", name ? "unknown shape '" : "no shape given",
                  name ? name : "", name ? "'" : "");
        return 2;
    }
    if (res < 0 || !out) {
        cli_error("gen: %s", res < 0 ? "--res N is required" : "-o OUT is required");
        return 2;
    }
    size_t len = strlen(out);
    int sdf = len > 4 && strcmp(out + len - 4, ".sdf") == 0;
    if (!sdf && !(len > 4 && strcmp(out + len - 4, ".npy") == 0)) {
        cli_error("gen: output must end in .npy or .sdf");
        return 2;
    }
    sdc_grid g;
    size_t n = (size_t)res + 1;
    sdc_status st = sdc_grid_init(&g, n, n, n);
    if (!st) st = sdc_grid_fill_shape(&g, s, c);
    if (st) {
        cli_error("gen: %s", sdc_status_str(st));
        sdc_grid_free(&g);
        return 1;
    }
    sdc_diag d = { { 0 }, 0, -1 };
    st = cli_write_grid(&g, out, sdf, &d);
    sdc_grid_free(&g);
    if (st) {
        cli_error_status(out, st, &d);
        return 1;
    }
    return 0;
}
