/* sdc/status.h - result codes and parser diagnostics.
 *
 * Every fallible sdc function returns an sdc_status. SDC_OK is 0, so `if (st) goto fail;` works.
 * The library never exits, never prints and never reads the environment: callers decide what to
 * tell the user, using sdc_status_str() and, for parsers, the sdc_diag filled on failure.
 *
 * Output structs (the one rule for every struct that owns memory and is filled by a function:
 * sdc_mesh, sdc_grid, sdc_dual, sdc_dual_manifold, sdc_bvh, sdc_kdtree, sdc_field,
 * sdc_nn_model, sdc_nn_plan, sdc_nn_ws, sdc_sdc_frame, sdc_train_manifest):
 *   - on entry it is valid (from an earlier call) or zeroed: a zeroed struct is a valid empty
 *     one, and its _free function is safe on it;
 *   - its storage is reused when large enough, or freed and replaced: nothing leaks;
 *   - on failure it is left empty (zeroed, owning nothing), never half filled.
 * One exception, kept for the callers written against it: the functions that create a struct
 * from nothing (the _init, _build and _read functions: sdc_grid_init, sdc_grid_read*,
 * sdc_mesh_read*, sdc_dual_build, sdc_bvh_build*, sdc_kdtree_build, sdc_nn_plan_build, ...)
 * zero it on entry without freeing it, so they also accept an uninitialised struct: pass them
 * an empty one (anything it owned would leak). The rest (the meshers, sdc_dual_to_mesh,
 * sdc_train_augment, ...) follow the rule as it stands. */
#ifndef SDC_STATUS_H
#define SDC_STATUS_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sdc_status {
    SDC_OK = 0,              /* success */
    SDC_ERR_NOMEM = 1,       /* an allocation failed */
    SDC_ERR_IO = 2,          /* a file could not be opened, read, written or renamed */
    SDC_ERR_FORMAT = 3,      /* input data is malformed (truncated, bad header, bad index) */
    SDC_ERR_INVALID = 4,     /* an argument is invalid (NULL, out of range, inconsistent sizes) */
    SDC_ERR_NUMERIC = 5,     /* input holds NaN/Inf, or a computation lost all precision */
    SDC_ERR_UNSUPPORTED = 6, /* well-formed input we do not handle (e.g. complex dtype, 4-D array) */
    SDC_ERR_RANGE = 7        /* a size exceeds what sdc accepts (too many nodes, indices > 2^32) */
} sdc_status;

/* Optional progress callback of long library calls (the `progress` / `progress_user` fields of
 * their options; NULL = none). It is called only from the calling thread, never from inside a
 * parallel region (between slabs or stages), with the stage now running (a static string),
 * and done <= total in the units the function documents; done never decreases within one
 * call, and on success the last call has done == total. The number and arguments of the calls do not
 * depend on the thread count, and the callback cannot change any result or its bytes. It must
 * not call back into the same computation. */
typedef void (*sdc_progress_fn)(void *user, const char *stage, size_t done, size_t total);

/* One line of English for a status ("out of memory", ...). Never NULL. */
const char *sdc_status_str(sdc_status st);

/* Diagnostic filled by parsers and writers on failure (and left untouched on success).
 * Pass NULL where no diagnostic is wanted. `line` is 1-based for text formats and 0 when not
 * applicable; `offset` is the byte offset into the input where the problem was found, -1 if not
 * applicable. `msg` is a NUL-terminated English sentence without a trailing newline. */
typedef struct sdc_diag {
    char msg[256];
    long line;
    long long offset;
} sdc_diag;

#ifdef __cplusplus
}
#endif
#endif
