/* sdc eval: a predicted mesh against a ground-truth mesh, or a batch of such pairs. */
#include <ctype.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>
#include "cli.h"
#include "sdc/metrics.h"

static void eval_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc eval PRED GT [--json] [--csv OUT] [options]\n"
            "       sdc eval --pred-dir D1 --gt-dir D2 [--csv OUT] [--json] [options]\n"
            "       sdc eval --manifest FILE [--csv OUT] [--json] [--shard I/N] [options]\n"
            "       sdc eval --merge PART.csv... --csv OUT\n"
            "\n"
            "Compares a predicted mesh with a ground-truth mesh (definitions: docs/metrics.md).\n"
            "Printed in the paper's units: CD, ECD, LSD and point-to-surface distances x 1e3;\n"
            "NC, F1, IoU and angle fractions in %%. Batch mode pairs files of the two folders by\n"
            "stem (a.obj with a.ply, ...) or reads a manifest of 'pred<TAB>gt' lines (paths\n"
            "relative to the manifest's folder, '#' comments), writes one CSV row per pair and\n"
            "prints the means; a pair that fails is reported and skipped.\n"
            "  --samples N        surface samples per mesh [default: 100000]\n"
            "  --seed S           sampling seed (the GT's samples depend only on it) [default: 0]\n"
            "  --threads N        worker threads [default: all processors]; results identical\n"
            "  --normalize M      none: the meshes' coordinates [default]; diag: both meshes\n"
            "                     scaled so the GT's bounding box has diagonal 1 (NDC); sdf: the\n"
            "                     GT mapped as 'sdc sdf' normalises it (prediction untouched)\n"
            "  --margin M         margin of --normalize sdf [default: 1/32]\n"
            "  --tau T            F1 distance threshold [default: 0.003]\n"
            "  --edge-radius R    edge-point radius [default: 0.004]\n"
            "  --edge-cos C       edge-point |cos| threshold [default: 0.2]\n"
            "  --lsdp-res N       LSD-P grid cells per axis [default: 64]\n"
            "  --lsdp-band B      LSD-P band half-width in cells [default: 2]\n"
            "  --iou-res N        IoU voxels per axis [default: 64]\n"
            "  --no-si            skip self-intersections;  --no-gt-si: of the GT only\n"
            "  --no-iou           skip IoU;  --no-lsdp: skip LSD-P\n"
            "  --vertex-offsets   also the signed offset of every predicted vertex from the GT\n"
            "                     (negative inside), its bias (mean) and spread (std) over\n"
            "                     the vertices landing on flat, curved and sharp GT regions\n"
            "                     (docs/metrics.md); adds the voff_* columns\n"
            "  --voff-res N       the prediction was meshed from N cells across [-0.5, 0.5]\n"
            "                     (a .npy's default frame): cell = 1/N in its coordinates\n"
            "  --voff-cell H      the prediction's grid cell, in its coordinates; with a cell\n"
            "                     the offsets are also printed in cells [default: unknown]\n"
            "  --voff-radius R    region radius r in the evaluation frame [default: one cell,\n"
            "                     else the LSD-P grid cell]; sharp: within r of a GT edge whose\n"
            "                     faces turn by more than acos(--edge-cos) (78.5 degrees)\n"
            "  --voff-curved D    curved: GT normals within r turn by more than D degrees\n"
            "                     [default: 2]\n"
            "  --json             one JSON object (single pair), or the summary as JSON (batch)\n"
            "  --csv OUT          per-pair CSV (written atomically at the end)\n"
            "  --shard I/N        batch mode: only the I-th of N equal consecutive parts of the\n"
            "                     pairs (0 <= I < N), so N processes or cluster tasks share a\n"
            "                     batch; '--merge' joins their CSVs into the one of the whole batch\n"
            "  --merge            join the CSVs of the shards 0..N-1, given in that order: one\n"
            "                     header (they must agree), the rows in order, into --csv OUT\n"
            "  --quiet            no progress line (shown only when stderr is a terminal)\n");
}

/* ---- the columns: one table for the CSV, the JSON and the text output -------------------- */

typedef enum col_kind { K_DIST, K_PCT, K_INT, K_RAW } col_kind;

typedef struct column {
    const char *name;
    col_kind kind; /* K_DIST: x 1e3; K_PCT: x 100; K_INT: a count; K_RAW: as is */
    const char *what;
} column;

static const column columns[] = {
    { "cd", K_DIST, "Chamfer distance, unsquared, sum of the two mean directions (paper)" },
    { "cd_pred_to_gt", K_DIST, "mean nearest-sample distance, prediction to GT" },
    { "cd_gt_to_pred", K_DIST, "mean nearest-sample distance, GT to prediction" },
    { "cd_sq_1e5", K_RAW, "NDC's CD: mean squared distances summed, x 1e5" },
    { "nc", K_PCT, "normal consistency, mean |cos| both ways" },
    { "f1", K_PCT, "F1 at tau" },
    { "precision", K_PCT, "prediction samples within tau of the GT samples" },
    { "recall", K_PCT, "GT samples within tau of the prediction samples" },
    { "ecd", K_DIST, "edge Chamfer distance (0 if the GT has no edge points; empty if only the "
                     "prediction has none)" },
    { "ecd_case", K_INT, "0 both have edge points, 1 the GT has none, 2 the prediction has none" },
    { "edge_pred", K_INT, "edge points among the prediction samples" },
    { "edge_gt", K_INT, "edge points among the GT samples" },
    { "edge_f1", K_PCT, "F1 of the edge-point sets" },
    { "edge_to_surface", K_DIST, "mean distance of GT edge points to the predicted surface" },
    { "p2s", K_DIST, "point-to-surface Chamfer distance (no sampling floor)" },
    { "p2s_pred_to_gt", K_DIST, "prediction samples to the GT surface" },
    { "p2s_gt_to_pred", K_DIST, "GT samples to the predicted surface" },
    { "lsd_a", K_DIST, "LSD-A: GT samples to the predicted surface (paper)" },
    { "lsd_p", K_DIST, "LSD-P: mean | |d_gt| - |d_pred| | at grid nodes near the GT" },
    { "lsd_p_nodes", K_INT, "grid nodes of LSD-P" },
    { "iou", K_PCT, "3D IoU of the occupancy grids" },
    { "si", K_INT, "self-intersecting triangles of the prediction (incl. degenerate)" },
    { "si_pairs", K_INT, "intersecting triangle pairs of the prediction" },
    { "si_degenerate", K_INT, "degenerate (collinear) triangles of the prediction" },
    { "gt_si", K_INT, "self-intersecting triangles of the GT" },
    { "pred_vertices", K_INT, "prediction vertices" },
    { "pred_triangles", K_INT, "prediction triangles" },
    { "gt_vertices", K_INT, "GT vertices" },
    { "gt_triangles", K_INT, "GT triangles" },
    { "angles_lt10", K_PCT, "prediction triangle angles under 10 degrees" },
    { "angles_lt20", K_PCT, "prediction triangle angles under 20 degrees" },
    { "angles_lt30", K_PCT, "prediction triangle angles under 30 degrees" },
    { "min_angle", K_RAW, "smallest prediction triangle angle, degrees" },
    { "boundary_edges", K_INT, "prediction edges with one triangle" },
    { "nonmanifold_edges", K_INT, "prediction edges with three or more triangles" },
    { "watertight", K_INT, "1 if the prediction has no boundary and no non-manifold edge" },
    { "gt_boundary_edges", K_INT, "GT edges with one triangle" },
    { "gt_nonmanifold_edges", K_INT, "GT edges with three or more triangles" },
    { "seconds", K_RAW, "evaluation time" },
};
#define NCOL (sizeof columns / sizeof columns[0])

/* The --vertex-offsets columns, after the others: per region (flat, curved, sharp, all) the
 * count, bias, std, mean |offset| (x 1e3) and bias and std in cells (empty without a cell). */
#define VOFF_PER 6
#define NVOFF (3 + 4 * VOFF_PER)
static const char *const voff_region[4] = { "flat", "curved", "sharp", "all" };
#define VOFF_REGION(R)                                                                      \
    { "voff_" R "_n", K_INT, "predicted vertices whose nearest GT point is " R },              \
    { "voff_" R "_bias", K_DIST, "mean signed offset from the GT (negative inside), " R },     \
    { "voff_" R "_std", K_DIST, "spread: standard deviation of the signed offsets, " R },      \
    { "voff_" R "_abs", K_DIST, "mean |offset|, " R },                                         \
    { "voff_" R "_bias_cells", K_RAW, "bias in cells of the prediction's grid, " R },          \
    { "voff_" R "_std_cells", K_RAW, "std in cells, " R }
static const column voff_columns[] = {
    { "voff_radius", K_DIST, "region radius r of the vertex offsets" },
    { "voff_cell", K_DIST, "the prediction's grid cell in the evaluation frame (if known)" },
    { "voff_sharp_edges", K_INT, "sharp GT edges" },
    VOFF_REGION("flat"), VOFF_REGION("curved"), VOFF_REGION("sharp"), VOFF_REGION("all"),
};
#undef VOFF_REGION
_Static_assert(sizeof voff_columns / sizeof voff_columns[0] == NVOFF, "voff column count");

/* Column c of the whole table (the base columns, then the voff ones). */
static const column *col_at(size_t c)
{
    return c < NCOL ? &columns[c] : &voff_columns[c - NCOL];
}

/* What eval_pair needs besides the evaluation options. */
typedef struct eval_cfg {
    sdc_eval_options o;
    int voff;                       /* --vertex-offsets */
    sdc_vertex_offset_options vo;   /* radius 0: one cell, else the LSD-P cell */
    double cell;                    /* prediction's cell in its coordinates; 0 unknown */
    size_t ncol;                    /* NCOL, or NCOL + NVOFF */
    int warn_frame;                 /* print the partial-overlap warning (single pair) */
} eval_cfg;

/* The voff values (output units) of vr; cell_eval is the cell in the evaluation frame (NaN if
 * unknown). */
static void voff_values_of(const sdc_vertex_offset_result *vr, double cell_eval, double *v)
{
    v[0] = vr->radius * 1e3;
    v[1] = cell_eval * 1e3;
    v[2] = (double)vr->gt_sharp_edges;
    for (int g = 0; g < 4; g++) {
        const sdc_offset_stats *s = g < 3 ? &vr->region[g] : &vr->all;
        double *w = v + 3 + g * VOFF_PER;
        w[0] = (double)s->count;
        w[1] = s->bias * 1e3;
        w[2] = s->std * 1e3;
        w[3] = s->mean_abs * 1e3;
        w[4] = s->bias / cell_eval;
        w[5] = s->std / cell_eval;
    }
}

/* Column values in output units; NaN where undefined or skipped. */
static void values_of(const sdc_eval_result *r, double seconds, double *v)
{
    const double nan = NAN;
    double ang = r->angles_pred.angles ? (double)r->angles_pred.angles : nan;
    double out[] = {
        r->cd, r->cd_pred_to_gt, r->cd_gt_to_pred, r->cd_squared * 1e5, r->nc, r->f1,
        r->precision, r->recall, r->ecd, (double)r->ecd_case, (double)r->edge_pred,
        (double)r->edge_gt, r->edge_f1, r->edge_to_surface, r->p2s, r->p2s_pred_to_gt,
        r->p2s_gt_to_pred, r->lsd_a, r->lsd_p, (double)r->lsd_p_nodes, r->iou,
        r->si_done ? (double)r->si_pred.si : nan, r->si_done ? (double)r->si_pred.pairs : nan,
        r->si_done ? (double)r->si_pred.degenerate : nan,
        r->si_gt_done ? (double)r->si_gt.si : nan, (double)r->pred_vertices,
        (double)r->pred_triangles, (double)r->gt_vertices, (double)r->gt_triangles,
        (double)r->angles_pred.below[0] / ang, (double)r->angles_pred.below[1] / ang,
        (double)r->angles_pred.below[2] / ang, r->angles_pred.min_deg,
        (double)r->topo_pred.boundary_edges, (double)r->topo_pred.nonmanifold_edges,
        (double)(r->topo_pred.boundary_edges == 0 && r->topo_pred.nonmanifold_edges == 0),
        (double)r->topo_gt.boundary_edges, (double)r->topo_gt.nonmanifold_edges, seconds,
    };
    _Static_assert(sizeof out / sizeof out[0] == NCOL, "one value per column");
    for (size_t c = 0; c < NCOL; c++) {
        double x = out[c];
        if (columns[c].kind == K_DIST) x *= 1e3;
        else if (columns[c].kind == K_PCT) x *= 100;
        v[c] = x;
    }
}

static void fmt_value(char *buf, size_t n, const column *c, double v)
{
    if (!isfinite(v)) snprintf(buf, n, "%s", "");
    else if (c->kind == K_INT) snprintf(buf, n, "%.0f", v);
    else snprintf(buf, n, "%.6g", v);
}

/* ---- output helpers ------------------------------------------------------------------- */

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\') fprintf(f, "\\%c", *p);
        else if (*p < 0x20) fprintf(f, "\\u%04x", *p);
        else fputc(*p, f);
    }
    fputc('"', f);
}

/* CSV field: quoted when it holds a comma, quote or newline. */
static sdc_status csv_field(sdc_sink *s, const char *x)
{
    if (!strpbrk(x, ",\"\n\r")) return s->write(s->ctx, x, strlen(x));
    sdc_status st = s->write(s->ctx, "\"", 1);
    for (const char *p = x; *p && !st; p++)
        st = *p == '"' ? s->write(s->ctx, "\"\"", 2) : s->write(s->ctx, p, 1);
    return st ? st : s->write(s->ctx, "\"", 1);
}

static sdc_status csv_put(sdc_sink *s, const char *x)
{
    return s->write(s->ctx, x, strlen(x));
}

/* The CSV header line: name,pred,gt,status,error and one column per metric. */
static void csv_header(sdc_sink *s, size_t ncol)
{
    csv_put(s, "name,pred,gt,status,error");
    for (size_t c = 0; c < ncol; c++) {
        csv_put(s, ",");
        csv_put(s, col_at(c)->name);
    }
    csv_put(s, "\n");
}

static sdc_status emit_buf(sdc_sink *sink, const void *ctx)
{
    const sdc_membuf *b = ctx;
    return b->size ? sink->write(sink->ctx, b->data, b->size) : SDC_OK;
}

/* ---- one pair ------------------------------------------------------------------------- */

typedef struct pair {
    char *name, *pred, *gt; /* owned */
    const char *why;        /* set when the pair could not even be formed (missing GT) */
} pair;

/* Evaluates one pair: 0 and v filled (cfg->ncol values; vr too with --vertex-offsets), or -1
 * with why (a message). */
/* Bounding box of the referenced vertices (lo > hi when there are none). */
static void mesh_box(const sdc_mesh *m, double lo[3], double hi[3])
{
    for (int a = 0; a < 3; a++) lo[a] = INFINITY, hi[a] = -INFINITY;
    for (size_t t = 0; t < 3 * m->nt; t++) {
        const float *v = m->verts + 3 * (size_t)m->tris[t];
        for (int a = 0; a < 3; a++) {
            if (v[a] < lo[a]) lo[a] = v[a];
            if (v[a] > hi[a]) hi[a] = v[a];
        }
    }
}

/* The two meshes must share a frame (issue 12): in the frame of the measurement (the GT mapped
 * as --normalize sdf maps it, else as it is; diag maps both alike), disjoint bounding boxes
 * are refused (every metric would only measure the offset); boxes that share less than a
 * quarter of the smaller one's extent along some axis, or whose diagonals differ by more than
 * 1.5x, get a warning. Returns -1 with why set
 * when refused. */
static int frame_check(const sdc_mesh *p, const sdc_mesh *g, const sdc_eval_options *o,
                       const char *pred_path, const char *gt_path, int warn, char *why,
                       size_t nwhy)
{
    double plo[3], phi[3], glo[3], ghi[3];
    mesh_box(p, plo, phi);
    mesh_box(g, glo, ghi);
    if (!(plo[0] <= phi[0]) || !(glo[0] <= ghi[0])) return 0; /* an empty mesh: sdc_eval says */
    if (o->normalize == SDC_EVAL_NORMALIZE_GT_SDF) {
        sdc_sdf_transform xf;
        if (sdc_sdf_normalize(g, o->margin > 0 ? o->margin : 1.0 / 32.0, &xf, NULL)) return 0;
        for (int a = 0; a < 3; a++) {
            glo[a] = xf.scale * glo[a] + xf.translate[a];
            ghi[a] = xf.scale * ghi[a] + xf.translate[a];
        }
    }
    double worst = 1.0;
    for (int a = 0; a < 3; a++) {
        double ov = fmin(phi[a], ghi[a]) - fmax(plo[a], glo[a]);
        double ext = fmin(phi[a] - plo[a], ghi[a] - glo[a]);
        double f = ext > 0.0 ? ov / ext : (ov >= 0.0 ? 1.0 : -1.0);
        if (f < worst) worst = f;
    }
    const char *hint = o->normalize == SDC_EVAL_NORMALIZE_GT_SDF
                           ? "the prediction is not in the frame 'sdc sdf' normalises the GT to"
                           : "a mesh of 'sdc mesh' is in the grid's (normalised) frame: pass "
                             "--normalize sdf, or mesh with --to-source";
    if (worst < 0.0) {
        snprintf(why, nwhy, "%s and %s do not overlap (boxes [%.4g %.4g %.4g]-[%.4g %.4g %.4g] and "
                 "[%.4g %.4g %.4g]-[%.4g %.4g %.4g] in the measured frame): %s",
                 pred_path, gt_path, plo[0], plo[1], plo[2], phi[0], phi[1], phi[2], glo[0],
                 glo[1], glo[2], ghi[0], ghi[1], ghi[2], hint);
        return -1;
    }
    double dp = 0.0, dg = 0.0;
    for (int a = 0; a < 3; a++) {
        dp += (phi[a] - plo[a]) * (phi[a] - plo[a]);
        dg += (ghi[a] - glo[a]) * (ghi[a] - glo[a]);
    }
    double ratio = dp > 0.0 && dg > 0.0 ? sqrt(fmax(dp / dg, dg / dp)) : 1.0;
    if (warn && worst < 0.25)
        fprintf(stderr, "sdc: warning: %s and %s overlap by only %.0f%% along one axis: are they "
                        "in the same frame? (%s)\n", pred_path, gt_path, 100.0 * worst, hint);
    else if (warn && ratio > 1.5)
        fprintf(stderr, "sdc: warning: the bounding boxes of %s and %s differ %.1fx in size: are "
                        "they in the same frame? (%s)\n", pred_path, gt_path, ratio, hint);
    return 0;
}

static int eval_pair(const char *pred_path, const char *gt_path, const eval_cfg *cfg,
                     sdc_eval_result *r, sdc_vertex_offset_result *vr, double *v, char *why,
                     size_t nwhy)
{
    const sdc_eval_options *o = &cfg->o;
    sdc_mesh p = { 0 }, g = { 0 };
    sdc_diag d = { { 0 }, 0, -1 };
    int rc = -1;
    double t0 = cli_now();
    sdc_status st = sdc_mesh_read(&p, pred_path, &d);
    if (st) {
        cli_status_message(why, nwhy, pred_path, st, &d);
        goto done;
    }
    st = sdc_mesh_read(&g, gt_path, &d);
    if (st) {
        cli_status_message(why, nwhy, gt_path, st, &d);
        goto done;
    }
    if (frame_check(&p, &g, o, pred_path, gt_path, cfg->warn_frame, why, nwhy)) goto done;
    memset(&d, 0, sizeof d);
    st = sdc_eval(&p, &g, o, r, &d);
    double cell_eval = NAN;
    if (!st && cfg->voff) {
        sdc_vertex_offset_options vo = cfg->vo;
        vo.threads = o->threads;
        vo.normalize = o->normalize;
        vo.margin = o->margin;
        vo.sharp_cos = o->edge_cos;
        vo.winding_beta = o->winding_beta;
        if (cfg->cell > 0) cell_eval = cfg->cell * r->pred_scale;
        if (!(vo.radius > 0)) vo.radius = cfg->cell > 0 ? cell_eval : r->grid_cell;
        memset(&d, 0, sizeof d);
        st = sdc_vertex_offsets(&p, &g, &vo, vr, NULL, NULL, &d);
    }
    if (st) {
        /* Name the file the message is about. */
        const char *msg = d.msg[0] ? d.msg : sdc_status_str(st);
        if (strstr(msg, "ground-truth")) snprintf(why, nwhy, "%s: %s", gt_path, msg);
        else if (strstr(msg, "predicted")) snprintf(why, nwhy, "%s: %s", pred_path, msg);
        else snprintf(why, nwhy, "%s vs %s: %s", pred_path, gt_path, msg);
        goto done;
    }
    values_of(r, cli_now() - t0, v);
    if (cfg->voff) voff_values_of(vr, cell_eval, v + NCOL);
    rc = 0;
done:
    sdc_mesh_free(&p);
    sdc_mesh_free(&g);
    return rc;
}

/* The --vertex-offsets table of the text output. */
static void print_voff(const sdc_vertex_offset_result *vr, const double *w)
{
    int cells = isfinite(w[1]);
    printf("vertex offsets: signed distance of each predicted vertex to the GT (negative "
           "inside),\n  by the GT region at its nearest point; r = %.6g x1e-3", w[0]);
    if (cells) printf(" = %.3g x the cell (%.6g x1e-3)", vr->radius / (w[1] * 1e-3), w[1]);
    printf(", %zu sharp GT edges\n", vr->gt_sharp_edges);
    printf("  %-8s %9s %12s %12s %12s %12s", "region", "vertices", "bias x1e-3", "std x1e-3",
           "|off| x1e-3", "max x1e-3");
    if (cells) printf(" %12s %12s", "bias cells", "std cells");
    printf("\n");
    for (int g = 0; g < 4; g++) {
        const sdc_offset_stats *s = g < 3 ? &vr->region[g] : &vr->all;
        printf("  %-8s %9zu", voff_region[g], s->count);
        if (!s->count) {
            printf(" %12s %12s %12s %12s\n", "-", "-", "-", "-");
            continue;
        }
        printf(" %12.6g %12.6g %12.6g %12.6g", s->bias * 1e3, s->std * 1e3, s->mean_abs * 1e3,
               s->max_abs * 1e3);
        if (cells) printf(" %12.4g %12.4g", s->bias / (w[1] * 1e-3), s->std / (w[1] * 1e-3));
        printf("\n");
    }
    if (vr->unreferenced)
        printf("  (%zu unreferenced predicted vertices not measured)\n", vr->unreferenced);
}

static void print_text(const char *pred, const char *gt, const eval_cfg *cfg,
                       const sdc_eval_result *r, const sdc_vertex_offset_result *vr,
                       const double *v)
{
    const sdc_eval_options *o = &cfg->o;
    printf("%s vs %s (%zu samples per mesh, seed %llu; frame: %s)\n", pred, gt, r->samples,
           (unsigned long long)o->seed,
           o->normalize == SDC_EVAL_NORMALIZE_GT_SDF ? "the GT normalised as 'sdc sdf' does"
           : o->normalize == SDC_EVAL_NORMALIZE_GT_DIAG ? "both scaled to the GT's unit diagonal"
                                                        : "the meshes' own coordinates");
    for (size_t c = 0; c < NCOL; c++) {
        char buf[64];
        fmt_value(buf, sizeof buf, &columns[c], v[c]);
        const char *unit = columns[c].kind == K_DIST ? "x1e-3" : columns[c].kind == K_PCT ? "%" : "";
        printf("  %-20s %12s %-6s %s\n", columns[c].name, buf[0] ? buf : "-", unit, columns[c].what);
    }
    if (r->ecd_case == SDC_ECD_NO_GT_EDGES)
        printf("note: the ground truth has no edge points: ECD is 0 by convention\n");
    else if (r->ecd_case == SDC_ECD_NO_PRED_EDGES)
        printf("note: the prediction has no edge points: ECD is undefined; see edge_to_surface\n");
    if (cfg->voff) print_voff(vr, v + NCOL);
}

static void print_json(const char *pred, const char *gt, const eval_cfg *cfg,
                       const sdc_eval_result *r, const double *v)
{
    const sdc_eval_options *o = &cfg->o;
    printf("{\"pred\": ");
    json_string(stdout, pred);
    printf(", \"gt\": ");
    json_string(stdout, gt);
    printf(", \"samples\": %zu, \"seed\": %llu, \"units\": {\"distances\": 1e-3, \"fractions\": "
           "\"percent\"}",
           r->samples, (unsigned long long)o->seed);
    for (size_t c = 0; c < cfg->ncol; c++) {
        const column *k = col_at(c);
        if (!isfinite(v[c])) printf(", \"%s\": null", k->name);
        else if (k->kind == K_INT) printf(", \"%s\": %.0f", k->name, v[c]);
        else printf(", \"%s\": %.9g", k->name, v[c]);
    }
    printf("}\n");
}

/* ---- batch ---------------------------------------------------------------------------- */

static const char *mesh_exts[] = { ".obj", ".ply", ".stl", ".off" };

static int is_mesh_name(const char *s)
{
    size_t n = strlen(s);
    for (size_t e = 0; e < 4; e++)
        if (n > 4 && strcasecmp(s + n - 4, mesh_exts[e]) == 0) return 1;
    return 0;
}

static char *str_dup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

static char *join(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s%s%s", dir, (*dir && dir[strlen(dir) - 1] != '/') ? "/" : "", name);
    return p;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The mesh files of a folder, sorted by name. Returns the count, or -1. */
static long list_meshes(const char *dir, char ***out)
{
    DIR *d = opendir(dir);
    if (!d) return -1;
    char **v = NULL;
    size_t n = 0, cap = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.' || !is_mesh_name(e->d_name)) continue;
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            char **nv = realloc(v, cap * sizeof *nv);
            if (!nv) break;
            v = nv;
        }
        if (!(v[n] = str_dup(e->d_name))) break;
        n++;
    }
    closedir(d);
    if (n) qsort(v, n, sizeof *v, cmp_str);
    *out = v;
    return (long)n;
}

static char *stem_of(const char *name)
{
    const char *b = strrchr(name, '/');
    b = b ? b + 1 : name;
    char *s = str_dup(b);
    if (s) {
        char *dot = strrchr(s, '.');
        if (dot && dot != s) *dot = 0;
    }
    return s;
}

static int push_pair(pair **v, size_t *n, size_t *cap, char *name, char *pred, char *gt,
                     const char *why)
{
    if (*n == *cap) {
        *cap = *cap ? 2 * *cap : 64;
        pair *nv = realloc(*v, *cap * sizeof *nv);
        if (!nv) return -1;
        *v = nv;
    }
    (*v)[*n].name = name;
    (*v)[*n].pred = pred;
    (*v)[*n].gt = gt;
    (*v)[*n].why = why;
    (*n)++;
    return 0;
}

static long pairs_from_dirs(const char *pd, const char *gd, pair **out)
{
    char **pf = NULL, **gf = NULL;
    long np = list_meshes(pd, &pf), ng = list_meshes(gd, &gf);
    if (np < 0 || ng < 0) {
        cli_error("cannot read the folder '%s'", np < 0 ? pd : gd);
        for (long i = 0; i < np; i++) free(pf[i]);
        for (long i = 0; i < ng; i++) free(gf[i]);
        free(pf);
        free(gf);
        return -1;
    }
    pair *v = NULL;
    size_t n = 0, cap = 0;
    for (long i = 0; i < np; i++) {
        char *stem = stem_of(pf[i]);
        const char *match = NULL;
        for (long j = 0; j < ng && !match; j++) {
            char *gs = stem_of(gf[j]);
            if (gs && stem && strcmp(gs, stem) == 0) match = gf[j];
            free(gs);
        }
        push_pair(&v, &n, &cap, stem, join(pd, pf[i]), match ? join(gd, match) : NULL,
                  match ? NULL : "no ground-truth file with this stem");
    }
    for (long i = 0; i < np; i++) free(pf[i]);
    for (long i = 0; i < ng; i++) free(gf[i]);
    free(pf);
    free(gf);
    *out = v;
    return (long)n;
}

static long pairs_from_manifest(const char *path, pair **out)
{
    unsigned char *data;
    size_t size;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_read_file(path, (size_t)1 << 28, &data, &size, &d);
    if (st) {
        cli_error_status(path, st, &d);
        return -1;
    }
    char *dir = str_dup(path);
    char *slash = dir ? strrchr(dir, '/') : NULL;
    if (slash) slash[1] = 0;
    else if (dir) dir[0] = 0;
    pair *v = NULL;
    size_t n = 0, cap = 0;
    long line = 0;
    for (char *s = (char *)data; s && *s;) {
        char *nl = strchr(s, '\n');
        if (nl) *nl = 0;
        line++;
        size_t len = strlen(s);
        if (len && s[len - 1] == '\r') s[--len] = 0;
        char *p = s;
        while (*p == ' ') p++;
        if (*p && *p != '#') {
            char *tab = strchr(p, '\t');
            if (!tab) {
                char *name = malloc(32);
                if (name) snprintf(name, 32, "line %ld", line);
                push_pair(&v, &n, &cap, name, str_dup(p), NULL,
                          "manifest line without a TAB between pred and gt");
            } else {
                *tab = 0;
                char *g = tab + 1;
                char *tab2 = strchr(g, '\t'); /* extra columns are ignored */
                if (tab2) *tab2 = 0;
                char *pp = p[0] == '/' ? str_dup(p) : join(dir ? dir : "", p);
                char *gp = g[0] == '/' ? str_dup(g) : join(dir ? dir : "", g);
                push_pair(&v, &n, &cap, stem_of(p), pp, gp, g[0] ? NULL : "empty gt path");
            }
        }
        s = nl ? nl + 1 : NULL;
    }
    free(dir);
    free(data);
    *out = v;
    return (long)n;
}

static int run_batch(pair *v, size_t n, const eval_cfg *cfg, const char *csv, int json,
                     int quiet)
{
    const size_t ncol = cfg->ncol;
    sdc_membuf buf = { 0 };
    sdc_sink s = sdc_membuf_sink(&buf);
    csv_header(&s, ncol);
    double *sum = calloc(ncol, sizeof *sum);
    size_t *cnt = calloc(ncol, sizeof *cnt);
    double *val = malloc(ncol * sizeof *val);
    char **why = calloc(n ? n : 1, sizeof *why);
    if (!sum || !cnt || !val || !why) {
        cli_error("out of memory");
        return 1;
    }
    size_t ok = 0, failed = 0;
    cli_progress bar;
    cli_progress_init(&bar, NULL, quiet);
    for (size_t i = 0; i < n; i++) {
        cli_progress_draw(&bar, i, n, v[i].name, 1);
        char msg[512] = "";
        sdc_eval_result r;
        sdc_vertex_offset_result vr;
        int rc = -1;
        if (v[i].why) snprintf(msg, sizeof msg, "%s", v[i].why);
        else if (!v[i].name || !v[i].pred || !v[i].gt) snprintf(msg, sizeof msg, "out of memory");
        else rc = eval_pair(v[i].pred, v[i].gt, cfg, &r, &vr, val, msg, sizeof msg);
        csv_field(&s, v[i].name ? v[i].name : "");
        csv_put(&s, ",");
        csv_field(&s, v[i].pred ? v[i].pred : "");
        csv_put(&s, ",");
        csv_field(&s, v[i].gt ? v[i].gt : "");
        csv_put(&s, rc ? ",failed," : ",ok,");
        csv_field(&s, rc ? msg : "");
        for (size_t c = 0; c < ncol; c++) {
            char b[64] = "";
            if (!rc) fmt_value(b, sizeof b, col_at(c), val[c]);
            csv_put(&s, ",");
            csv_put(&s, b);
            if (!rc && isfinite(val[c])) {
                sum[c] += val[c];
                cnt[c]++;
            }
        }
        csv_put(&s, "\n");
        if (rc) {
            failed++;
            why[i] = str_dup(msg);
            cli_progress_end(&bar);
            fprintf(stderr, "sdc: warning: %s: skipped: %s\n", v[i].name ? v[i].name : "?", msg);
        } else {
            ok++;
        }
    }
    cli_progress_draw(&bar, n, n, "", 1);
    int rc = 0;
    if (csv) {
        sdc_diag d = { { 0 }, 0, -1 };
        sdc_status st = sdc_write_atomic(csv, emit_buf, &buf, &d);
        if (st) {
            cli_error_status(csv, st, &d);
            rc = 1;
        }
    }
    if (json) {
        printf("{\"pairs\": %zu, \"ok\": %zu, \"failed\": %zu, \"means\": {", n, ok, failed);
        int first = 1;
        for (size_t c = 0; c < ncol; c++) {
            printf("%s\"%s\": ", first ? "" : ", ", col_at(c)->name);
            first = 0;
            if (cnt[c]) printf("%.9g", sum[c] / (double)cnt[c]);
            else printf("null");
        }
        printf("}, \"defined\": {");
        for (size_t c = 0; c < ncol; c++) printf("%s\"%s\": %zu", c ? ", " : "", col_at(c)->name, cnt[c]);
        printf("}, \"failures\": [");
        first = 1;
        for (size_t i = 0; i < n; i++)
            if (why[i]) {
                printf("%s{\"name\": ", first ? "" : ", ");
                json_string(stdout, v[i].name ? v[i].name : "");
                printf(", \"why\": ");
                json_string(stdout, why[i]);
                printf("}");
                first = 0;
            }
        printf("]}\n");
    } else {
        printf("%zu pairs: %zu evaluated, %zu failed\n", n, ok, failed);
        printf("  %-20s %12s %-6s %s\n", "metric", "mean", "unit", "(pairs where defined)");
        for (size_t c = 0; c < ncol; c++) {
            char b[64] = "-";
            if (cnt[c]) snprintf(b, sizeof b, "%.6g", sum[c] / (double)cnt[c]);
            const column *k = col_at(c);
            const char *unit = k->kind == K_DIST ? "x1e-3" : k->kind == K_PCT ? "%" : "";
            printf("  %-20s %12s %-6s", k->name, b, unit);
            if (cnt[c] != ok) printf(" (%zu of %zu)", cnt[c], ok);
            printf("\n");
        }
        if (failed) {
            printf("failed:\n");
            for (size_t i = 0; i < n; i++)
                if (why[i]) printf("  %s: %s\n", v[i].name ? v[i].name : "?", why[i]);
        }
    }
    for (size_t i = 0; i < n; i++) free(why[i]);
    free(why);
    free(sum);
    free(cnt);
    free(val);
    sdc_membuf_free(&buf);
    return rc;
}

/* ---- arguments ------------------------------------------------------------------------ */

/* The command line. */
typedef struct eval_args {
    const char *pos[2], *pred_dir, *gt_dir, *manifest, *csv;
    int npos, json, quiet;
    long shard_i, shard_n;   /* --shard I/N (shard_n 0: none) */
    sdc_eval_options o;
    eval_cfg cfg;
    long threads;
} eval_args;

/* The options without a value. Returns 1 when a is one of them. */
static int eval_flag(eval_args *A, const char *a)
{
    if (strcmp(a, "--json") == 0) A->json = 1;
    else if (strcmp(a, "--quiet") == 0 || strcmp(a, "-q") == 0) A->quiet = 1;
    else if (strcmp(a, "--no-si") == 0) A->o.skip |= SDC_EVAL_SKIP_SI;
    else if (strcmp(a, "--no-gt-si") == 0) A->o.skip |= SDC_EVAL_SKIP_GT_SI;
    else if (strcmp(a, "--no-iou") == 0) A->o.skip |= SDC_EVAL_SKIP_IOU;
    else if (strcmp(a, "--no-lsdp") == 0) A->o.skip |= SDC_EVAL_SKIP_LSDP;
    else if (strcmp(a, "--vertex-offsets") == 0) A->cfg.voff = 1;
    else return 0;
    return 1;
}

/* The setters of the options with a value (eval_value_opts): each sets option opt from its
 * value v and returns 0, or reports a usage error and returns 2. */

/* --pred-dir, --gt-dir, --manifest, --csv: paths, checked when they are opened. */
static int eval_set_path(eval_args *A, const char *opt, const char *v)
{
    if (strcmp(opt, "--pred-dir") == 0) A->pred_dir = v;
    else if (strcmp(opt, "--gt-dir") == 0) A->gt_dir = v;
    else if (strcmp(opt, "--manifest") == 0) A->manifest = v;
    else A->csv = v;
    return 0;
}

static int eval_set_samples(eval_args *A, const char *opt, const char *v)
{
    long lv;
    if (cli_parse_long(v, 1, 100000000, &lv)) {
        cli_error("--samples needs an integer in 1..100000000");
        return 2;
    }
    A->o.samples = (size_t)lv;
    return 0;
}

/* --seed S: decimal digits only (no sign, no blanks). */
static int eval_set_seed(eval_args *A, const char *opt, const char *v)
{
    char *end;
    unsigned long long s = strtoull(v, &end, 10);
    if (!*v || *end || !isdigit((unsigned char)v[0])) {
        cli_error("--seed needs a non-negative integer");
        return 2;
    }
    A->o.seed = s;
    return 0;
}

static int eval_set_threads(eval_args *A, const char *opt, const char *v)
{
    if (cli_parse_long(v, 1, 1024, &A->threads)) {
        cli_error("--threads needs an integer in 1..1024");
        return 2;
    }
    return 0;
}

static int eval_set_normalize(eval_args *A, const char *opt, const char *v)
{
    if (strcmp(v, "none") == 0) A->o.normalize = SDC_EVAL_NORMALIZE_NONE;
    else if (strcmp(v, "diag") == 0) A->o.normalize = SDC_EVAL_NORMALIZE_GT_DIAG;
    else if (strcmp(v, "sdf") == 0) A->o.normalize = SDC_EVAL_NORMALIZE_GT_SDF;
    else {
        cli_error("--normalize needs none, diag or sdf");
        return 2;
    }
    return 0;
}

/* --lsdp-res, --iou-res: grid cells per axis. */
static int eval_set_res(eval_args *A, const char *opt, const char *v)
{
    long lv;
    if (cli_parse_long(v, 2, 1024, &lv)) {
        cli_error("%s needs an integer in 2..1024", opt);
        return 2;
    }
    if (opt[2] == 'l') A->o.lsdp_res = (int)lv;
    else A->o.iou_res = (int)lv;
    return 0;
}

/* --margin (below 0.5 too), --tau, --edge-radius, --edge-cos, --lsdp-band: positive numbers. */
static int eval_set_positive(eval_args *A, const char *opt, const char *v)
{
    double dv;
    if (cli_parse_double(v, &dv) || !(dv > 0)) {
        cli_error("%s needs a positive number", opt);
        return 2;
    }
    if (strcmp(opt, "--margin") == 0) {
        if (!(dv < 0.5)) {
            cli_error("--margin needs a number in (0, 0.5)");
            return 2;
        }
        A->o.margin = dv;
    } else if (strcmp(opt, "--tau") == 0) A->o.f1_tau = dv;
    else if (strcmp(opt, "--edge-radius") == 0) A->o.edge_radius = dv;
    else if (strcmp(opt, "--edge-cos") == 0) A->o.edge_cos = dv;
    else A->o.lsdp_band = dv;
    return 0;
}

/* --shard I/N: 0 <= I < N <= 2^20. */
static int eval_set_shard(eval_args *A, const char *opt, const char *v)
{
    const char *slash = strchr(v, '/');
    char first[32];
    if (slash && (size_t)(slash - v) < sizeof first) {
        memcpy(first, v, (size_t)(slash - v));
        first[slash - v] = 0;
        if (!cli_parse_long(first, 0, 1 << 20, &A->shard_i) &&
            !cli_parse_long(slash + 1, 1, 1 << 20, &A->shard_n) && A->shard_i < A->shard_n)
            return 0;
    }
    cli_error("--shard needs I/N with 0 <= I < N (such as 0/4)");
    return 2;
}

/* --voff-res N: the prediction's grid had N cells across [-0.5, 0.5]. */
static int eval_set_voff_res(eval_args *A, const char *opt, const char *v)
{
    long lv;
    if (cli_parse_long(v, 1, 1 << 20, &lv)) {
        cli_error("--voff-res needs an integer in 1..1048576");
        return 2;
    }
    A->cfg.cell = 1.0 / (double)lv;
    return 0;
}

/* --voff-cell, --voff-radius, --voff-curved (degrees, below 90): positive finite numbers. */
static int eval_set_voff(eval_args *A, const char *opt, const char *v)
{
    double dv;
    int curved = strcmp(opt, "--voff-curved") == 0;
    if (cli_parse_double(v, &dv) || !(dv > 0) || !isfinite(dv) || (curved && !(dv < 90))) {
        cli_error("%s needs a positive number%s", opt, curved ? " below 90" : "");
        return 2;
    }
    if (curved) A->cfg.vo.curved_deg = dv;
    else if (strcmp(opt, "--voff-cell") == 0) A->cfg.cell = dv;
    else A->cfg.vo.radius = dv;
    return 0;
}

/* The options with a value, and their setters. */
static const struct eval_value_opt {
    const char *name;
    int (*set)(eval_args *A, const char *opt, const char *v);
} eval_value_opts[] = {
    { "--pred-dir", eval_set_path },        { "--gt-dir", eval_set_path },
    { "--manifest", eval_set_path },        { "--csv", eval_set_path },
    { "--samples", eval_set_samples },      { "--seed", eval_set_seed },
    { "--threads", eval_set_threads },      { "--normalize", eval_set_normalize },
    { "--lsdp-res", eval_set_res },         { "--iou-res", eval_set_res },
    { "--margin", eval_set_positive },      { "--tau", eval_set_positive },
    { "--edge-radius", eval_set_positive }, { "--edge-cos", eval_set_positive },
    { "--lsdp-band", eval_set_positive },   { "--shard", eval_set_shard },
    { "--voff-res", eval_set_voff_res },    { "--voff-cell", eval_set_voff },
    { "--voff-radius", eval_set_voff },     { "--voff-curved", eval_set_voff },
};

static const struct eval_value_opt *eval_value_opt_find(const char *a)
{
    for (size_t k = 0; k < sizeof eval_value_opts / sizeof eval_value_opts[0]; k++)
        if (strcmp(a, eval_value_opts[k].name) == 0) return &eval_value_opts[k];
    return NULL;
}

/* Parses the options into *A. Returns -1 to go on, else the exit status (0 after --help, 2 a
 * usage error, already reported). */
static int parse_eval_args(int argc, char **argv, eval_args *A)
{
    memset(A, 0, sizeof *A);
    A->threads = cli_default_threads();
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const struct eval_value_opt *opt;
        if (cli_is_help(a)) {
            eval_usage(stdout);
            return 0;
        } else if (eval_flag(A, a)) {
            continue;
        } else if ((opt = eval_value_opt_find(a))) {
            if (++i >= argc) {
                cli_error("%s needs a value (see 'sdc eval --help')", a);
                return 2;
            }
            if (opt->set(A, a, argv[i])) return 2;
        } else if (a[0] == '-' && a[1]) {
            cli_error("eval: unknown option '%s' (see 'sdc eval --help')", a);
            return 2;
        } else if (A->npos < 2) {
            A->pos[A->npos++] = a;
        } else {
            cli_error("eval: more than two meshes given ('%s')", a);
            return 2;
        }
    }
    A->o.threads = (int)A->threads;
    A->cfg.o = A->o;
    A->cfg.ncol = A->cfg.voff ? NCOL + NVOFF : NCOL;
    if (!A->cfg.voff && (A->cfg.cell > 0 || A->cfg.vo.radius > 0 || A->cfg.vo.curved_deg > 0)) {
        cli_error("eval: the --voff-* options need --vertex-offsets");
        return 2;
    }
    return -1;
}

/* Batch mode: the pairs of --pred-dir/--gt-dir or --manifest, one CSV row each. Returns the
 * exit status. */
static int eval_batch(eval_args *A)
{
    if (A->npos) {
        cli_error("eval: give either PRED GT or a batch (--pred-dir/--gt-dir or --manifest)");
        return 2;
    }
    if (A->manifest && (A->pred_dir || A->gt_dir)) {
        cli_error("eval: --manifest and --pred-dir/--gt-dir exclude each other");
        return 2;
    }
    if (!A->manifest && (!A->pred_dir || !A->gt_dir)) {
        cli_error("eval: batch mode needs both --pred-dir and --gt-dir");
        return 2;
    }
    pair *v = NULL;
    long n = A->manifest ? pairs_from_manifest(A->manifest, &v)
                         : pairs_from_dirs(A->pred_dir, A->gt_dir, &v);
    if (n < 0) return 1;
    if (n == 0) {
        cli_error("eval: no pairs to evaluate (%s)",
                  A->manifest ? "the manifest lists none"
                              : "no mesh files in the prediction folder");
        free(v);
        return 1;
    }
    /* --shard I/N: pairs [I n / N, (I + 1) n / N) (an empty part is fine: a header only) */
    long lo = 0, hi = n;
    if (A->shard_n > 0) {
        lo = (long)((long long)A->shard_i * n / A->shard_n);
        hi = (long)((long long)(A->shard_i + 1) * n / A->shard_n);
    }
    int rc = run_batch(v + lo, (size_t)(hi - lo), &A->cfg, A->csv, A->json, A->quiet);
    for (long i = 0; i < n; i++) {
        free(v[i].name);
        free(v[i].pred);
        free(v[i].gt);
    }
    free(v);
    return rc;
}

/* --csv for a single pair: the header and its one row, written atomically. */
static int write_single_csv(const eval_args *A, const double *val)
{
    pair p = { (char *)"", (char *)A->pos[0], (char *)A->pos[1], NULL };
    char *stem = stem_of(A->pos[0]);
    p.name = stem ? stem : (char *)"";
    sdc_membuf buf = { 0 };
    sdc_sink s = sdc_membuf_sink(&buf);
    csv_header(&s, A->cfg.ncol);
    csv_field(&s, p.name);
    csv_put(&s, ",");
    csv_field(&s, p.pred);
    csv_put(&s, ",");
    csv_field(&s, p.gt);
    csv_put(&s, ",ok,");
    for (size_t c = 0; c < A->cfg.ncol; c++) {
        char b[64];
        fmt_value(b, sizeof b, col_at(c), val[c]);
        csv_put(&s, ",");
        csv_put(&s, b);
    }
    csv_put(&s, "\n");
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_write_atomic(A->csv, emit_buf, &buf, &d);
    sdc_membuf_free(&buf);
    free(stem);
    if (st) {
        cli_error_status(A->csv, st, &d);
        return 1;
    }
    return 0;
}

/* One pair, PRED GT: printed as text or JSON (and --csv). Returns the exit status. */
static int eval_single(eval_args *A)
{
    if (A->npos != 2) {
        cli_error("eval: %s", A->npos ? "no ground-truth mesh given" : "no meshes given");
        eval_usage(stderr);
        return 2;
    }
    sdc_eval_result r;
    sdc_vertex_offset_result vr;
    double val[NCOL + NVOFF];
    char why[512];
    cli_progress bar;
    cli_progress_init(&bar, "eval", A->quiet);
    A->cfg.o.progress = cli_progress_cb;
    A->cfg.o.progress_user = &bar;
    A->cfg.warn_frame = 1;
    int failed = eval_pair(A->pos[0], A->pos[1], &A->cfg, &r, &vr, val, why, sizeof why);
    cli_progress_end(&bar);
    if (failed) {
        cli_error("%s", why);
        return 1;
    }
    if (A->json) print_json(A->pos[0], A->pos[1], &A->cfg, &r, val);
    else print_text(A->pos[0], A->pos[1], &A->cfg, &r, &vr, val);
    if (A->csv) return write_single_csv(A, val);
    return 0;
}

/* sdc eval --merge PART.csv... --csv OUT: the shards' CSVs joined in the order given. */
static int eval_merge(int argc, char **argv)
{
    const char *out = NULL;
    int nparts = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--merge") == 0) continue;
        if (strcmp(argv[i], "--csv") == 0) {
            if (++i >= argc) {
                cli_error("--csv needs a file name");
                return 2;
            }
            out = argv[i];
        } else if (argv[i][0] == '-' && argv[i][1]) {
            cli_error("eval --merge: only PART.csv files and --csv OUT (not '%s')", argv[i]);
            return 2;
        } else {
            nparts++;
        }
    }
    if (!out || nparts == 0) {
        cli_error("eval --merge: give the shards' CSV files and --csv OUT");
        return 2;
    }
    sdc_membuf buf = { 0 };
    sdc_sink s = sdc_membuf_sink(&buf);
    char *header = NULL;
    size_t rows = 0, failed = 0;
    int rc = 1;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--merge") == 0) continue;
        if (strcmp(argv[i], "--csv") == 0) {
            i++;
            continue;
        }
        unsigned char *data = NULL;
        size_t size = 0;
        sdc_diag d = { { 0 }, 0, -1 };
        sdc_status st = sdc_read_file(argv[i], 1u << 30, &data, &size, &d);
        if (st) {
            cli_error_status(argv[i], st, &d);
            goto done;
        }
        const char *t = (const char *)data, *end = t + size;
        const char *nl = memchr(t, '\n', size);
        if (!nl || size == 0 || memchr(t, 0, size)) {
            cli_error("%s: not an 'sdc eval --csv' file (no header line)", argv[i]);
            free(data);
            goto done;
        }
        size_t hl = (size_t)(nl - t) + 1;
        if (!header) {
            header = malloc(hl + 1);
            if (!header) {
                free(data);
                cli_error("out of memory");
                goto done;
            }
            memcpy(header, t, hl);
            header[hl] = 0;
            if (strncmp(header, "name,pred,gt,status,", 20) != 0) {
                cli_error("%s: not an 'sdc eval --csv' file (header '%.40s...')", argv[i], header);
                free(data);
                goto done;
            }
            csv_put(&s, header);
        } else if (strlen(header) != hl || memcmp(header, t, hl) != 0) {
            cli_error("%s: its columns differ from the first part's (another --vertex-offsets "
                      "setting or sdc version?)", argv[i]);
            free(data);
            goto done;
        }
        /* the rows as they are; count them and the failed ones (the 4th field) */
        for (const char *r = nl + 1; r < end;) {
            const char *e = memchr(r, '\n', (size_t)(end - r));
            size_t len = e ? (size_t)(e - r) + 1 : (size_t)(end - r);
            if (len > 1 || *r != '\n') {
                rows++;
                if (strstr(r, ",failed,") && (size_t)(strstr(r, ",failed,") - r) < len) failed++;
                s.write(s.ctx, r, len);
                if (!e) s.write(s.ctx, "\n", 1);
            }
            r += len;
        }
        free(data);
    }
    {
        sdc_diag d = { { 0 }, 0, -1 };
        sdc_status st = sdc_write_atomic(out, emit_buf, &buf, &d);
        if (st) {
            cli_error_status(out, st, &d);
            goto done;
        }
    }
    printf("%s: %zu rows from %d parts (%zu failed)\n", out, rows, nparts, failed);
    rc = 0;
done:
    free(header);
    sdc_membuf_free(&buf);
    return rc;
}

int cmd_eval(int argc, char **argv)
{
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], "--merge") == 0) return eval_merge(argc, argv);
    eval_args A;
    int rc = parse_eval_args(argc, argv, &A);
    if (rc >= 0) return rc;
    int batch = A.pred_dir || A.gt_dir || A.manifest;
    return batch ? eval_batch(&A) : eval_single(&A);
}
