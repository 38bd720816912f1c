/* Allocation-failure injection (SQLite's approach; docs/fuzzing.md "Allocation failures").
 *
 * This program is linked with -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,
 * --wrap=posix_memalign, so every allocation the library (and this program) makes goes through
 * the __wrap_ functions below. Each operation is run once unarmed, counting its N allocations,
 * then once per n in 1..N (all of them when N <= AF_SAMPLES, else the first and last 50 and an
 * even spread between) with the n-th allocation made to fail (one-shot: the calls after it
 * succeed again, so the recovery path itself runs), then for up to AF_SAMPLES_STICKY values of
 * n with every allocation from the n-th on failing (persistent: the cleanup must not need
 * memory). Every run must then:
 *   - return SDC_ERR_NOMEM, or SDC_OK with exactly the unarmed result (an optional allocation
 *     whose failure the operation absorbs);
 *   - leave its outputs as the header documents (a mesh left empty, a grid zeroed, a result
 *     untouched, an old file kept and no temporary left beside it);
 *   - leak nothing: the count of live blocks is back to its value before the run once the
 *     caller has freed what the operation returned (LeakSanitizer agrees in the sanitize
 *     build).
 * Every library call runs with one thread, so the allocation order is deterministic. libgomp's
 * and libc's own allocations (fopen, opendir) are not wrapped and never fail here.
 *
 * Usage: test_alloc_fail [--full] [OP...]   --full: every n; OP: run only those operations
 *        test_alloc_fail --where OP N        the backtrace of OP's N-th allocation, and the
 *                                            status OP then returns */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "sdc/sdc.h"
#include "sdc/untangle.h"
#include "sdc/refine.h"
#include "sdc/train.h"
#include "sdc/loss.h"
#include "../support/check.h"
#include "../support/fixtures.h"
#include "alloc_wrap.h"

/* ---- digests of results (FNV-1a, allocation-free) --------------------------------------- */

typedef struct af_out {
    uint64_t hash;     /* digest of the result on success */
    int broken;        /* the operation's output broke its documented failure state */
    char why[200];
} af_out;

static void af_hash(af_out *o, const void *data, size_t n)
{
    const unsigned char *p = data;
    uint64_t h = o->hash ? o->hash : 1469598103934665603ull;
    for (size_t i = 0; i < n; i++) h = (h ^ p[i]) * 1099511628211ull;
    o->hash = h;
}

static void af_hash_size(af_out *o, size_t v)
{
    uint64_t u = v;
    af_hash(o, &u, sizeof u);
}

static void af_hash_double(af_out *o, double v) { af_hash(o, &v, sizeof v); }

static void af_hash_mesh(af_out *o, const sdc_mesh *m)
{
    af_hash_size(o, m->nv);
    af_hash_size(o, m->nt);
    if (m->nv) af_hash(o, m->verts, m->nv * 3 * sizeof *m->verts);
    if (m->nt) af_hash(o, m->tris, m->nt * 3 * sizeof *m->tris);
}

static void af_hash_grid(af_out *o, const sdc_grid *g)
{
    af_hash_size(o, g->nx);
    af_hash_size(o, g->ny);
    af_hash_size(o, g->nz);
    af_hash(o, g->origin, sizeof g->origin);
    af_hash(o, g->spacing, sizeof g->spacing);
    af_hash(o, &g->has_geometry, sizeof g->has_geometry);
    if (g->values) af_hash(o, g->values, g->nx * g->ny * g->nz * sizeof *g->values);
}

/* The stats of a run too: a failure absorbed on an optional path must not change them. */
static void af_hash_sdf_stats(af_out *o, const sdc_sdf_stats *st)
{
    const size_t v[] = { (size_t)st->closed, (size_t)st->sign_used, st->components,
                         st->winding_evals, st->inside, st->checked, st->check_failed,
                         (size_t)st->fell_back };
    af_hash(o, v, sizeof v);
}

static void af_broken(af_out *o, const char *why)
{
    if (!o->broken) snprintf(o->why, sizeof o->why, "%s", why);
    o->broken = 1;
}

/* "on failure *m is zeroed": every field 0. */
static void af_want_zero_mesh(af_out *o, const sdc_mesh *m)
{
    static const sdc_mesh zero;
    if (memcmp(m, &zero, sizeof zero) != 0) af_broken(o, "mesh not zeroed on failure");
}

/* "on failure *out is left empty": no vertex, no triangle (its storage may be kept). */
static void af_want_empty_mesh(af_out *o, const sdc_mesh *m)
{
    if (m->nv || m->nt) af_broken(o, "mesh not left empty on failure");
}

static void af_want_zero_grid(af_out *o, const sdc_grid *g)
{
    if (g->nx || g->ny || g->nz || g->values || g->has_geometry || g->origin[0] ||
        g->origin[1] || g->origin[2] || g->spacing[0] || g->spacing[1] || g->spacing[2])
        af_broken(o, "grid not zeroed on failure");
}

/* The outcome of an operation that makes a grid: the grid's digest (then the grid is freed), or
 * on failure the check that it was left zeroed. */
static void af_grid_result(af_out *o, sdc_status st, sdc_grid *g)
{
    if (st == SDC_OK) {
        af_hash_grid(o, g);
        sdc_grid_free(g);
    } else {
        af_want_zero_grid(o, g);
    }
}

/* The same for a model: its parameters' digest, or the check that it was left zeroed. */
static void af_model_result(af_out *o, sdc_status st, sdc_nn_model *m)
{
    static const sdc_nn_model zero;
    if (st == SDC_OK) {
        af_hash(o, m->params, m->nparams * sizeof *m->params);
        sdc_nn_model_free(m);
    } else if (memcmp(m, &zero, sizeof *m) != 0) {
        af_broken(o, "model not zeroed on failure");
    }
}

/* ---- inputs, made once before the sweeps --------------------------------------------------- */

static char g_dir[256];
static sdc_grid g_sphere, g_torus;   /* 17^3 analytic grids */
static sdc_membuf g_npy, g_sdf, g_obj, g_ply, g_stl, g_off, g_model_file;
static sdc_mesh g_mesh_sphere, g_mesh_torus; /* MC meshes of the grids */
static sdc_mesh g_ico;                       /* an icosphere, for sdc_sdf_from_mesh */
static sdc_nn_model g_model;                 /* the built-in SDC model */
static sdc_dual g_dual;                      /* dual of g_torus, with its DC vertices: */
static float *g_dc_world;                    /*   world coordinates */
static float *g_dc_cell;                     /*   cell units (for refinement) */

static const char g_sdfgen_text[] =
    "2 2 3\n-1 -1 -1\n1\n"
    "-0.5 0.5 0.5 0.5 0.5 0.5\n0.5 0.5 0.5 0.5 0.5 0.5\n";
static const char g_ply_ascii[] =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
    "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
static const char g_stl_ascii[] =
    "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
    "endloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\n"
    "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
static const char g_obj_poly[] =
    "# a quad and a pentagon, negative indices\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 1\n"
    "f 1/1/1 2/2/2 3/3/3 4/4/4\nf -5 -4 -3 -2 -1\n";

static void make_grid(sdc_grid *g, sdc_shape s, double shift)
{
    CHECK(sdc_grid_init(g, 17, 17, 17) == SDC_OK);
    double c[3] = { shift, -0.37 * shift, 0.011 };
    CHECK(sdc_grid_fill_shape(g, s, c) == SDC_OK);
}

static void write_file(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (!f) return;
    CHECK(fwrite(data, 1, n, f) == n);
    CHECK(fclose(f) == 0);
}

static void setup(void)
{
    make_grid(&g_sphere, SDC_SHAPE_SPHERE, 0.013);
    make_grid(&g_torus, SDC_SHAPE_TORUS, 0.026);
    sdc_sink s;
    s = sdc_membuf_sink(&g_npy);
    CHECK(sdc_grid_write_npy_sink(&g_sphere, &s) == SDC_OK);
    s = sdc_membuf_sink(&g_sdf);
    CHECK(sdc_grid_write_sdf_sink(&g_sphere, &s) == SDC_OK);
    sdc_mc_options mo = { 0.0f, 1 };
    CHECK(sdc_mc_extract(&g_sphere, &mo, &g_mesh_sphere, NULL) == SDC_OK);
    CHECK(sdc_mc_extract(&g_torus, &mo, &g_mesh_torus, NULL) == SDC_OK);
    s = sdc_membuf_sink(&g_obj);
    CHECK(sdc_mesh_write_obj_sink(&g_mesh_sphere, &s) == SDC_OK);
    s = sdc_membuf_sink(&g_ply);
    CHECK(sdc_mesh_write_ply_sink(&g_mesh_sphere, &s) == SDC_OK);
    s = sdc_membuf_sink(&g_stl);
    CHECK(sdc_mesh_write_stl_sink(&g_mesh_sphere, &s) == SDC_OK);
    s = sdc_membuf_sink(&g_off);
    CHECK(sdc_mesh_write_off_sink(&g_mesh_sphere, &s) == SDC_OK);
    const double ctr[3] = { 0.01, -0.02, 0.03 };
    fixture_icosphere_mesh(&g_ico, 2, 0.3, ctr);
    CHECK(sdc_nn_model_builtin(&g_model, "sdc-default", NULL) == SDC_OK);
    s = sdc_membuf_sink(&g_model_file);
    CHECK(sdc_nn_model_write_sink(&g_model, 0, &s) == SDC_OK);
    CHECK(sdc_dual_build(&g_torus, 0.0f, 1, &g_dual) == SDC_OK);
    g_dc_world = malloc((g_dual.ncells ? g_dual.ncells : 1) * 3 * sizeof(float));
    g_dc_cell = malloc((g_dual.ncells ? g_dual.ncells : 1) * 3 * sizeof(float));
    CHECK(g_dc_world && g_dc_cell);
    sdc_dc_options dco = { 0.0f, 0, 0.0, 1 };
    CHECK(sdc_dc_solve(&g_torus, &g_dual, &dco, g_dc_world, NULL) == SDC_OK);
    sdc_loss_world_to_cell(&g_torus, g_dc_world, g_dual.ncells, g_dc_cell);
    for (size_t c = 0; c < g_dual.ncells; c++) /* offsets = vertex - cell */
        for (int a = 0; a < 3; a++) g_dc_cell[3 * c + a] -= (float)g_dual.cells[3 * c + a];

    /* the training data: two train grids, one val grid */
    char p[512];
    sdc_grid g = { 0 };
    const sdc_shape shapes[3] = { SDC_SHAPE_SPHERE, SDC_SHAPE_TORUS, SDC_SHAPE_CSG };
    const char *names[3] = { "sphere", "torus", "csg" };
    for (int i = 0; i < 3; i++) {
        make_grid(&g, shapes[i], 0.013 * (i + 1));
        snprintf(p, sizeof p, "%s/%s.npy", g_dir, names[i]);
        CHECK(sdc_grid_write_npy(&g, p, NULL) == SDC_OK);
        sdc_grid_free(&g);
    }
    snprintf(p, sizeof p, "%s/m.tsv", g_dir);
    const char man[] = "id\tsplit\tgrid_16\n"
                       "sphere\ttrain\tsphere.npy\n"
                       "torus\ttrain\ttorus.npy\n"
                       "csg\tval\tcsg.npy\n";
    write_file(p, man, sizeof man - 1);
    snprintf(p, sizeof p, "%s/run", g_dir);
    CHECK(mkdir(p, 0777) == 0);

    /* the supervised (NDC) data: meshes and their `sdc sdf`-normalised grids */
    for (int i = 0; i < 3; i++) {
        sdc_mesh m;
        if (i == 1) {
            const double lo[3] = { -1.3, -0.4, -0.75 }, hi[3] = { 1.1, 0.55, 0.6 };
            fixture_box_mesh(&m, lo, hi);
        } else {
            double c[3] = { 0.3 * i, -0.1, 0.2 };
            fixture_icosphere_mesh(&m, 1, 1.0 + 0.5 * i, c);
        }
        sdc_sdf_transform xf;
        CHECK(sdc_sdf_normalize(&m, SDC_SDF_DEFAULT_MARGIN, &xf, NULL) == SDC_OK);
        sdc_sdf_domain dom;
        CHECK(sdc_sdf_domain_ndc(&dom, 16) == SDC_OK);
        CHECK(sdc_sdf_from_mesh(&m, &xf, &dom, NULL, &g, NULL, NULL) == SDC_OK);
        snprintf(p, sizeof p, "%s/s%d.npy", g_dir, i);
        CHECK(sdc_grid_write_npy(&g, p, NULL) == SDC_OK);
        snprintf(p, sizeof p, "%s/s%d.off", g_dir, i);
        CHECK(sdc_mesh_write(&m, p, NULL) == SDC_OK);
        sdc_grid_free(&g);
        sdc_mesh_free(&m);
    }
    snprintf(p, sizeof p, "%s/m_ndc.tsv", g_dir);
    const char man_ndc[] = "id\tsplit\tgrid_16\tmesh\n"
                           "ball\ttrain\ts0.npy\ts0.off\n"
                           "brick\ttrain\ts1.npy\ts1.off\n"
                           "bead\tval\ts2.npy\ts2.off\n";
    write_file(p, man_ndc, sizeof man_ndc - 1);
    snprintf(p, sizeof p, "%s/run_ndc", g_dir);
    CHECK(mkdir(p, 0777) == 0);
    snprintf(p, sizeof p, "%s/in.ply", g_dir);
    write_file(p, g_ply.data, g_ply.size);
}

static void teardown(void)
{
    sdc_grid_free(&g_sphere);
    sdc_grid_free(&g_torus);
    sdc_membuf_free(&g_npy);
    sdc_membuf_free(&g_sdf);
    sdc_membuf_free(&g_obj);
    sdc_membuf_free(&g_ply);
    sdc_membuf_free(&g_stl);
    sdc_membuf_free(&g_off);
    sdc_membuf_free(&g_model_file);
    sdc_mesh_free(&g_mesh_sphere);
    sdc_mesh_free(&g_mesh_torus);
    sdc_mesh_free(&g_ico);
    sdc_nn_model_free(&g_model);
    sdc_dual_free(&g_dual);
    free(g_dc_world);
    free(g_dc_cell);
}

/* ---- files ------------------------------------------------------------------------------- */

/* Hashes a file's bytes into o (read in chunks: no wrapped allocation); -1 if unreadable. */
static int hash_file(af_out *o, const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return -1;
    unsigned char buf[4096];
    size_t n, total = 0;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) {
        af_hash(o, buf, n);
        total += n;
    }
    fclose(f);
    af_hash_size(o, total);
    return 0;
}

/* 1 if the file holds exactly `text`. */
static int file_is(const char *path, const char *text)
{
    char buf[256];
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    return n == strlen(text) && memcmp(buf, text, n) == 0;
}

/* Number of entries of dir whose name contains ".tmp-" (temporaries of the atomic writer);
 * with clear != 0 every regular file in dir is removed first. */
static int dir_scan(const char *dir, int clear)
{
    DIR *d = opendir(dir);
    if (!d) return -1;
    int tmp = 0;
    struct dirent *e;
    char p[768];
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.') continue;
        if (strstr(e->d_name, ".tmp-")) tmp++;
        if (clear) {
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            unlink(p);
        }
    }
    closedir(d);
    return tmp;
}

/* ---- the operations ---------------------------------------------------------------------
 * Each runs the operation once with its inputs from setup(), frees everything it got, and
 * returns the status. On success it hashes the result into o; on failure it checks the
 * documented state of the outputs (af_broken says what is wrong). */

typedef sdc_status (*af_fn)(af_out *o);

static sdc_status read_grid_with(af_out *o,
                                 sdc_status (*rd)(sdc_grid *, const void *, size_t, sdc_diag *),
                                 const void *data, size_t n)
{
    sdc_grid g;
    memset(&g, 0x5a, sizeof g); /* the readers need no valid input state */
    sdc_diag d;
    sdc_status st = rd(&g, data, n, &d);
    af_grid_result(o, st, &g);
    return st;
}

static sdc_status op_read_npy(af_out *o)
{
    return read_grid_with(o, sdc_grid_read_npy_mem, g_npy.data, g_npy.size);
}
static sdc_status op_read_sdf(af_out *o)
{
    return read_grid_with(o, sdc_grid_read_sdf_mem, g_sdf.data, g_sdf.size);
}
static sdc_status op_read_sdfgen(af_out *o)
{
    return read_grid_with(o, sdc_grid_read_sdf_mem, g_sdfgen_text, sizeof g_sdfgen_text - 1);
}

/* A file reader on the .npy file of g_sphere. */
static sdc_status read_npy_file_with(af_out *o,
                                     sdc_status (*rd)(sdc_grid *, const char *, sdc_diag *))
{
    char p[512];
    snprintf(p, sizeof p, "%s/sphere.npy", g_dir);
    sdc_grid g;
    memset(&g, 0x5a, sizeof g);
    sdc_status st = rd(&g, p, NULL);
    af_grid_result(o, st, &g);
    return st;
}

/* sdc_grid_read on a file (the streamed .npy path). */
static sdc_status op_read_npy_file(af_out *o) { return read_npy_file_with(o, sdc_grid_read); }

/* sdc_grid_read_mapped on the same file (the mapped path): the same grid, or zeroed. */
static sdc_status op_read_npy_mapped(af_out *o)
{
    return read_npy_file_with(o, sdc_grid_read_mapped);
}

/* sdc_grid_read_summary on the same file (the streamed summary): the dims and summary, or
 * both zeroed. */
static sdc_status op_read_summary(af_out *o)
{
    char p[512];
    snprintf(p, sizeof p, "%s/sphere.npy", g_dir);
    sdc_grid g;
    sdc_grid_summary s;
    memset(&g, 0x5a, sizeof g);
    memset(&s, 0x5a, sizeof s);
    sdc_status st = sdc_grid_read_summary(&g, p, 0.0, &s, NULL);
    if (st == SDC_OK) {
        if (g.values) af_broken(o, "the summary kept the values");
        af_hash(o, &s, sizeof s);
        af_hash_size(o, g.nx * g.ny * g.nz);
        sdc_grid_free(&g);
    } else {
        static const sdc_grid_summary zs;
        af_want_zero_grid(o, &g);
        if (memcmp(&s, &zs, sizeof s) != 0) af_broken(o, "the summary was not zeroed");
    }
    return st;
}

static sdc_status op_grid_stats(af_out *o)
{
    sdc_grid_summary s;
    sdc_status st = sdc_grid_stats(&g_torus, 0.0, &s);
    if (st == SDC_OK) af_hash(o, &s, sizeof s);
    return st;
}

static sdc_status read_mesh_with(af_out *o, sdc_mesh_format fmt, const void *data, size_t n)
{
    sdc_mesh m = { 0 };
    sdc_diag d;
    sdc_status st = sdc_mesh_read_mem(&m, fmt, data, n, &d);
    if (st == SDC_OK) af_hash_mesh(o, &m);
    else af_want_zero_mesh(o, &m);
    sdc_mesh_free(&m);
    return st;
}

static sdc_status op_read_obj(af_out *o)
{
    return read_mesh_with(o, SDC_MESH_FORMAT_OBJ, g_obj.data, g_obj.size);
}
static sdc_status op_read_obj_poly(af_out *o)
{
    return read_mesh_with(o, SDC_MESH_FORMAT_OBJ, g_obj_poly, sizeof g_obj_poly - 1);
}
static sdc_status op_read_ply(af_out *o)
{
    return read_mesh_with(o, SDC_MESH_FORMAT_PLY, g_ply.data, g_ply.size);
}
static sdc_status op_read_ply_ascii(af_out *o)
{
    return read_mesh_with(o, SDC_MESH_FORMAT_PLY, g_ply_ascii, sizeof g_ply_ascii - 1);
}
static sdc_status op_read_stl(af_out *o)
{
    return read_mesh_with(o, SDC_MESH_FORMAT_STL, g_stl.data, g_stl.size);
}
static sdc_status op_read_stl_ascii(af_out *o)
{
    return read_mesh_with(o, SDC_MESH_FORMAT_STL, g_stl_ascii, sizeof g_stl_ascii - 1);
}
static sdc_status op_read_off(af_out *o)
{
    return read_mesh_with(o, SDC_MESH_FORMAT_OFF, g_off.data, g_off.size);
}

/* sdc_mesh_read on a file (format from the extension). */
static sdc_status op_read_mesh_file(af_out *o)
{
    char p[512];
    snprintf(p, sizeof p, "%s/in.ply", g_dir);
    sdc_mesh m = { 0 };
    sdc_status st = sdc_mesh_read(&m, p, NULL);
    if (st == SDC_OK) af_hash_mesh(o, &m);
    else af_want_zero_mesh(o, &m);
    sdc_mesh_free(&m);
    return st;
}

static sdc_status op_read_model(af_out *o)
{
    sdc_nn_model m;
    memset(&m, 0x5a, sizeof m);
    sdc_status st = sdc_nn_model_read_mem(&m, g_model_file.data, g_model_file.size, NULL);
    af_model_result(o, st, &m);
    return st;
}

static sdc_status op_model_builtin(af_out *o)
{
    sdc_nn_model m;
    memset(&m, 0x5a, sizeof m);
    sdc_status st = sdc_nn_model_builtin(&m, "sdc-default", NULL);
    af_model_result(o, st, &m);
    return st;
}

static sdc_status op_manifest_parse(af_out *o)
{
    const char t[] = "id\tsplit\tmesh\tgrid_32\tgrid_64\n"
                     "a\ttrain\ta.obj\ta32.npy\ta64.npy\n"
                     "b\tval\t\tb32.npy\t\n"
                     "c\ttest\tc.ply\t\tc64.npy\n";
    sdc_train_manifest m;
    memset(&m, 0x5a, sizeof m);
    sdc_status st = sdc_train_manifest_parse(&m, t, sizeof t - 1, "/base", NULL);
    if (st == SDC_OK) {
        af_hash_size(o, m.nshapes);
        for (size_t i = 0; i < m.nshapes; i++) {
            af_hash(o, m.shapes[i].id, strlen(m.shapes[i].id));
            if (m.shapes[i].mesh) af_hash(o, m.shapes[i].mesh, strlen(m.shapes[i].mesh));
        }
        sdc_train_manifest_free(&m);
    } else {
        if (m.nshapes || m.shapes || m.nres) af_broken(o, "manifest not zeroed on failure");
    }
    return st;
}

/* An atomic write over an existing file: on failure the old content stays and no temporary
 * is left beside it. */
static sdc_status write_over_old(af_out *o, const char *name,
                                 sdc_status (*wr)(const void *obj, const char *path,
                                                  sdc_diag *diag),
                                 const void *obj)
{
    char dir[512], p[640];
    snprintf(dir, sizeof dir, "%s/w", g_dir);
    mkdir(dir, 0777);
    dir_scan(dir, 1);
    snprintf(p, sizeof p, "%s/%s", dir, name);
    write_file(p, "old\n", 4);
    sdc_diag d;
    sdc_status st = wr(obj, p, &d);
    if (st == SDC_OK) {
        if (hash_file(o, p) != 0) af_broken(o, "written file unreadable");
    } else if (!file_is(p, "old\n")) {
        af_broken(o, "old file not kept after a failed write");
    }
    if (dir_scan(dir, 0) != 0) af_broken(o, "temporary file left beside the target");
    return st;
}

static sdc_status wr_mesh(const void *obj, const char *path, sdc_diag *d)
{
    return sdc_mesh_write(obj, path, d);
}
static sdc_status wr_npy(const void *obj, const char *path, sdc_diag *d)
{
    return sdc_grid_write_npy(obj, path, d);
}
static sdc_status wr_sdf(const void *obj, const char *path, sdc_diag *d)
{
    return sdc_grid_write_sdf(obj, path, d);
}
static sdc_status wr_model(const void *obj, const char *path, sdc_diag *d)
{
    return sdc_nn_model_write(obj, 0, path, d);
}

static sdc_status op_write_obj(af_out *o) { return write_over_old(o, "m.obj", wr_mesh, &g_mesh_sphere); }
static sdc_status op_write_ply(af_out *o) { return write_over_old(o, "m.ply", wr_mesh, &g_mesh_sphere); }
static sdc_status op_write_stl(af_out *o) { return write_over_old(o, "m.stl", wr_mesh, &g_mesh_sphere); }
static sdc_status op_write_off(af_out *o) { return write_over_old(o, "m.off", wr_mesh, &g_mesh_sphere); }
static sdc_status op_write_npy(af_out *o) { return write_over_old(o, "g.npy", wr_npy, &g_sphere); }
static sdc_status op_write_sdf(af_out *o) { return write_over_old(o, "g.sdf", wr_sdf, &g_sphere); }
static sdc_status op_write_model(af_out *o) { return write_over_old(o, "m.sdcnn", wr_model, &g_model); }

/* The meshers: *out starts as a mesh with contents, to be replaced ("left empty" on failure). */
static void prefill(sdc_mesh *m)
{
    af_paused++;
    memset(m, 0, sizeof *m);
    CHECK(sdc_mesh_push_vertex(m, 1, 2, 3) == SDC_OK);
    CHECK(sdc_mesh_push_triangle(m, 0, 0, 0) == SDC_OK);
    af_paused--;
}

static sdc_status mesher_result(af_out *o, sdc_status st, sdc_mesh *m)
{
    if (st == SDC_OK) af_hash_mesh(o, m);
    else af_want_empty_mesh(o, m);
    sdc_mesh_free(m);
    return st;
}

static sdc_status op_mc(af_out *o)
{
    sdc_mesh m;
    prefill(&m);
    sdc_mc_options opt = { 0.0f, 1 };
    sdc_mc_stats stats;
    return mesher_result(o, sdc_mc_extract(&g_torus, &opt, &m, &stats), &m);
}

static sdc_status op_dc(af_out *o)
{
    sdc_mesh m;
    prefill(&m);
    sdc_dc_options opt = { 0.0f, 0, 0.0, 1 };
    sdc_dc_stats stats;
    return mesher_result(o, sdc_dc_extract(&g_torus, &opt, &m, &stats), &m);
}

static sdc_status op_sdc(af_out *o)
{
    sdc_mesh m;
    prefill(&m);
    sdc_sdc_options opt;
    sdc_sdc_options_default(&opt);
    opt.threads = 1;
    sdc_sdc_stats stats;
    return mesher_result(o, sdc_sdc_extract(&g_torus, &g_model, &opt, &m, &stats), &m);
}

/* SDC over tiles of 5^3 cells: the workspace grown and reused across tiles. */
static sdc_status op_sdc_tiles(af_out *o)
{
    sdc_mesh m;
    prefill(&m);
    sdc_sdc_options opt;
    sdc_sdc_options_default(&opt);
    opt.threads = 1;
    opt.tile = 5;
    return mesher_result(o, sdc_sdc_extract(&g_torus, &g_model, &opt, &m, NULL), &m);
}

/* SDC at a nonzero level (the shifted grid copy) with 2 refinement steps. */
static sdc_status op_sdc_refine(af_out *o)
{
    sdc_mesh m;
    prefill(&m);
    sdc_sdc_options opt;
    sdc_sdc_options_default(&opt);
    opt.threads = 1;
    opt.level = 0.01f;
    opt.refine = 2;
    return mesher_result(o, sdc_sdc_extract(&g_sphere, &g_model, &opt, &m, NULL), &m);
}

static sdc_status op_dual_build(af_out *o)
{
    sdc_dual d;
    memset(&d, 0x5a, sizeof d);
    sdc_status st = sdc_dual_build(&g_torus, 0.0f, 1, &d);
    if (st == SDC_OK) {
        af_hash_size(o, d.ncells);
        af_hash(o, d.cells, d.ncells * 3 * sizeof *d.cells);
        af_hash(o, d.quads, d.nquads * sizeof *d.quads);
        sdc_dual_free(&d);
    } else {
        static const sdc_dual zero;
        if (memcmp(&d, &zero, sizeof d) != 0) af_broken(o, "dual not zeroed on failure");
    }
    return st;
}

static sdc_status op_weld(af_out *o)
{
    sdc_mesh m = { 0 };
    af_paused++;
    CHECK(sdc_mesh_reserve(&m, g_mesh_sphere.nv, g_mesh_sphere.nt) == SDC_OK);
    af_paused--;
    m.nv = g_mesh_sphere.nv;
    m.nt = g_mesh_sphere.nt;
    memcpy(m.verts, g_mesh_sphere.verts, m.nv * 3 * sizeof *m.verts);
    memcpy(m.tris, g_mesh_sphere.tris, m.nt * 3 * sizeof *m.tris);
    sdc_mesh_weld_stats ws;
    sdc_status st = sdc_mesh_weld(&m, &ws);
    af_hash_mesh(o, &m); /* SDC_ERR_NOMEM: unchanged, so the hash must be the input's */
    if (st != SDC_OK) {
        af_out a = { 0 }, b = { 0 };
        af_hash_mesh(&a, &m);
        af_hash_mesh(&b, &g_mesh_sphere);
        if (a.hash != b.hash) af_broken(o, "mesh changed by a failed weld");
    }
    sdc_mesh_free(&m);
    return st;
}

/* sdc_mesh_weld_grid on MC's mesh of the sphere grid shifted so nodes sit on the level:
 * unchanged on failure. */
static sdc_status op_weld_grid(af_out *o)
{
    sdc_mesh m = { 0 }, in = { 0 };
    sdc_mc_stats ms;
    af_paused++;
    sdc_grid q;
    CHECK(sdc_grid_init(&q, g_sphere.nx, g_sphere.ny, g_sphere.nz) == SDC_OK);
    for (size_t x = 0; x < q.nx * q.ny * q.nz; x++)
        q.values[x] = (float)((int)(g_sphere.values[x] * 8.0f)); /* many exact zeros */
    sdc_mc_options mo = { 0.0f, 1 };
    CHECK(sdc_mc_extract(&q, &mo, &m, &ms) == SDC_OK);
    CHECK(sdc_mc_extract(&q, &mo, &in, NULL) == SDC_OK);
    af_paused--;
    size_t dims[3] = { q.nx, q.ny, q.nz };
    sdc_mesh_weld_stats ws;
    sdc_status st = sdc_mesh_weld_grid(&m, dims, q.origin, q.spacing, ms.interior_vertices, &ws);
    af_hash_mesh(o, &m);
    if (st != SDC_OK) {
        af_out a = { 0 }, b = { 0 };
        af_hash_mesh(&a, &m);
        af_hash_mesh(&b, &in);
        if (a.hash != b.hash) af_broken(o, "mesh changed by a failed weld");
    }
    af_paused++;
    sdc_mesh_free(&m);
    sdc_mesh_free(&in);
    sdc_grid_free(&q);
    af_paused--;
    return st;
}

static sdc_status op_untangle(af_out *o)
{
    sdc_mesh m = { 0 };
    af_paused++;
    CHECK(sdc_dual_to_mesh(&g_dual, g_dc_world, &m) == SDC_OK);
    af_paused--;
    sdc_untangle_stats us;
    sdc_status st = sdc_dual_untangle(&g_torus, &g_dual, 1, &m, &us);
    /* on an error the vertices may be partly moved: nothing to check but the status */
    if (st == SDC_OK) af_hash_mesh(o, &m);
    sdc_mesh_free(&m);
    return st;
}

static sdc_status op_refine(af_out *o)
{
    size_t n = g_dual.ncells * 3;
    af_paused++;
    float *off = malloc(n * sizeof *off);
    af_paused--;
    if (!off) return SDC_ERR_NOMEM;
    memcpy(off, g_dc_cell, n * sizeof *off);
    sdc_refine_options opt;
    sdc_refine_options_default(&opt);
    opt.iters = 3;
    opt.threads = 1;
    sdc_refine_stats rs;
    sdc_status st = sdc_refine_offsets(&g_torus, &g_dual, &opt, off, &rs);
    if (st == SDC_OK) af_hash(o, off, n * sizeof *off);
    else if (memcmp(off, g_dc_cell, n * sizeof *off) != 0)
        af_broken(o, "offsets changed by a failed refinement");
    free(off);
    return st;
}

static sdc_status op_loss(af_out *o)
{
    size_t n = g_dual.ncells * 3;
    af_paused++;
    float *verts = malloc(n * sizeof *verts), *grad = malloc(n * sizeof *grad);
    af_paused--;
    sdc_status st = SDC_ERR_NOMEM;
    if (verts && grad) {
        for (size_t i = 0; i < n; i++) verts[i] = g_dc_cell[i] + (float)g_dual.cells[i];
        sdc_loss_terms t;
        st = sdc_loss_eval(&g_torus, &g_torus, &g_dual, verts, NULL, &t, grad);
        if (st == SDC_OK) {
            af_hash_double(o, t.total);
            af_hash(o, grad, n * sizeof *grad);
        }
    }
    free(verts);
    free(grad);
    return st;
}

static sdc_status op_eval(af_out *o)
{
    sdc_eval_options opt;
    memset(&opt, 0, sizeof opt);
    opt.samples = 2000;
    opt.threads = 1;
    opt.lsdp_res = 16;
    opt.iou_res = 16;
    sdc_eval_result r, sentinel;
    memset(&r, 0xa5, sizeof r);
    memset(&sentinel, 0xa5, sizeof sentinel);
    sdc_diag d;
    sdc_status st = sdc_eval(&g_mesh_sphere, &g_mesh_torus, &opt, &r, &d);
    if (st == SDC_OK) {
        const double v[] = { r.cd, r.nc, r.f1, r.ecd, r.edge_f1, r.p2s, r.lsd_a, r.lsd_p,
                             r.iou };
        af_hash(o, v, sizeof v);
        const size_t c[] = { r.edge_pred, r.edge_gt, r.lsd_p_nodes, r.occupied_both,
                             r.si_pred.si, r.si_gt.si, r.topo_pred.edges, r.topo_gt.components };
        af_hash(o, c, sizeof c);
    } else if (memcmp(&r, &sentinel, sizeof r) != 0) {
        af_broken(o, "eval result written on failure");
    }
    return st;
}

/* sdc_sdf_from_mesh of mesh on an NDC domain of res cells: the grid and the stats. */
static sdc_status sdf_with(af_out *o, const sdc_mesh *mesh, size_t res,
                           const sdc_sdf_options *opt, sdc_diag *d)
{
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, res) == SDC_OK);
    sdc_grid g;
    memset(&g, 0x5a, sizeof g);
    sdc_sdf_stats ss;
    sdc_status st = sdc_sdf_from_mesh(mesh, NULL, &dom, opt, &g, &ss, d);
    af_grid_result(o, st, &g);
    if (st == SDC_OK) af_hash_sdf_stats(o, &ss);
    return st;
}

static sdc_status op_sdf_from_mesh(af_out *o)
{
    sdc_sdf_options opt;
    sdc_sdf_options_default(&opt);
    opt.threads = 1;
    sdc_diag d;
    return sdf_with(o, &g_ico, 16, &opt, &d);
}

static sdc_status op_sdf_winding(af_out *o)
{
    sdc_sdf_options opt;
    sdc_sdf_options_default(&opt);
    opt.sign = SDC_SDF_SIGN_WINDING;
    return sdf_with(o, &g_mesh_torus, 8, &opt, NULL);
}

static sdc_status op_si_count(af_out *o)
{
    uint8_t flags[64];
    uint32_t *pairs = NULL;
    sdc_si_result r;
    af_paused++;
    sdc_mesh m = { 0 }; /* DC of the torus, clamped off: some self-intersections */
    sdc_dc_options dco = { 0.0f, 0, 0.0, 1 };
    CHECK(sdc_dc_extract(&g_torus, &dco, &m, NULL) == SDC_OK);
    uint8_t *fl = m.nt <= sizeof flags ? flags : malloc(m.nt);
    af_paused--;
    sdc_status st = sdc_si_count(&m, 1, &r, fl, &pairs);
    if (st == SDC_OK) {
        af_hash(o, &r, sizeof r);
        af_hash(o, fl, m.nt);
        if (pairs) af_hash(o, pairs, r.pairs * 2 * sizeof *pairs);
    } else if (pairs) {
        af_broken(o, "pairs returned on failure");
    }
    free(pairs);
    if (fl != flags) free(fl);
    sdc_mesh_free(&m);
    return st;
}

static sdc_status op_topology(af_out *o)
{
    sdc_mesh_topology t;
    sdc_status st = sdc_mesh_topology_compute(&g_mesh_torus, &t);
    if (st == SDC_OK) af_hash(o, &t, sizeof t);
    return st;
}

static sdc_status op_noise(af_out *o)
{
    sdc_grid_noise n;
    sdc_status st = sdc_grid_noise_estimate(&g_torus, 0.0, 1, &n);
    if (st == SDC_OK) af_hash(o, &n, sizeof n);
    return st;
}

/* sdc_grid_thin_close on a copy of the torus grid with a sub-cell sheet written into its
 * corner: the closed values, or on failure the grid unchanged. */
static sdc_status op_thin(af_out *o)
{
    sdc_grid g = g_torus;
    const size_t nn = g.nx * g.ny * g.nz, ns = g.ny * g.nz;
    af_paused++;
    g.values = malloc(nn * sizeof(float));
    float *orig = malloc(nn * sizeof(float));
    af_paused--;
    if (!g.values || !orig) {
        free(g.values);
        free(orig);
        af_broken(o, "no memory for the copies");
        return SDC_ERR_NOMEM;
    }
    memcpy(g.values, g_torus.values, nn * sizeof(float));
    for (size_t i = 0; i < 3 * ns; i++) g.values[i] = (float)(0.3 * g.spacing[0]); /* x = 0..2 */
    g.values[ns + 5] = (float)(0.1 * g.spacing[0]); /* a valley at x = 1 */
    memcpy(orig, g.values, nn * sizeof(float));
    size_t closed = 99;
    sdc_status st = sdc_grid_thin_close(&g, 0.0, SDC_THIN_RADIUS, SDC_THIN_DEPTH, 1, &closed);
    if (st == SDC_OK) {
        if (closed == 0) af_broken(o, "nothing closed");
        af_hash_size(o, closed);
        af_hash(o, g.values, nn * sizeof(float));
    } else if (memcmp(orig, g.values, nn * sizeof(float)) != 0 || closed != 0) {
        af_broken(o, "the grid changed on failure");
    }
    af_paused++;
    free(g.values);
    free(orig);
    af_paused--;
    return st;
}

static sdc_status op_augment(af_out *o)
{
    sdc_grid g; /* a valid grid with contents, to be replaced */
    af_paused++;
    CHECK(sdc_grid_init(&g, 3, 3, 3) == SDC_OK);
    af_paused--;
    sdc_status st = sdc_train_augment(&g, &g_torus, 77, 1);
    af_grid_result(o, st, &g);
    return st;
}

static sdc_status op_vertex_offsets(af_out *o)
{
    sdc_vertex_offset_options opt;
    memset(&opt, 0, sizeof opt);
    opt.radius = 0.05;
    opt.threads = 1;
    sdc_vertex_offset_result r;
    sdc_status st = sdc_vertex_offsets(&g_mesh_sphere, &g_ico, &opt, &r, NULL, NULL, NULL);
    if (st == SDC_OK) {
        af_hash(o, &r.all, sizeof r.all);
        af_hash_size(o, r.gt_sharp_edges);
    }
    return st;
}

static sdc_status op_sdf_points(af_out *o)
{
    const double p[6] = { 0, 0, 0, 0.2, 0.3, -0.4 };
    double d[2];
    sdc_sdf_stats ss;
    sdc_status st = sdc_sdf_points(&g_ico, NULL, p, 2, NULL, d, &ss, NULL);
    if (st == SDC_OK) {
        af_hash(o, d, sizeof d);
        af_hash_sdf_stats(o, &ss);
    }
    return st;
}

static sdc_status op_field_fit(af_out *o)
{
    sdc_field_options opt;
    sdc_field_options_default(&opt);
    opt.iters = 3;
    opt.batch = 64;
    opt.samples = 256;
    opt.threads = 1;
    sdc_sdf_domain dom;
    CHECK(sdc_sdf_domain_ndc(&dom, 8) == SDC_OK);
    sdc_field f;
    memset(&f, 0x5a, sizeof f);
    sdc_status st = sdc_field_fit(&f, &g_ico, NULL, &dom, &opt, NULL, NULL);
    if (st == SDC_OK) {
        sdc_grid g = { 0 };
        st = sdc_field_sample(&f, &dom, 1, &g);
        if (st == SDC_OK) af_hash_grid(o, &g);
        else af_want_zero_grid(o, &g);
        sdc_grid_free(&g);
        sdc_field_free(&f);
    } else if (f.params || f.nparams) {
        af_broken(o, "field not zeroed on failure");
    }
    return st;
}

static sdc_status op_render(af_out *o)
{
    static unsigned char rgb[64 * 48 * 3];
    sdc_render_options ro;
    sdc_render_options_init(&ro);
    ro.width = 64;
    ro.height = 48;
    sdc_status st = sdc_render_mesh(&g_mesh_torus, NULL, &ro, 1, rgb);
    if (st == SDC_OK) af_hash(o, rgb, sizeof rgb);
    return st;
}

static sdc_status train_loss(void *ctx, const sdc_grid *input, const sdc_grid *target,
                             const sdc_dual *d, const float *verts, const sdc_loss_options *opt,
                             sdc_loss_terms *out, float *grad)
{
    (void)ctx;
    return sdc_loss_eval(input, target, d, verts, opt, out, grad);
}

/* One epoch of training (width 8, two 17^3 train grids: 2 steps) with checkpoints and a validation
 * pass, into a cleared run folder. */
static sdc_status train_with(af_out *o, int supervised, int resume)
{
    char dir[512], man[512], p[640];
    snprintf(dir, sizeof dir, "%s/%s", g_dir, supervised ? "run_ndc" : "run");
    snprintf(man, sizeof man, "%s/%s", g_dir, supervised ? "m_ndc.tsv" : "m.tsv");
    dir_scan(dir, 1);
    sdc_train_config cfg;
    sdc_train_config_default(&cfg);
    cfg.width = 8;
    cfg.nres = 1;
    cfg.res[0] = 16;
    cfg.epochs = 1;
    cfg.max_steps = 0; /* one epoch: 2 steps, then the validation pass */
    cfg.lr = 1e-3;
    cfg.val_every = 1;
    cfg.val_metric_shapes = 1;
    cfg.val_samples = 500;
    cfg.checkpoint_steps = 0; /* at the end of the epoch (fsync is slow on a busy disk) */
    cfg.checkpoint_seconds = 0;
    cfg.seed = 7;
    cfg.supervised = supervised;
    sdc_train_hooks h;
    memset(&h, 0, sizeof h);
    h.loss = train_loss;
    sdc_train_result r;
    sdc_diag d;
    if (resume) { /* the first epoch, not counted; then the second, resumed, is swept */
        af_paused++;
        sdc_status st0 = sdc_train_run(man, dir, &cfg, 0, 1, &h, &r, &d);
        af_paused--;
        if (st0) {
            af_broken(o, "the first epoch failed");
            return st0;
        }
        cfg.epochs = 2;
    }
    sdc_status st = sdc_train_run(man, dir, &cfg, resume, 1, &h, &r, &d);
    if (st == SDC_OK) {
        snprintf(p, sizeof p, "%s/model.sdcnn", dir);
        if (hash_file(o, p) != 0) af_broken(o, "no model.sdcnn after a successful run");
        /* the checkpoint but its training seconds (not deterministic) */
        snprintf(p, sizeof p, "%s/checkpoint.sdct", dir);
        unsigned char *data = NULL;
        size_t size = 0;
        sdc_train_checkpoint ck;
        af_paused++;
        if (sdc_read_file(p, (size_t)1 << 30, &data, &size, NULL) != SDC_OK ||
            sdc_train_checkpoint_parse(&ck, data, size, NULL) != SDC_OK) {
            af_broken(o, "no valid checkpoint.sdct after a successful run");
        } else {
            const uint64_t f[] = { ck.version, ck.step, ck.epoch, ck.position, ck.rng_state,
                                   ck.rng_inc, ck.log_bytes, ck.val_bytes, ck.items_hash,
                                   ck.items, ck.run_hash, ck.seed, ck.plotted };
            af_hash(o, f, sizeof f);
            af_hash(o, ck.model, ck.model_size);
            if (ck.grid_table) af_hash(o, ck.grid_table, ck.grid_entries * 24);
        }
        free(data);
        af_paused--;
        snprintf(p, sizeof p, "%s/val.csv", dir); /* (log.csv has the seconds) */
        if (hash_file(o, p) != 0) af_broken(o, "no val.csv after a successful run");
        af_hash_size(o, (size_t)r.steps);
    }
    if (dir_scan(dir, 0) != 0) af_broken(o, "temporary file left in the run folder");
    return st;
}

static sdc_status op_train(af_out *o) { return train_with(o, 0, 0); }
/* The same in supervised mode (NDC): ground-truth DC targets from the meshes. */
static sdc_status op_train_ndc(af_out *o) { return train_with(o, 1, 0); }
/* A second epoch resumed from the first's checkpoint (logs truncated, plot series reloaded). */
static sdc_status op_train_resume(af_out *o) { return train_with(o, 0, 1); }

/* ---- the sweep --------------------------------------------------------------------------- */

#define AF_SAMPLES 300   /* one-shot runs per operation at most (without --full) */
#define AF_SAMPLES_STICKY 60 /* persistent-mode runs per operation at most */
#define AF_EDGE 50

static int g_full;

typedef struct af_op {
    const char *name;
    af_fn fn;
    long samples, samples_sticky; /* runs at most (0: AF_SAMPLES, AF_SAMPLES_STICKY) */
} af_op;

/* The n of the i-th run: all of 1..N, or the first and last AF_EDGE and an even spread. */
static long sample_n(long i, long total, long runs)
{
    if (runs == total) return i + 1;
    long edge = runs >= 3 * AF_EDGE ? AF_EDGE : runs / 3;
    if (i < edge) return i + 1;
    if (i >= runs - edge) return total - (runs - 1 - i);
    long mid = runs - 2 * edge, span = total - 2 * edge;
    return edge + 1 + (long)(((double)(i - edge) + 0.5) * (double)span / (double)mid);
}

static void sweep(const af_op *op)
{
    long live0 = af_live;
    af_out ref = { 0 };
    af_arm(0);
    sdc_status st = op->fn(&ref);
    long total = af_calls;
    CHECKF(st == SDC_OK, "%s: unarmed run failed: %s", op->name, sdc_status_str(st));
    CHECKF(!ref.broken, "%s: unarmed run: %s", op->name, ref.why);
    CHECKF(af_live == live0, "%s: unarmed run leaks %ld blocks", op->name, af_live - live0);
    if (st != SDC_OK) return;
    long cap1 = op->samples ? op->samples : AF_SAMPLES;
    long cap2 = op->samples_sticky ? op->samples_sticky : AF_SAMPLES_STICKY;
    long runs1 = (g_full || total <= cap1) ? total : cap1;
    long runs2 = (g_full || total <= cap2) ? total : cap2;
    long nomem = 0, absorbed = 0, bad = 0;
    for (long i = 0; i < runs1 + runs2; i++) {
        /* one-shot runs first, then persistent ones (every allocation from n on fails) */
        int sticky = i >= runs1;
        long n = sticky ? sample_n(i - runs1, total, runs2) : sample_n(i, total, runs1);
        af_out o = { 0 };
        live0 = af_live;
        af_arm(n);
        af_sticky = sticky;
        st = op->fn(&o);
        int injected = af_injected;
        af_disarm();
        af_sticky = 0;
        int ok = 1;
        if (!injected) {
            CHECKF(0, "%s: n = %ld%s: only %ld allocations this time (not deterministic?)",
                   op->name, n, sticky ? " on" : "", af_calls);
            ok = 0;
        } else if (st == SDC_OK) {
            absorbed++;
            CHECKF(o.hash == ref.hash, "%s: n = %ld%s: SDC_OK after a failed allocation, "
                   "with a result different from the unarmed one", op->name, n, sticky ? " on" : "");
            ok = o.hash == ref.hash;
        } else {
            nomem += st == SDC_ERR_NOMEM;
            CHECKF(st == SDC_ERR_NOMEM, "%s: n = %ld%s: %s instead of SDC_ERR_NOMEM", op->name,
                   n, sticky ? " on" : "", sdc_status_str(st));
            ok = st == SDC_ERR_NOMEM;
        }
        CHECKF(!o.broken, "%s: n = %ld%s: %s", op->name, n, sticky ? " on" : "", o.why);
        CHECKF(af_live == live0, "%s: n = %ld%s: %ld blocks leaked", op->name, n,
               sticky ? " on" : "", af_live - live0);
        if (!ok || o.broken || af_live != live0) {
            af_live = live0; /* report each leak once */
            if (++bad >= 20) {
                fprintf(stderr, "%s: stopping after 20 failures\n", op->name);
                break;
            }
        }
    }
    printf("  %-16s %6ld allocations, %4ld + %3ld runs: %4ld SDC_ERR_NOMEM, %3ld absorbed\n",
           op->name, total, runs1, runs2, nomem, absorbed);
}

static const af_op g_ops[] = {
    { "read_npy", op_read_npy, 0, 0 },
    { "read_sdf", op_read_sdf, 0, 0 },
    { "read_sdfgen", op_read_sdfgen, 0, 0 },
    { "read_npy_file", op_read_npy_file, 0, 0 },
    { "read_npy_mapped", op_read_npy_mapped, 0, 0 },
    { "read_summary", op_read_summary, 0, 0 },
    { "grid_stats", op_grid_stats, 0, 0 },
    { "read_obj", op_read_obj, 0, 0 },
    { "read_obj_poly", op_read_obj_poly, 0, 0 },
    { "read_ply", op_read_ply, 0, 0 },
    { "read_ply_ascii", op_read_ply_ascii, 0, 0 },
    { "read_stl", op_read_stl, 0, 0 },
    { "read_stl_ascii", op_read_stl_ascii, 0, 0 },
    { "read_off", op_read_off, 0, 0 },
    { "read_mesh_file", op_read_mesh_file, 0, 0 },
    { "read_model", op_read_model, 0, 0 },
    { "model_builtin", op_model_builtin, 0, 0 },
    { "manifest_parse", op_manifest_parse, 0, 0 },
    { "write_obj", op_write_obj, 0, 0 },
    { "write_ply", op_write_ply, 0, 0 },
    { "write_stl", op_write_stl, 0, 0 },
    { "write_off", op_write_off, 0, 0 },
    { "write_npy", op_write_npy, 0, 0 },
    { "write_sdf", op_write_sdf, 0, 0 },
    { "write_model", op_write_model, 0, 0 },
    { "mc", op_mc, 0, 0 },
    { "dc", op_dc, 0, 0 },
    { "dual_build", op_dual_build, 0, 0 },
    { "weld", op_weld, 0, 0 },
    { "sdc", op_sdc, 0, 0 },
    { "sdc_tiles", op_sdc_tiles, 0, 0 },
    { "sdc_refine", op_sdc_refine, 0, 0 },
    { "untangle", op_untangle, 0, 0 },
    { "refine", op_refine, 0, 0 },
    { "loss", op_loss, 0, 0 },
    { "eval", op_eval, 0, 0 },
    { "sdf_from_mesh", op_sdf_from_mesh, 0, 0 },
    { "sdf_winding", op_sdf_winding, 0, 0 },
    { "sdf_points", op_sdf_points, 0, 0 },
    { "si_count", op_si_count, 0, 0 },
    { "topology", op_topology, 0, 0 },
    { "weld_grid", op_weld_grid, 0, 0 },
    { "noise", op_noise, 0, 0 },
    { "thin", op_thin, 0, 0 },
    { "augment", op_augment, 0, 0 },
    { "vertex_offsets", op_vertex_offsets, 0, 0 },
    { "field_fit", op_field_fit, 0, 0 },
    { "render", op_render, 0, 0 },
    { "train", op_train, 150, 20 },
    { "train_ndc", op_train_ndc, 150, 20 },
    { "train_resume", op_train_resume, 100, 16 },
};

static const af_op *g_current;
static void run_current(void) { sweep(g_current); }

int main(int argc, char **argv)
{
    if (argc == 4 && strcmp(argv[1], "--where") == 0) {
        if (fixture_temp_dir(g_dir, sizeof g_dir, "alloc-fail")) return 1;
        setup();
        int found = 0;
        for (size_t k = 0; k < sizeof g_ops / sizeof g_ops[0]; k++) {
            if (strcmp(argv[2], g_ops[k].name) != 0) continue;
            af_out o = { 0 };
            af_trace = 1;
            af_arm(atol(argv[3]));
            sdc_status st = g_ops[k].fn(&o);
            af_disarm();
            printf("%s at n = %s: %s%s%s\n", argv[2], argv[3], sdc_status_str(st),
                   o.broken ? "; " : "", o.broken ? o.why : "");
            found = 1;
        }
        teardown();
        fixture_rm_rf(g_dir);
        return found ? 0 : 2;
    }
    int nsel = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--full") == 0) g_full = 1;
        else nsel++;
    }
    if (fixture_temp_dir(g_dir, sizeof g_dir, "alloc-fail")) return 1;
    setup();
    for (size_t k = 0; k < sizeof g_ops / sizeof g_ops[0]; k++) {
        int want = nsel == 0;
        for (int i = 1; i < argc && !want; i++) want = strcmp(argv[i], g_ops[k].name) == 0;
        if (!want) continue;
        g_current = &g_ops[k];
        check__run(g_ops[k].name, run_current);
    }
    teardown();
    fixture_rm_rf(g_dir);
    return check_report();
}
