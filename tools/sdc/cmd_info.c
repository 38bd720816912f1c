/* sdc info FILE: describe a grid or a mesh. */
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include "cli.h"

static void info_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc info FILE [--level L] [--json]\n"
            "\n"
            "Describes a grid (.npy, .sdf): dimensions, spacing, bounds, value range, nodes inside\n"
            "and cells with a sign change at the level; or a mesh (.obj .ply .stl .off): vertex and\n"
            "triangle counts, bounding box, edges, boundary / non-manifold / misoriented edges,\n"
            "degenerate triangles, connected components, Euler characteristic, watertightness.\n"
            "  --level L   iso-level for the grid statistics [default: 0]\n"
            "  --json      one JSON object on stdout instead of text\n");
}

static int has_ext(const char *p, const char *ext)
{
    size_t n = strlen(p), e = strlen(ext);
    return n > e && strcasecmp(p + n - e, ext) == 0;
}

/* Writes s as a JSON string literal (quotes, backslashes and control characters escaped). */
static void json_string(const char *s)
{
    putchar('"');
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\') printf("\\%c", *p);
        else if (*p < 0x20) printf("\\u%04x", *p);
        else putchar(*p);
    }
    putchar('"');
}

static int info_grid(const char *path, double level, int json)
{
    sdc_grid g;
    int sidecar;
    sdc_grid_summary s;
    if (cli_read_grid_summary(path, &g, level, &s, &sidecar)) return 1;
    double hi[3];
    size_t dims[3] = { g.nx, g.ny, g.nz };
    for (int a = 0; a < 3; a++) hi[a] = g.origin[a] + g.spacing[a] * (double)(dims[a] - 1);
    if (json) {
        printf("{\"kind\": \"grid\", \"file\": ");
        json_string(path);
        printf(", \"dims\": [%zu, %zu, %zu], "
               "\"origin\": [%.17g, %.17g, %.17g], \"spacing\": [%.17g, %.17g, %.17g], "
               "\"geometry_from_file\": %s, \"min\": %.9g, \"max\": %.9g, \"level\": %.9g, "
               "\"nodes\": %zu, \"inside_nodes\": %zu, \"cells\": %zu, \"sign_change_cells\": %zu}\n",
               g.nx, g.ny, g.nz, g.origin[0], g.origin[1], g.origin[2], g.spacing[0],
               g.spacing[1], g.spacing[2], g.has_geometry ? "true" : "false", s.min, s.max, level,
               s.nodes, s.inside, s.cells, s.sign_change_cells);
    } else {
        printf("%s: grid\n", path);
        printf("  dims              %zu x %zu x %zu nodes (%zu x %zu x %zu cells)\n", g.nx, g.ny,
               g.nz, g.nx - 1, g.ny - 1, g.nz - 1);
        printf("  spacing           %.9g %.9g %.9g\n", g.spacing[0], g.spacing[1], g.spacing[2]);
        printf("  bounds            [%.9g %.9g %.9g] - [%.9g %.9g %.9g]%s\n", g.origin[0],
               g.origin[1], g.origin[2], hi[0], hi[1], hi[2],
               sidecar ? " (from the .json sidecar)"
                       : g.has_geometry ? "" : " (default: the file has no geometry)");
        printf("  values            %.9g .. %.9g\n", s.min, s.max);
        printf("  inside nodes      %zu of %zu (value < %g)\n", s.inside, s.nodes, level);
        printf("  sign-change cells %zu of %zu\n", s.sign_change_cells, s.cells);
    }
    sdc_grid_free(&g);
    return 0;
}

static int info_mesh(const char *path, int json)
{
    sdc_mesh m = { 0 };
    if (cli_read_mesh(path, &m)) return 1;
    sdc_mesh_topology t;
    sdc_status st = sdc_mesh_topology_compute(&m, &t);
    if (st) {
        cli_error("%s: %s", path, sdc_status_str(st));
        sdc_mesh_free(&m);
        return 1;
    }
    double lo[3] = { 0, 0, 0 }, hi[3] = { 0, 0, 0 };
    if (m.nv) sdc_mesh_bounds(&m, lo, hi);
    int closed = m.nt > 0 && t.boundary_edges == 0 && t.nonmanifold_edges == 0 &&
                 t.misoriented_edges == 0;
    if (json) {
        printf("{\"kind\": \"mesh\", \"file\": ");
        json_string(path);
        printf(", \"vertices\": %zu, \"triangles\": %zu, "
               "\"bbox_min\": [%.9g, %.9g, %.9g], \"bbox_max\": [%.9g, %.9g, %.9g], "
               "\"edges\": %zu, \"boundary_edges\": %zu, \"nonmanifold_edges\": %zu, "
               "\"misoriented_edges\": %zu, \"degenerate_triangles\": %zu, \"components\": %zu, "
               "\"euler\": %lld, \"watertight\": %s}\n",
               m.nv, m.nt, lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], t.edges,
               t.boundary_edges, t.nonmanifold_edges, t.misoriented_edges,
               t.degenerate_triangles, t.components, t.euler, closed ? "true" : "false");
    } else {
        printf("%s: mesh\n", path);
        printf("  vertices          %zu (%zu referenced)\n", m.nv, t.referenced_vertices);
        printf("  triangles         %zu (%zu degenerate)\n", m.nt, t.degenerate_triangles);
        printf("  bbox              [%.9g %.9g %.9g] - [%.9g %.9g %.9g]\n", lo[0], lo[1], lo[2],
               hi[0], hi[1], hi[2]);
        printf("  edges             %zu: %zu boundary, %zu non-manifold, %zu misoriented\n",
               t.edges, t.boundary_edges, t.nonmanifold_edges, t.misoriented_edges);
        printf("  components        %zu\n", t.components);
        printf("  euler             %lld\n", t.euler);
        printf("  watertight        %s\n", closed ? "yes (closed, manifold, oriented)" : "no");
    }
    sdc_mesh_free(&m);
    return 0;
}

int cmd_info(int argc, char **argv)
{
    const char *path = NULL;
    double level = 0.0;
    int json = 0;
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i])) {
            info_usage(stdout);
            return 0;
        } else if (strcmp(argv[i], "--json") == 0) {
            json = 1;
        } else if (strcmp(argv[i], "--level") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &level)) {
                cli_error("--level needs a finite decimal number (such as 0.25 or -1e-3)");
                return 2;
            }
        } else if (argv[i][0] == '-' && argv[i][1]) {
            cli_error("info: unknown option '%s'", argv[i]);
            return 2;
        } else if (!path) {
            path = argv[i];
        } else {
            cli_error("info: one file at a time ('%s' and '%s')", path, argv[i]);
            return 2;
        }
    }
    if (!path) {
        cli_error("info: no file given");
        info_usage(stderr);
        return 2;
    }
    if (sdc_mesh_format_from_path(path) != SDC_MESH_FORMAT_UNKNOWN) return info_mesh(path, json);
    if (has_ext(path, ".npy") || has_ext(path, ".sdf")) return info_grid(path, level, json);
    cli_error("info: cannot tell what '%s' is (grids: .npy .sdf; meshes: .obj .ply .stl .off)",
              path);
    return 2;
}
