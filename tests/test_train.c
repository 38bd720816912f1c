/* Tests of the training module: config and manifest parsing, the 96 symmetries (and the real
 * loss's invariance under them), noise, the PNG writer, and the loop: determinism, exact
 * resume after a stop or a simulated kill, missing files, corrupt checkpoints. The loop tests
 * use a stand-in loss (squared distance of the offsets to 0.5) except where marked. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "sdc/sdc.h"
#include "sdc/train.h"
#include "sdc/loss.h"
#include "support/check.h"
#include "support/fixtures.h"

static char g_dir[256];
static char g_msg[512]; /* the diag message of the last failed run() */

/* ---- helpers ---------------------------------------------------------------------------- */

static int read_bytes(const char *path, unsigned char **data, size_t *n)
{
    return sdc_read_file(path, (size_t)1 << 30, data, n, NULL) == SDC_OK ? 0 : -1;
}

static void path_in(char *out, size_t n, const char *run, const char *name)
{
    snprintf(out, n, "%s/%s/%s", g_dir, run, name);
}

/* A 17^3 analytic grid shifted so no node is exactly 0. */
static void make_grid(sdc_grid *g, sdc_shape s, double shift)
{
    CHECK(sdc_grid_init(g, 17, 17, 17) == SDC_OK);
    double c[3] = { shift, -0.37 * shift, 0.011 };
    CHECK(sdc_grid_fill_shape(g, s, c) == SDC_OK);
}

/* The tiny dataset: 3 train grids, 1 val grid, 1 missing train file. */
static void make_dataset(void)
{
    char p[512];
    const sdc_shape shapes[4] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_BOX, SDC_SHAPE_CSG };
    const char *names[4] = { "sphere", "torus", "box", "csg" };
    for (int i = 0; i < 4; i++) {
        sdc_grid g = { 0 };
        make_grid(&g, shapes[i], 0.013 * (i + 1));
        snprintf(p, sizeof p, "%s/%s.npy", g_dir, names[i]);
        CHECK(sdc_grid_write_npy(&g, p, NULL) == SDC_OK);
        sdc_grid_free(&g);
    }
    snprintf(p, sizeof p, "%s/m.tsv", g_dir);
    FILE *f = fopen(p, "w");
    CHECK(f != NULL);
    if (!f) return;
    fprintf(f, "id\tsplit\textra\tgrid_16\tmesh\n"
               "sphere\ttrain\tx\tsphere.npy\t\n"
               "torus\ttrain\tx\ttorus.npy\t\n"
               "gone\ttrain\tx\tgone.npy\t\n"
               "box\ttrain\tx\tbox.npy\t\n"
               "csg\tval\tx\tcsg.npy\t\n"
               "t\ttest\tx\tcsg.npy\t\n");
    fclose(f);
}

typedef struct stand_in_ctx { long calls; } stand_in_ctx;

/* L = mean over cells of |offset - 0.5|^2 (offset = vertex - cell). */
static sdc_status stand_in_loss(void *ctx, const sdc_grid *input, const sdc_grid *target,
                                const sdc_dual *d, const float *verts,
                                const sdc_loss_options *opt, sdc_loss_terms *out, float *grad)
{
    (void)input, (void)target, (void)opt;
    if (ctx) ((stand_in_ctx *)ctx)->calls++;
    double s = 0;
    for (size_t c = 0; c < d->ncells; c++)
        for (int a = 0; a < 3; a++) {
            double e = (double)verts[3 * c + a] - d->cells[3 * c + a] - 0.5;
            s += e * e;
            if (grad) grad[3 * c + a] = (float)(2 * e / (double)d->ncells);
        }
    memset(out, 0, sizeof *out);
    out->dist = out->total = s / (double)d->ncells;
    return SDC_OK;
}

static sdc_status real_loss(void *ctx, const sdc_grid *input, const sdc_grid *target,
                            const sdc_dual *d, const float *verts, const sdc_loss_options *opt,
                            sdc_loss_terms *out, float *grad)
{
    (void)ctx;
    return sdc_loss_eval(input, target, d, verts, opt, out, grad);
}

typedef struct run_ctx {
    long long stop_at, abort_at;  /* -1: never */
    int warnings, checkpoints;
    long long last_ckpt_step;
} run_ctx;

static void on_event(void *vctx, const sdc_train_event *ev)
{
    run_ctx *c = vctx;
    if (ev->kind == SDC_TRAIN_EVENT_WARNING) c->warnings++;
    if (ev->kind == SDC_TRAIN_EVENT_CHECKPOINT) {
        c->checkpoints++;
        c->last_ckpt_step = ev->step;
    }
}

static int on_stop(void *vctx, long long step)
{
    run_ctx *c = vctx;
    if (c->abort_at >= 0 && step >= c->abort_at) return SDC_TRAIN_ABORT;
    if (c->stop_at >= 0 && step >= c->stop_at) return SDC_TRAIN_STOP;
    return SDC_TRAIN_CONTINUE;
}

static void tiny_config(sdc_train_config *cfg)
{
    sdc_train_config_default(cfg);
    cfg->width = 8;
    cfg->nres = 1;
    cfg->res[0] = 16;
    cfg->res[1] = 0;
    cfg->epochs = 2;          /* 3 items per epoch: 6 steps */
    cfg->lr = 1e-2;
    cfg->val_every = 0;
    cfg->checkpoint_steps = 0;
    cfg->checkpoint_seconds = 0;
    cfg->seed = 7;
}

/* Runs in g_dir/<run>; returns the status. */
static sdc_status run(const char *name, const sdc_train_config *cfg, int resume, int threads,
                      sdc_train_loss_fn loss, run_ctx *rc, sdc_train_result *res)
{
    char dir[512], man[512];
    snprintf(dir, sizeof dir, "%s/%s", g_dir, name);
    snprintf(man, sizeof man, "%s/m.tsv", g_dir);
    mkdir(dir, 0777);
    run_ctx local = { -1, -1, 0, 0, -1 };
    if (!rc) rc = &local;
    sdc_train_hooks h = { loss, NULL, on_event, on_stop, rc, NULL, 0, 0, NULL, NULL };
    sdc_diag d;
    memset(&d, 0, sizeof d);
    sdc_status st = sdc_train_run(man, dir, cfg, resume, threads, &h, res, &d);
    if (st) fprintf(stderr, "  (train %s: %s)\n", name, d.msg);
    snprintf(g_msg, sizeof g_msg, "%s", st ? d.msg : "");
    return st;
}

/* ---- config ----------------------------------------------------------------------------- */

static void test_config_roundtrip(void)
{
    sdc_train_config a, b;
    sdc_train_config_default(&a);
    CHECK(sdc_train_config_check(&a, NULL) == SDC_OK);
    a.lr = 3.3e-5;
    a.noise_std = 1.0 / 3.0;
    a.nres = 3;
    a.res[0] = 64, a.res[1] = 32, a.res[2] = 128;
    a.seed = 18446744073709551615ull;
    a.crop = 40;
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    CHECK(sdc_train_config_write_sink(&a, &s) == SDC_OK);
    memset(&b, 0x5a, sizeof b);
    sdc_train_config_default(&b);
    sdc_diag d;
    CHECK(sdc_train_config_parse(&b, (const char *)mb.data, mb.size, &d) == SDC_OK);
    CHECK(memcmp(&a, &b, sizeof a) == 0);
    sdc_membuf_free(&mb);

    const char *ok = "# comment\n\n  lr = 0.5 # trailing\nresolutions=32\r\nepochs\t=\t7\n";
    sdc_train_config_default(&b);
    CHECK(sdc_train_config_parse(&b, ok, strlen(ok), &d) == SDC_OK);
    CHECK(b.lr == 0.5 && b.nres == 1 && b.res[0] == 32 && b.epochs == 7);
    struct { const char *text; long line; } bad[] = {
        { "lr = 1e-4\nbogus = 3\n", 2 },  { "lr = 1e-4\nlr = 2e-4\n", 2 },
        { "width = 0\n", 1 },              { "width = 8x\n", 1 },
        { "\n\nepochs\n", 3 },              { "resolutions = 32,,64\n", 1 },
        { "resolutions = 32,32\n", 1 },     { "seed = -1\n", 1 },
        { "lr = nan\n", 1 },                { "resolutions = 32,64,\n", 1 },
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        sdc_train_config_default(&b);
        memset(&d, 0, sizeof d);
        sdc_status st = sdc_train_config_parse(&b, bad[i].text, strlen(bad[i].text), &d);
        CHECKF(st == SDC_ERR_FORMAT && d.line == bad[i].line && d.msg[0], "case %zu: st %d line %ld",
               i, (int)st, d.line);
    }
    CHECK(sdc_train_config_set(&b, "width", "16", NULL) == SDC_OK && b.width == 16);
    CHECK(sdc_train_config_set(&b, "nope", "16", NULL) == SDC_ERR_FORMAT);
    b.epochs = -1;
    CHECK(sdc_train_config_check(&b, NULL) == SDC_ERR_INVALID);
}

/* ---- manifest --------------------------------------------------------------------------- */

static void test_manifest(void)
{
    const char *t = "x\tsplit\tgrid_64\tid\tgrid_32\tmesh\n"
                    "a\ttrain\tg64/a.npy\tA\t/abs/a.npy\tm/a.off\n"
                    "\n"
                    "b\tval\t\tB\tg32/b.npy\t\r\n";
    sdc_train_manifest m;
    sdc_diag d;
    CHECK(sdc_train_manifest_parse(&m, t, strlen(t), "/base", &d) == SDC_OK);
    CHECK(m.nshapes == 2 && m.nres == 2 && m.res[0] == 64 && m.res[1] == 32);
    if (m.nshapes == 2) {
        CHECK(strcmp(m.shapes[0].id, "A") == 0 && m.shapes[0].split == SDC_TRAIN_SPLIT_TRAIN);
        CHECK(strcmp(m.shapes[0].grid[0], "/base/g64/a.npy") == 0);
        CHECK(strcmp(m.shapes[0].grid[1], "/abs/a.npy") == 0);
        CHECK(strcmp(m.shapes[0].mesh, "/base/m/a.off") == 0);
        CHECK(m.shapes[1].split == SDC_TRAIN_SPLIT_VAL && m.shapes[1].grid[0] == NULL &&
              m.shapes[1].mesh == NULL);
    }
    sdc_train_manifest_free(&m);
    const char *bad1 = "name\tsplit\n a\ttrain\n";
    CHECK(sdc_train_manifest_parse(&m, bad1, strlen(bad1), NULL, &d) == SDC_ERR_FORMAT);
    const char *bad2 = "id\tsplit\na\ttrain\textra\n";
    CHECK(sdc_train_manifest_parse(&m, bad2, strlen(bad2), NULL, &d) == SDC_ERR_FORMAT &&
          d.line == 2);
    CHECK(sdc_train_manifest_parse(&m, "", 0, NULL, &d) == SDC_ERR_FORMAT);
    CHECK(m.nshapes == 0 && m.shapes == NULL);
    /* a NUL byte would truncate the field (an id "\0x" read as empty): binary content
     * (found by tests/fuzz/fuzz_manifest; tests/fuzz/crashes/manifest/nul-in-id.tsv) */
    const char bad3[] = "id\tsplit\n\0x\ttrain\n";
    CHECK(sdc_train_manifest_parse(&m, bad3, sizeof bad3 - 1, NULL, &d) == SDC_ERR_FORMAT &&
          d.line == 2 && d.offset == 9 && strstr(d.msg, "NUL"));
    CHECK(m.nshapes == 0 && m.shapes == NULL);
}

/* ---- augmentation ----------------------------------------------------------------------- */

static void test_augment_maps(void)
{
    /* a grid of distinct values: every code gives a different grid; values map as stated */
    sdc_grid g = { 0 }, a = { 0 };
    CHECK(sdc_grid_init(&g, 4, 5, 6) == SDC_OK);
    for (size_t t = 0; t < 120; t++) g.values[t] = (float)t + 1.0f;
    double sums[SDC_TRAIN_SYMMETRIES];
    for (int code = 0; code < SDC_TRAIN_SYMMETRIES; code++) {
        CHECK(sdc_train_augment(&a, &g, code, 2) == SDC_OK);
        CHECK(a.nx * a.ny * a.nz == 120);
        double s = 0;
        for (size_t t = 0; t < 120; t++) s += (double)a.values[t] * (double)(t + 1) * (t % 7 + 1);
        sums[code] = s;
        /* cell map: the cell (i,j,k) of g with its lowest node value v maps to a cell of a whose
         * 8 corners hold the same 8 values (signs aside) */
        size_t n[3] = { g.nx, g.ny, g.nz };
        uint32_t c[3] = { 1, 2, 3 }, o[3];
        sdc_train_augment_cell(code, n, c, o);
        CHECK(o[0] < a.nx - 1 && o[1] < a.ny - 1 && o[2] < a.nz - 1);
        double s_in = 0, s_out = 0;
        for (int q = 0; q < 8; q++) {
            s_in += g.values[sdc_grid_index(&g, c[0] + (q & 1), c[1] + ((q >> 1) & 1),
                                            c[2] + ((q >> 2) & 1))];
            s_out += fabs(a.values[sdc_grid_index(&a, o[0] + (q & 1), o[1] + ((q >> 1) & 1),
                                                  o[2] + ((q >> 2) & 1))]);
        }
        CHECK(s_in == s_out);
    }
    int distinct = 1;
    for (int i = 0; i < SDC_TRAIN_SYMMETRIES; i++)
        for (int j = 0; j < i; j++)
            if (sums[i] == sums[j]) distinct = 0;
    CHECK(distinct);
    CHECK(sdc_train_augment(&a, &g, 0, 1) == SDC_OK);
    CHECK(memcmp(a.values, g.values, 120 * sizeof(float)) == 0);
    CHECK(sdc_train_augment(&a, &g, 96, 1) == SDC_ERR_INVALID);
    CHECK(sdc_train_augment(&a, &g, -1, 1) == SDC_ERR_INVALID);
    sdc_grid_free(&a);
    sdc_grid_free(&g);
}

/* The real loss of a mesh equals the loss of the transformed mesh on the transformed grid, for
 * every symmetry, sign inversion included (the quads wind the other way and the gradient
 * flips with them). The vertices are arbitrary (not the network's): offsets from a hash. */
static void test_augment_loss_invariance(void)
{
    sdc_grid g = { 0 }, a = { 0 };
    make_grid(&g, SDC_SHAPE_CSG, 0.017);
    sdc_dual d = { 0 }, da = { 0 };
    CHECK(sdc_dual_build(&g, 0.0f, 1, &d) == SDC_OK);
    float *v = malloc(d.ncells * 3 * sizeof(float)), *va = malloc(d.ncells * 3 * sizeof(float));
    for (size_t c = 0; c < d.ncells; c++)
        for (int k = 0; k < 3; k++)
            v[3 * c + k] = (float)d.cells[3 * c + k] + 0.2f + 0.6f * (float)((c * 7 + k * 3) % 11) / 10.0f;
    sdc_loss_terms t0, t1;
    CHECK(sdc_loss_eval(&g, &g, &d, v, NULL, &t0, NULL) == SDC_OK);
    CHECK(t0.band_nodes > 0 && t0.normal_edges > 0);
    double worst_n = 0, worst_d_exact = 0, worst_d_mirror = 0;
    for (int code = 0; code < SDC_TRAIN_SYMMETRIES; code++) {
        CHECK(sdc_train_augment(&a, &g, code, 1) == SDC_OK);
        sdc_dual_free(&da);
        CHECK(sdc_dual_build(&a, 0.0f, 1, &da) == SDC_OK);
        CHECK(da.ncells == d.ncells && da.nquads == d.nquads);
        if (da.ncells != d.ncells) break;
        size_t n[3] = { g.nx, g.ny, g.nz };
        for (size_t c = 0; c < d.ncells; c++) {
            uint32_t o[3];
            float off[3], offa[3];
            sdc_train_augment_cell(code, n, d.cells + 3 * c, o);
            for (int k = 0; k < 3; k++) off[k] = v[3 * c + k] - (float)d.cells[3 * c + k];
            sdc_train_augment_offset(code, off, offa);
            long long idx = sdc_dual_find_cell(&da, o[0], o[1], o[2]);
            CHECK(idx >= 0);
            if (idx < 0) break;
            for (int k = 0; k < 3; k++) va[3 * idx + k] = (float)o[k] + offa[k];
        }
        CHECK(sdc_loss_eval(&a, &a, &da, va, NULL, &t1, NULL) == SDC_OK);
        CHECK(t1.band_nodes == t0.band_nodes && t1.normal_edges == t0.normal_edges);
        /* L_N uses the quad's vector area: exactly invariant. L_D uses the two triangles of
         * each quad, split along the fixed diagonal A-C of the connectivity; a mirror along
         * one or two axes maps that diagonal to the other one (B-D), so a non-planar quad's
         * surface changes a little; permutations, inversion and the point reflection (all
         * three axes flipped) keep it. */
        double en = fabs(t1.normal - t0.normal) / t0.normal;
        double ed = fabs(t1.dist - t0.dist) / t0.dist;
        int flips = (code / 6) % 8;
        if (en > worst_n) worst_n = en;
        if (flips == 0 || flips == 7) {
            if (ed > worst_d_exact) worst_d_exact = ed;
        } else if (ed > worst_d_mirror) {
            worst_d_mirror = ed;
        }
    }
    CHECKF(worst_n < 1e-6, "L_N changed by %g", worst_n);
    CHECKF(worst_d_exact < 1e-6, "L_D changed by %g under a permutation/inversion", worst_d_exact);
    CHECKF(worst_d_mirror < 0.05, "L_D changed by %g under a mirror", worst_d_mirror);
    free(v);
    free(va);
    sdc_dual_free(&d);
    sdc_dual_free(&da);
    sdc_grid_free(&a);
    sdc_grid_free(&g);
}

static void test_noise(void)
{
    sdc_grid a = { 0 }, b = { 0 };
    CHECK(sdc_grid_init(&a, 33, 33, 33) == SDC_OK);
    CHECK(sdc_grid_init(&b, 33, 33, 33) == SDC_OK);
    sdc_train_add_noise(&a, 0.5, 99, 1);
    sdc_train_add_noise(&b, 0.5, 99, 2);
    size_t n = 33 * 33 * 33;
    CHECK(memcmp(a.values, b.values, n * sizeof(float)) == 0);
    double s = 0, s2 = 0;
    for (size_t t = 0; t < n; t++) s += a.values[t], s2 += (double)a.values[t] * a.values[t];
    double mean = s / n, sd = sqrt(s2 / n - mean * mean);
    CHECKF(fabs(mean) < 0.02 && fabs(sd - 0.5) < 0.015, "mean %g std %g", mean, sd);
    sdc_train_add_noise(&b, 0.5, 100, 2);
    CHECK(memcmp(a.values, b.values, n * sizeof(float)) != 0);
    sdc_grid_free(&a);
    sdc_grid_free(&b);
}

/* ---- PNG -------------------------------------------------------------------------------- */

static uint32_t be32(const unsigned char *p)
{
    return ((uint32_t)p[0] << 24) | ((uint32_t)p[1] << 16) | ((uint32_t)p[2] << 8) | p[3];
}
static uint32_t crc32_ref(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1)));
    }
    return ~c;
}

/* A small inflater for the block types our writer emits: stored (0) and fixed Huffman (1).
 * Returns 0 on success; *outn = bytes produced, *used = input bytes consumed. */
typedef struct bitr { const unsigned char *p; size_t n, pos; int bit; } bitr;
static int getbit(bitr *b)
{
    if (b->pos >= b->n) return -1;
    int v = (b->p[b->pos] >> b->bit) & 1;
    if (++b->bit == 8) b->bit = 0, b->pos++;
    return v;
}
static int getbits(bitr *b, int n)
{
    int v = 0;
    for (int i = 0; i < n; i++) {
        int x = getbit(b);
        if (x < 0) return -1;
        v |= x << i;
    }
    return v;
}
static int fixed_sym(bitr *b)
{
    int code = 0;
    for (int len = 1; len <= 9; len++) {
        int x = getbit(b);
        if (x < 0) return -1;
        code = (code << 1) | x;
        if (len == 7 && code <= 0x17) return 256 + code;
        if (len == 8 && code >= 0x30 && code <= 0xBF) return code - 0x30;
        if (len == 8 && code >= 0xC0 && code <= 0xC7) return 280 + code - 0xC0;
        if (len == 9 && code >= 0x190) return 144 + code - 0x190;
    }
    return -1;
}
static int inflate_min(const unsigned char *in, size_t n, unsigned char *out, size_t cap,
                       size_t *outn, size_t *used)
{
    static const int lb[29] = { 3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43,
                                51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258 };
    static const int le[29] = { 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4,
                                4, 4, 5, 5, 5, 5, 0 };
    static const int db[30] = { 1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257,
                                385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289,
                                16385, 24577 };
    bitr b = { in, n, 0, 0 };
    size_t o = 0;
    int final = 0;
    while (!final) {
        final = getbit(&b);
        int type = getbits(&b, 2);
        if (final < 0 || type < 0) return -1;
        if (type == 0) {
            if (b.bit) b.bit = 0, b.pos++;
            if (b.pos + 4 > n) return -1;
            size_t len = in[b.pos] | (size_t)in[b.pos + 1] << 8;
            size_t nlen = in[b.pos + 2] | (size_t)in[b.pos + 3] << 8;
            if ((len ^ nlen) != 0xFFFF || b.pos + 4 + len > n || o + len > cap) return -1;
            memcpy(out + o, in + b.pos + 4, len);
            o += len;
            b.pos += 4 + len;
        } else if (type == 1) {
            for (;;) {
                int s = fixed_sym(&b);
                if (s < 0 || s > 285) return -1;
                if (s == 256) break;
                if (s < 256) {
                    if (o >= cap) return -1;
                    out[o++] = (unsigned char)s;
                    continue;
                }
                int len = lb[s - 257] + getbits(&b, le[s - 257]);
                int dc = getbits(&b, 5), rev = 0;
                for (int k = 0; k < 5; k++) rev |= ((dc >> k) & 1) << (4 - k);
                if (dc < 0 || rev >= 30) return -1;
                int extra = rev < 4 ? 0 : rev / 2 - 1;
                int dist = db[rev] + getbits(&b, extra);
                if ((size_t)dist > o || o + (size_t)len > cap) return -1;
                for (int k = 0; k < len; k++, o++) out[o] = out[o - (size_t)dist];
            }
        } else {
            return -1;
        }
    }
    if (b.bit) b.pos++;
    *outn = o;
    *used = b.pos;
    return 0;
}

/* Decodes our own PNG and compares the pixels. */
static void check_png(const unsigned char *rgb, int w, int h)
{
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    CHECK(sdc_train_png_write_sink(rgb, w, h, &s) == SDC_OK);
    const unsigned char *p = mb.data;
    CHECK(mb.size > 8 && memcmp(p, "\x89PNG\r\n\x1a\n", 8) == 0);
    size_t o = 8;
    unsigned char pal[768], *z = malloc(mb.size);
    size_t zn = 0;
    int ctype = -1, ok = 1;
    while (o + 12 <= mb.size) {
        uint32_t n = be32(p + o);
        const unsigned char *type = p + o + 4;
        if (o + 12 + n > mb.size) { ok = 0; break; }
        if (crc32_ref(type, n + 4) != be32(p + o + 8 + n)) ok = 0;
        if (!memcmp(type, "IHDR", 4)) {
            CHECK(be32(type + 4) == (uint32_t)w && be32(type + 8) == (uint32_t)h);
            ctype = type[13];
        } else if (!memcmp(type, "PLTE", 4)) {
            memcpy(pal, type + 4, n);
        } else if (!memcmp(type, "IDAT", 4)) {
            memcpy(z + zn, type + 4, n);
            zn += n;
        }
        o += 12 + n;
    }
    CHECK(ok && o == mb.size && (ctype == 2 || ctype == 3));
    size_t bpp = ctype == 3 ? 1 : 3, row = (size_t)w * bpp + 1;
    unsigned char *raw = malloc(row * (size_t)h + 1);
    size_t rn = 0, q = 0;
    CHECK(inflate_min(z + 2, zn - 2 - 4, raw, row * (size_t)h, &rn, &q) == 0);
    q += 2;
    CHECK(rn == row * (size_t)h && q + 4 == zn);
    uint32_t a = 1, b = 0;
    for (size_t i = 0; i < rn; i++) a = (a + raw[i]) % 65521, b = (b + a) % 65521;
    CHECK(((b << 16) | a) == be32(z + q));
    int same = 1;
    for (int y = 0; y < h; y++) {
        if (raw[y * row] != 0) same = 0;
        for (int x = 0; x < w; x++) {
            const unsigned char *src = rgb + ((size_t)y * w + x) * 3;
            const unsigned char *dec = ctype == 3 ? pal + 3 * raw[y * row + 1 + x]
                                                  : raw + y * row + 1 + 3 * x;
            if (memcmp(src, dec, 3)) same = 0;
        }
    }
    CHECK(same);
    free(raw);
    free(z);
    sdc_membuf_free(&mb);
}

static void test_png(void)
{
    int w = 300, h = 250; /* > 65535 raw bytes: several stored blocks */
    unsigned char *rgb = malloc((size_t)w * h * 3);
    for (int i = 0; i < w * h * 3; i++) rgb[i] = (unsigned char)((i / 3 % 7) * 30);
    check_png(rgb, w, h);                  /* 7 colours: palette */
    for (int i = 0; i < w * h * 3; i++) rgb[i] = (unsigned char)(i * 31 % 251);
    check_png(rgb, w, h);                  /* many colours: truecolour */
    check_png(rgb, 1, 1);
    free(rgb);
    double x[3] = { 1, 2, 3 }, y[3] = { 0.5, 0.1, 0.02 };
    sdc_train_plot_series s = { x, y, 3, { 200, 0, 0 }, "L", 0 };
    char p[512];
    snprintf(p, sizeof p, "%s/plot.png", g_dir);
    CHECK(sdc_train_plot_png(p, &s, 1, 400, 300, NULL) == SDC_OK);
    CHECK(sdc_train_plot_png(p, NULL, 0, 400, 300, NULL) == SDC_OK);
    CHECK(sdc_train_plot_png(p, &s, 1, 10, 300, NULL) == SDC_ERR_INVALID);
}

/* ---- the loop --------------------------------------------------------------------------- */

static void test_train_determinism(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    sdc_train_result r;
    run_ctx rc = { -1, -1, 0, 0, -1 };
    CHECK(run("a", &cfg, 0, 1, stand_in_loss, &rc, &r) == SDC_OK);
    CHECK(r.finished && r.steps == 6 && r.epochs_done == 2 && !r.resumed);
    CHECK(rc.warnings >= 1); /* gone.npy */
    CHECK(run("b", &cfg, 0, 2, stand_in_loss, NULL, &r) == SDC_OK);
    char pa[512], pb[512];
    path_in(pa, sizeof pa, "a", "model.sdcnn");
    path_in(pb, sizeof pb, "b", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    /* the model learnt something: it differs from the initial one */
    cfg.epochs = 0;
    CHECK(run("c", &cfg, 0, 1, stand_in_loss, NULL, &r) == SDC_OK);
    path_in(pb, sizeof pb, "c", "model.sdcnn");
    CHECK(!fixture_same_file(pa, pb));
    /* another seed, another model */
    tiny_config(&cfg);
    cfg.seed = 8;
    CHECK(run("d", &cfg, 0, 1, stand_in_loss, NULL, &r) == SDC_OK);
    path_in(pb, sizeof pb, "d", "model.sdcnn");
    CHECK(!fixture_same_file(pa, pb));
    /* log: header + 6 rows, steps 1..6; the config file parses back */
    path_in(pa, sizeof pa, "a", "log.csv");
    FILE *f = fopen(pa, "r");
    char line[256];
    int rows = 0, inorder = 1;
    if (f) {
        while (fgets(line, sizeof line, f)) {
            if (rows++ == 0) continue;
            if (atoi(line) != rows - 1) inorder = 0;
        }
        fclose(f);
    }
    CHECK(rows == 7 && inorder);
    unsigned char *txt = NULL;
    size_t n = 0;
    path_in(pa, sizeof pa, "a", "config.txt");
    CHECK(read_bytes(pa, &txt, &n) == 0);
    sdc_train_config back;
    sdc_train_config_default(&back);
    tiny_config(&cfg);
    CHECK(sdc_train_config_parse(&back, (const char *)txt, n, NULL) == SDC_OK);
    CHECK(memcmp(&back, &cfg, sizeof cfg) == 0);
    free(txt);
}

/* Stop at step 2 / resume == straight; a kill after step 5 with checkpoints every 4 steps (and
 * at every epoch end) loses step 5 only and the resumed run still gives the same bytes and a
 * consistent log. */
static void test_train_resume(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    cfg.val_every = 1;
    cfg.val_metric_shapes = 1;
    cfg.val_samples = 500;
    sdc_train_result r;
    CHECK(run("s", &cfg, 0, 1, stand_in_loss, NULL, &r) == SDC_OK);
    run_ctx rc = { 2, -1, 0, 0, -1 };
    CHECK(run("r", &cfg, 0, 1, stand_in_loss, &rc, &r) == SDC_OK);
    CHECK(!r.finished && r.steps == 2 && rc.last_ckpt_step == 2);
    CHECK(run("r", &cfg, 1, 2, stand_in_loss, NULL, &r) == SDC_OK);
    CHECK(r.finished && r.steps == 6 && r.resumed);
    char pa[512], pb[512];
    path_in(pa, sizeof pa, "s", "model.sdcnn");
    path_in(pb, sizeof pb, "r", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    /* the simulated kill */
    cfg.checkpoint_steps = 4;
    run_ctx rk = { -1, 5, 0, 0, -1 };
    CHECK(run("k", &cfg, 0, 1, stand_in_loss, &rk, &r) == SDC_OK);
    CHECK(!r.finished && rk.last_ckpt_step == 4);
    rk.abort_at = -1;
    rk.checkpoints = 0;
    CHECK(run("k", &cfg, 1, 1, stand_in_loss, &rk, &r) == SDC_OK);
    CHECK(r.finished && r.steps == 6);
    path_in(pb, sizeof pb, "k", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    path_in(pb, sizeof pb, "k", "log.csv");
    FILE *f = fopen(pb, "r");
    char line[256];
    int rows = 0, inorder = 1;
    if (f) {
        while (fgets(line, sizeof line, f))
            if (rows++ > 0 && atoi(line) != rows - 1) inorder = 0;
        fclose(f);
    }
    CHECK(rows == 7 && inorder);
    /* val.csv: one validation per epoch, even across the kill */
    path_in(pb, sizeof pb, "k", "val.csv");
    f = fopen(pb, "r");
    rows = 0;
    if (f) {
        while (fgets(line, sizeof line, f)) rows++;
        fclose(f);
    }
    CHECK(rows == 3);
    path_in(pb, sizeof pb, "k", "loss.png");
    struct stat sb;
    CHECK(stat(pb, &sb) == 0 && sb.st_size > 1000);
    /* more epochs on resume: continues */
    cfg.epochs = 3;
    CHECK(run("k", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_OK);
    CHECK(r.finished && r.steps == 9);
    /* a changed run-defining key is refused */
    cfg.lr = 2e-2;
    CHECK(run("k", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_ERR_INVALID);
}

static void test_train_bad_inputs(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    sdc_train_result r;
    /* a corrupt checkpoint */
    CHECK(run("x", &cfg, 0, 1, stand_in_loss, NULL, &r) == SDC_OK);
    char p[512];
    path_in(p, sizeof p, "x", "checkpoint.sdct");
    FILE *f = fopen(p, "r+b");
    if (f) {
        fseek(f, 100, SEEK_SET);
        int c = fgetc(f);
        fseek(f, 100, SEEK_SET);
        fputc(c ^ 1, f);
        fclose(f);
    }
    CHECK(run("x", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_ERR_FORMAT);
    /* a truncated one */
    CHECK(truncate(p, 50) == 0);
    CHECK(run("x", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_ERR_FORMAT);
    /* no checkpoint at all */
    CHECK(run("y", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_ERR_IO);
    /* no resolution in common with the manifest: no training grid */
    cfg.res[0] = 32;
    run_ctx rc = { -1, -1, 0, 0, -1 };
    CHECK(run("z", &cfg, 0, 1, stand_in_loss, &rc, &r) == SDC_ERR_INVALID);
    CHECK(rc.warnings >= 1);
    /* no loss hook */
    char man[512];
    snprintf(man, sizeof man, "%s/m.tsv", g_dir);
    sdc_train_hooks h = { NULL, NULL, NULL, NULL, NULL, NULL, 0, 0, NULL, NULL };
    CHECK(sdc_train_run(man, g_dir, &cfg, 0, 1, &h, &r, NULL) == SDC_ERR_INVALID);
    /* a missing manifest */
    h.loss = stand_in_loss;
    CHECK(sdc_train_run("/nonexistent/m.tsv", g_dir, &cfg, 0, 1, &h, &r, NULL) == SDC_ERR_IO);
}

static void put_le(unsigned char *p, uint64_t v, int bytes)
{
    for (int i = 0; i < bytes; i++) p[i] = (unsigned char)(v >> (8 * i));
}
static uint64_t get_le(const unsigned char *p, int bytes)
{
    uint64_t v = 0;
    for (int i = 0; i < bytes; i++) v |= (uint64_t)p[i] << (8 * i);
    return v;
}

/* Writes n bytes of b to path with header field `field` (0 step, 1 epoch, 2 position, ...;
 * -1: none) set to v and the CRC recomputed, so only the range checks can refuse it. */
static void write_crafted(const char *path, const unsigned char *b, size_t n, int field, uint64_t v)
{
    unsigned char *c = malloc(n);
    CHECK(c != NULL);
    if (!c) return;
    memcpy(c, b, n);
    if (field >= 0) put_le(c + 16 + 8 * field, v, 8);
    put_le(c + n - 4, crc32_ref(c, n - 4), 4);
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(c, 1, n, f) == n);
    if (f) fclose(f);
    free(c);
}

/* A checkpoint with a valid CRC and an out-of-range field is refused, naming the field
 * (epoch -3, step 2^64-1, a position past the epoch, a step inconsistent with epoch and
 * position, an even PCG32 increment, a negative time); the original still resumes; a version 1
 * checkpoint (no grid table) still resumes, with a warning. */
static void test_train_checkpoint_ranges(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    sdc_train_result r;
    run_ctx rc = { 2, -1, 0, 0, -1 };
    CHECK(run("cr", &cfg, 0, 1, stand_in_loss, &rc, &r) == SDC_OK && r.steps == 2);
    char p[512];
    path_in(p, sizeof p, "cr", "checkpoint.sdct");
    unsigned char *b = NULL;
    size_t n = 0;
    CHECK(read_bytes(p, &b, &n) == 0 && n > 200);
    if (!b) return;
    /* layout (docs/training.md): magic 8, version 4, flags 4, 13 u64 fields from offset 16 */
    CHECK(get_le(b + 16, 8) == 2 && get_le(b + 24, 8) == 0 && get_le(b + 32, 8) == 2);
    /* the in-memory parser: the same fields, views into the buffer, every prefix refused */
    sdc_train_checkpoint ck;
    sdc_diag d;
    CHECK(sdc_train_checkpoint_parse(&ck, b, n, &d) == SDC_OK);
    CHECK(ck.version == 2 && ck.step == 2 && ck.epoch == 0 && ck.position == 2 &&
          ck.items == 3 && (ck.rng_inc & 1) && ck.seconds >= 0 && ck.plotted <= ck.step);
    CHECK(ck.model == b + 16 + 8 * 13 + 8 && ck.model_size == get_le(b + 16 + 8 * 13, 8));
    CHECK(ck.grid_table == ck.model + ck.model_size + 8 && ck.grid_entries >= ck.items &&
          ck.grid_table + 24 * ck.grid_entries + 4 == b + n);
    sdc_nn_model cm = { 0 };
    CHECK(sdc_nn_model_read_mem(&cm, ck.model, ck.model_size, NULL) == SDC_OK && cm.m);
    sdc_nn_model_free(&cm);
    int prefixes_ok = 1;
    for (size_t k = 0; k < n; k++)
        if (sdc_train_checkpoint_parse(&ck, b, k, &d) != SDC_ERR_FORMAT || ck.model)
            prefixes_ok = 0;
    CHECK(prefixes_ok);
    CHECK(sdc_train_checkpoint_parse(NULL, b, n, &d) == SDC_ERR_INVALID);
    CHECK(sdc_train_checkpoint_parse(&ck, NULL, n, &d) == SDC_ERR_INVALID);
    double neg = -1.0;
    uint64_t negbits;
    memcpy(&negbits, &neg, 8);
    const struct { int field; uint64_t v; const char *says; } bad[] = {
        { 1, (uint64_t)-3, "epoch" },
        { 0, UINT64_MAX, "step" },
        { 1, 3, "epoch" },             /* past epochs = 2 */
        { 2, 4, "position" },          /* 3 items per epoch */
        { 0, 3, "step" },              /* epoch 0, position 2: step 2 */
        { 4, get_le(b + 16 + 32, 8) & ~(uint64_t)1, "rng increment" },
        { 5, negbits, "seconds" },
        { 12, 1000, "plotted steps" },
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        write_crafted(p, b, n, bad[i].field, bad[i].v);
        sdc_status st = run("cr", &cfg, 1, 1, stand_in_loss, NULL, &r);
        CHECKF(st == SDC_ERR_FORMAT && strstr(g_msg, bad[i].says) && strstr(g_msg, "out of range"),
               "field %d = %llu: status %d, '%s'", bad[i].field, (unsigned long long)bad[i].v,
               (int)st, g_msg);
    }
    /* the untouched checkpoint (CRC recomputed to the same value) resumes */
    write_crafted(p, b, n, -1, 0);
    CHECK(run("cr", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_OK && r.finished && r.steps == 6);
    /* version 1: the same header and model, no grid table; read with a warning */
    size_t head = 16 + 8 * 13 + 8, mlen = (size_t)get_le(b + 16 + 8 * 13, 8);
    CHECK(get_le(b + 8, 4) == 2 && head + mlen + 8 < n);
    size_t n1 = head + mlen + 4;
    unsigned char *v1 = malloc(n1);
    CHECK(v1 != NULL);
    if (v1) {
        memcpy(v1, b, head + mlen);
        put_le(v1 + 8, 1, 4);
        write_crafted(p, v1, n1, -1, 0);
        run_ctx rw = { -1, -1, 0, 0, -1 };
        CHECK(run("cr", &cfg, 1, 1, stand_in_loss, &rw, &r) == SDC_OK && r.steps == 6);
        CHECK(rw.warnings >= 1);
        char pa[512];
        path_in(pa, sizeof pa, "cr", "model.sdcnn");
        path_in(p, sizeof p, "s", "model.sdcnn"); /* test_train_resume's straight run */
        CHECK(fixture_same_file(pa, p));
        free(v1);
    }
    free(b);
}

/* Rewrites g_dir/name.npy as shape s (same dims, so the same size, other bytes). */
static void rewrite_grid(const char *name, sdc_shape s, double shift)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s.npy", g_dir, name);
    sdc_grid g = { 0 };
    make_grid(&g, s, shift);
    CHECK(sdc_grid_write_npy(&g, p, NULL) == SDC_OK);
    sdc_grid_free(&g);
}

/* A grid file whose content changed since the checkpoint (same size, another shape) makes
 * the resume fail, naming the item; so does a changed size or a changed val grid; with the
 * original files back the resume works. */
static void test_train_changed_grid(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    sdc_train_result r;
    run_ctx rc = { 2, -1, 0, 0, -1 };
    CHECK(run("cg", &cfg, 0, 1, stand_in_loss, &rc, &r) == SDC_OK && r.steps == 2);
    char p[512];
    snprintf(p, sizeof p, "%s/torus.npy", g_dir);
    unsigned char *orig = NULL;
    size_t n = 0;
    CHECK(read_bytes(p, &orig, &n) == 0);
    rewrite_grid("torus", SDC_SHAPE_BOX, 0.026);
    struct stat sb;
    CHECK(stat(p, &sb) == 0 && (size_t)sb.st_size == n);
    CHECK(run("cg", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_ERR_INVALID);
    CHECKF(strstr(g_msg, "torus.npy") && strstr(g_msg, "torus at 16^3") &&
           strstr(g_msg, "changed since the checkpoint") && strstr(g_msg, "same size"),
           "'%s'", g_msg);
    /* a different size */
    FILE *f = fopen(p, "ab");
    CHECK(f && fputc(0, f) == 0);
    if (f) fclose(f);
    CHECK(run("cg", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_ERR_INVALID);
    CHECKF(strstr(g_msg, "torus.npy") && strstr(g_msg, "bytes then"), "'%s'", g_msg);
    /* the original back: resumes */
    f = fopen(p, "wb");
    CHECK(f && orig && fwrite(orig, 1, n, f) == n);
    if (f) fclose(f);
    /* a changed val grid */
    snprintf(p, sizeof p, "%s/csg.npy", g_dir);
    unsigned char *vorig = NULL;
    size_t vn = 0;
    CHECK(read_bytes(p, &vorig, &vn) == 0);
    rewrite_grid("csg", SDC_SHAPE_SPHERE, 0.052);
    CHECK(run("cg", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_ERR_INVALID);
    CHECKF(strstr(g_msg, "validation grid") && strstr(g_msg, "csg at 16^3"), "'%s'", g_msg);
    f = fopen(p, "wb");
    CHECK(f && vorig && fwrite(vorig, 1, vn, f) == vn);
    if (f) fclose(f);
    CHECK(run("cg", &cfg, 1, 1, stand_in_loss, NULL, &r) == SDC_OK && r.finished && r.steps == 6);
    free(orig);
    free(vorig);
}

/* The real loss through the loop: finite terms, 1 and 2 threads give the same bytes, and
 * random crops run. */
static void test_train_real_loss(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    cfg.epochs = 1;
    cfg.lr = 1e-3;
    cfg.crop = 8;
    cfg.crop_min_res = 16;
    sdc_train_result r;
    CHECK(run("l1", &cfg, 0, 1, real_loss, NULL, &r) == SDC_OK && r.steps == 3);
    CHECK(run("l2", &cfg, 0, 2, real_loss, NULL, &r) == SDC_OK);
    char pa[512], pb[512];
    path_in(pa, sizeof pa, "l1", "model.sdcnn");
    path_in(pb, sizeof pb, "l2", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    path_in(pa, sizeof pa, "l1", "log.csv");
    FILE *f = fopen(pa, "r");
    char line[256];
    int rows = 0, finite = 1;
    if (f) {
        while (fgets(line, sizeof line, f)) {
            if (rows++ == 0) continue;
            long long st;
            long ep;
            double lr, l, ld, ln;
            size_t cells;
            if (sscanf(line, "%lld,%ld,%lf,%lf,%lf,%lf,%zu", &st, &ep, &lr, &l, &ld, &ln, &cells) != 7 ||
                !isfinite(l) || !(l > 0) || cells == 0)
                finite = 0;
        }
        fclose(f);
    }
    CHECK(rows == 4 && finite);
}

/* gate = 1 (the smooth-region gate in the loop) and a fresh run from an initial model. */
static void test_train_gate_and_init(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    cfg.epochs = 1;
    cfg.lr = 1e-3;
    cfg.gate = 1;
    sdc_train_result r;
    CHECK(run("g1", &cfg, 0, 1, real_loss, NULL, &r) == SDC_OK && r.steps == 3);
    CHECK(run("g2", &cfg, 0, 2, real_loss, NULL, &r) == SDC_OK);
    char pa[512], pb[512], man[512], dir[512];
    path_in(pa, sizeof pa, "g1", "model.sdcnn");
    path_in(pb, sizeof pb, "g2", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    /* the gate changes the training */
    cfg.gate = 0;
    CHECK(run("g0", &cfg, 0, 1, real_loss, NULL, &r) == SDC_OK);
    path_in(pb, sizeof pb, "g0", "model.sdcnn");
    CHECK(!fixture_same_file(pa, pb));
    cfg.gate = 1;
    cfg.supervised = 1;
    sdc_diag d;
    CHECK(sdc_train_config_check(&cfg, &d) == SDC_ERR_INVALID && strstr(d.msg, "gate"));
    cfg.supervised = 0;

    /* init: a fresh run from g1's weights at a vanishing rate keeps them */
    sdc_nn_model init = { 0 }, got = { 0 };
    memset(&d, 0, sizeof d);
    CHECK(sdc_nn_model_read(&init, pa, &d) == SDC_OK);
    cfg.lr = 1e-12; /* the smallest allowed: an Adam step of 1e-12 is below float resolution */
    snprintf(man, sizeof man, "%s/m.tsv", g_dir);
    snprintf(dir, sizeof dir, "%s/%s", g_dir, "fi");
    mkdir(dir, 0777);
    run_ctx rc = { -1, -1, 0, 0, -1 };
    sdc_train_hooks h = { real_loss, NULL, on_event, on_stop, &rc, &init, 0, 0, NULL, NULL };
    CHECK(sdc_train_run(man, dir, &cfg, 0, 1, &h, &r, &d) == SDC_OK && r.steps == 3);
    path_in(pb, sizeof pb, "fi", "model.sdcnn");
    CHECK(sdc_nn_model_read(&got, pb, &d) == SDC_OK);
    double md = got.nparams == init.nparams ? 0.0 : 1e9;
    for (size_t i = 0; md < 1e9 && i < init.nparams; i++)
        md = fmax(md, fabs((double)got.params[i] - (double)init.params[i]));
    CHECKF(md < 1e-7, "largest weight change %g", md); /* a fresh initialisation: ~0.1 */
    sdc_nn_model_free(&got);
    /* a different architecture is refused */
    cfg.width = 4;
    snprintf(dir, sizeof dir, "%s/%s", g_dir, "fw");
    mkdir(dir, 0777);
    memset(&d, 0, sizeof d);
    sdc_status wst = sdc_train_run(man, dir, &cfg, 0, 1, &h, &r, &d);
    CHECKF(wst == SDC_ERR_INVALID && strstr(d.msg, "initial model"), "status %d: %s", (int)wst,
           d.msg);
    sdc_nn_model_free(&init);
}

/* ---- batches and ranks -------------------------------------------------------------------- */

/* Two "ranks" as two threads of this process, the allreduce a barrier-synchronised sum (each
 * slot has one nonzero contributor, so the order does not matter, as with MPI). */
typedef struct comm2 {
    pthread_barrier_t bar;
    float *ptr[2];
    float *tmp;
} comm2;
typedef struct rank_arg {
    comm2 *c;
    int rank;
    const sdc_train_config *cfg;
    const char *name;
    int resume;
    run_ctx rc;
    sdc_status st;
} rank_arg;

static sdc_status thread_allreduce(void *vc, float *data, size_t n)
{
    rank_arg *a = vc;
    comm2 *c = a->c;
    c->ptr[a->rank] = data;
    pthread_barrier_wait(&c->bar);
    if (a->rank == 0) {
        c->tmp = malloc(n * sizeof(float));
        for (size_t i = 0; c->tmp && i < n; i++) c->tmp[i] = c->ptr[0][i] + c->ptr[1][i];
    }
    pthread_barrier_wait(&c->bar);
    if (c->tmp) memcpy(data, c->tmp, n * sizeof(float));
    pthread_barrier_wait(&c->bar);
    if (a->rank == 0) {
        free(c->tmp);
        c->tmp = NULL;
    }
    pthread_barrier_wait(&c->bar);
    return SDC_OK;
}

static void *rank_main(void *va)
{
    rank_arg *a = va;
    char dir[512], man[512];
    snprintf(dir, sizeof dir, "%s/%s-r%d", g_dir, a->name, a->rank);
    snprintf(man, sizeof man, "%s/m.tsv", g_dir);
    mkdir(dir, 0777);
    sdc_train_hooks h = { stand_in_loss, NULL, on_event, on_stop, &a->rc, NULL, 0, 0, NULL, NULL };
    h.rank = a->rank;
    h.ranks = 2;
    h.allreduce = thread_allreduce;
    h.comm = a;
    sdc_diag d;
    memset(&d, 0, sizeof d);
    sdc_train_result r;
    a->st = sdc_train_run(man, dir, a->cfg, a->resume, 1, &h, &r, &d);
    if (a->st) fprintf(stderr, "  (rank %d: %s)\n", a->rank, d.msg);
    return NULL;
}

static void run_two_ranks(const char *name, const sdc_train_config *cfg, int resume,
                          long long stop_at)
{
    comm2 c;
    memset(&c, 0, sizeof c);
    pthread_barrier_init(&c.bar, NULL, 2);
    rank_arg a[2];
    pthread_t th[2];
    for (int r = 0; r < 2; r++) {
        rank_arg x = { &c, r, cfg, name, resume, { stop_at, -1, 0, 0, -1 }, SDC_OK };
        a[r] = x;
    }
    for (int r = 0; r < 2; r++) pthread_create(&th[r], NULL, rank_main, &a[r]);
    for (int r = 0; r < 2; r++) pthread_join(th[r], NULL);
    pthread_barrier_destroy(&c.bar);
    CHECK(a[0].st == SDC_OK && a[1].st == SDC_OK);
}

/* batch = 2 on one process, on two ranks, and stopped and resumed on two ranks: the same model
 * bytes; batch 2 trains another model than batch 1; the key round-trips (and is left out of
 * the file at its default, so older configurations and their run hashes do not change). */
static void test_train_batch_ranks(void)
{
    sdc_train_config cfg;
    tiny_config(&cfg);
    cfg.batch = 2;
    sdc_train_result r;
    CHECK(run("bat1", &cfg, 0, 1, stand_in_loss, NULL, &r) == SDC_OK);
    CHECK(r.finished && r.steps == 4 && r.epochs_done == 2); /* 3 items: 2 + 1 a epoch */
    run_two_ranks("bat2", &cfg, 0, -1);
    char pa[512], pb[512], pc[512];
    path_in(pa, sizeof pa, "bat1", "model.sdcnn");
    path_in(pb, sizeof pb, "bat2-r0", "model.sdcnn");
    path_in(pc, sizeof pc, "bat2-r1", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    CHECK(fixture_same_file(pa, pc));
    /* two ranks stopped after step 1 (rank 0's decision), then resumed */
    run_two_ranks("bat3", &cfg, 0, 1);
    run_two_ranks("bat3", &cfg, 1, -1);
    path_in(pb, sizeof pb, "bat3-r0", "model.sdcnn");
    CHECK(fixture_same_file(pa, pb));
    /* batch 1 is another run */
    tiny_config(&cfg);
    CHECK(run("bat4", &cfg, 0, 1, stand_in_loss, NULL, &r) == SDC_OK);
    path_in(pb, sizeof pb, "bat4", "model.sdcnn");
    CHECK(!fixture_same_file(pa, pb));
    /* the key in the file */
    sdc_membuf mb = { 0 };
    sdc_sink s = sdc_membuf_sink(&mb);
    CHECK(sdc_train_config_write_sink(&cfg, &s) == SDC_OK);
    char *txt = mb.data ? calloc(mb.size + 1, 1) : NULL; /* the sink's bytes are not a string */
    if (txt) memcpy(txt, mb.data, mb.size);
    CHECK(txt && !strstr(txt, "batch"));
    free(txt);
    sdc_membuf_free(&mb);
    cfg.batch = 3;
    s = sdc_membuf_sink(&mb);
    CHECK(sdc_train_config_write_sink(&cfg, &s) == SDC_OK);
    sdc_train_config back;
    sdc_train_config_default(&back);
    CHECK(sdc_train_config_parse(&back, (const char *)mb.data, mb.size, NULL) == SDC_OK &&
          back.batch == 3);
    sdc_membuf_free(&mb);
    CHECK(sdc_train_config_set(&back, "batch", "0", NULL) == SDC_ERR_FORMAT);
}

int main(void)
{
    if (fixture_temp_dir(g_dir, sizeof g_dir, "train")) return 1;
    make_dataset();
    RUN(test_config_roundtrip);
    RUN(test_manifest);
    RUN(test_augment_maps);
    RUN(test_augment_loss_invariance);
    RUN(test_noise);
    RUN(test_png);
    RUN(test_train_determinism);
    RUN(test_train_resume);
    RUN(test_train_bad_inputs);
    RUN(test_train_checkpoint_ranges);
    RUN(test_train_changed_grid);
    RUN(test_train_real_loss);
    RUN(test_train_gate_and_init);
    RUN(test_train_batch_ranks);
    fixture_rm_rf(g_dir);
    return check_report();
}
