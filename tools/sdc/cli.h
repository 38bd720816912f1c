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

#define SDC_VERSION_STRING "0.1.0"

/* Prints "sdc: error: <message>" to stderr. */
void cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Prints "sdc: error: <what>: <diag or status>" for a failed library call. */
void cli_error_status(const char *what, sdc_status st, const sdc_diag *diag);
/* Strict number parsing: the whole string must be a number in [lo, hi]. 0 on success. */
int cli_parse_long(const char *s, long lo, long hi, long *out);
int cli_parse_double(const char *s, double *out);
/* True if s is "-h" or "--help". */
int cli_is_help(const char *s);
/* Number of processors (the default --threads). */
int cli_default_threads(void);
/* Monotonic clock in seconds. */
double cli_now(void);
/* Parses the six numbers after argv[i] ("--bounds") into lo/hi; prints the error and returns -1
 * on failure. */
int cli_parse_bounds(char **argv, int argc, int i, double lo[3], double hi[3]);
/* Reads a grid file, printing the error on failure. The grid's geometry: lo/hi when both are
 * non-NULL (--bounds); else the file's own; else the "bounds" of the sidecar PATH.json that
 * `sdc sdf` writes (*from_sidecar = 1); else NDC's [-0.5,0.5]^3. from_sidecar may be NULL. */
int cli_read_grid(const char *path, sdc_grid *g, const double *lo, const double *hi,
                  int *from_sidecar);

#endif
