/* The README's C API example: mesh a grid file with Marching Cubes. */
#include <stdio.h>
#include <sdc/sdc.h>

int main(int argc, char **argv)
{
    if (argc != 3) { fprintf(stderr, "usage: %s IN.npy OUT.obj\n", argv[0]); return 2; }
    sdc_grid g;
    sdc_diag diag = {0};
    if (sdc_grid_read(&g, argv[1], &diag)) { fprintf(stderr, "%s\n", diag.msg); return 1; }
    sdc_mesh m = {0};
    sdc_mc_options opt = { .level = 0.0f, .threads = 2 };
    sdc_status st = sdc_mc_extract(&g, &opt, &m, NULL);
    if (!st) st = sdc_mesh_write(&m, argv[2], &diag);
    if (st) fprintf(stderr, "%s: %s\n", sdc_status_str(st), diag.msg);
    printf("%zu vertices, %zu triangles\n", m.nv, m.nt);
    sdc_mesh_free(&m);
    sdc_grid_free(&g);
    return st != SDC_OK;
}
