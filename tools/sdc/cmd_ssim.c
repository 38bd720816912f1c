/* sdc ssim PRED GT: two meshes compared by the SSIM of their renderings from the same views
 * (sdc_render_ssim), the single-view reconstruction measure of the SDC paper. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/render.h"
#include "sdc/sdf.h"

static void ssim_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc ssim PRED GT [--views N] [--size S] [--elevation E] [--up x|y|z]\n"
            "                [--normalize none|sdf] [--margin M] [--json] [--threads T]\n"
            "\n"
            "Renders both meshes (.obj .ply .stl .off) from the same N views with one orthographic\n"
            "camera fitted to GT's bounding box, and prints the mean SSIM (in %%, as the paper) of\n"
            "the images' luma and each view's: Wang et al.'s index, 11x11 Gaussian window of\n"
            "sigma 1.5, C1 = (0.01 * 255)^2, C2 = (0.03 * 255)^2 (docs/metrics.md). A prediction\n"
            "of another extent is framed like the truth and penalised for it.\n"
            "  --views N        views, azimuths evenly spaced from 30 degrees [default: 8]\n"
            "  --size S         image side in pixels, 11..8192 [default: 256]\n"
            "  --elevation E    camera elevation in degrees [default: 20]\n"
            "  --up x|y|z       up axis [default: y]\n"
            "  --normalize M    none: both in their own coordinates [default]; sdf: GT mapped as\n"
            "                   'sdc sdf' normalises it (a prediction meshed from its grid)\n"
            "  --margin M       margin of --normalize sdf [default: 1/32]\n"
            "  --json           one JSON object\n");
}

int cmd_ssim(int argc, char **argv)
{
    const char *pos[2] = { NULL, NULL };
    int npos = 0, json = 0, sdf = 0;
    long threads = cli_default_threads(), v;
    double margin = SDC_SDF_DEFAULT_MARGIN;
    sdc_render_ssim_options o;
    sdc_render_ssim_options_default(&o);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            ssim_usage(stdout);
            return 0;
        } else if (strcmp(a, "--views") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 64, &v)) {
                cli_error("--views needs an integer in 1..64");
                return 2;
            }
            o.views = (int)v;
        } else if (strcmp(a, "--size") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 11, SDC_RENDER_MAX_SIDE, &v)) {
                cli_error("--size needs an integer in 11..%d", SDC_RENDER_MAX_SIDE);
                return 2;
            }
            o.size = (int)v;
        } else if (strcmp(a, "--elevation") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &o.elevation) || o.elevation < -90 ||
                o.elevation > 90) {
                cli_error("--elevation needs degrees in [-90, 90]");
                return 2;
            }
        } else if (strcmp(a, "--up") == 0) {
            if (++i >= argc || strlen(argv[i]) != 1 || !strchr("xyz", argv[i][0])) {
                cli_error("--up needs x, y or z");
                return 2;
            }
            o.up = argv[i][0] - 'x';
        } else if (strcmp(a, "--normalize") == 0) {
            if (++i >= argc || (strcmp(argv[i], "none") && strcmp(argv[i], "sdf"))) {
                cli_error("--normalize needs none or sdf");
                return 2;
            }
            sdf = strcmp(argv[i], "sdf") == 0;
        } else if (strcmp(a, "--margin") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &margin) || !(margin >= 0) || !(margin < 0.5)) {
                cli_error("--margin needs a number in [0, 0.5)");
                return 2;
            }
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &threads)) {
                cli_error("--threads needs an integer in 1..1024");
                return 2;
            }
        } else if (a[0] == '-' && a[1]) {
            cli_error("ssim: unknown option '%s' (see 'sdc ssim --help')", a);
            return 2;
        } else if (npos < 2) {
            pos[npos++] = a;
        } else {
            cli_error("ssim: more than two meshes given");
            return 2;
        }
    }
    if (npos != 2) {
        cli_error("ssim: PRED and GT are required (see 'sdc ssim --help')");
        return 2;
    }
    sdc_mesh p = { 0 }, g = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    int rc = 1;
    double mean = 0, pv[64];
    sdc_status st = sdc_mesh_read(&p, pos[0], &d);
    if (st) {
        cli_error_status(pos[0], st, &d);
        goto done;
    }
    st = sdc_mesh_read(&g, pos[1], &d);
    if (st) {
        cli_error_status(pos[1], st, &d);
        goto done;
    }
    if (g.nt == 0) {
        cli_error("%s: the ground-truth mesh is empty (no triangles)", pos[1]);
        goto done;
    }
    if (sdf) {
        sdc_sdf_transform xf;
        st = sdc_sdf_normalize(&g, margin, &xf, &d);
        if (st) {
            cli_error_status(pos[1], st, &d);
            goto done;
        }
        for (size_t k = 0; k < 3 * g.nv; k++)
            g.verts[k] = (float)(xf.scale * (double)g.verts[k] + xf.translate[k % 3]);
    }
    st = sdc_render_ssim(&p, &g, &o, (int)threads, &mean, pv);
    if (st) {
        cli_error("ssim: %s vs %s: %s", pos[0], pos[1],
                  st == SDC_ERR_NUMERIC ? "a coordinate is not finite" : sdc_status_str(st));
        goto done;
    }
    if (json) {
        printf("{\"ssim\": %.9g, \"views\": [", 100 * mean);
        for (int k = 0; k < o.views; k++) printf("%s%.9g", k ? ", " : "", 100 * pv[k]);
        printf("], \"size\": %d}\n", o.size);
    } else {
        printf("ssim %.4f %%  (%d views of %d x %d px; per view:", 100 * mean, o.views, o.size, o.size);
        for (int k = 0; k < o.views; k++) printf(" %.2f", 100 * pv[k]);
        printf(")\n");
    }
    rc = 0;
done:
    sdc_mesh_free(&p);
    sdc_mesh_free(&g);
    return rc;
}
