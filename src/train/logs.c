/* The run folder's logs (train/session.h): log.csv, val.csv, gt_times.csv (formats in
 * docs/training.md), the plot series and loss.png. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "train/session.h"

#define LOG_HEADER "step,epoch,lr,loss,loss_d,loss_n,cells,seconds\n"
#define VAL_COLUMNS \
    "epoch,step,loss,loss_d,loss_n,loss_dc,loss_d_dc,loss_n_dc,cd,nc,cd_dc,nc_dc,measured"
#define VAL_HEADER VAL_COLUMNS "\n"
#define VAL_HEADER_SUP VAL_COLUMNS ",loss_sup\n"
#define GT_HEADER "id,split,res,seconds,mesh_seconds,cells,targets\n"

int sdc__train_series_push(series *s, double x, double a, double b, double c)
{
    if (s->n == s->cap) {
        size_t nc = s->cap ? 2 * s->cap : 1024;
        double *p[4];
        p[0] = realloc(s->x, nc * sizeof(double));
        if (p[0]) s->x = p[0];
        for (int i = 0; i < 3; i++) {
            p[i + 1] = realloc(s->y[i], nc * sizeof(double));
            if (p[i + 1]) s->y[i] = p[i + 1];
        }
        if (!p[0] || !p[1] || !p[2] || !p[3]) return -1;
        s->cap = nc;
    }
    s->x[s->n] = x;
    s->y[0][s->n] = a;
    s->y[1][s->n] = b;
    s->y[2][s->n] = c;
    s->n++;
    return 0;
}

void sdc__train_series_free(series *s)
{
    free(s->x);
    for (int i = 0; i < 3; i++) free(s->y[i]);
    memset(s, 0, sizeof *s);
}

/* Truncates a log to `bytes` and opens it for appending. */
static sdc_status log_reopen(session *S, const char *path, uint64_t bytes, FILE **f)
{
    struct stat sb;
    if (stat(path, &sb) != 0 || (uint64_t)sb.st_size < bytes)
        return sdc__fail(S->diag, SDC_ERR_IO, 0, -1,
                         "%s is missing or shorter than the checkpoint recorded", path);
    if (truncate(path, (off_t)bytes) != 0)
        return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot truncate %s: %s", path,
                         strerror(errno));
    *f = fopen(path, "a");
    if (!*f) return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot open %s", path);
    return SDC_OK;
}

/* Rebuilds the plot series from the (truncated) logs. SDC_ERR_NOMEM if a series cannot grow
 * (its length goes into the checkpoint: a point dropped would change the run's bytes). */
static sdc_status series_reload(session *S)
{
    int err = 0;
    FILE *f = fopen(S->path_log, "r");
    char line[512];
    if (f) {
        while (fgets(line, sizeof line, f)) {
            long long step;
            long ep;
            double lr, l, ld, ln;
            if (sscanf(line, "%lld,%ld,%lf,%lf,%lf,%lf", &step, &ep, &lr, &l, &ld, &ln) == 6)
                err |= sdc__train_series_push(&S->tr, (double)step, l, ld, ln);
        }
        fclose(f);
    }
    f = fopen(S->path_val, "r");
    if (f) {
        while (fgets(line, sizeof line, f)) {
            long ep;
            long long step;
            double l, ld, ln;
            if (sscanf(line, "%ld,%lld,%lf,%lf,%lf", &ep, &step, &l, &ld, &ln) != 5) continue;
            if (S->cfg.supervised) {
                /* the last column, loss_sup */
                const char *c = strrchr(line, ',');
                if (!c || sscanf(c + 1, "%lf", &l) != 1) continue;
            }
            err |= sdc__train_series_push(&S->va, (double)step, l, ld, ln);
        }
        fclose(f);
    }
    return err ? SDC_ERR_NOMEM : SDC_OK;
}

sdc_status sdc__train_logs_create(session *S, const char *dir)
{
    S->log = fopen(S->path_log, "w");
    S->valf = fopen(S->path_val, "w");
    if (!S->log || !S->valf || fputs(LOG_HEADER, S->log) < 0 ||
        fputs(S->cfg.supervised ? VAL_HEADER_SUP : VAL_HEADER, S->valf) < 0)
        return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot create the logs in '%s': %s", dir,
                         strerror(errno));
    return SDC_OK;
}

sdc_status sdc__train_logs_resume(session *S, uint64_t log_bytes, uint64_t val_bytes)
{
    sdc_status st;
    if ((st = log_reopen(S, S->path_log, log_bytes, &S->log)) ||
        (st = log_reopen(S, S->path_val, val_bytes, &S->valf)))
        return st;
    if ((st = series_reload(S))) return sdc__fail(S->diag, st, 0, -1, "out of memory");
    return SDC_OK;
}

sdc_status sdc__train_gt_log_open(session *S, int resume)
{
    S->gtf = fopen(S->path_gt, resume ? "a" : "w");
    if (!S->gtf || (!resume && fputs(GT_HEADER, S->gtf) < 0))
        return sdc__fail(S->diag, SDC_ERR_IO, 0, -1, "cannot create %s: %s", S->path_gt,
                         strerror(errno));
    return SDC_OK;
}

void sdc__train_log_step(session *S, double lr, const sdc_loss_terms *terms, size_t cells,
                         double secs)
{
    fprintf(S->log, "%lld,%ld,%.9g,%.9g,%.9g,%.9g,%zu,%.3f\n", S->step, S->epoch, lr,
            terms->total, terms->dist, terms->normal, cells, secs);
}

void sdc__train_log_val(session *S, const sdc_train_event *ev)
{
    fprintf(S->valf, "%ld,%lld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%zu",
            S->epoch, S->step, ev->loss.total, ev->loss.dist, ev->loss.normal,
            ev->val_loss_dc.total, ev->val_loss_dc.dist, ev->val_loss_dc.normal, ev->val_cd,
            ev->val_nc, ev->val_cd_dc, ev->val_nc_dc, ev->val_measured);
    if (S->cfg.supervised) fprintf(S->valf, ",%.9g", ev->val_loss_sup);
    fputc('\n', S->valf);
}

sdc_status sdc__train_plot_write(session *S)
{
    sdc_train_plot_series s[4];
    memset(s, 0, sizeof s);
    const char *labels[3] = { "L", "L_D", "L_N" };
    const unsigned char cols[4][3] = { { 31, 90, 180 }, { 230, 130, 20 }, { 40, 160, 60 },
                                       { 210, 30, 30 } };
    for (int i = 0; i < 3; i++) {
        s[i].x = S->tr.x;
        s[i].y = S->tr.y[i];
        s[i].n = S->tr.n;
        memcpy(s[i].rgb, cols[i], 3);
        s[i].label = labels[i];
    }
    s[3].x = S->va.x;
    s[3].y = S->va.y[0];
    s[3].n = S->va.n;
    memcpy(s[3].rgb, cols[3], 3);
    s[3].label = "val L";
    s[3].points = 1;
    return sdc_train_plot_png(S->path_png, s, 4, 800, 480, S->diag);
}
