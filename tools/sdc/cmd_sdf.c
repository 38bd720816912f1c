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

/* The command line. */
typedef struct sdf_args {
    const char *in, *out;
    long res, threads;
    double margin, lo[3], hi[3], band;
    int normalize, have_bounds, have_margin, verbose, quiet;
    sdc_sdf_sign sign;
} sdf_args;

/* Parses and checks the options. Returns -1 to go on, else the exit status (0 after --help,
 * 2 a usage error, already reported). */
static int parse_sdf_args(int argc, char **argv, sdf_args *A)
{
    memset(A, 0, sizeof *A);
    A->res = -1;
    A->threads = cli_default_threads();
    A->margin = SDC_SDF_DEFAULT_MARGIN;
    A->normalize = 1;
    A->sign = SDC_SDF_SIGN_AUTO;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            sdf_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0) {
            if (cli_output("sdf", argc, argv, &i, &A->out)) return 2;
        } else if (strcmp(a, "--res") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1289, &A->res)) {
                cli_error("sdf: --res needs an integer in 1..1289");
                return 2;
            }
        } else if (strcmp(a, "--margin") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &A->margin) ||
                !(A->margin >= 0 && A->margin < 0.5)) {
                cli_error("sdf: --margin needs a number in [0, 0.5)");
                return 2;
            }
            A->have_margin = 1;
        } else if (strcmp(a, "--no-normalize") == 0) {
            A->normalize = 0;
        } else if (strcmp(a, "--bounds") == 0) {
            if (cli_parse_bounds(argv, argc, i, A->lo, A->hi)) return 2;
            i += 6;
            A->have_bounds = 1;
            A->normalize = 0;
        } else if (strcmp(a, "--band") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &A->band) || !(A->band > 0 && A->band <= 1e6)) {
                cli_error("sdf: --band needs a number of cells in (0, 1e6]");
                return 2;
            }
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &A->threads)) {
                cli_error("sdf: --threads needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "--sign") == 0) {
            if (++i >= argc) { cli_error("sdf: --sign needs auto, winding or none"); return 2; }
            if (strcmp(argv[i], "auto") == 0) A->sign = SDC_SDF_SIGN_AUTO;
            else if (strcmp(argv[i], "winding") == 0) A->sign = SDC_SDF_SIGN_WINDING;
            else if (strcmp(argv[i], "none") == 0) A->sign = SDC_SDF_SIGN_NONE;
            else { cli_error("sdf: --sign needs auto, winding or none (got '%s')", argv[i]); return 2; }
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            A->quiet = 1;
        } else if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            A->verbose = 1;
        } else if (cli_argument("sdf", a, &A->in)) {
            return 2;
        }
    }
    if (!A->in || !A->out || A->res < 0) {
        cli_error("sdf: %s", !A->in ? "no input mesh given" : !A->out ? "-o OUT is required" : "--res N is required");
        return 2;
    }
    if (A->have_margin && !A->normalize) {
        cli_error("sdf: --margin applies only to normalised meshes (not with --no-normalize or --bounds)");
        return 2;
    }
    return -1;
}

/* Without normalisation the grid samples only its box: a warning when the mesh (mapped by
 * meta's transform) reaches outside it. */
static void warn_outside(const sdf_args *A, const sdc_mesh *m, const sdc_sdf_meta *meta)
{
    /* The grid samples only its box: say so when the mesh reaches outside it. */
    double mlo[3] = { INFINITY, INFINITY, INFINITY }, mhi[3] = { -INFINITY, -INFINITY, -INFINITY };
    for (size_t t = 0; t < 3 * m->nt; t++)
        for (int a = 0; a < 3; a++) {
            double x = meta->transform.scale * (double)m->verts[3 * (size_t)m->tris[t] + a] +
                       meta->transform.translate[a];
            mlo[a] = fmin(mlo[a], x);
            mhi[a] = fmax(mhi[a], x);
        }
    int outside = 0;
    for (int a = 0; a < 3; a++)
        outside |= mlo[a] < meta->domain.lo[a] || mhi[a] > meta->domain.hi[a];
    if (outside && !A->quiet)
        fprintf(stderr, "sdc: warning: %s: the mesh ([%g %g %g] - [%g %g %g]) reaches outside "
                        "the grid ([%g %g %g] - [%g %g %g]): the grid holds only the part "
                        "inside; %s\n", A->in, mlo[0], mlo[1], mlo[2], mhi[0], mhi[1], mhi[2],
                meta->domain.lo[0], meta->domain.lo[1], meta->domain.lo[2], meta->domain.hi[0],
                meta->domain.hi[1], meta->domain.hi[2],
                A->have_bounds ? "widen --bounds" : "drop --no-normalize (the mesh is then "
                                                 "mapped into the grid) or give --bounds");
}

int cmd_sdf(int argc, char **argv)
{
    sdf_args A;
    int prc = parse_sdf_args(argc, argv, &A);
    if (prc >= 0) return prc;
    int as_sdf;
    if (cli_grid_output("sdf", A.out, &as_sdf)) return 2;
    char *json = cli_sidecar_path(A.out);
    if (!json) { cli_error("sdf: out of memory"); return 1; }

    int rc = 1;
    sdc_mesh m = { 0 };
    sdc_grid g = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = SDC_OK;
    if (cli_read_mesh(A.in, &m)) goto done;
    sdc_sdf_meta meta;
    memset(&meta, 0, sizeof meta);
    meta.transform.scale = 1;
    if (A.normalize) {
        st = sdc_sdf_normalize(&m, A.margin, &meta.transform, &d);
        if (st) {
            cli_error_status(A.in, st, &d);
            goto done;
        }
    }
    st = sdc_sdf_domain_ndc(&meta.domain, (size_t)A.res);
    if (!st && A.have_bounds)
        for (int a = 0; a < 3; a++) {
            meta.domain.lo[a] = A.lo[a];
            meta.domain.hi[a] = A.hi[a];
        }
    if (st) {
        cli_error("sdf: --res %ld: %s", A.res, sdc_status_str(st));
        rc = 2;
        goto done;
    }
    if (!A.normalize || A.have_bounds) warn_outside(&A, &m, &meta);
    sdc_sdf_options o;
    sdc_sdf_options_default(&o);
    o.threads = (int)A.threads;
    o.sign = A.sign;
    o.band = A.band;
    cli_progress bar;
    cli_progress_init(&bar, "sdf", A.quiet);
    o.progress = cli_progress_cb;
    o.progress_user = &bar;
    double t0 = cli_now();
    st = sdc_sdf_from_mesh(&m, &meta.transform, &meta.domain, &o, &g, &meta.stats, &d);
    double t1 = cli_now();
    cli_progress_end(&bar);
    if (st) {
        cli_error_status(A.in, st, &d);
        goto done;
    }
    meta.normalized = A.normalize;
    meta.margin = A.margin;
    if (cli_write_sdf_outputs(&g, A.out, as_sdf, &meta, json, A.in, &m, (size_t)A.res)) goto done;
    /* The propagated signs failed their check (docs/sdf.md): the grid is right (w at every
     * node), but say so, since it means a distance was wrong. */
    if (meta.stats.fell_back)
        fprintf(stderr,
                "sdc: warning: %s: sign propagation disagreed with the winding number at %zu of %zu "
                "check nodes; the signs were recomputed with the winding number at every node\n",
                A.in, meta.stats.check_failed, meta.stats.checked);
    if (A.verbose)
        printf("%s: %zu triangles, %s mesh, sign %s, %zu^3 nodes%s, %zu inside, %.3f s -> %s (+ %s)\n", A.in,
               m.nt, meta.stats.closed ? "closed" : "open",
               meta.stats.sign_used == SDC_SDF_SIGN_AUTO ? "propagated" :
               meta.stats.fell_back ? "winding at every node (propagation failed its check)" :
               meta.stats.sign_used == SDC_SDF_SIGN_WINDING ? "winding at every node" : "none",
               (size_t)A.res + 1, A.band > 0 ? " (narrow band)" : "", meta.stats.inside, t1 - t0,
               A.out, json);
    rc = 0;
done:
    sdc_grid_free(&g);
    sdc_mesh_free(&m);
    free(json);
    return rc;
}
