/* sdc mesh IN -o OUT: grid to triangle mesh. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/sdcmesh.h"
#include "sdc/untangle.h"
#include "sdc/metrics.h"

/* What the written mesh is (issue 11): a closed 2-manifold or not, and its self-intersections
 * (sdc_si_count's exact test), on stderr. Skipped by --quiet (it costs about a third of a
 * 64^3 SDC run). */
static void mesh_check(const sdc_mesh *m, int threads, const sdc_untangle_stats *untangled)
{
    if (m->nt == 0) return;
    sdc_mesh_topology tp;
    sdc_si_result si;
    if (sdc_mesh_topology_compute(m, &tp)) return;
    if (untangled) si.si = untangled->si_after; /* its last exact count is of this mesh */
    else if (sdc_si_count(m, threads, &si, NULL, NULL)) return;
    int closed = tp.boundary_edges == 0 && tp.nonmanifold_edges == 0 && tp.misoriented_edges == 0;
    fprintf(stderr, "sdc: mesh: %s (%zu boundary, %zu non-manifold, %zu misoriented edges; "
                    "Euler characteristic %lld, %zu component%s), %zu self-intersecting "
                    "triangle%s%s\n",
            closed ? "watertight" : "not watertight",
            tp.boundary_edges, tp.nonmanifold_edges, tp.misoriented_edges, tp.euler,
            tp.components, tp.components == 1 ? "" : "s", si.si, si.si == 1 ? "" : "s",
            si.si ? " (--no-self-intersections removes them)" : "");
}

static void mesh_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc mesh IN -o OUT [--method sdc|ndc|mc|dc] [--model FILE] [--level L] [--clamp] [--refine [N]]\n"
            "                [--inside negative|positive] [--field sdf|density] [--to-source]\n"
            "                [--gate LO:HI|off] [--gate-noise LO:HI|off] [--[no-]self-intersections]\n"
            "                [--manifold]\n"
            "                [--bounds XMIN YMIN ZMIN XMAX YMAX ZMAX | --spacing X Y Z --origin X Y Z]\n"
            "                [--threads N] [--quiet]\n"
            "\n"
            "Meshes the level set of a signed distance grid (negative inside).\n"
            "  IN              .npy (float32/float64, 3-D) or .sdf (NDC binary or SDFGen text)\n"
            "  -o OUT          output mesh; the extension picks the format: .obj .ply .stl .off\n"
            "  --method M      sdc: Self-Supervised Dual Contouring, the built-in model\n"
            "                       (vertices strictly inside their cells)   [default]\n"
            "                  ndc: Neural Dual Contouring, the built-in supervised model\n"
            "                  mc: Marching Cubes (Lewiner MC33, topologically consistent)\n"
            "                  dc: Dual Contouring (QEF from grid gradients)\n"
            "                  dmc: Dual Marching Cubes (manifold dual connectivity, each patch\n"
            "                       vertex at the mean of its edge crossings: FlexiCubes at its\n"
            "                       initial weights)\n"
            "  --model FILE    sdc/ndc: another vertex network (model file, docs/model-format.md;\n"
            "                  a sigmoid or residual head meshes as SDC, a linear head as NDC)\n"
            "  --level L       iso-level [default: 0]\n"
            "  --inside S      negative: values below the level are inside (an SDF) [default];\n"
            "                  positive: values above it are (a positive-inside SDF; an\n"
            "                  occupancy or density grid with --level 0.5)\n"
            "  --field F       sdf: the values are signed distances [default]; density: any\n"
            "                  smooth monotone field (a density, an occupancy probability), meshed\n"
            "                  from its distance estimate (v - level) / |grad v| (docs/conventions.md)\n"
            "  --to-source     write the mesh in the source mesh's coordinates, undoing the\n"
            "                  normalisation recorded in IN.json by 'sdc sdf' (docs/conventions.md)\n"
            "  --clamp         dc only: keep every vertex inside its cell\n"
            "  --gate LO:HI    sdc: where the Hermite normals of a cell spread by less than HI\n"
            "                  degrees (and its SDF gradients have length 1), blend the network's\n"
            "                  vertex toward the cell's clamped QEF point (fully below LO); 'off'\n"
            "                  keeps the network everywhere [default: 8:20] (docs/gate.md)\n"
            "  --gate-noise LO:HI  sdc: fade the gate out on noisy grids: in full where the\n"
            "                  grid's noise estimate is <= LO cells, not at all from HI; 'off'\n"
            "                  gates whatever the noise [default: 0.1:0.2]\n"
            "  --refine [N]    sdc/ndc: then minimise the self-supervised loss of this grid over\n"
            "                  the vertices for N steps (Adam; vertices stay in their cells)\n"
            "                  [default N: 30]; slower, closer to the surface (docs/refine.md)\n"
            "  --refine-lr R   the refinement's first step size in cells [default: 0.02]\n"
            "  --refine-noisy  refine even a grid whose noise estimate is >= 0.1 cell (skipped\n"
            "                  by default: refinement takes the grid as the truth)\n"

            "  --no-self-intersections  sdc/ndc/dc: then move the vertices of self-intersecting\n"
            "                  triangles toward their cell centres until none is left\n"
            "                  (docs/untangle.md); the default for an SDC model\n"
            "  --self-intersections  sdc: keep the network's vertices where triangles cross\n"
            "  --manifold      sdc/ndc/dc: one vertex per surface patch of a cell (its contour\n"
            "                  loop) instead of one per cell, so a closed surface gives a closed,\n"
            "                  oriented 2-manifold with no non-manifold edge or vertex; the same\n"
            "                  mesh where every cell holds one patch (docs/manifold.md)\n"
            "  --no-weld       mc only: keep the coincident vertices and zero-area triangles MC\n"
            "                  makes at nodes exactly on the level (skimage's output); by\n"
            "                  default they are welded (sdc_mesh_weld)\n"
            "  --spacing X Y Z, --origin X Y Z  scikit-image's geometry: node (i,j,k) at\n"
            "                  origin + spacing * (i,j,k) (defaults (1,1,1) and (0,0,0) once one\n"
            "                  is given); the learned methods read the values in these units\n"
            "  --bounds ...    world box the grid spans (node 0 at MIN, last node at MAX);\n"
            "                  default: the file's geometry, else the bounds in IN.json (written\n"
            "                  by 'sdc sdf'), else [-0.5,0.5]^3 (NDC's convention; a non-cubic\n"
            "                  array gets cubic cells, its longest axis spanning [-0.5,0.5])\n"
            "  --threads N     worker threads [default: all processors]; output is identical\n"
            "  --quiet         no statistics on stderr (and no topology / self-intersection\n"
            "                  check of the written mesh)\n");
}

/* No triangles: say why. Either no cell changes sign (the level set is empty), or it crosses
 * cells but none of their sign-changing edges is interior, which dual connectivity needs
 * (sdc/dual.h: a quad per edge with all 4 incident cells in the grid), as in a grid 2 nodes
 * thick; or MC's triangles were all degenerate and welded away. */
static void empty_mesh_warning(const char *in, double level, int dual, size_t active,
                               const size_t dims[3])
{
    if (active == 0) {
        fprintf(stderr, "sdc: warning: %s: the level set is empty (no sign change at level %g); "
                        "writing an empty mesh\n", in, level);
        return;
    }
    const char *s = active == 1 ? "" : "s";
    if (!dual) {
        fprintf(stderr, "sdc: warning: %s: the level set crosses %zu cell%s but every triangle "
                        "was degenerate and welded away (--no-weld keeps them); writing an empty "
                        "mesh\n", in, active, s);
        return;
    }
    int n = 0;
    for (int a = 0; a < 3; a++)
        if (dims[a] == 2) n++;
    if (n == 0) {
        fprintf(stderr, "sdc: warning: %s: the level set crosses %zu cell%s but no interior grid "
                        "edge: it only touches the grid's boundary faces, where dual "
                        "connectivity makes no quads (--method mc meshes it); writing a mesh "
                        "with no triangles\n", in, active, s);
        return;
    }
    char axes[16] = "";
    for (int a = 0, seen = 0, k = 0; a < 3; a++)
        if (dims[a] == 2)
            k += snprintf(axes + k, sizeof axes - (size_t)k, "%s%c",
                          seen++ == 0 ? "" : seen == n ? " and " : ", ", "xyz"[a]);
    fprintf(stderr, "sdc: warning: %s: the level set crosses %zu cell%s but no interior grid "
                    "edge: with 2 nodes along %s the grid is too thin for dual connectivity (a "
                    "quad needs the 4 cells around a sign-changing edge; --method mc meshes it); "
                    "writing a mesh with no triangles\n", in, active, s, axes);
}

/* Grids in another sign convention mesh inside out (or not at all) without any error: say so
 * (sdc_grid_orientation, one pass over the boundary faces). */
static void orientation_warning(const char *in, const sdc_grid *g, double level)
{
    sdc_grid_orient o;
    if (sdc_grid_orientation(g, level, &o) != SDC_OK) return;
    if (o.occupancy)
        fprintf(stderr, "sdc: warning: %s: all values lie in [0, 1] and the level is 0: this looks "
                        "like an occupancy or density grid, which has no node inside (value < 0) "
                        "here; it needs level 0.5 with inside = above the level, and sdc takes "
                        "values below the level as inside: use --inside positive --level 0.5 (and, for a smooth "
                        "density with the learned methods, --field density)\n", in);
    else if (o.inside_out)
        fprintf(stderr, "sdc: warning: %s: the grid looks inside out: %.1f%% of its boundary "
                        "nodes are inside (value < level %g) while interior nodes are outside; "
                        "sdc takes values below the level as inside, so a positive-inside SDF or "
                        "an occupancy/density grid is meshed inside out: use --inside positive "
                        "(a 0/1 occupancy or density grid also needs --level 0.5)\n", in,
                100.0 * (double)o.boundary_inside / (double)o.boundary, level);
}

int cmd_mesh(int argc, char **argv)
{
    const char *in = NULL, *out = NULL, *method = "sdc", *model_path = NULL;
    double level = 0.0, lo[3], hi[3];
    int clamp = 0, have_bounds = 0, quiet = 0, weld = 1, have_spacing = 0, have_origin = 0;
    double spacing[3] = { 1.0, 1.0, 1.0 }, origin[3] = { 0.0, 0.0, 0.0 };
    long threads = cli_default_threads();
    long refine = 0;
    double refine_lr = 0.0;
    double gate_lo = SDC_SDC_GATE_LO, gate_hi = SDC_SDC_GATE_HI;
    double gnoise_lo = SDC_SDC_GATE_NOISE_LO, gnoise_hi = SDC_SDC_GATE_NOISE_HI;
    int gate_set = 0, no_si = -1, inside_positive = 0, to_source = 0, density = 0;
    int refine_noisy = 0, manifold = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            mesh_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            if (cli_output("mesh", argc, argv, &i, &out)) return 2;
        } else if (strcmp(a, "--method") == 0) {
            if (++i >= argc) { cli_error("--method needs sdc, ndc, mc or dc"); return 2; }
            method = argv[i];
        } else if (strcmp(a, "--model") == 0) {
            if (++i >= argc) { cli_error("--model needs a file name"); return 2; }
            model_path = argv[i];
        } else if (strcmp(a, "--level") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &level)) {
                cli_error("--level needs a finite decimal number (such as 0.25 or -1e-3)");
                return 2;
            }
        } else if (strcmp(a, "--inside") == 0) {
            if (++i < argc && strcmp(argv[i], "positive") == 0) inside_positive = 1;
            else if (i < argc && strcmp(argv[i], "negative") == 0) inside_positive = 0;
            else {
                cli_error("--inside needs 'negative' (an SDF: value < level is inside) or "
                          "'positive' (a positive-inside SDF, an occupancy or density grid)");
                return 2;
            }
        } else if (strcmp(a, "--field") == 0) {
            if (++i < argc && strcmp(argv[i], "density") == 0) density = 1;
            else if (i < argc && strcmp(argv[i], "sdf") == 0) density = 0;
            else {
                cli_error("--field needs 'sdf' (a signed distance, the default) or 'density' "
                          "(any smooth monotone field: meshed from (v - level) / |grad v|)");
                return 2;
            }
        } else if (strcmp(a, "--to-source") == 0) {
            to_source = 1;
        } else if (strcmp(a, "--clamp") == 0) {
            clamp = 1;
        } else if (strcmp(a, "--refine") == 0) {
            refine = SDC_REFINE_DEFAULT_ITERS;
            if (i + 1 < argc && argv[i + 1][0] >= '0' && argv[i + 1][0] <= '9') {
                if (cli_parse_long(argv[++i], 0, 100000, &refine)) {
                    cli_error("--refine takes an optional step count in 0..100000");
                    return 2;
                }
            }
        } else if (strcmp(a, "--refine-noisy") == 0) {
            refine_noisy = 1;
        } else if (strcmp(a, "--refine-lr") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &refine_lr) || !(refine_lr > 0.0) ||
                refine_lr > 1.0) {
                cli_error("--refine-lr needs a rate in (0, 1] cells per step");
                return 2;
            }
        } else if (strcmp(a, "--gate") == 0) {
            gate_set = 1;
            char *colon = ++i < argc ? strchr(argv[i], ':') : NULL;
            if (i < argc && strcmp(argv[i], "off") == 0) {
                gate_lo = gate_hi = 0.0;
            } else if (!colon) {
                cli_error("--gate needs LO:HI in degrees (0 <= LO < HI <= 180) or 'off'");
                return 2;
            } else {
                *colon = '\0';
                int bad = cli_parse_double(argv[i], &gate_lo) ||
                          cli_parse_double(colon + 1, &gate_hi);
                *colon = ':';
                if (bad || !(gate_lo >= 0.0) || !(gate_hi > gate_lo) || gate_hi > 180.0) {
                    cli_error("--gate needs LO:HI in degrees (0 <= LO < HI <= 180) or 'off'");
                    return 2;
                }
            }
        } else if (strcmp(a, "--gate-noise") == 0) {
            gate_set = 1;
            char *colon = ++i < argc ? strchr(argv[i], ':') : NULL;
            if (i < argc && strcmp(argv[i], "off") == 0) {
                gnoise_lo = gnoise_hi = 0.0;
            } else if (!colon) {
                cli_error("--gate-noise needs LO:HI in cells (0 <= LO < HI) or 'off'");
                return 2;
            } else {
                *colon = '\0';
                int bad = cli_parse_double(argv[i], &gnoise_lo) ||
                          cli_parse_double(colon + 1, &gnoise_hi);
                *colon = ':';
                if (bad || !(gnoise_lo >= 0.0) || !(gnoise_hi > gnoise_lo) || !isfinite(gnoise_hi)) {
                    cli_error("--gate-noise needs LO:HI in cells (0 <= LO < HI) or 'off'");
                    return 2;
                }
            }
        } else if (strcmp(a, "--no-self-intersections") == 0 || strcmp(a, "--no-si") == 0) {
            no_si = 1;
        } else if (strcmp(a, "--self-intersections") == 0) {
            no_si = 0;
        } else if (strcmp(a, "--manifold") == 0) {
            manifold = 1;
        } else if (strcmp(a, "--no-weld") == 0) {
            weld = 0;
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            quiet = 1;
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &threads)) {
                cli_error("--threads needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "--spacing") == 0 || strcmp(a, "--origin") == 0) {
            int sp = a[2] == 's';
            double *v = sp ? spacing : origin;
            if (i + 3 >= argc) {
                cli_error("%s needs three numbers (x y z)", a);
                return 2;
            }
            for (int k = 0; k < 3; k++) {
                if (cli_parse_double(argv[i + 1 + k], &v[k]) || (sp && !(v[k] > 0.0))) {
                    cli_error("%s: '%s' is not a %s decimal number", a, argv[i + 1 + k],
                              sp ? "positive" : "finite");
                    return 2;
                }
            }
            i += 3;
            if (sp) have_spacing = 1;
            else have_origin = 1;
        } else if (strcmp(a, "--bounds") == 0) {
            if (cli_parse_bounds(argv, argc, i, lo, hi)) return 2;
            have_bounds = 1;
            i += 6;
        } else if (a[0] == '-' && a[1]) {
            cli_error("mesh: unknown option '%s' (see 'sdc mesh --help')", a);
            return 2;
        } else if (!in) {
            in = a;
        } else {
            cli_error("mesh: more than one input ('%s' and '%s')", in, a);
            return 2;
        }
    }
    if (!in || !out) {
        cli_error("mesh: %s", !in ? "no input grid given" : "no output given (-o OUT)");
        mesh_usage(stderr);
        return 2;
    }
    int is_dmc = strcmp(method, "dmc") == 0;
    int is_dc = strcmp(method, "dc") == 0 || is_dmc, is_ndc = strcmp(method, "ndc") == 0;
    int is_sdc = strcmp(method, "sdc") == 0 || is_ndc;
    if (!is_dc && !is_sdc && strcmp(method, "mc") != 0) {
        cli_error("mesh: unknown method '%s' (use sdc, ndc, mc, dc or dmc)", method);
        return 2;
    }
    if (is_dmc && clamp) {
        cli_error("mesh: --clamp applies to --method dc only (dmc's mass points are inside)");
        return 2;
    }
    if (is_dmc) manifold = 1; /* DMC is the manifold connectivity with mass points */
    if (model_path && !is_sdc) {
        cli_error("mesh: --model applies to --method sdc or ndc only");
        return 2;
    }
    if (!weld && (is_dc || is_sdc)) {
        cli_error("mesh: --no-weld applies to --method mc only");
        return 2;
    }
    if (refine && !is_sdc) {
        cli_error("mesh: --refine applies to --method sdc or ndc only");
        return 2;
    }
    if (no_si > 0 && !is_dc && !is_sdc) {
        cli_error("mesh: --no-self-intersections applies to the dual methods (sdc, ndc, dc) only");
        return 2;
    }
    if (manifold && !is_dc && !is_sdc) {
        cli_error("mesh: --manifold applies to the dual methods (sdc, ndc, dc) only");
        return 2;
    }
    if (clamp && !is_dc) {
        cli_error("mesh: --clamp applies to --method dc only");
        return 2;
    }
    if (sdc_mesh_format_from_path(out) == SDC_MESH_FORMAT_UNKNOWN) {
        cli_error("mesh: cannot tell the output format of '%s' (use .obj, .ply, .stl or .off)", out);
        return 2;
    }
    if (have_bounds && (have_spacing || have_origin)) {
        cli_error("mesh: --bounds and --spacing/--origin both set the geometry: give one");
        return 2;
    }
    sdc_grid g;
    if (cli_read_grid(in, &g, have_bounds ? lo : NULL, have_bounds ? hi : NULL, NULL)) return 1;
    if (have_spacing || have_origin) {
        /* scikit-image's convention: node (i,j,k) at origin + spacing * (i,j,k); a missing
         * one of the two defaults to (1,1,1) / (0,0,0), as skimage.measure.marching_cubes. */
        sdc_diag gd = { { 0 }, 0, -1 };
        for (int a = 0; a < 3; a++) g.spacing[a] = spacing[a], g.origin[a] = origin[a];
        g.has_geometry = 1;
        if (sdc_grid_check_geometry(&g, &gd) != SDC_OK) {
            cli_error("%s: unusable --spacing/--origin for this %zu x %zu x %zu grid: %s", in,
                      g.nx, g.ny, g.nz, gd.msg);
            sdc_grid_free(&g);
            return 1;
        }
    }
    if (inside_positive) {
        /* value > level is inside: mesh -value at -level, the same surface with the meshers'
         * convention (and outward normals); the learned methods see the negated distances. */
        size_t nn = g.nx * g.ny * g.nz;
        for (size_t k = 0; k < nn; k++) g.values[k] = -g.values[k];
        level = -level;
    }
    if (density) {
        /* (v - level) / |grad v|: a distance near the surface, meshed at level 0 */
        sdc_grid dg;
        sdc_status ds = sdc_grid_distance_estimate(&g, level, (int)threads, &dg);
        if (ds) {
            cli_error("%s: --field density: %s", in, sdc_status_str(ds));
            sdc_grid_free(&g);
            return 1;
        }
        sdc_grid_free(&g);
        g = dg;
        level = 0.0;
    }
    sdc_sdf_transform src_xf = { 1.0, { 0.0, 0.0, 0.0 } };
    if (to_source && cli_read_sidecar_transform(in, &src_xf)) {
        sdc_grid_free(&g);
        return 1;
    }
    if (!quiet && !inside_positive) orientation_warning(in, &g, level);
    sdc_nn_model model = { 0 };
    const char *builtin = is_ndc ? "ndc-default" : "sdc-default";
    if (refine && is_sdc) {
        /* Refinement takes the grid as the truth: on a noisy grid it fits the noise (on 1/3-cell
         * noise it raised SDC's CD from 4.90 to 6.44, docs/refine.md), so it is skipped there
         * unless asked for by --refine-noisy. */
        sdc_grid_noise ne;
        double sigma = -1.0;
        if (!refine_noisy && sdc_grid_noise_estimate(&g, level, (int)threads, &ne) == SDC_OK &&
            ne.samples)
            sigma = ne.sigma;
        if (sigma >= SDC_REFINE_NOISY_SIGMA) {
            if (!quiet)
                fprintf(stderr, "sdc: warning: %s: the grid looks noisy (noise estimate %.3f cell "
                                ">= %.2f): refinement would fit the noise; not refining "
                                "(--refine-noisy refines anyway)\n", in, sigma, SDC_REFINE_NOISY_SIGMA);
            refine = 0;
        }
    }
    if (is_sdc) {
        sdc_diag md = { { 0 }, 0, -1 };
        sdc_status ms = model_path ? sdc_nn_model_read(&model, model_path, &md)
                                   : sdc_nn_model_builtin(&model, builtin, &md);
        if (ms) {
            if (model_path) cli_error_status(model_path, ms, &md);
            else cli_error("mesh: %s (pass --model FILE)", md.msg);
            sdc_grid_free(&g);
            return 1;
        }
        int linear = model.cfg.head == SDC_NN_HEAD_LINEAR;
        if (!model_path && linear != is_ndc) {
            cli_error("mesh: the built-in model '%s' has the wrong head for --method %s", builtin,
                      method);
            sdc_nn_model_free(&model);
            sdc_grid_free(&g);
            return 1;
        }
    }
    if (gate_set && (!is_sdc || model.cfg.head == SDC_NN_HEAD_LINEAR)) {
        cli_error("mesh: --gate applies to SDC models (--method sdc) only");
        sdc_nn_model_free(&model);
        sdc_grid_free(&g);
        return 2;
    }
    if (is_sdc && model.cfg.head == SDC_NN_HEAD_LINEAR) gate_lo = gate_hi = 0.0; /* NDC: none */
    /* An SDC model's mesh is made free of self-intersections by default (docs/untangle.md); the
     * baselines (NDC, DC) keep their vertices unless asked. */
    if (no_si < 0) no_si = is_sdc && model.cfg.head != SDC_NN_HEAD_LINEAR;
    sdc_mesh m = { 0 };
    sdc_status st;
    char stats[256] = "";
    size_t active = 0; /* cells the level set crosses, for the warning on an empty mesh */
    size_t dims[3] = { g.nx, g.ny, g.nz };
    sdc_dual_manifold_stats ms = { 0, 0, 0, 0 };
    double t0 = cli_now();
    if (is_sdc) {
        sdc_sdc_options o;
        sdc_sdc_options_default(&o);
        o.level = (float)level;
        o.threads = (int)threads;
        o.refine = (int)refine;
        o.refine_lr = refine_lr;
        o.gate_lo = gate_lo;
        o.gate_hi = gate_hi;
        o.gate_noise_lo = gnoise_lo;
        o.gate_noise_hi = gnoise_hi;
        sdc_sdc_stats s;
        st = manifold ? sdc_sdc_extract_manifold(&g, &model, &o, &m, &s, &ms)
                      : sdc_sdc_extract(&g, &model, &o, &m, &s);
        if (!st) active = s.cells;
        if (!st) {
            int k = snprintf(stats, sizeof stats, "%s: %zu cells, %zu clipped",
                             model.cfg.head != SDC_NN_HEAD_LINEAR ? "sdc" : "ndc", s.cells,
                             s.clipped);
            if (gate_hi > 0.0 && k > 0 && (size_t)k < sizeof stats)
                k += snprintf(stats + k, sizeof stats - (size_t)k, ", %zu gated", s.gated);
            if (gate_hi > 0.0 && gnoise_hi > 0.0 && s.gate_fade > 0.0 && k > 0 &&
                (size_t)k < sizeof stats)
                k += snprintf(stats + k, sizeof stats - (size_t)k,
                              " (noise estimate %.3f cell: gate %s)", s.noise,
                              s.gate_fade >= 1.0 ? "off" : "faded");
            if (refine && k > 0 && (size_t)k < sizeof stats)
                snprintf(stats + k, sizeof stats - (size_t)k,
                         "; refined %ld steps, L %.6g -> %.6g", refine, s.loss_start,
                         s.loss_end);
        }
    } else if (is_dc) {
        sdc_dc_options o = { (float)level, clamp, 0.0, (int)threads };
        sdc_dc_stats s;
        st = is_dmc     ? sdc_dmc_extract(&g, &o, &m, &s, &ms)
             : manifold ? sdc_dc_extract_manifold(&g, &o, &m, &s, &ms)
                        : sdc_dc_extract(&g, &o, &m, &s);
        if (!st && manifold) s.cells = ms.cells;
        if (!st) active = s.cells;
        if (!st && is_dmc)
            snprintf(stats, sizeof stats, "dmc: %zu cells, %zu patch vertices", ms.cells,
                     ms.patches);
        else if (!st)
            snprintf(stats, sizeof stats, "dc: %zu cells, %zu QEF fallbacks, %zu %s", s.cells,
                     s.fallbacks, s.clamped, clamp ? "clamped" : "outside their cell");
    } else {
        sdc_mc_options o = { (float)level, (int)threads };
        sdc_mc_stats s;
        st = sdc_mc_extract(&g, &o, &m, &s);
        if (!st) active = s.cells_active;
        sdc_mesh_weld_stats ws = { 0, 0 };
        /* weld only what can coincide: the vertices on nodes (sdc_mesh_weld_grid) */
        if (!st && weld)
            st = sdc_mesh_weld_grid(&m, dims, g.origin, g.spacing, s.interior_vertices, &ws);
        if (!st)
            snprintf(stats, sizeof stats,
                     "mc: %zu active cells, %zu interior vertices, %zu welded, %zu dropped",
                     s.cells_active, s.interior_vertices, ws.merged_vertices,
                     ws.dropped_triangles);
    }
    if (!st && manifold) {
        size_t k = strlen(stats);
        snprintf(stats + k, sizeof stats - k, "; manifold: %zu patches, %zu cells with several, "
                 "%zu face vertices", ms.patches, ms.multi_cells, ms.face_vertices);
    }
    char untangled[160] = "";
    sdc_untangle_stats us;
    memset(&us, 0, sizeof us);
    if (!st && no_si)
        st = sdc_dual_untangle_mesh(&g, (float)level, manifold, (int)threads, &m, &us);
    if (!st && no_si) {
        snprintf(untangled, sizeof untangled,
                 "; untangled %zu -> %zu self-intersecting triangles, %zu vertices moved (%zu "
                 "onto their %s) in %d rounds",
                 us.si_before, us.si_after, us.moved, us.centred,
                 manifold ? "patch's mass point" : "cell centre", us.rounds);
        if (us.si_after && !quiet)
            fprintf(stderr, "sdc: warning: %s: %zu self-intersecting triangles remain%s\n", in,
                    us.si_after,
                    manifold ? ": with --manifold the vertices head for their patches' mass "
                               "points, which guarantee nothing (docs/untangle.md)"
                             : " (cells narrower than a float step)");
    }
    double t1 = cli_now();
    sdc_grid_free(&g);
    sdc_nn_model_free(&model);
    if (st) {
        cli_error("%s: meshing failed: %s", in, sdc_status_str(st));
        sdc_mesh_free(&m);
        return 1;
    }
    if (m.nt == 0 && !quiet) empty_mesh_warning(in, level, is_dc || is_sdc, active, dims);
    if (to_source) {
        /* The grid's frame is x' = scale x + translate (the sidecar): back to x, in double. */
        for (size_t k = 0; k < 3 * m.nv; k++) {
            int a = (int)(k % 3);
            m.verts[k] = (float)(((double)m.verts[k] - src_xf.translate[a]) / src_xf.scale);
        }
    }
    sdc_diag d = { { 0 }, 0, -1 };
    st = sdc_mesh_write(&m, out, &d);
    if (st) {
        cli_error_status(out, st, &d);
        sdc_mesh_free(&m);
        return 1;
    }
    if (!quiet) {
        fprintf(stderr, "sdc: %s -> %s: %zu vertices, %zu triangles in %.1f ms (%s%s)\n", in,
                out, m.nv, m.nt, 1e3 * (t1 - t0), stats, untangled);
        mesh_check(&m, (int)threads, no_si ? &us : NULL);
    }
    sdc_mesh_free(&m);
    return 0;
}
