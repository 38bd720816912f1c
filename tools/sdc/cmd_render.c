/* sdc render MESH... -o OUT.png: pictures of meshes (sdc/render.h); several meshes make a
 * labelled strip under one camera, for comparing meshing methods. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli.h"
#include "sdc/render.h"

static void render_usage(FILE *f)
{
    fprintf(f,
            "usage: sdc render MESH [MESH...] -o OUT.png [--size WxH] [--view AZ,EL] [--up x|y|z]\n"
            "                  [--persp] [--fov DEG] [--si] [--wire] [--ss N] [--label TEXT]\n"
            "                  [--labels A,B,...] [--cols N] [--fit union|each] [--bg RRGGBB]\n"
            "                  [--text-scale N] [--threads T] [-q]\n"
            "\n"
            "Draws each mesh (.obj .ply .stl .off) with flat shading, a headlight and a fill light;\n"
            "faces seen from inside (holes, flipped faces) are blue. Several meshes are laid side\n"
            "by side under the same camera, fitted to the union of their bounding boxes.\n"
            "  -o OUT.png        the image, written atomically\n"
            "  --size WxH        pixels per mesh (or N for N x N), up to 8192 [default: 512x512]\n"
            "  --view AZ,EL      azimuth and elevation in degrees around the up axis; 0,0 looks\n"
            "                    along -z (up y) or +y (up z) [default: 30,20]\n"
            "  --up x|y|z        the up axis [default: y]\n"
            "  --persp           perspective projection (default orthographic); --fov DEG its\n"
            "                    full field of view, (0, 120] [default: 30]\n"
            "  --si              paint self-intersecting faces red (sdc_si_count) and print the\n"
            "                    counts; '%%si' in a label becomes the mesh's SI count\n"
            "  --wire            draw the visible triangle edges\n"
            "  --ss N            N x N samples per pixel (antialiasing), 1..8 [default: 2]\n"
            "  --label TEXT      a caption under the image ('\\n' starts a new line)\n"
            "  --labels A,B,...  one caption per mesh, comma-separated [default with several\n"
            "                    meshes: the file names]\n"
            "  --cols N          meshes per row of the strip [default: all in one row]\n"
            "  --fit union|each  one camera for all meshes, fitted to the union of their\n"
            "                    boxes (to compare methods), or one per mesh [default: union]\n"
            "  --bg RRGGBB       background colour in hex [default: ffffff]\n"
            "  --text-scale N    caption pixels per font dot, 1..8 [default: 1, 2 from 384 px]\n"
            "  --threads T       OpenMP threads (the image does not depend on it) [default: all]\n"
            "  -q                print nothing on success\n");
}

/* "W x H" or "N": both in 1..SDC_RENDER_MAX_SIDE. 0 on success, 1 too large, -1 malformed. */
static int parse_size(const char *s, int *w, int *h)
{
    char buf[64];
    if (strlen(s) >= sizeof buf) return -1;
    strcpy(buf, s);
    char *x = strchr(buf, 'x');
    if (!x) x = strchr(buf, 'X');
    long a, b;
    if (x) *x = 0;
    if (cli_parse_long(buf, 1, 1000000000L, &a)) return -1;
    if (x) {
        if (cli_parse_long(x + 1, 1, 1000000000L, &b)) return -1;
    } else {
        b = a;
    }
    if (a > SDC_RENDER_MAX_SIDE || b > SDC_RENDER_MAX_SIDE) return 1;
    *w = (int)a;
    *h = (int)b;
    return 0;
}

static int parse_view(const char *s, double *az, double *el)
{
    char buf[128];
    if (strlen(s) >= sizeof buf) return -1;
    strcpy(buf, s);
    char *c = strchr(buf, ',');
    if (!c) return -1;
    *c = 0;
    if (cli_parse_double(buf, az) || cli_parse_double(c + 1, el)) return -1;
    return *el >= -90 && *el <= 90 ? 0 : -1;
}

static int parse_hex(const char *s, unsigned char rgb[3])
{
    if (s[0] == '#') s++;
    if (strlen(s) != 6) return -1;
    for (int i = 0; i < 3; i++) {
        int v = 0;
        for (int k = 0; k < 2; k++) {
            char c = s[2 * i + k];
            int d = c >= '0' && c <= '9' ? c - '0'
                    : c >= 'a' && c <= 'f' ? c - 'a' + 10
                    : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                           : -1;
            if (d < 0) return -1;
            v = v * 16 + d;
        }
        rgb[i] = (unsigned char)v;
    }
    return 0;
}

/* A caption: the two characters '\' 'n' become a newline and "%si" the SI count (or "?"). */
static char *make_label(const char *s, long long si)
{
    size_t n = strlen(s), cap = n + 32 * (n / 3 + 1) + 1;
    char *out = malloc(cap), num[32];
    if (!out) return NULL;
    snprintf(num, sizeof num, si >= 0 ? "%lld" : "?", si);
    size_t o = 0;
    for (size_t i = 0; i < n;) {
        if (s[i] == '\\' && s[i + 1] == 'n') {
            out[o++] = '\n';
            i += 2;
        } else if (strncmp(s + i, "%si", 3) == 0) {
            size_t k = strlen(num);
            memcpy(out + o, num, k);
            o += k;
            i += 3;
        } else {
            out[o++] = s[i++];
        }
    }
    out[o] = 0;
    return out;
}

static const char *base_name(const char *p)
{
    const char *s = strrchr(p, '/');
    return s ? s + 1 : p;
}

/* The command line. */
typedef struct render_args {
    const char *out, *label, *labels;
    long threads, ss, cols, text_scale;
    int quiet, si, fit_each;
    sdc_render_options o;
    char **in; /* the input meshes, nin of them (argv's strings) */
    int nin;
} render_args;

/* Parses the options into *A (A->in allocated, argc entries). Returns -1 to go on, else the
 * exit status (0 after --help, 1 out of memory, 2 a usage error, already reported). */
static int parse_args(int argc, char **argv, render_args *A)
{
    memset(A, 0, sizeof *A);
    A->threads = cli_default_threads();
    A->ss = 2;
    sdc_render_options *o = &A->o;
    sdc_render_options_init(o);
    A->in = calloc((size_t)argc, sizeof *A->in);
    if (!A->in) { cli_error("render: out of memory"); return 1; }
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int usage_rc = -1;
        if (cli_is_help(a)) {
            render_usage(stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0) {
            if (cli_output("render", argc, argv, &i, &A->out)) usage_rc = 2;
        } else if (strcmp(a, "--size") == 0) {
            int r = ++i >= argc ? -1 : parse_size(argv[i], &o->width, &o->height);
            if (r > 0) {
                cli_error("render: --size %s: at most %d x %d pixels", argv[i],
                          SDC_RENDER_MAX_SIDE, SDC_RENDER_MAX_SIDE);
                usage_rc = 2;
            } else if (r < 0) {
                cli_error("render: --size needs WxH (or N), positive integers");
                usage_rc = 2;
            }
        } else if (strcmp(a, "--view") == 0) {
            if (++i >= argc || parse_view(argv[i], &o->azimuth, &o->elevation)) {
                cli_error("render: --view needs AZ,EL in degrees (elevation in [-90, 90])");
                usage_rc = 2;
            }
        } else if (strcmp(a, "--up") == 0) {
            if (++i >= argc || !argv[i][0] || argv[i][1] || !strchr("xyz", argv[i][0])) {
                cli_error("render: --up needs x, y or z");
                usage_rc = 2;
            } else {
                o->up = argv[i][0] - 'x';
            }
        } else if (strcmp(a, "--persp") == 0 || strcmp(a, "--perspective") == 0) {
            o->perspective = 1;
        } else if (strcmp(a, "--fov") == 0) {
            if (++i >= argc || cli_parse_double(argv[i], &o->fov) ||
                !(o->fov > 0 && o->fov <= 120)) {
                cli_error("render: --fov needs degrees in (0, 120]");
                usage_rc = 2;
            }
        } else if (strcmp(a, "--si") == 0) {
            A->si = 1;
        } else if (strcmp(a, "--wire") == 0) {
            o->wire = 1;
        } else if (strcmp(a, "--ss") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, SDC_RENDER_MAX_SS, &A->ss)) {
                cli_error("render: --ss needs an integer in 1..%d", SDC_RENDER_MAX_SS);
                usage_rc = 2;
            }
        } else if (strcmp(a, "--label") == 0) {
            if (++i >= argc) { cli_error("render: --label needs a text"); usage_rc = 2; }
            else A->label = argv[i];
        } else if (strcmp(a, "--labels") == 0) {
            if (++i >= argc) { cli_error("render: --labels needs A,B,..."); usage_rc = 2; }
            else A->labels = argv[i];
        } else if (strcmp(a, "--cols") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &A->cols)) {
                cli_error("render: --cols needs an integer in 1..1024");
                usage_rc = 2;
            }
        } else if (strcmp(a, "--fit") == 0) {
            if (++i >= argc || (strcmp(argv[i], "union") && strcmp(argv[i], "each"))) {
                cli_error("render: --fit needs union or each");
                usage_rc = 2;
            } else {
                A->fit_each = strcmp(argv[i], "each") == 0;
            }
        } else if (strcmp(a, "--bg") == 0) {
            if (++i >= argc || parse_hex(argv[i], o->background)) {
                cli_error("render: --bg needs a colour RRGGBB in hex");
                usage_rc = 2;
            }
        } else if (strcmp(a, "--text-scale") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 8, &A->text_scale)) {
                cli_error("render: --text-scale needs an integer in 1..8");
                usage_rc = 2;
            }
        } else if (strcmp(a, "--threads") == 0) {
            if (++i >= argc || cli_parse_long(argv[i], 1, 1024, &A->threads)) {
                cli_error("render: --threads needs an integer in 1..1024");
                usage_rc = 2;
            }
        } else if (strcmp(a, "-q") == 0 || strcmp(a, "--quiet") == 0) {
            A->quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            cli_error("render: unknown option '%s' (see 'sdc render --help')", a);
            usage_rc = 2;
        } else {
            A->in[A->nin++] = argv[i];
        }
        if (usage_rc >= 0) return usage_rc;
    }
    o->ss = (int)A->ss;
    const char *why = !A->nin ? "no input mesh given" : !A->out ? "-o OUT.png is required"
                      : A->label && A->labels          ? "--label and --labels exclude each other"
                      : A->label && A->nin > 1         ? "--label is for one mesh; use --labels"
                                                       : NULL;
    if (why) {
        cli_error("render: %s", why);
        return 2;
    }
    return -1;
}

/* Reads every mesh first (one bad file fails before any rendering) and, with several and
 * --fit union, fits the camera to the union of their boxes. 0, or 1 (reported). */
static int read_meshes(render_args *A, sdc_mesh *m, long long *sicount)
{
    double lo[3], hi[3];
    for (int k = 0; k < A->nin; k++) {
        if (cli_read_mesh(A->in[k], &m[k])) return 1;
        if (m[k].nt == 0) {
            cli_error("%s: empty mesh (no triangles)", A->in[k]);
            return 1;
        }
        double l[3], h[3];
        sdc_mesh_bounds(&m[k], l, h);
        for (int a = 0; a < 3; a++) {
            lo[a] = k == 0 || l[a] < lo[a] ? l[a] : lo[a];
            hi[a] = k == 0 || h[a] > hi[a] ? h[a] : hi[a];
        }
        sicount[k] = -1;
    }
    if (A->nin > 1 && !A->fit_each) {
        A->o.fit_bounds = 1;
        memcpy(A->o.lo, lo, sizeof lo);
        memcpy(A->o.hi, hi, sizeof hi);
    }
    return 0;
}

/* One tile per mesh (with --si, its self-intersections counted, printed and painted). 0, or
 * 1 (reported). */
static int render_tiles(const render_args *A, const sdc_mesh *m, unsigned char **tiles,
                        long long *sicount)
{
    const sdc_render_options *o = &A->o;
    size_t tile_bytes = (size_t)o->width * (size_t)o->height * 3;
    uint8_t *flags = NULL;
    int rc = 1;
    for (int k = 0; k < A->nin; k++) {
        tiles[k] = malloc(tile_bytes);
        if (!tiles[k]) {
            cli_error("render: out of memory (%d x %d)", o->width, o->height);
            goto done;
        }
        free(flags);
        flags = NULL;
        if (A->si) {
            sdc_si_result r;
            flags = malloc(m[k].nt);
            if (!flags) { cli_error("render: out of memory"); goto done; }
            sdc_status st = sdc_si_count(&m[k], (int)A->threads, &r, flags, NULL);
            if (st) {
                cli_error("%s: self-intersections: %s", A->in[k], sdc_status_str(st));
                goto done;
            }
            sicount[k] = (long long)r.si;
            if (!A->quiet)
                printf("%s: SI %zu (%zu intersecting triangles in %zu pairs, %zu degenerate)\n",
                       A->in[k], r.si, r.triangles, r.pairs, r.degenerate);
        }
        sdc_status st = sdc_render_mesh(&m[k], flags, o, (int)A->threads, tiles[k]);
        if (st) {
            cli_error("%s: render: %s", A->in[k], sdc_status_str(st));
            goto done;
        }
    }
    rc = 0;
done:
    free(flags);
    return rc;
}

/* Captions: --label, one --labels field per mesh, or the file names for a strip. Returns 1 if
 * any mesh has one, 0 if none, -1 out of memory (reported). */
static int make_captions(const render_args *A, const long long *sicount, char **caps)
{
    const char *lp = A->labels;
    int have_caps = 0;
    for (int k = 0; k < A->nin; k++) {
        const char *src = NULL;
        char field[1024];
        if (A->label) {
            src = A->label;
        } else if (A->labels) {
            const char *e = lp ? strchr(lp, ',') : NULL;
            size_t len = lp ? (e ? (size_t)(e - lp) : strlen(lp)) : 0;
            if (len >= sizeof field) len = sizeof field - 1;
            if (lp) memcpy(field, lp, len);
            field[len] = 0;
            src = field;
            lp = lp && e ? e + 1 : NULL;
        } else if (A->nin > 1) {
            src = base_name(A->in[k]);
        }
        if (!src) continue;
        caps[k] = make_label(src, sicount[k]);
        if (!caps[k]) { cli_error("render: out of memory"); return -1; }
        have_caps = 1;
    }
    return have_caps;
}

/* Lays the tiles out (several, or captions) and writes the PNG. Returns the exit status. */
static int compose_and_write(const render_args *A, unsigned char *const *tiles,
                             const char *const *caps, int have_caps, int scale)
{
    const sdc_render_options *o = &A->o;
    const int n = A->nin;
    int ow = o->width, oh = o->height, rc = 1;
    unsigned char *img = NULL;
    const unsigned char *pixels = tiles[0];
    if (n > 1 || have_caps) {
        sdc_status st = sdc_render_grid_size(n, (int)A->cols, o->width, o->height, caps, scale,
                                             &ow, &oh);
        if (st) {
            cli_error("render: the strip of %d images of %d x %d with its captions would exceed "
                      "16384 pixels a side (use --cols or a smaller --size)", n, o->width,
                      o->height);
            return 2;
        }
        img = malloc((size_t)ow * (size_t)oh * 3);
        if (!img) { cli_error("render: out of memory (%d x %d)", ow, oh); return 1; }
        static const unsigned char black[3] = { 0, 0, 0 };
        st = sdc_render_grid((const unsigned char *const *)tiles, caps, n, (int)A->cols,
                             o->width, o->height, scale, o->background, black, img);
        if (st) {
            cli_error("render: layout: %s", sdc_status_str(st));
            goto done;
        }
        pixels = img;
    }
    sdc_diag d = { { 0 }, 0, -1 };
    sdc_status st = sdc_render_png_write(A->out, pixels, ow, oh, &d);
    if (st) {
        cli_error_status(A->out, st, &d);
        goto done;
    }
    if (!A->quiet)
        printf("wrote %s (%d x %d, %d mesh%s)\n", A->out, ow, oh, n, n > 1 ? "es" : "");
    rc = 0;
done:
    free(img);
    return rc;
}

int cmd_render(int argc, char **argv)
{
    render_args A;
    int rc = parse_args(argc, argv, &A);
    if (rc >= 0) {
        free(A.in);
        return rc;
    }
    const sdc_render_options *o = &A.o;
    const int n = A.nin;
    int ow, oh;
    int scale = A.text_scale ? (int)A.text_scale : o->width >= 384 ? 2 : 1;
    if (n > 1 || A.label || A.labels) {
        /* the strip without its caption band: refused before anything is read or drawn */
        if (sdc_render_grid_size(n, (int)A.cols, o->width, o->height, NULL, scale, &ow, &oh)) {
            cli_error("render: a strip of %d images of %d x %d would exceed 16384 pixels a side "
                      "(use --cols or a smaller --size)", n, o->width, o->height);
            free(A.in);
            return 2;
        }
    }
    rc = 1;
    sdc_mesh *m = calloc((size_t)n, sizeof *m);
    unsigned char **tiles = calloc((size_t)n, sizeof *tiles);
    char **caps = calloc((size_t)n, sizeof *caps);
    long long *sicount = calloc((size_t)n, sizeof *sicount);
    if (!m || !tiles || !caps || !sicount) { cli_error("render: out of memory"); goto done; }
    if (read_meshes(&A, m, sicount) || render_tiles(&A, m, tiles, sicount)) goto done;
    int have_caps = make_captions(&A, sicount, caps);
    if (have_caps < 0) goto done;
    rc = compose_and_write(&A, tiles, (const char *const *)caps, have_caps, scale);
done:
    for (int k = 0; m && k < n; k++) sdc_mesh_free(&m[k]);
    for (int k = 0; tiles && k < n; k++) free(tiles[k]);
    for (int k = 0; caps && k < n; k++) free(caps[k]);
    free(m);
    free(tiles);
    free(caps);
    free(sicount);
    free(A.in);
    return rc;
}
