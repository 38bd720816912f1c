/* Training configuration: defaults, range checks, the key = value text format. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/train.h"
#include "sdc/nn.h"
#include "core/diag.h"

void sdc_train_config_default(sdc_train_config *c)
{
    memset(c, 0, sizeof *c);
    c->lr = 1e-4;
    c->lr_every = 100;
    c->lr_factor = 0.5;
    c->alpha_normal = 0.01;
    c->band = 1.5;
    c->noise_std = 1.0 / 3.0;
    c->width = 64;
    c->head_scale = 10.0;
    c->nres = 2;
    c->res[0] = 32;
    c->res[1] = 64;
    c->epochs = 200;
    c->max_steps = 0;
    c->augment = 1;
    c->crop = 0;
    c->crop_min_res = 64;
    c->checkpoint_steps = 1000;
    c->checkpoint_seconds = 600.0;
    c->val_every = 1;
    c->val_max = 0;
    c->val_metric_shapes = 4;
    c->val_samples = 20000;
    c->max_shapes = 0;
    c->cache_mb = 2048;
    c->seed = 1;
    c->batch = 1;
}

/* One table drives parsing, writing and checking. */
typedef enum { K_DOUBLE, K_LONG, K_INT, K_U64, K_RES } kind;
typedef struct key_def {
    const char *name;
    kind k;
    size_t off;
    double lo, hi;      /* inclusive range (doubles and integers) */
} key_def;

#define F(field) offsetof(sdc_train_config, field)
static const key_def keys[] = {
    { "lr", K_DOUBLE, F(lr), 1e-12, 10.0 },
    { "lr_every", K_LONG, F(lr_every), 0, 1e9 },
    { "lr_factor", K_DOUBLE, F(lr_factor), 1e-6, 1.0 },
    { "alpha_normal", K_DOUBLE, F(alpha_normal), 0.0, 1e6 },
    { "band", K_DOUBLE, F(band), 0.01, 100.0 },
    { "noise_std", K_DOUBLE, F(noise_std), 0.0, 100.0 },
    { "width", K_INT, F(width), 1, SDC_NN_MAX_CHANNELS },
    { "head_scale", K_DOUBLE, F(head_scale), 1e-3, 1e3 },
    { "supervised", K_INT, F(supervised), 0, 1 },
    { "resolutions", K_RES, F(res), 2, 4096 },
    { "epochs", K_LONG, F(epochs), 0, 1e9 },
    { "max_steps", K_LONG, F(max_steps), 0, 1e15 },
    { "augment", K_INT, F(augment), 0, 1 },
    { "crop", K_INT, F(crop), 0, 4096 },
    { "crop_min_res", K_INT, F(crop_min_res), 1, 4096 },
    { "checkpoint_steps", K_LONG, F(checkpoint_steps), 0, 1e15 },
    { "checkpoint_seconds", K_DOUBLE, F(checkpoint_seconds), 0.0, 1e9 },
    { "val_every", K_LONG, F(val_every), 0, 1e9 },
    { "val_max", K_LONG, F(val_max), 0, 1e12 },
    { "val_metric_shapes", K_LONG, F(val_metric_shapes), 0, 1e6 },
    { "val_samples", K_LONG, F(val_samples), 100, 1e8 },
    { "max_shapes", K_LONG, F(max_shapes), 0, 1e12 },
    { "cache_mb", K_LONG, F(cache_mb), 0, 1e9 },
    { "seed", K_U64, F(seed), 0, 0 },
    { "residual", K_INT, F(residual), 0, 1 },
    { "noise_uniform", K_INT, F(noise_uniform), 0, 1 },
    { "noise_clean", K_DOUBLE, F(noise_clean), 0.0, 1.0 },
    { "lr_cosine", K_INT, F(lr_cosine), 0, 1 },
    { "lr_min", K_DOUBLE, F(lr_min), 0.0, 10.0 },
    { "gate", K_INT, F(gate), 0, 1 },
    { "batch", K_INT, F(batch), 1, 4096 },
};
#undef F
#define NKEYS (sizeof keys / sizeof keys[0])

static const key_def *find_key(const char *name, size_t len)
{
    for (size_t i = 0; i < NKEYS; i++)
        if (strlen(keys[i].name) == len && memcmp(keys[i].name, name, len) == 0) return &keys[i];
    return NULL;
}

/* Strict number parsers on a NUL-terminated string. */
static int parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno == ERANGE || !isfinite(v)) return -1;
    *out = v;
    return 0;
}
static int parse_ll(const char *s, long long *out)
{
    char *end;
    errno = 0;
    if (!*s) return -1;
    long long v = strtoll(s, &end, 10);
    if (end == s || *end || errno == ERANGE) return -1;
    *out = v;
    return 0;
}

static sdc_status set_value(sdc_train_config *c, const key_def *k, const char *v, long line,
                            sdc_diag *diag)
{
    char *base = (char *)c;
    if (k->k == K_DOUBLE) {
        double d;
        if (parse_double(v, &d) || d < k->lo || d > k->hi)
            return sdc__fail(diag, SDC_ERR_FORMAT, line, -1,
                             "%s: '%s' is not a number in [%g, %g]", k->name, v, k->lo, k->hi);
        *(double *)(base + k->off) = d;
    } else if (k->k == K_LONG || k->k == K_INT) {
        long long x;
        if (parse_ll(v, &x) || (double)x < k->lo || (double)x > k->hi)
            return sdc__fail(diag, SDC_ERR_FORMAT, line, -1,
                             "%s: '%s' is not an integer in [%.0f, %.0f]", k->name, v, k->lo,
                             k->hi);
        if (k->k == K_LONG) *(long *)(base + k->off) = (long)x;
        else *(int *)(base + k->off) = (int)x;
    } else if (k->k == K_U64) {
        char *end;
        errno = 0;
        if (!*v || *v == '-') goto bad_u64;
        unsigned long long x = strtoull(v, &end, 10);
        if (end == v || *end || errno == ERANGE) goto bad_u64;
        *(uint64_t *)(base + k->off) = (uint64_t)x;
        return SDC_OK;
    bad_u64:
        return sdc__fail(diag, SDC_ERR_FORMAT, line, -1,
                         "%s: '%s' is not an unsigned 64-bit integer", k->name, v);
    } else { /* K_RES: a comma-separated list of distinct cell counts */
        int res[SDC_TRAIN_MAX_RES], n = 0;
        const char *p = v;
        while (*p) {
            char num[32];
            size_t len = strcspn(p, ",");
            if (len == 0 || len >= sizeof num || n == SDC_TRAIN_MAX_RES) goto bad_res;
            memcpy(num, p, len);
            num[len] = 0;
            long long x;
            if (parse_ll(num, &x) || x < (long long)k->lo || x > (long long)k->hi) goto bad_res;
            for (int i = 0; i < n; i++)
                if (res[i] == (int)x) goto bad_res;
            res[n++] = (int)x;
            p += len;
            if (*p == ',') {
                p++;
                if (!*p) goto bad_res;
            }
        }
        if (n == 0) goto bad_res;
        c->nres = n;
        for (int i = 0; i < SDC_TRAIN_MAX_RES; i++) c->res[i] = i < n ? res[i] : 0;
        return SDC_OK;
    bad_res:
        return sdc__fail(diag, SDC_ERR_FORMAT, line, -1,
                         "resolutions: '%s' is not a list of 1..%d distinct cell counts "
                         "(2..4096) separated by commas", v, SDC_TRAIN_MAX_RES);
    }
    return SDC_OK;
}

sdc_status sdc_train_config_set(sdc_train_config *c, const char *key, const char *value,
                                sdc_diag *diag)
{
    if (!c || !key || !value) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    const key_def *k = find_key(key, strlen(key));
    if (!k) return sdc__fail(diag, SDC_ERR_FORMAT, 0, -1, "unknown key '%s'", key);
    return set_value(c, k, value, 0, diag);
}

static int is_space(char ch) { return ch == ' ' || ch == '\t' || ch == '\r'; }

sdc_status sdc_train_config_parse(sdc_train_config *c, const char *text, size_t len,
                                  sdc_diag *diag)
{
    if (!c || (!text && len)) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL argument");
    unsigned char seen[NKEYS];
    memset(seen, 0, sizeof seen);
    size_t pos = 0;
    long line = 0;
    while (pos < len) {
        line++;
        size_t end = pos;
        while (end < len && text[end] != '\n') end++;
        /* strip the comment and surrounding space */
        size_t e = pos;
        while (e < end && text[e] != '#') e++;
        size_t a = pos;
        while (a < e && is_space(text[a])) a++;
        while (e > a && is_space(text[e - 1])) e--;
        if (a < e) {
            size_t eq = a;
            while (eq < e && text[eq] != '=') eq++;
            if (eq == e)
                return sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)a,
                                 "expected 'key = value'");
            size_t ke = eq;
            while (ke > a && is_space(text[ke - 1])) ke--;
            size_t vs = eq + 1;
            while (vs < e && is_space(text[vs])) vs++;
            const key_def *k = find_key(text + a, ke - a);
            if (!k)
                return sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)a, "unknown key '%.*s'",
                                 (int)(ke - a > 64 ? 64 : ke - a), text + a);
            size_t ki = (size_t)(k - keys);
            if (seen[ki])
                return sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)a,
                                 "key '%s' given twice", k->name);
            seen[ki] = 1;
            char val[128];
            if (e - vs >= sizeof val)
                return sdc__fail(diag, SDC_ERR_FORMAT, line, (long long)vs,
                                 "%s: value too long", k->name);
            memcpy(val, text + vs, e - vs);
            val[e - vs] = 0;
            sdc_status st = set_value(c, k, val, line, diag);
            if (st) return st;
        }
        pos = end + 1;
    }
    return SDC_OK;
}

sdc_status sdc_train_config_check(const sdc_train_config *c, sdc_diag *diag)
{
    if (!c) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "NULL config");
    const char *base = (const char *)c;
    for (size_t i = 0; i < NKEYS; i++) {
        const key_def *k = &keys[i];
        double v;
        if (k->k == K_DOUBLE) v = *(const double *)(base + k->off);
        else if (k->k == K_LONG) v = (double)*(const long *)(base + k->off);
        else if (k->k == K_INT) v = (double)*(const int *)(base + k->off);
        else continue;
        if (!(v >= k->lo && v <= k->hi))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "%s = %g is outside [%g, %g]",
                             k->name, v, k->lo, k->hi);
    }
    if (c->nres < 1 || c->nres > SDC_TRAIN_MAX_RES)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "resolutions: 1..%d values",
                         SDC_TRAIN_MAX_RES);
    for (int i = 0; i < c->nres; i++)
        if (c->res[i] < 2 || c->res[i] > 4096)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "resolutions: %d is not in 2..4096",
                             c->res[i]);
    if (c->lr_cosine && c->max_steps <= 0)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "lr_cosine = 1 needs max_steps > 0 (the schedule's length)");
    if (c->gate && c->supervised)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "gate = 1 is for the self-supervised SDC (supervised = 0)");
    if (c->lr_cosine && c->lr_min > c->lr)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "lr_min = %g is above lr = %g",
                         c->lr_min, c->lr);
    if (c->residual && c->supervised)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1,
                         "residual = 1 is for the self-supervised SDC (supervised = 0)");
    return SDC_OK;
}

sdc_status sdc_train_config_write_sink(const sdc_train_config *c, sdc_sink *sink)
{
    char buf[256];
    const char *head = "# sdc train configuration (key = value; docs/training.md)\n";
    sdc_status st = sink->write(sink->ctx, head, strlen(head));
    const char *base = (const char *)c;
    for (size_t i = 0; i < NKEYS && !st; i++) {
        const key_def *k = &keys[i];
        int n = 0;
        /* batch = 1 (the default) is left out, so configurations (and the run hash of their
         * checkpoints) from before the key existed stay the same */
        if (k->off == offsetof(sdc_train_config, batch) && c->batch == 1) continue;
        if (k->k == K_DOUBLE)
            n = snprintf(buf, sizeof buf, "%s = %.17g\n", k->name, *(const double *)(base + k->off));
        else if (k->k == K_LONG)
            n = snprintf(buf, sizeof buf, "%s = %ld\n", k->name, *(const long *)(base + k->off));
        else if (k->k == K_INT)
            n = snprintf(buf, sizeof buf, "%s = %d\n", k->name, *(const int *)(base + k->off));
        else if (k->k == K_U64)
            n = snprintf(buf, sizeof buf, "%s = %llu\n", k->name,
                         (unsigned long long)*(const uint64_t *)(base + k->off));
        else {
            n = snprintf(buf, sizeof buf, "%s = ", k->name);
            for (int r = 0; r < c->nres && n < (int)sizeof buf - 16; r++)
                n += snprintf(buf + n, sizeof buf - (size_t)n, r ? ",%d" : "%d", c->res[r]);
            n += snprintf(buf + n, sizeof buf - (size_t)n, "\n");
        }
        st = sink->write(sink->ctx, buf, (size_t)n);
    }
    return st;
}
