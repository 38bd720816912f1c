/* Shared helpers of the sdc subcommands. */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#include "cli.h"

void cli_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("sdc: error: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* Whether msg names path: as its "path: " or "'path': " prefix, or quoted anywhere ("cannot
 * open 'path': ..."). The readers name their file in one of these forms (sdc_read_file quoted
 * inside the sentence, the grid readers as a quoted prefix, the mesh readers as a bare one). */
static int names_path(const char *msg, const char *path, size_t n)
{
    if (strncmp(msg, path, n) == 0 && msg[n] == ':') return 1;
    for (const char *q = strchr(msg, '\''); q; q = strchr(q + 1, '\''))
        if (strncmp(q + 1, path, n) == 0 && q[n + 1] == '\'') return 1;
    return 0;
}

/* Whether msg already gives line as "FILE:line:" (the manifest and config parsers). */
static int names_line(const char *msg, long line)
{
    char tag[32];
    snprintf(tag, sizeof tag, ":%ld:", line);
    return strstr(msg, tag) != NULL;
}

void cli_status_message(char *buf, size_t size, const char *what, sdc_status st,
                        const sdc_diag *diag)
{
    size_t n = what ? strlen(what) : 0;
    if (!diag || !diag->msg[0]) {
        if (what) snprintf(buf, size, "%s: %s", what, sdc_status_str(st));
        else snprintf(buf, size, "%s", sdc_status_str(st));
        return;
    }
    const char *msg = diag->msg;
    if (what && n && msg[0] == '\'' && strncmp(msg + 1, what, n) == 0 && msg[n + 1] == '\'' &&
        msg[n + 2] == ':')
        snprintf(buf, size, "%s%s", what, msg + n + 2); /* "'x.npy': why" -> "x.npy: why" */
    else if (!what || !n || names_path(msg, what, n))
        snprintf(buf, size, "%s", msg);
    else if (diag->line > 0 && strncmp(msg, "line ", 5) != 0 && !names_line(msg, diag->line))
        snprintf(buf, size, "%s: line %ld: %s", what, diag->line, msg);
    else
        snprintf(buf, size, "%s: %s", what, msg);
}

void cli_error_status(const char *what, sdc_status st, const sdc_diag *diag)
{
    char buf[sizeof diag->msg + 4096];
    cli_status_message(buf, sizeof buf, what, st, diag);
    cli_error("%s", buf);
}

/* The whole of s is a decimal number: [+-] digits [. digits] [(e|E) [+-] digits], with at least
 * one digit before the exponent, when `fraction`; [+-] digits otherwise. strtod and strtol also
 * take leading blanks, and strtod hex ("0x10", "0x1p3"), "inf", "infinity" and "nan": none of
 * them is a number a user means on our command line. */
static int is_decimal(const char *s, int fraction)
{
    const char *p = s;
    int digits = 0;
    if (*p == '+' || *p == '-') p++;
    while (*p >= '0' && *p <= '9') p++, digits++;
    if (fraction && *p == '.')
        for (p++; *p >= '0' && *p <= '9'; p++) digits++;
    if (!digits) return 0;
    if (fraction && (*p == 'e' || *p == 'E')) {
        p++;
        if (*p == '+' || *p == '-') p++;
        if (!(*p >= '0' && *p <= '9')) return 0;
        while (*p >= '0' && *p <= '9') p++;
    }
    return *p == 0;
}

int cli_parse_long(const char *s, long lo, long hi, long *out)
{
    if (!s || !is_decimal(s, 0)) return -1;
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || *end || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}

int cli_parse_double(const char *s, double *out)
{
    if (!s || !is_decimal(s, 1)) return -1;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || *end || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

int cli_output(const char *cmd, int argc, char **argv, int *i, const char **out)
{
    const char *opt = argv[*i];
    if (*i + 1 >= argc) {
        cli_error("%s: %s needs a file name", cmd, opt);
        return 2;
    }
    const char *v = argv[++*i];
    if (*out) {
        cli_error("%s: more than one output ('%s', then %s '%s'); give %s once", cmd, *out, opt,
                  v, opt);
        return 2;
    }
    *out = v;
    return 0;
}

int cli_is_help(const char *s)
{
    return s && (strcmp(s, "-h") == 0 || strcmp(s, "--help") == 0);
}

int cli_default_threads(void)
{
#ifdef _OPENMP
    int n = omp_get_num_procs();
    return n > 0 ? n : 1;
#else
    return 1;
#endif
}

double cli_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void cli_progress_init(cli_progress *p, const char *label, int quiet)
{
    memset(p, 0, sizeof *p);
    p->on = !quiet && isatty(2);
    p->label = label;
    p->start = p->last = cli_now();
}

void cli_progress_draw(cli_progress *p, size_t done, size_t total, const char *name, int counts)
{
    if (!p->on) return;
    int w = 30, fill = total ? (int)((double)w * (double)done / (double)total) : w;
    if (fill > w) fill = w;
    char text[64];
    if (counts) snprintf(text, sizeof text, "%zu/%zu", done, total);
    else snprintf(text, sizeof text, "%3.0f%%", total ? 100.0 * (double)done / (double)total : 100.0);
    fprintf(stderr, "\r%s%s[%.*s%*s] %s %-30.30s", p->label ? p->label : "", p->label ? ": " : "",
            fill, "##############################", w - fill, "", text, name ? name : "");
    p->shown = done < total;
    if (done >= total) fputc('\n', stderr);
    fflush(stderr);
    p->last = cli_now();
}

void cli_progress_cb(void *user, const char *stage, size_t done, size_t total)
{
    cli_progress *p = user;
    if (!p || !p->on) return;
    p->done = done;
    p->total = total;
    p->stage = stage;
    double now = cli_now();
    if (now - p->start < 0.3) return;
    if (done >= total) {
        if (p->shown) cli_progress_draw(p, done, total, stage, 0);
        return;
    }
    if (!p->shown || now - p->last >= 0.2) cli_progress_draw(p, done, total, stage, 0);
}

void cli_progress_end(cli_progress *p)
{
    if (!p->on || !p->shown) return;
    fputc('\n', stderr);
    fflush(stderr);
    p->shown = 0;
}

int cli_parse_bounds(char **argv, int argc, int i, double lo[3], double hi[3])
{
    if (i + 6 >= argc) {
        cli_error("--bounds needs six numbers: XMIN YMIN ZMIN XMAX YMAX ZMAX");
        return -1;
    }
    double v[6];
    for (int k = 0; k < 6; k++) {
        if (cli_parse_double(argv[i + 1 + k], &v[k])) {
            cli_error("--bounds: '%s' is not a finite decimal number", argv[i + 1 + k]);
            return -1;
        }
        /* Mesh vertices are float32: a bound beyond its range cannot be a vertex coordinate. */
        if (fabs(v[k]) > FLT_MAX) {
            cli_error("--bounds: %s is beyond the float32 range of mesh coordinates "
                      "(|x| <= %.9g)", argv[i + 1 + k], (double)FLT_MAX);
            return -1;
        }
    }
    for (int a = 0; a < 3; a++) {
        lo[a] = v[a];
        hi[a] = v[a + 3];
        if (!(hi[a] > lo[a])) {
            cli_error("--bounds: max must exceed min on every axis (axis %c: %g >= %g)", "xyz"[a],
                      lo[a], hi[a]);
            return -1;
        }
    }
    return 0;
}

/* Reads the "bounds" of the JSON sidecar PATH.json that `sdc sdf` writes beside a grid
 * ("bounds": [[xmin, ymin, zmin], [xmax, ymax, zmax]]). Returns 1 if found and valid. */
static int read_sidecar_bounds(const char *path, double lo[3], double hi[3])
{
    char side[4096];
    if (snprintf(side, sizeof side, "%s.json", path) >= (int)sizeof side) return 0;
    unsigned char *data;
    size_t size;
    if (sdc_read_file(side, 1 << 20, &data, &size, NULL) != SDC_OK) return 0;
    int ok = 0;
    const char *b = strstr((const char *)data, "\"bounds\"");
    if (b && sscanf(b, "\"bounds\" : [ [ %lf , %lf , %lf ] , [ %lf , %lf , %lf ] ]", &lo[0], &lo[1],
                    &lo[2], &hi[0], &hi[1], &hi[2]) == 6) {
        ok = 1;
        for (int a = 0; a < 3; a++)
            if (!isfinite(lo[a]) || !isfinite(hi[a]) || !(hi[a] > lo[a])) ok = 0;
    }
    free(data);
    return ok;
}

int cli_read_sidecar_transform(const char *path, sdc_sdf_transform *xf)
{
    char side[4096];
    if (snprintf(side, sizeof side, "%s.json", path) >= (int)sizeof side) {
        cli_error("%s: path too long", path);
        return -1;
    }
    unsigned char *data;
    size_t size;
    sdc_diag d = { { 0 }, 0, -1 };
    if (sdc_read_file(side, 1 << 20, &data, &size, &d) != SDC_OK) {
        cli_error("--to-source needs %s (the sidecar 'sdc sdf' writes beside its grid, with the "
                  "normalisation it applied): %s", side, d.msg);
        return -1;
    }
    const char *text = (const char *)data, *s = strstr(text, "\"scale\""),
               *t = strstr(text, "\"translate\"");
    double sc = 0.0, tr[3] = { 0.0, 0.0, 0.0 };
    int ok = s && t && sscanf(s, "\"scale\" : %lf", &sc) == 1 &&
             sscanf(t, "\"translate\" : [ %lf , %lf , %lf ]", &tr[0], &tr[1], &tr[2]) == 3 &&
             isfinite(sc) && sc > 0.0 && isfinite(tr[0]) && isfinite(tr[1]) && isfinite(tr[2]);
    free(data);
    if (!ok) {
        cli_error("%s: no usable \"scale\" and \"translate\" (a positive scale and three finite "
                  "numbers) for --to-source", side);
        return -1;
    }
    xf->scale = sc;
    for (int a = 0; a < 3; a++) xf->translate[a] = tr[a];
    return 0;
}

/* The geometry of a grid just read (sidecar bounds, a bare non-cubic array's cells, --bounds),
 * checked; prints the error and frees the grid on failure. */
static int grid_geometry(const char *path, sdc_grid *g, const double *lo, const double *hi,
                         int *from_sidecar);

int cli_read_grid(const char *path, sdc_grid *g, const double *lo, const double *hi,
                  int *from_sidecar)
{
    sdc_diag d = { { 0 }, 0, -1 };
    if (from_sidecar) *from_sidecar = 0;
    /* mapped, not copied: every caller frees the grid with sdc_grid_free */
    sdc_status st = sdc_grid_read_mapped(g, path, &d);
    if (st) {
        cli_error_status(path, st, &d);
        return -1;
    }
    return grid_geometry(path, g, lo, hi, from_sidecar);
}

int cli_read_grid_summary(const char *path, sdc_grid *g, double level, sdc_grid_summary *s,
                          int *from_sidecar)
{
    sdc_diag d = { { 0 }, 0, -1 };
    if (from_sidecar) *from_sidecar = 0;
    sdc_status st = sdc_grid_read_summary(g, path, level, s, &d);
    if (st) {
        cli_error_status(path, st, &d);
        return -1;
    }
    return grid_geometry(path, g, NULL, NULL, from_sidecar);
}

static int grid_geometry(const char *path, sdc_grid *g, const double *lo, const double *hi,
                         int *from_sidecar)
{
    sdc_diag d = { { 0 }, 0, -1 };
    double slo[3], shi[3];
    if (!(lo && hi) && !g->has_geometry && read_sidecar_bounds(path, slo, shi)) {
        if (sdc_grid_set_bounds(g, slo, shi) != SDC_OK) {
            sdc_grid_check_bounds(g, slo, shi, &d);
            cli_error("%s.json: unusable bounds for this %zu x %zu x %zu grid: %s", path, g->nx,
                      g->ny, g->nz, d.msg);
            sdc_grid_free(g);
            return -1;
        }
        if (from_sidecar) *from_sidecar = 1;
    }
    if (!(lo && hi) && !g->has_geometry && (g->nx != g->ny || g->ny != g->nz)) {
        /* A bare non-cubic array: isotropic cells (as scikit-image's spacing (1,1,1) scaled),
         * the longest axis spanning [-0.5, 0.5], centred; NDC's per-axis 1/(n-1) would stretch
         * the shape. */
        size_t dims[3] = { g->nx, g->ny, g->nz }, mx = g->nx;
        if (g->ny > mx) mx = g->ny;
        if (g->nz > mx) mx = g->nz;
        double h = 1.0 / (double)(mx - 1);
        for (int a = 0; a < 3; a++) {
            g->spacing[a] = h;
            g->origin[a] = -0.5 * h * (double)(dims[a] - 1);
        }
    }
    if (lo && hi && sdc_grid_set_bounds(g, lo, hi) != SDC_OK) {
        /* The numbers were fine alone (cli_parse_bounds); the node count makes the spacing. */
        sdc_grid_check_bounds(g, lo, hi, &d);
        cli_error("%s: cannot apply --bounds to this %zu x %zu x %zu grid: %s", path, g->nx,
                  g->ny, g->nz, d.msg);
        sdc_grid_free(g);
        return -1;
    }
    /* Readers and sdc_grid_set_bounds already refuse a bad geometry; say it plainly if one
     * got through anyway, before a mesher fails with a bare status. */
    if (sdc_grid_check_geometry(g, &d) != SDC_OK) {
        cli_error("%s: unusable grid geometry: %s", path, d.msg);
        sdc_grid_free(g);
        return -1;
    }
    return 0;
}

int cli_argument(const char *cmd, const char *a, const char **in)
{
    if (a[0] == '-' && a[1]) {
        cli_error("%s: unknown option '%s' (see 'sdc %s --help')", cmd, a, cmd);
        return 2;
    }
    if (*in) {
        cli_error("%s: unexpected argument '%s'", cmd, a);
        return 2;
    }
    *in = a;
    return 0;
}

/* 1 if s ends in the four characters ext, with at least one character before them. */
static int ends_with4(const char *s, size_t len, const char *ext)
{
    return len > 4 && strcmp(s + len - 4, ext) == 0;
}

int cli_grid_output(const char *cmd, const char *out, int *as_sdf)
{
    size_t len = strlen(out);
    *as_sdf = ends_with4(out, len, ".sdf");
    if (!*as_sdf && !ends_with4(out, len, ".npy")) {
        cli_error("%s: output '%s' must end in .npy or .sdf", cmd, out);
        return -1;
    }
    return 0;
}

char *cli_sidecar_path(const char *path)
{
    size_t n = strlen(path) + 6;
    char *json = malloc(n);
    if (json) snprintf(json, n, "%s.json", path);
    return json;
}

sdc_status cli_write_grid(const sdc_grid *g, const char *path, int as_sdf, sdc_diag *diag)
{
    return as_sdf ? sdc_grid_write_sdf(g, path, diag) : sdc_grid_write_npy(g, path, diag);
}

int cli_read_mesh(const char *path, sdc_mesh *m)
{
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_mesh_read(m, path, &d);
    if (st) {
        cli_error_status(path, st, &d);
        return -1;
    }
    return 0;
}

int cli_write_sdf_outputs(const sdc_grid *g, const char *out, int as_sdf, sdc_sdf_meta *meta,
                          const char *json, const char *in, const sdc_mesh *m, size_t res)
{
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = cli_write_grid(g, out, as_sdf, &d);
    if (st) {
        cli_error_status(out, st, &d);
        return -1;
    }
    meta->source = in;
    meta->triangles = m->nt;
    meta->vertices = m->nv;
    meta->res = res;
    st = sdc_sdf_write_meta(meta, json, &d);
    if (st) {
        cli_error_status(json, st, &d);
        return -1;
    }
    return 0;
}

int cli_write_sdc_mesh(const sdc_grid *g, const char *out, const char *cmd, const char *what,
                       long res, int threads, const char *model)
{
    sdc_nn_model nm = { 0 };
    sdc_mesh mesh = { 0 };
    sdc_sdc_options so;
    sdc_sdc_options_default(&so);
    so.threads = threads;
    sdc_sdc_stats ss;
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = model ? sdc_nn_model_read(&nm, model, &d)
                          : sdc_nn_model_builtin(&nm, "sdc-default", &d);
    if (st && model) {
        cli_error_status(model, st, &d);
        return 1;
    }
    if (!st && nm.cfg.head == SDC_NN_HEAD_LINEAR) {
        cli_error("%s: %s is an NDC model (linear head); an SDC model is needed", cmd, model);
        sdc_nn_model_free(&nm);
        return 1;
    }
    if (!st) st = sdc_sdc_extract(g, &nm, &so, &mesh, &ss);
    sdc_untangle_stats us;
    if (!st && mesh.nt) st = sdc_dual_untangle_mesh(g, 0.0f, 0, threads, &mesh, &us);
    sdc_nn_model_free(&nm);
    if (st) {
        cli_error("%s: meshing the predicted grid: %s", cmd, sdc_status_str(st));
        sdc_mesh_free(&mesh);
        return 1;
    }
    if (mesh.nt == 0)
        fprintf(stderr, "sdc: warning: %s: the predicted SDF has no sign change at %ld^3; "
                        "writing an empty mesh\n", what, res);
    st = sdc_mesh_write(&mesh, out, &d);
    size_t nv = mesh.nv, nt = mesh.nt;
    sdc_mesh_free(&mesh);
    if (st) {
        cli_error_status(out, st, &d);
        return 1;
    }
    printf("%s: %zu vertices, %zu triangles (SDC of the %ld^3 predicted grid)\n", out, nv, nt, res);
    return 0;
}
