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
            "                [--[no-]thin] [--manifold]\n"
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
            "                  keeps the network everywhere [default: 20:45] (docs/gate.md)\n"
            "  --gate-noise LO:HI  sdc: fade the gate out on noisy grids: in full where the\n"
            "                  grid's noise estimate is <= LO cells, not at all from HI; 'off'\n"
            "                  gates whatever the noise [default: 0.1:0.2]\n"
            "  --refine [N]    sdc/ndc: then minimise the self-supervised loss of this grid over\n"
            "                  the vertices for N steps (Adam; vertices stay in their cells)\n"
            "                  [default N: 30]; slower, closer to the surface (docs/refine.md)\n"
            "  --refine-lr R   the refinement's first step size in cells [default: 0.02]\n"
            "  --tile N        sdc/ndc: run the network over cubes of N^3 cells, one at a time:\n"
            "                  less memory for smaller N, the same mesh [default: 64]\n"
            "  --refine-noisy  refine even a grid whose noise estimate is >= 0.1 cell (skipped\n"
            "                  by default: refinement takes the grid as the truth)\n"

            "  --no-self-intersections  sdc/ndc/dc: then move the vertices of self-intersecting\n"
            "                  triangles toward their cell centres until none is left\n"
            "                  (docs/untangle.md); the default for an SDC model\n"
            "  --self-intersections  sdc: keep the network's vertices where triangles cross\n"
            "  --thin          close thin features before meshing: a node just outside a sheet or\n"
            "                  wire thinner than a cell (no sign change around it) is moved just\n"
            "                  inside, so the feature is meshed (docs/thin.md); the default for\n"
            "                  an SDC model of a grid that reads as a distance field: not noisy\n"
            "                  (noise estimate < 0.1 cell), gradient scale 0.75-2.5, no --field\n"
            "                  density\n"
            "  --no-thin       leave them open (every classical mesher's behaviour)\n"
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

/* The learned methods read value / spacing as a distance in cells: on a field whose gradient is
 * far from 1 at the surface (a decoder's clamped prediction, a density) they misplace their
 * vertices. Say so (sdc_grid_gradient_scale). */
static double grid_scale(const sdc_grid *g, double level, int threads, double *cache)
{
    if (*cache == -2.0) {
        sdc_grid_gradient gs;
        *cache = sdc_grid_gradient_scale(g, level, threads, &gs) == SDC_OK && gs.samples >= 64
                     ? gs.median
                     : -1.0;
    }
    return *cache;
}

static void scale_warning(const char *in, const sdc_grid *g, double level, int threads,
                          double *cache)
{
    sdc_grid_gradient gs;
    gs.median = grid_scale(g, level, threads, cache);
    gs.samples = 0;
    if (gs.median < 0.0) return;
    if (gs.median >= SDC_GRID_SDF_SCALE_LO && gs.median <= SDC_GRID_SDF_SCALE_HI) return;
    int steep = gs.median > SDC_GRID_SDF_SCALE_HI;
    fprintf(stderr, "sdc: warning: %s: the values change by %.3g per unit length at the surface "
                    "(median over its nodes at the surface), a signed distance field's by 1: %s, and the "
                    "learned methods, which read values as distances, misplace their vertices "
                    "on it; %s\n",
            in, gs.median,
            steep ? "this is steeper than a distance field in the grid's units (an occupancy "
                    "grid, or distances in other units)"
                  : "this is flatter than a distance field in the grid's units (a decoder's "
                    "prediction trained with a clamped loss, a density, or distances in other "
                    "units)",
            steep ? "use --method mc for a 0/1 occupancy grid, --field density for a smooth "
                    "field"
                  : "use --field density (meshes the distance estimate (v - level) / |grad v|) "
                    "or --method mc");
}

/* The command line; is_* are the method's flags (sdc includes ndc, dc includes dmc). */
typedef struct mesh_args {
    const char *in, *out, *method, *model_path;
    double level, lo[3], hi[3];
    int clamp, have_bounds, quiet, weld, have_spacing, have_origin;
    double spacing[3], origin[3];
    long threads, refine, tile;
    double refine_lr, gate_lo, gate_hi, gnoise_lo, gnoise_hi;
    int gate_set, no_si, inside_positive, to_source, density, refine_noisy, manifold, thin;
    int is_dmc, is_dc, is_ndc, is_sdc;
    double gscale; /* the grid's gradient scale once measured (-2: not yet; -1: unknown) */
} mesh_args;

/* The options against each other and the method (sets the is_* flags; dmc implies
 * --manifold). Returns -1 to go on, else 2 (reported). */
static int check_mesh_args(mesh_args *A)
{
    if (!A->in || !A->out) {
        cli_error("mesh: %s", !A->in ? "no input grid given" : "no output given (-o OUT)");
        mesh_usage(stderr);
        return 2;
    }
    A->is_dmc = strcmp(A->method, "dmc") == 0;
    A->is_dc = strcmp(A->method, "dc") == 0 || A->is_dmc;
    A->is_ndc = strcmp(A->method, "ndc") == 0;
    A->is_sdc = strcmp(A->method, "sdc") == 0 || A->is_ndc;
    if (!A->is_dc && !A->is_sdc && strcmp(A->method, "mc") != 0) {
        cli_error("mesh: unknown method '%s' (use sdc, ndc, mc, dc or dmc)", A->method);
        return 2;
    }
    if (A->is_dmc && A->clamp) {
        cli_error("mesh: --clamp applies to --method dc only (dmc's mass points are inside)");
        return 2;
    }
    if (A->is_dmc) A->manifold = 1; /* DMC is the manifold connectivity with mass points */
    if (A->model_path && !A->is_sdc) {
        cli_error("mesh: --model applies to --method sdc or ndc only");
        return 2;
    }
    if (!A->weld && (A->is_dc || A->is_sdc)) {
        cli_error("mesh: --no-weld applies to --method mc only");
        return 2;
    }
    if (A->refine && !A->is_sdc) {
        cli_error("mesh: --refine applies to --method sdc or ndc only");
        return 2;
    }
    if (A->tile && !A->is_sdc) {
        cli_error("mesh: --tile applies to --method sdc or ndc only");
        return 2;
    }
    if (A->no_si > 0 && !A->is_dc && !A->is_sdc) {
        cli_error("mesh: --no-self-intersections applies to the dual methods (sdc, ndc, dc) only");
        return 2;
    }
    if (A->manifold && !A->is_dc && !A->is_sdc) {
        cli_error("mesh: --manifold applies to the dual methods (sdc, ndc, dc) only");
        return 2;
    }
    if (A->clamp && !A->is_dc) {
        cli_error("mesh: --clamp applies to --method dc only");
        return 2;
    }
    if (sdc_mesh_format_from_path(A->out) == SDC_MESH_FORMAT_UNKNOWN) {
        cli_error("mesh: cannot tell the output format of '%s' (use .obj, .ply, .stl or .off)",
                  A->out);
        return 2;
    }
    if (A->have_bounds && (A->have_spacing || A->have_origin)) {
        cli_error("mesh: --bounds and --spacing/--origin both set the geometry: give one");
        return 2;
    }
    return -1;
}

/* Parses and checks the options. Returns -1 to go on, else the exit status (0 after --help,
 * 2 a usage error, already reported). */
/* "LO:HI" with 0 <= LO < HI <= max (HI finite), or "off" (LO = HI = 0). 0 or -1. */
static int parse_range(const char *arg, double max, double *lo, double *hi)
{
    if (!arg) return -1;
    if (strcmp(arg, "off") == 0) {
        *lo = *hi = 0.0;
        return 0;
    }
    const char *colon = strchr(arg, ':');
    if (!colon || (size_t)(colon - arg) >= 64) return -1;
    char first[64];
    memcpy(first, arg, (size_t)(colon - arg));
    first[colon - arg] = '\0';
    double l, h;
    if (cli_parse_double(first, &l) || cli_parse_double(colon + 1, &h) || !(l >= 0.0) ||
        !(h > l) || !isfinite(h) || h > max)
        return -1;
    *lo = l;
    *hi = h;
    return 0;
}

/* The three numbers after argv[i] (--spacing: positive; --origin: finite). 0 or 2. */
static int parse_vec3(int argc, char **argv, int i, int positive, double v[3])
{
    if (i + 3 >= argc) {
        cli_error("%s needs three numbers (x y z)", argv[i]);
        return 2;
    }
    for (int k = 0; k < 3; k++) {
        if (cli_parse_double(argv[i + 1 + k], &v[k]) || (positive && !(v[k] > 0.0))) {
            cli_error("%s: '%s' is not a %s decimal number", argv[i], argv[i + 1 + k],
                      positive ? "positive" : "finite");
            return 2;
        }
    }
    return 0;
}

static int parse_mesh_args(int argc, char **argv, mesh_args *A)
{
    memset(A, 0, sizeof *A);
    A->method = "sdc";
    A->weld = 1;
    for (int a = 0; a < 3; a++) A->spacing[a] = 1.0, A->origin[a] = 0.0;
    A->threads = cli_default_threads();
    A->gate_lo = SDC_SDC_GATE_LO;
    A->gate_hi = SDC_SDC_GATE_HI;
    A->gnoise_lo = SDC_SDC_GATE_NOISE_LO;
    A->gnoise_hi = SDC_SDC_GATE_NOISE_HI;
    A->no_si = -1; /* the method's default: SDC models untangled (docs/untangle.md) */
    A->thin = -1;  /* the method's default: SDC models close thin features (docs/thin.md) */
    A->gscale = -2.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) {
            mesh_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            if (cli_output("mesh", argc, argv, &i, &A->out)) return 2;
        } else if (strcmp(a, "--method") == 0) {
            if (++i >= argc) { cli_error("--method needs sdc, ndc, mc or dc"); return 2; }
            A->method = argv[i];
        } else if (strcmp(a, "--model") == 0) {
            if (++i >= argc) { cli_error("--model needs a file name"); return 2; }
            A->model_path = argv[i];
        } else if (strcmp(a, "--level") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &A->level)) {
                cli_error("--level needs a finite decimal number (such as 0.25 or -1e-3)");
                return 2;
            }
        } else if (strcmp(a, "--inside") == 0) {
            if (++i < argc && strcmp(argv[i], "positive") == 0) A->inside_positive = 1;
            else if (i < argc && strcmp(argv[i], "negative") == 0) A->inside_positive = 0;
            else {
                cli_error("--inside needs 'negative' (an SDF: value < level is inside) or "
                          "'positive' (a positive-inside SDF, an occupancy or density grid)");
                return 2;
            }
        } else if (strcmp(a, "--field") == 0) {
            if (++i < argc && strcmp(argv[i], "density") == 0) A->density = 1;
            else if (i < argc && strcmp(argv[i], "sdf") == 0) A->density = 0;
            else {
                cli_error("--field needs 'sdf' (a signed distance, the default) or 'density' "
                          "(any smooth monotone field: meshed from (v - level) / |grad v|)");
                return 2;
            }
        } else if (strcmp(a, "--to-source") == 0) {
            A->to_source = 1;
        } else if (strcmp(a, "--clamp") == 0) {
            A->clamp = 1;
        } else if (strcmp(a, "--refine") == 0) {
            A->refine = SDC_REFINE_DEFAULT_ITERS;
            if (i + 1 < argc && argv[i + 1][0] >= '0' && argv[i + 1][0] <= '9') {
                if (cli_parse_long(argv[++i], 0, 100000, &A->refine)) {
                    cli_error("--refine takes an optional step count in 0..100000");
                    return 2;
                }
            }
        } else if (strcmp(a, "--tile") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1 << 20, &A->tile)) {
                cli_error("--tile needs a tile edge in cells, 1..1048576");
                return 2;
            }
        } else if (strcmp(a, "--refine-noisy") == 0) {
            A->refine_noisy = 1;
        } else if (strcmp(a, "--refine-lr") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &A->refine_lr) || !(A->refine_lr > 0.0) ||
                A->refine_lr > 1.0) {
                cli_error("--refine-lr needs a rate in (0, 1] cells per step");
                return 2;
            }
        } else if (strcmp(a, "--gate") == 0) {
            A->gate_set = 1;
            if (parse_range(++i < argc ? argv[i] : NULL, 180.0, &A->gate_lo, &A->gate_hi)) {
                cli_error("--gate needs LO:HI in degrees (0 <= LO < HI <= 180) or 'off'");
                return 2;
            }
        } else if (strcmp(a, "--gate-noise") == 0) {
            A->gate_set = 1;
            if (parse_range(++i < argc ? argv[i] : NULL, INFINITY, &A->gnoise_lo, &A->gnoise_hi)) {
                cli_error("--gate-noise needs LO:HI in cells (0 <= LO < HI) or 'off'");
                return 2;
            }
        } else if (strcmp(a, "--no-self-intersections") == 0 || strcmp(a, "--no-si") == 0) {
            A->no_si = 1;
        } else if (strcmp(a, "--self-intersections") == 0) {
            A->no_si = 0;
        } else if (strcmp(a, "--thin") == 0) {
            A->thin = 1;
        } else if (strcmp(a, "--no-thin") == 0) {
            A->thin = 0;
        } else if (strcmp(a, "--manifold") == 0) {
            A->manifold = 1;
        } else if (strcmp(a, "--no-weld") == 0) {
            A->weld = 0;
        } else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) {
            A->quiet = 1;
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &A->threads)) {
                cli_error("--threads needs an integer in 1..1024");
                return 2;
            }
        } else if (strcmp(a, "--spacing") == 0 || strcmp(a, "--origin") == 0) {
            int sp = a[2] == 's';
            if (parse_vec3(argc, argv, i, sp, sp ? A->spacing : A->origin)) return 2;
            i += 3;
            if (sp) A->have_spacing = 1;
            else A->have_origin = 1;
        } else if (strcmp(a, "--bounds") == 0) {
            if (cli_parse_bounds(argv, argc, i, A->lo, A->hi)) return 2;
            A->have_bounds = 1;
            i += 6;
        } else if (a[0] == '-' && a[1]) {
            cli_error("mesh: unknown option '%s' (see 'sdc mesh --help')", a);
            return 2;
        } else if (!A->in) {
            A->in = a;
        } else {
            cli_error("mesh: more than one input ('%s' and '%s')", A->in, a);
            return 2;
        }
    }
    return check_mesh_args(A);
}

/* Reads the grid and puts it in the meshers' terms: --spacing/--origin, --inside positive
 * (negated), --field density (the distance estimate, level 0); the sidecar's transform for
 * --to-source; the orientation warning. 0, or 1 (reported; *g freed). */
static int load_grid(mesh_args *A, sdc_grid *g, sdc_sdf_transform *src_xf)
{
    const char *in = A->in;
    if (cli_read_grid(in, g, A->have_bounds ? A->lo : NULL, A->have_bounds ? A->hi : NULL, NULL))
        return 1;
    if (A->have_spacing || A->have_origin) {
        /* scikit-image's convention: node (i,j,k) at origin + spacing * (i,j,k); a missing
         * one of the two defaults to (1,1,1) / (0,0,0), as skimage.measure.marching_cubes. */
        sdc_diag gd = { { 0 }, 0, -1 };
        for (int a = 0; a < 3; a++) g->spacing[a] = A->spacing[a], g->origin[a] = A->origin[a];
        g->has_geometry = 1;
        if (sdc_grid_check_geometry(g, &gd) != SDC_OK) {
            cli_error("%s: unusable --spacing/--origin for this %zu x %zu x %zu grid: %s", in,
                      g->nx, g->ny, g->nz, gd.msg);
            sdc_grid_free(g);
            return 1;
        }
    }
    if (A->inside_positive) {
        /* value > level is inside: mesh -value at -level, the same surface with the meshers'
         * convention (and outward normals); the learned methods see the negated distances. */
        size_t nn = g->nx * g->ny * g->nz;
        for (size_t k = 0; k < nn; k++) g->values[k] = -g->values[k];
        A->level = -A->level;
    }
    if (A->density) {
        /* (v - level) / |grad v|: a distance near the surface, meshed at level 0 */
        sdc_grid dg;
        sdc_status ds = sdc_grid_distance_estimate(g, A->level, (int)A->threads, &dg);
        if (ds) {
            cli_error("%s: --field density: %s", in, sdc_status_str(ds));
            sdc_grid_free(g);
            return 1;
        }
        sdc_grid_free(g);
        *g = dg;
        A->level = 0.0;
    }
    if (A->to_source && cli_read_sidecar_transform(in, src_xf)) {
        sdc_grid_free(g);
        return 1;
    }
    if (!A->quiet && !A->inside_positive) orientation_warning(in, g, A->level);
    if (!A->quiet && A->is_sdc && !A->density)
        scale_warning(in, g, A->level, (int)A->threads, &A->gscale);
    return 0;
}

/* The grid's noise estimate in cells (computed once, the first time it is asked for; -1 when
 * it cannot be told). */
static double grid_noise(mesh_args *A, const sdc_grid *g, double *cache)
{
    if (*cache == -2.0) {
        sdc_grid_noise ne;
        *cache = sdc_grid_noise_estimate(g, A->level, (int)A->threads, &ne) == SDC_OK &&
                         ne.samples
                     ? ne.sigma
                     : -1.0;
    }
    return *cache;
}

/* Refinement takes the grid as the truth: on a noisy grid it fits the noise (on 1/3-cell noise
 * it raised SDC's CD from 4.90 to 6.44, docs/refine.md), so it is skipped there (A->refine = 0)
 * unless asked for by --refine-noisy. */
static void skip_noisy_refine(mesh_args *A, const sdc_grid *g, double *noise)
{
    double sigma = A->refine_noisy ? -1.0 : grid_noise(A, g, noise);
    if (sigma >= SDC_REFINE_NOISY_SIGMA) {
        if (!A->quiet)
            fprintf(stderr, "sdc: warning: %s: the grid looks noisy (noise estimate %.3f cell "
                            ">= %.2f): refinement would fit the noise; not refining "
                            "(--refine-noisy refines anyway)\n",
                    A->in, sigma, SDC_REFINE_NOISY_SIGMA);
        A->refine = 0;
    }
}

/* Thin features (sdc_grid_thin_close) closed in g, in place, before any mesher sees it;
 * A->thin = 2: only on a grid that reads as a distance field with little noise (its noise
 * estimate below SDC_THIN_NOISE_MAX, its gradient scale within SDC_GRID_SDF_SCALE_LO..HI where
 * there is enough surface to measure it).
 * msg (n bytes) gets the summary. 0, or 1 (reported). */
static int close_thin(mesh_args *A, sdc_grid *g, double *noise, char *msg, size_t n)
{
    size_t closed = 0;
    sdc_status st;
    if (A->thin == 2) {
        /* the checks cost more than the pass (the gradient scale ~2.5 ms at 64^3): only when
         * there is something to close */
        st = sdc_grid_thin_count(g, A->level, SDC_THIN_RADIUS, SDC_THIN_DEPTH, (int)A->threads,
                                 &closed);
        if (!st && closed == 0) {
            snprintf(msg, n, "; 0 thin-feature nodes closed");
            return 0;
        }
        double sigma = grid_noise(A, g, noise);
        double gs = grid_scale(g, A->level, (int)A->threads, &A->gscale);
        if (sigma < 0.0 || sigma >= SDC_THIN_NOISE_MAX) {
            snprintf(msg, n, "; thin features left open: noise estimate %.3f cell", sigma);
            return 0;
        }
        if (gs >= 0.0 && (gs < SDC_GRID_SDF_SCALE_LO || gs > SDC_GRID_SDF_SCALE_HI)) {
            snprintf(msg, n, "; thin features left open: gradient scale %.3g, not a distance",
                     gs);
            return 0;
        }
    }
    st = sdc_grid_thin_close(g, A->level, SDC_THIN_RADIUS, SDC_THIN_DEPTH, (int)A->threads,
                             &closed);
    if (st) {
        cli_error("%s: closing thin features: %s", A->in, sdc_status_str(st));
        return 1;
    }
    snprintf(msg, n, "; %zu thin-feature nodes closed", closed);
    return 0;
}

/* The learned methods' model (--model, or the built-in one of the method), and the gate's
 * range for it. Returns -1 to go on, else the exit status (reported; the model freed). */
static int load_model(mesh_args *A, sdc_nn_model *model)
{
    const char *builtin = A->is_ndc ? "ndc-default" : "sdc-default";
    if (A->is_sdc) {
        sdc_diag md = { { 0 }, 0, -1 };
        sdc_status ms = A->model_path ? sdc_nn_model_read(model, A->model_path, &md)
                                      : sdc_nn_model_builtin(model, builtin, &md);
        if (ms) {
            if (A->model_path) cli_error_status(A->model_path, ms, &md);
            else cli_error("mesh: %s (pass --model FILE)", md.msg);
            return 1;
        }
        int linear = model->cfg.head == SDC_NN_HEAD_LINEAR;
        if (!A->model_path && linear != A->is_ndc) {
            cli_error("mesh: the built-in model '%s' has the wrong head for --method %s", builtin,
                      A->method);
            sdc_nn_model_free(model);
            return 1;
        }
    }
    if (A->gate_set && (!A->is_sdc || model->cfg.head == SDC_NN_HEAD_LINEAR)) {
        cli_error("mesh: --gate applies to SDC models (--method sdc) only");
        sdc_nn_model_free(model);
        return 2;
    }
    if (A->is_sdc && model->cfg.head == SDC_NN_HEAD_LINEAR)
        A->gate_lo = A->gate_hi = 0.0; /* NDC: none */
    /* An SDC model's mesh is made free of self-intersections by default (docs/untangle.md); the
     * baselines (NDC, DC) keep their vertices unless asked. */
    if (A->no_si < 0) A->no_si = A->is_sdc && model->cfg.head != SDC_NN_HEAD_LINEAR;
    /* Likewise thin features are closed for an SDC model of a distance field (2: unless the
     * grid looks noisy); --thin closes them for any method and grid. */
    if (A->thin < 0) A->thin = A->is_sdc && model->cfg.head != SDC_NN_HEAD_LINEAR && !A->density ? 2 : 0;
    return -1;
}

/* Runs the method into *m; stats (n bytes) gets its summary, *active the cells the level set
 * crosses (for the warning on an empty mesh), *ms the manifold connectivity's counts. */
static sdc_status run_mesher(const mesh_args *A, const sdc_grid *g, const sdc_nn_model *model,
                             sdc_mesh *m, char *stats, size_t n, size_t *active,
                             sdc_dual_manifold_stats *ms)
{
    const int manifold = A->manifold;
    sdc_status st;
    if (A->is_sdc) {
        sdc_sdc_options o;
        sdc_sdc_options_default(&o);
        o.level = (float)A->level;
        o.threads = (int)A->threads;
        o.refine = (int)A->refine;
        o.refine_lr = A->refine_lr;
        o.tile = (int)A->tile;
        o.gate_lo = A->gate_lo;
        o.gate_hi = A->gate_hi;
        o.gate_noise_lo = A->gnoise_lo;
        o.gate_noise_hi = A->gnoise_hi;
        sdc_sdc_stats s;
        st = manifold ? sdc_sdc_extract_manifold(g, model, &o, m, &s, ms)
                      : sdc_sdc_extract(g, model, &o, m, &s);
        if (!st) *active = s.cells;
        if (!st) {
            int k = snprintf(stats, n, "%s: %zu cells, %zu clipped",
                             model->cfg.head != SDC_NN_HEAD_LINEAR ? "sdc" : "ndc", s.cells,
                             s.clipped);
            if (A->gate_hi > 0.0 && k > 0 && (size_t)k < n)
                k += snprintf(stats + k, n - (size_t)k, ", %zu gated", s.gated);
            if (A->gate_hi > 0.0 && A->gnoise_hi > 0.0 && s.gate_fade > 0.0 && k > 0 &&
                (size_t)k < n)
                k += snprintf(stats + k, n - (size_t)k, " (noise estimate %.3f cell: gate %s)",
                              s.noise, s.gate_fade >= 1.0 ? "off" : "faded");
            if (A->refine && k > 0 && (size_t)k < n)
                snprintf(stats + k, n - (size_t)k, "; refined %ld steps, L %.6g -> %.6g",
                         A->refine, s.loss_start, s.loss_end);
        }
    } else if (A->is_dc) {
        sdc_dc_options o = { (float)A->level, A->clamp, 0.0, (int)A->threads };
        sdc_dc_stats s;
        st = A->is_dmc  ? sdc_dmc_extract(g, &o, m, &s, ms)
             : manifold ? sdc_dc_extract_manifold(g, &o, m, &s, ms)
                        : sdc_dc_extract(g, &o, m, &s);
        if (!st && manifold) s.cells = ms->cells;
        if (!st) *active = s.cells;
        if (!st && A->is_dmc)
            snprintf(stats, n, "dmc: %zu cells, %zu patch vertices", ms->cells, ms->patches);
        else if (!st)
            snprintf(stats, n, "dc: %zu cells, %zu QEF fallbacks, %zu %s", s.cells, s.fallbacks,
                     s.clamped, A->clamp ? "clamped" : "outside their cell");
    } else {
        sdc_mc_options o = { (float)A->level, (int)A->threads };
        sdc_mc_stats s;
        st = sdc_mc_extract(g, &o, m, &s);
        if (!st) *active = s.cells_active;
        sdc_mesh_weld_stats ws = { 0, 0 };
        /* weld only what can coincide: the vertices on nodes (sdc_mesh_weld_grid) */
        const size_t dims[3] = { g->nx, g->ny, g->nz };
        if (!st && A->weld)
            st = sdc_mesh_weld_grid(m, dims, g->origin, g->spacing, s.interior_vertices, &ws);
        if (!st)
            snprintf(stats, n,
                     "mc: %zu active cells, %zu interior vertices, %zu welded, %zu dropped",
                     s.cells_active, s.interior_vertices, ws.merged_vertices,
                     ws.dropped_triangles);
    }
    if (!st && manifold) {
        size_t k = strlen(stats);
        snprintf(stats + k, n - k, "; manifold: %zu patches, %zu cells with several, "
                 "%zu face vertices", ms->patches, ms->multi_cells, ms->face_vertices);
    }
    return st;
}

/* --no-self-intersections: the untangle pass on *m; untangled (n bytes) gets its summary. */
static sdc_status untangle(const mesh_args *A, const sdc_grid *g, sdc_mesh *m,
                           sdc_untangle_stats *us, char *untangled, size_t n)
{
    const int manifold = A->manifold;
    sdc_status st = sdc_dual_untangle_mesh(g, (float)A->level, manifold, (int)A->threads, m, us);
    if (st) return st;
    snprintf(untangled, n,
             "; untangled %zu -> %zu self-intersecting triangles, %zu vertices moved (%zu "
             "onto their %s) in %d rounds",
             us->si_before, us->si_after, us->moved, us->centred,
             manifold ? "patch's mass point" : "cell centre", us->rounds);
    if (us->si_after && !A->quiet)
        fprintf(stderr, "sdc: warning: %s: %zu self-intersecting triangles remain%s\n", A->in,
                us->si_after,
                manifold ? ": with --manifold the vertices head for their patches' mass "
                           "points, which guarantee nothing (docs/untangle.md)"
                         : " (cells narrower than a float step)");
    return SDC_OK;
}

int cmd_mesh(int argc, char **argv)
{
    mesh_args A;
    int rc = parse_mesh_args(argc, argv, &A);
    if (rc >= 0) return rc;
    const char *in = A.in, *out = A.out;
    sdc_grid g;
    sdc_sdf_transform src_xf = { 1.0, { 0.0, 0.0, 0.0 } };
    if (load_grid(&A, &g, &src_xf)) return 1;
    sdc_nn_model model = { 0 };
    double noise = -2.0; /* not computed yet */
    if (A.refine && A.is_sdc) skip_noisy_refine(&A, &g, &noise);
    if ((rc = load_model(&A, &model)) >= 0) {
        sdc_grid_free(&g);
        return rc;
    }
    char thinned[96] = "";
    if (A.thin && close_thin(&A, &g, &noise, thinned, sizeof thinned)) {
        sdc_grid_free(&g);
        sdc_nn_model_free(&model);
        return 1;
    }
    sdc_mesh m = { 0 };
    char stats[256] = "";
    size_t active = 0; /* cells the level set crosses, for the warning on an empty mesh */
    size_t dims[3] = { g.nx, g.ny, g.nz };
    sdc_dual_manifold_stats ms = { 0, 0, 0, 0 };
    double t0 = cli_now();
    sdc_status st = run_mesher(&A, &g, &model, &m, stats, sizeof stats, &active, &ms);
    char untangled[160] = "";
    sdc_untangle_stats us;
    memset(&us, 0, sizeof us);
    if (!st && A.no_si) st = untangle(&A, &g, &m, &us, untangled, sizeof untangled);
    double t1 = cli_now();
    sdc_grid_free(&g);
    sdc_nn_model_free(&model);
    if (st) {
        cli_error("%s: meshing failed: %s", in, sdc_status_str(st));
        sdc_mesh_free(&m);
        return 1;
    }
    if (m.nt == 0 && !A.quiet) empty_mesh_warning(in, A.level, A.is_dc || A.is_sdc, active, dims);
    if (A.to_source) {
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
    if (!A.quiet) {
        fprintf(stderr, "sdc: %s -> %s: %zu vertices, %zu triangles in %.1f ms (%s%s%s)\n", in,
                out, m.nv, m.nt, 1e3 * (t1 - t0), stats, thinned, untangled);
        mesh_check(&m, (int)A.threads, A.no_si ? &us : NULL);
    }
    sdc_mesh_free(&m);
    return 0;
}
