/* The sdc command line: subcommands and shared helpers. Each subcommand lives in its own
 * tools/sdc/cmd_<name>.c and is listed in main.c's table. A subcommand returns the process
 * exit status: 0 on success, 1 on a runtime failure (bad file, I/O), 2 on a usage error. */
#ifndef SDC_CLI_H
#define SDC_CLI_H

#include "sdc/sdc.h"

int cmd_mesh(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_gen(int argc, char **argv);
int cmd_sdf(int argc, char **argv);
int cmd_field(int argc, char **argv);
int cmd_noise(int argc, char **argv);
int cmd_eval(int argc, char **argv);
int cmd_train(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_din(int argc, char **argv);
int cmd_ssim(int argc, char **argv);
int cmd_svr(int argc, char **argv);

#define SDC_VERSION_STRING "0.1.0"

/* Prints "sdc: error: <message>" to stderr. */
void cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* The message of a failed library call on the file (or subject) WHAT, naming WHAT exactly
 * once: "<what>: <diag or status>", with diag's line when it has one; a diag that already names
 * WHAT (the readers' "what: ...", "'what': ..." or "cannot open 'what': ...") is kept, a quoted
 * prefix unquoted, so every command reports a file as "x.npy: why". Into buf (size bytes,
 * truncated, NUL-terminated). what and diag may be NULL. */
void cli_status_message(char *buf, size_t size, const char *what, sdc_status st,
                        const sdc_diag *diag);
/* Prints "sdc: error: " and cli_status_message's text. */
void cli_error_status(const char *what, sdc_status st, const sdc_diag *diag);
/* Strict number parsing: the whole string must be a decimal number ([+-]digits for a long;
 * [+-]digits[.digits][e[+-]digits] for a double, finite), no blanks, hex, inf or nan; a long
 * must lie in [lo, hi]. 0 on success. */
int cli_parse_long(const char *s, long lo, long hi, long *out);
int cli_parse_double(const char *s, double *out);
/* The output option argv[*i] (-o, --output, --out) of CMD: stores its value in *out and
 * advances *i. A missing value, or a second output option when *out is already set (a
 * repeated -o must not silently win), prints the error and returns 2; else 0. */
int cli_output(const char *cmd, int argc, char **argv, int *i, const char **out);
/* True if s is "-h" or "--help". */
int cli_is_help(const char *s);
/* Number of processors (the default --threads). */
int cli_default_threads(void);
/* Monotonic clock in seconds. */
double cli_now(void);
/* A progress line on stderr: one line, redrawn in place with \r, only when stderr is a tty and
 * not --quiet (nothing at all otherwise, so logs and pipes stay clean). */
typedef struct cli_progress {
    int on;            /* drawing at all: isatty(2) && !quiet */
    int shown;         /* a line is on the screen (cli_progress_end ends it) */
    const char *label; /* printed before the bar ("sdf", "eval"); may be NULL */
    double start, last; /* cli_now() at init and at the last line drawn */
    size_t done, total; /* the latest report */
    const char *stage;
} cli_progress;
void cli_progress_init(cli_progress *p, const char *label, int quiet);
/* Draws "\r[label: ][#####     ] TEXT" now, TEXT "done/total name" (counts) or "pct% name";
 * at done == total it ends the line. Nothing when !p->on. */
void cli_progress_draw(cli_progress *p, size_t done, size_t total, const char *name, int counts);
/* An sdc_progress_fn (sdc/status.h) for a library call, user = a cli_progress: throttled to
 * 5 lines a second, and silent for the first 0.3 s so quick calls print nothing. */
void cli_progress_cb(void *user, const char *stage, size_t done, size_t total);
/* Ends a line left on the screen (after the last report, or on failure) with a newline. */
void cli_progress_end(cli_progress *p);
/* Parses the six numbers after argv[i] ("--bounds") into lo/hi: finite decimals within the
 * float32 range, max > min per axis; prints the error and returns -1 on failure. */
int cli_parse_bounds(char **argv, int argc, int i, double lo[3], double hi[3]);
/* Reads a grid file, printing the error on failure. The grid's geometry: lo/hi when both are
 * non-NULL (--bounds); else the file's own; else the "bounds" of the sidecar PATH.json that
 * `sdc sdf` writes (*from_sidecar = 1); else NDC's [-0.5,0.5]^3. from_sidecar may be NULL.
 * A geometry sdc_grid_check_geometry refuses (e.g. bounds whose spacing for this node count
 * is below FLT_MIN) is an error naming the axis and the numbers. */
/* The transform x' = scale x + translate of the sidecar PATH.json ('sdc sdf'), for
 * --to-source; prints the error and returns -1 without one. */
int cli_read_sidecar_transform(const char *path, sdc_sdf_transform *xf);
int cli_read_grid(const char *path, sdc_grid *g, const double *lo, const double *hi,
                  int *from_sidecar);
/* cli_read_grid without --bounds, with the grid's statistics at `level` computed in the same
 * pass over the values (sdc_grid_read_summary), for sdc info. */
int cli_read_grid_summary(const char *path, sdc_grid *g, double level, sdc_grid_summary *s,
                          int *from_sidecar);
/* A PNG picture (any colour type; transparency composited onto white) as 8-bit greyscale with
 * the views' luma (sdc_svr_luma): *grey (w * h bytes, top row first; free it) and its size. 0,
 * or 1 (reported, e.g. a build without libpng, a damaged file, more than 16384 pixels a side). */
int cli_read_png_grey(const char *path, uint8_t **grey, int *w, int *h);
/* A predicted SDF grid meshed as 'sdc mesh' does by default (SDC with the built-in model, or
 * the SDC model file `model` when not NULL; the gate, no self-intersections) and written to out; what names the input in the empty-mesh
 * warning, cmd the command in errors. Prints what it wrote; 0, or 1 (reported). */
int cli_write_sdc_mesh(const sdc_grid *g, const char *out, const char *cmd, const char *what,
                       long res, int threads, const char *model);
/* Reads a mesh file (sdc_mesh_read), printing the error on failure: 0, or -1. */
int cli_read_mesh(const char *path, sdc_mesh *m);
/* The outputs of 'sdc sdf' and 'sdc field': the grid g to out (.sdf when as_sdf, else .npy),
 * then meta, its source, mesh counts and res filled in from in, m and res (the rest is the
 * caller's), to the sidecar json. Prints the error; 0, or -1 on failure. */
int cli_write_sdf_outputs(const sdc_grid *g, const char *out, int as_sdf, sdc_sdf_meta *meta,
                          const char *json, const char *in, const sdc_mesh *m, size_t res);
/* The last branch of a subcommand's option loop for the argument a: an unknown option ("-x",
 * not a lone "-") or a second positional argument prints the error of CMD and returns 2; else
 * the first positional argument is stored in *in and it returns 0. */
int cli_argument(const char *cmd, const char *a, const char **in);
/* Checks that the grid output OUT ends in .npy or .sdf and sets *as_sdf (1 for .sdf); prints
 * the error of CMD and returns -1 otherwise. */
int cli_grid_output(const char *cmd, const char *out, int *as_sdf);
/* The sidecar's name "PATH.json" in a malloc'd string the caller frees; NULL when out of memory
 * (nothing printed). */
char *cli_sidecar_path(const char *path);
/* Writes g to path as .sdf (as_sdf: sdc_grid_write_sdf) or .npy (sdc_grid_write_npy). */
sdc_status cli_write_grid(const sdc_grid *g, const char *path, int as_sdf, sdc_diag *diag);

#endif
