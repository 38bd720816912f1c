/* sdc sdf MESH -o OUT --res N: exact signed distance grids from triangle meshes (sdc/sdf.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/sdf.h"

static void sdf_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc sdf MESH -o OUT --res N [--no-normalize] [--margin M]\n"
            "               [--bounds XMIN YMIN ZMIN XMAX YMAX ZMAX] [--sign auto|winding|none]\n"
            "               [--band K] [--threads T] [--quiet] [-v]\n"
            "\n"
            "Samples the exact distance to the nearest triangle of MESH (.obj .ply .stl .off) at the\n"
            "(N+1)^3 nodes of a grid of N cells per axis, negative inside (generalised winding\n"
            "number >= 0.5). The grid spans [-0.5,0.5]^3, node (i,j,k) at -0.5 + (i,j,k)/N.\n"
            "  --res N          cells per axis, 1..1289\n"
            "  -o OUT           .npy (or .sdf, NDC binary); OUT.json gets the transform (docs/sdf.md)\n"
            "  --margin M       normalise so the mesh's bounding sphere has radius 0.5 - M\n"
            "                   (M a fraction of the grid side, [0, 0.5)) [default: 0.03125]\n"
            "  --no-normalize   keep the mesh's coordinates\n"
            "  --bounds ...     keep the mesh's coordinates and span this box instead\n"
            "  --sign MODE      auto (propagate on closed meshes, checked against the winding\n"
            "                   number at sample nodes; any disagreement: every node, with a\n"
            "                   warning), winding (every node), none\n"
            "  --band K         narrow band: the exact distance only within K cells of the\n"
            "                   surface; every node holds sign * min(d, K h) (h the cell size),\n"
            "                   so far nodes keep their sign with magnitude K h (docs/sdf.md)\n"
            "  --threads T      OpenMP threads (the output does not depend on it) [default: all]\n"
            "  --quiet          no progress line (shown only when stderr is a terminal)\n"
            "  -v               print a summary line\n");
}

int cmd_sdf(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    long res = -1, threads = cli_default_threads();
    double margin = SDC_SDF_DEFAULT_MARGIN, lo[3], hi[3];
    int normalize = 1, have_bounds = 0, have_margin = 0, verbose = 0, quiet = 0;
    double band = 0;
    sdc_sdf_sign sign = SDC_SDF_SIGN_AUTO;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            sdf_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0) {
            if (cli_output("sdf", argc, argv, &i, &out)) return 2;
        } else if (strcmp(a, "--res") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1289, &res)) {
                cli_error("sdf: --res needs an integer in 1..1289");
                return 2;
            }
        } else if (strcmp(a, "--margin") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &margin) || !(margin >= 0 && margin < 0.5)) {
                cli_error("sdf: --margin needs a number in [0, 0.5)");
                return 2;
            }
            have_margin = 1;
        } else if (strcmp(a, "--no-normalize") == 0) {
            normalize = 0;
        } else if (strcmp(a, "--bounds") == 0) {
            if (cli_parse_bounds(argv, argc, i, lo, hi)) return 2;
            i += 6;
            have_bounds = 1;
            normalize = 0;
        } else if (strcmp(a, "--band") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &band) || !(band > 0 && band <= 1e6)) {
                cli_error("sdf: --band needs a number of cells in (0, 1e6]");
                return 2;
            }
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &threads)) {
                cli_error("sdf: --threads needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "--sign") == 0) {
            if (++i >= argc) { cli_error("sdf: --sign needs auto, winding or none"); return 2; }
            if (strcmp(argv[i], "auto") == 0) sign = SDC_SDF_SIGN_AUTO;
            else if (strcmp(argv[i], "winding") == 0) sign = SDC_SDF_SIGN_WINDING;
            else if (strcmp(argv[i], "none") == 0) sign = SDC_SDF_SIGN_NONE;
            else { cli_error("sdf: --sign needs auto, winding or none (got '%s')", argv[i]); return 2; }
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            quiet = 1;
        } else if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            verbose = 1;
        } else if (cli_argument("sdf", a, &in)) {
            return 2;
        }
    }
    if (!in || !out || res < 0) {
        cli_error("sdf: %s", !in ? "no input mesh given" : !out ? "-o OUT is required" : "--res N is required");
        return 2;
    }
    if (have_margin && !normalize) {
        cli_error("sdf: --margin applies only to normalised meshes (not with --no-normalize or --bounds)");
        return 2;
    }
    int as_sdf;
    if (cli_grid_output("sdf", out, &as_sdf)) return 2;
    char *json = cli_sidecar_path(out);
    if (!json) { cli_error("sdf: out of memory"); return 1; }

    int rc = 1;
    sdc_mesh m = { 0 };
    sdc_grid g = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = SDC_OK;
    if (cli_read_mesh(in, &m)) goto done;
    sdc_sdf_meta meta;
    memset(&meta, 0, sizeof meta);
    meta.transform.scale = 1;
    if (normalize) {
        st = sdc_sdf_normalize(&m, margin, &meta.transform, &d);
        if (st) {
            cli_error_status(in, st, &d);
            goto done;
        }
    }
    st = sdc_sdf_domain_ndc(&meta.domain, (size_t)res);
    if (!st && have_bounds)
        for (int a = 0; a < 3; a++) {
            meta.domain.lo[a] = lo[a];
            meta.domain.hi[a] = hi[a];
        }
    if (st) {
        cli_error("sdf: --res %ld: %s", res, sdc_status_str(st));
        rc = 2;
        goto done;
    }
    if (!normalize || have_bounds) {
        /* The grid samples only its box: say so when the mesh reaches outside it. */
        double mlo[3] = { INFINITY, INFINITY, INFINITY }, mhi[3] = { -INFINITY, -INFINITY, -INFINITY };
        for (size_t t = 0; t < 3 * m.nt; t++)
            for (int a = 0; a < 3; a++) {
                double x = meta.transform.scale * (double)m.verts[3 * (size_t)m.tris[t] + a] +
                           meta.transform.translate[a];
                mlo[a] = fmin(mlo[a], x);
                mhi[a] = fmax(mhi[a], x);
            }
        int outside = 0;
        for (int a = 0; a < 3; a++)
            outside |= mlo[a] < meta.domain.lo[a] || mhi[a] > meta.domain.hi[a];
        if (outside && !quiet)
            fprintf(stderr, "sdc: warning: %s: the mesh ([%g %g %g] - [%g %g %g]) reaches outside "
                            "the grid ([%g %g %g] - [%g %g %g]): the grid holds only the part "
                            "inside; %s\n", in, mlo[0], mlo[1], mlo[2], mhi[0], mhi[1], mhi[2],
                    meta.domain.lo[0], meta.domain.lo[1], meta.domain.lo[2], meta.domain.hi[0],
                    meta.domain.hi[1], meta.domain.hi[2],
                    have_bounds ? "widen --bounds" : "drop --no-normalize (the mesh is then "
                                                     "mapped into the grid) or give --bounds");
    }
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.threads = (int)threads;
    o.sign = sign;
    o.band = band;
    cli_progress bar;
    cli_progress_init(&bar, "sdf", quiet);
    o.progress = cli_progress_cb;
    o.progress_user = &bar;
    double t0 = cli_now();
    st = sdc_sdf_from_mesh(&m, &meta.transform, &meta.domain, &o, &g, &meta.stats, &d);
    double t1 = cli_now();
    cli_progress_end(&bar);
    if (st) {
        cli_error_status(in, st, &d);
        goto done;
    }
    meta.normalized = normalize;
    meta.margin = margin;
    if (cli_write_sdf_outputs(&g, out, as_sdf, &meta, json, in, &m, (size_t)res)) goto done;
    /* The propagated signs failed their check (docs/sdf.md): the grid is right (w at every
     * node), but say so, since it means a distance was wrong. */
    if (meta.stats.fell_back)
        fprintf(stderr,
                "sdc: warning: %s: sign propagation disagreed with the winding number at %zu of %zu "
                "check nodes; the signs were recomputed with the winding number at every node\n",
                in, meta.stats.check_failed, meta.stats.checked);
    if (verbose)
        printf("%s: %zu triangles, %s mesh, sign %s, %zu^3 nodes%s, %zu inside, %.3f s -> %s (+ %s)\n", in,
               m.nt, meta.stats.closed ? "closed" : "open",
               meta.stats.sign_used == SDC_SDF_SIGN_AUTO ? "propagated" :
               meta.stats.fell_back ? "winding at every node (propagation failed its check)" :
               meta.stats.sign_used == SDC_SDF_SIGN_WINDING ? "winding at every node" : "none",
               (size_t)res + 1, band > 0 ? " (narrow band)" : "", meta.stats.inside, t1 - t0, out,
               json);
    rc = 0;
done:
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
    free(json);
    return rc;
}
