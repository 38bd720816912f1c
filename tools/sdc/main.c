/* sdc: the command-line front end. Dispatches to one subcommand per tools/sdc/cmd_*.c. */
#include <stdio.h>
#include <string.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include "cli.h"

typedef struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} command;

static const command commands[] = {
    { "mesh", cmd_mesh, "mesh a signed distance grid (.npy, .sdf) into a triangle mesh" },
    { "info", cmd_info, "describe a grid or mesh file" },
    { "gen", cmd_gen, "write an analytic SDF grid (sphere, torus, box, csg)" },
    { "sdf", cmd_sdf, "exact signed distance grid of a triangle mesh (winding-number sign)" },
    { "field", cmd_field, "SDF grid predicted by a neural field fitted to a mesh (NGLOD-like)" },
    { "noise", cmd_noise, "add seeded Gaussian noise (in cells) to an SDF grid" },
    { "eval", cmd_eval, "compare a predicted mesh with a ground truth (CD, NC, ECD, SI, LSD, IoU)" },
    { "train", cmd_train, "train the SDC vertex network on a dataset manifest (self-supervised)" },
    { "render", cmd_render, "draw meshes as a PNG (shaded, side by side, self-intersections red)" },
    { "ssim", cmd_ssim, "compare two meshes by the SSIM of their renderings from the same views" },
    { "svr", cmd_svr, "single-view reconstruction: render the input views of shapes (svr views)" },
    { "din", cmd_din, "latent-conditioned SDF network (DeepSDF auto-decoder): sample, train, infer, grid" },
};

static void usage(FILE *f)
{
    fprintf(f,
            "sdc %s - signed distance grids to triangle meshes\n"
            "\n"
            "usage: sdc COMMAND [ARGS...]\n"
            "       sdc COMMAND --help\n"
            "\n"
            "commands:\n",
            SDC_VERSION_STRING);
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-6s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nexit status: 0 success, 1 failure (bad input, I/O), 2 usage error\n");
}

/* The program's allocation policy (glibc): keep freed memory in the heap instead of returning
 * it to the kernel. Training steps, refinement iterations and batch evaluation allocate and
 * free the same large buffers over and over; with glibc's defaults every buffer above 128 KiB
 * is a fresh mmap whose pages fault in again each time (measured: 23% of a 64^3 training step,
 * 20-30% of `sdc mesh --refine`). Peak memory is unchanged: the memory is reused. */
static void allocation_policy(void)
{
#ifdef __GLIBC__
    mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024); /* glibc's largest allowed threshold */
    mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
#endif
}

int main(int argc, char **argv)
{
    allocation_policy();
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (cli_is_help(argv[1]) || strcmp(argv[1], "help") == 0) {
        usage(stdout);
        return 0;
    }
    if (strcmp(argv[1], "--version") == 0) {
        printf("sdc %s\n", SDC_VERSION_STRING);
        return 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0) return commands[i].run(argc - 1, argv + 1);
    cli_error("unknown command '%s' (run 'sdc --help' for the list)", argv[1]);
    return 2;
}
