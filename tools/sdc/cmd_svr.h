/* sdc svr's parts shared between its files: cmd_svr.c (views, train, predict) and
 * cmd_svr_joint.c (finetune). */
#ifndef SDC_CMD_SVR_H
#define SDC_CMD_SVR_H

#include "sdc/din.h"
#include "sdc/svr.h"

/* the file name without its directory and extension, as a shape id: 0, or -1 */
int svr_stem_of(const char *path, char *id);
/* Reads n samples files into smp, their ids (file stems) into idbuf/ids: 0, or 1 (reported;
 * the caller frees smp[0..n)). */
int svr_read_samples(const char *const *paths, int n, sdc_din_samples *smp,
                     char (*idbuf)[SDC_SVR_MAX_ID + 1], const char **ids);
int svr_finetune(int argc, char **argv);
/* The loss curves of a --log CSV ('step,v1,..,vN' rows; the header and damaged rows skipped)
 * as LOG.png (the log's name with .png for its extension): ncols <= 4 series on a log axis.
 * 0, or 1 (nothing written). */
int svr_plot_log(const char *log, int ncols, const char *const *labels);
extern const char svr_finetune_usage[];

#endif
