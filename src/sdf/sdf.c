/* Mesh to signed distance grid: exact nearest-triangle distances, winding-number signs.
 *
 * Legend: grid nx*ny*nz nodes, x slowest; a row is the nz nodes of one (i, j); a block is
 * ROWS consecutive rows of one i, the unit of parallel work. Inside a block the rows are walked
 * in serpentine order and each query starts from the previous node's nearest triangle (a tight
 * upper bound, so the BVH search prunes almost everything). Blocks are fixed by the grid, not
 * by the thread count, so the hint chains and therefore the bytes are identical for any count. */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/sdf.h"
#include "sdc/geom.h"
#include "core/diag.h"
#include "sdf/bvh4.h"
#include "sdf/sdf_internal.h"
#include "core/big_alloc.h"

#define ROWS 8

void sdc_sdf_options_default(sdc_sdf_options *opt)
{
    if (!opt) return;
    opt->threads = 1;
    opt->beta = 2;
    opt->sign = SDC_SDF_SIGN_AUTO;
    opt->progress = NULL;
    opt->progress_user = NULL;
    opt->band = 0;
}

sdc_status sdc__sdf_resolve(const sdc_sdf_options *opt, const sdc_sdf_transform *xf,
                            sdc_sdf_options *o, sdc_sdf_transform *t, sdc_diag *diag)
{
    sdc_sdf_options_default(o);
    if (opt) *o = *opt;
    if (o->threads < 1) o->threads = 1;
    if (!(o->beta > 0)) o->beta = 2;
    if (o->sign != SDC_SDF_SIGN_AUTO && o->sign != SDC_SDF_SIGN_WINDING && o->sign != SDC_SDF_SIGN_NONE)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "unknown sign mode %d", (int)o->sign);
    if (!isfinite(o->band) || o->band < 0)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the band (%g cells) must be finite and >= 0",
                         o->band);
    sdc_sdf_transform id = { 1, { 0, 0, 0 } };
    *t = xf ? *xf : id;
    if (!isfinite(t->scale) || !(t->scale > 0) || !isfinite(t->translate[0]) ||
        !isfinite(t->translate[1]) || !isfinite(t->translate[2]))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the transform is not finite with a positive scale");
    return SDC_OK;
}

sdc_status sdc__sdf_build_bvh(const sdc_mesh *m, const sdc_sdf_transform *xf, sdc_bvh *bvh,
                              sdc_sdf_stats *s, sdc_diag *diag)
{
    memset(s, 0, sizeof *s);
    sdc_status st = sdc_bvh_build_mesh(bvh, m, xf->scale, xf->translate, NULL, diag);
    if (st) return st;
    s->bvh_nodes = bvh->n_nodes;
    return SDC_OK;
}

sdc_status sdc_sdf_domain_ndc(sdc_sdf_domain *dom, size_t res)
{
    if (!dom) return SDC_ERR_INVALID;
    memset(dom, 0, sizeof *dom);
    if (res < 1) return SDC_ERR_INVALID;
    size_t n = res + 1, tot;
    if (n < res || !sdc__mul_ok(n, n, &tot) || !sdc__mul_ok(tot, n, &tot) ||
        tot > SDC_GRID_MAX_NODES)
        return SDC_ERR_RANGE;
    for (int a = 0; a < 3; a++) {
        dom->nodes[a] = n;
        dom->lo[a] = -0.5;
        dom->hi[a] = 0.5;
    }
    return SDC_OK;
}

sdc_status sdc_sdf_domain_check(const sdc_sdf_domain *dom, sdc_diag *diag)
{
    if (!dom) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid domain");
    sdc_status st;
    size_t tot = 1;
    for (int a = 0; a < 3; a++) {
        if (dom->nodes[a] < 2)
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the grid needs at least 2 nodes per axis (axis %d has %zu)",
                             a, dom->nodes[a]);
        if (!isfinite(dom->lo[a]) || !isfinite(dom->hi[a]) || !(dom->hi[a] > dom->lo[a]))
            return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the grid bounds of axis %d are empty or not finite", a);
        if (!sdc__mul_ok(tot, dom->nodes[a], &tot) || tot > SDC_GRID_MAX_NODES)
            return sdc__fail(diag, SDC_ERR_RANGE, 0, -1, "the grid has too many nodes (limit %zu)",
                             (size_t)SDC_GRID_MAX_NODES);
    }
    /* The geometry must suit float32 mesh coordinates (sdc_grid_check_geometry), before any
     * work is done; sdc_grid_set_bounds then cannot fail. */
    sdc_grid probe = { dom->nodes[0], dom->nodes[1], dom->nodes[2], { 0 }, { 0 }, 0, NULL, NULL, 0 };
    sdc_diag gd = { { 0 }, 0, -1 };
    st = sdc_grid_check_bounds(&probe, dom->lo, dom->hi, &gd);
    if (st) return sdc__fail(diag, st, 0, -1, "the grid domain: %s", gd.msg);
    return SDC_OK;
}

sdc_status sdc_sdf_domain_grid(const sdc_sdf_domain *dom, sdc_grid *out, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output grid");
    memset(out, 0, sizeof *out);
    sdc_status st = sdc_sdf_domain_check(dom, diag);
    if (st) return st;
    st = sdc_grid_init(out, dom->nodes[0], dom->nodes[1], dom->nodes[2]);
    if (st)
        return sdc__fail(diag, st, 0, -1, "cannot allocate a %zu x %zu x %zu grid: %s", dom->nodes[0],
                         dom->nodes[1], dom->nodes[2], sdc_status_str(st));
    sdc_grid_set_bounds(out, dom->lo, dom->hi);
    return SDC_OK;
}


/* Checks indices and the finiteness of referenced vertices; fills the referenced bbox. */
static sdc_status check_mesh(const sdc_mesh *m, double lo[3], double hi[3], sdc_diag *diag)
{
    if (!m || m->nt == 0 || !m->tris || !m->verts)
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "the mesh has no triangles");
    for (int a = 0; a < 3; a++) {
        lo[a] = INFINITY;
        hi[a] = -INFINITY;
    }
    for (size_t t = 0; t < m->nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t v = m->tris[3 * t + k];
            if (v >= m->nv)
                return sdc__fail(diag, SDC_ERR_FORMAT, 0, -1,
                                 "triangle %zu uses vertex %u, but there are %zu vertices", t,
                                 (unsigned)v, m->nv);
            for (int a = 0; a < 3; a++) {
                double x = (double)m->verts[3 * (size_t)v + a];
                if (!isfinite(x))
                    return sdc__fail(diag, SDC_ERR_NUMERIC, 0, -1,
                                     "vertex %u (used by triangle %zu) is not finite", (unsigned)v, t);
                if (x < lo[a]) lo[a] = x;
                if (x > hi[a]) hi[a] = x;
            }
        }
    return SDC_OK;
}

sdc_status sdc_sdf_normalize(const sdc_mesh *m, double margin, sdc_sdf_transform *xf,
                             sdc_diag *diag)
{
    if (!xf) return SDC_ERR_INVALID;
    if (!(margin >= 0 && margin < 0.5))
        return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "margin %g is not in [0, 0.5)", margin);
    double lo[3], hi[3];
    sdc_status st = check_mesh(m, lo, hi, diag);
    if (st) return st;
    double d2 = 0, c[3];
    for (int a = 0; a < 3; a++) {
        c[a] = 0.5 * (lo[a] + hi[a]);
        d2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    }
    double radius = 0.5 * sqrt(d2);
    if (!(radius > 0) || !isfinite(radius))
        return sdc__fail(diag, SDC_ERR_NUMERIC, 0, -1,
                         "the mesh has no extent (all vertices coincide), cannot normalise it");
    xf->scale = (0.5 - margin) / radius;
    for (int a = 0; a < 3; a++) xf->translate[a] = -xf->scale * c[a];
    return SDC_OK;
}

/* ---- closedness: every undirected edge used equally often in both directions ------------ */

typedef struct half_edge { uint32_t hi; int sign; } half_edge;

static int cmp_half(const void *a, const void *b)
{
    uint32_t x = ((const half_edge *)a)->hi, y = ((const half_edge *)b)->hi;
    return x < y ? -1 : x > y;
}

int sdc_sdf_mesh_is_closed(const sdc_mesh *m) { return sdc__sdf_closed(m) == 1; }

int sdc__sdf_closed(const sdc_mesh *m)
{
    if (!m || m->nt == 0 || !m->tris || m->nt > SIZE_MAX / 3) return 0;
    size_t nv = m->nv, ne = 3 * m->nt;
    size_t *start = calloc(nv + 1, sizeof *start);
    half_edge *he = malloc(ne * sizeof *he);
    int closed = 0;
    if (!start || !he) {
        closed = -1;
        goto done;
    }
    /* Counting sort of the edges by their smaller vertex, then sort each bucket by the larger. */
    for (size_t t = 0; t < m->nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t u = m->tris[3 * t + k], v = m->tris[3 * t + (k + 1) % 3];
            if (u >= nv || v >= nv) goto done;
            if (u != v) start[(u < v ? u : v) + 1]++;
        }
    for (size_t i = 0; i < nv; i++) start[i + 1] += start[i];
    for (size_t t = 0; t < m->nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t u = m->tris[3 * t + k], v = m->tris[3 * t + (k + 1) % 3];
            if (u == v) continue;
            uint32_t lo = u < v ? u : v;
            he[start[lo]++] = (half_edge){ u < v ? v : u, u < v ? 1 : -1 };
        }
    /* start[i] now is the end of bucket i (= the old start of bucket i+1). */
    closed = 1;
    for (size_t i = 0, s = 0; i < nv && closed; i++) {
        size_t e = start[i];
        size_t n = e - s;
        if (n > 1) {
            if (n <= 16) {
                for (size_t a = s + 1; a < e; a++) {
                    half_edge x = he[a];
                    size_t b = a;
                    while (b > s && he[b - 1].hi > x.hi) {
                        he[b] = he[b - 1];
                        b--;
                    }
                    he[b] = x;
                }
            } else {
                qsort(he + s, n, sizeof *he, cmp_half);
            }
        }
        for (size_t a = s; a < e;) {
            long sum = 0;
            size_t b = a;
            while (b < e && he[b].hi == he[a].hi) sum += he[b++].sign;
            if (sum != 0) {
                closed = 0;
                break;
            }
            a = b;
        }
        s = e;
    }
done:
    free(start);
    free(he);
    return closed;
}

/* ---- the grid ----------------------------------------------------------------------------- */

static inline void node_pos(const sdc_grid *g, size_t i, size_t j, size_t k, double p[3])
{
    p[0] = g->origin[0] + g->spacing[0] * (double)i;
    p[1] = g->origin[1] + g->spacing[1] * (double)j;
    p[2] = g->origin[2] + g->spacing[2] * (double)k;
}

/* The progress of one sdc_sdf_from_mesh call: its callback and the node count N. */
typedef struct sdf_progress {
    sdc_progress_fn fn;
    void *user;
    size_t total;
} sdf_progress;

static void report(const sdf_progress *pr, const char *stage, size_t done)
{
    if (pr && pr->fn) pr->fn(pr->user, stage, done, pr->total);
}

/* Planes of i per progress slab: all of them without a callback (one parallel loop), else
 * about 1/64 of the grid. Slabs only split the parallel loops, whose nodes are independent,
 * so they change neither the values nor the counts. */
static size_t slab_planes(const sdf_progress *pr, size_t nx)
{
    if (!pr || !pr->fn) return nx;
    size_t s = nx / 64;
    return s ? s : 1;
}

/* The band's distances of the nodes (i, j0..j1-1, k0..k1-1), a brick of one block: if nothing
 * lies within bound + r of the brick's centre (r its half diagonal), every node is farther than
 * bound (d(p) >= d(c) - |p - c|) and holds far without a search of its own; else each node is
 * searched with the cut-off bound (serpentine, each from the previous node's triangle).
 * Returns the nodes found within the bound. */
static size_t band_brick(const sdc__bvh4 *bvh, sdc_grid *g, size_t i, size_t j0, size_t j1,
                         size_t k0, size_t k1, float far, double bound, uint32_t *hint)
{
    double lo[3], hi[3], c[3], r2 = 0;
    node_pos(g, i, j0, k0, lo);
    node_pos(g, i, j1 - 1, k1 - 1, hi);
    for (int a = 0; a < 3; a++) {
        c[a] = 0.5 * (lo[a] + hi[a]);
        double e = 0.5 * (hi[a] - lo[a]);
        r2 += e * e;
    }
    /* r and the cut-off widened by 1e-6 of themselves: the rounding of c and of the node
       positions is far below that */
    double R = (bound + sqrt(r2)) * (1 + 1e-6);
    uint32_t s;
    double d2;
    sdc__bvh4_nearest_within(bvh, c, *hint, R * R, &s, &d2);
    size_t nz = g->nz;
    if (s == SDC_BVH_NO_HINT) {
        for (size_t j = j0; j < j1; j++)
            for (size_t k = k0; k < k1; k++) g->values[(i * g->ny + j) * nz + k] = far;
        return 0;
    }
    *hint = s;
    size_t within = 0;
    double bound2 = bound * bound;
    for (size_t j = j0; j < j1; j++) {
        int down = (int)((j - j0) & 1);
        for (size_t kk = k0; kk < k1; kk++) {
            size_t k = down ? k1 - 1 - (kk - k0) : kk;
            double p[3];
            node_pos(g, i, j, k, p);
            float *v = &g->values[(i * g->ny + j) * nz + k];
            sdc__bvh4_nearest_within(bvh, p, *hint, bound2, &s, &d2);
            if (s == SDC_BVH_NO_HINT) {
                *v = far; /* keep the hint: the next node may be back in range */
                continue;
            }
            *hint = s;
            within++;
            float e = (float)sqrt(d2);
            *v = e < far ? e : far;
        }
    }
    return within;
}

/* Unsigned distances into g->values; progress "distance" from base by one per node. With
 * far > 0 (the band's (float)(band * h)) a node's search is cut off at bound, a little past
 * far, and the value is min(exact, far): a node with nothing within the bound has an exact
 * distance > far * (1 + 1e-6), whose float is >= far. The band goes by bricks of one block's
 * rows and ROWS nodes along k (band_brick), so the far field costs a search per brick.
 * Returns the nodes found within the bound. */
static size_t distance_pass(const sdc__bvh4 *bvh, sdc_grid *g, int threads, float far,
                            const sdf_progress *pr, size_t base)
{
    size_t nx = g->nx, ny = g->ny, nz = g->nz, within = 0;
    size_t bpi = (ny + ROWS - 1) / ROWS; /* blocks per i */
    size_t step = slab_planes(pr, nx);
    double bound = (double)far * (1 + 1e-6);
    for (size_t i0 = 0; i0 < nx; i0 += step) {
        size_t i1 = i0 + step < nx ? i0 + step : nx;
        long long b0 = (long long)(i0 * bpi), b1 = (long long)(i1 * bpi);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1) reduction(+ : within)
        for (long long b = b0; b < b1; b++) {
            size_t i = (size_t)b / bpi, j0 = ((size_t)b % bpi) * ROWS;
            size_t j1 = j0 + ROWS < ny ? j0 + ROWS : ny;
            uint32_t hint = SDC_BVH_NO_HINT;
            if (far > 0) {
                for (size_t k0 = 0; k0 < nz; k0 += ROWS)
                    within += band_brick(bvh, g, i, j0, j1, k0, k0 + ROWS < nz ? k0 + ROWS : nz,
                                         far, bound, &hint);
                continue;
            }
            for (size_t j = j0; j < j1; j++) {
                int down = (int)((j - j0) & 1);
                for (size_t kk = 0; kk < nz; kk++) {
                    size_t k = down ? nz - 1 - kk : kk;
                    double p[3];
                    node_pos(g, i, j, k, p);
                    double d2;
                    sdc__bvh4_nearest(bvh, p, hint, &hint, &d2);
                    g->values[sdc_grid_index(g, i, j, k)] = (float)sqrt(d2);
                }
            }
        }
        report(pr, "distance", base + i1 * ny * nz);
    }
    return within;
}

/* Signs by w at every node; progress "sign" from base by one per node (pr may be NULL). */
static void winding_all(const sdc_bvh *bvh, sdc_grid *g, double beta, int threads,
                        size_t *inside, const sdf_progress *pr, size_t base)
{
    size_t nx = g->nx, ny = g->ny, nz = g->nz;
    size_t in = 0;
    size_t step = slab_planes(pr, nx);
    for (size_t i0 = 0; i0 < nx; i0 += step) {
        size_t i1 = i0 + step < nx ? i0 + step : nx;
        long long r0 = (long long)(i0 * ny), r1 = (long long)(i1 * ny);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4) reduction(+ : in)
        for (long long r = r0; r < r1; r++) {
            size_t i = (size_t)r / ny, j = (size_t)r % ny;
            for (size_t k = 0; k < nz; k++) {
                double p[3];
                node_pos(g, i, j, k, p);
                float *v = &g->values[sdc_grid_index(g, i, j, k)];
                if (sdc_bvh_winding(bvh, p, beta) >= 0.5) {
                    in++;
                    if (*v > 0) *v = -*v;
                }
            }
        }
        if (i1 < nx) report(pr, "sign", base + i1 * ny * nz);
    }
    *inside = in;
}

static inline uint32_t uf_find(uint32_t *parent, uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

/* The root of a component is its smallest node index, so parent[x] < x for every non-root. */
static inline void uf_union(uint32_t *parent, uint32_t a, uint32_t b)
{
    uint32_t ra = uf_find(parent, a), rb = uf_find(parent, b);
    if (ra < rb) parent[rb] = ra;
    else if (rb < ra) parent[ra] = rb;
}

/* Two neighbours are joined when their distance balls overlap along the segment. The float
 * distances carry a relative error below 2^-24, hence the 1e-6 guard. */
static inline int joined(float a, float b, double h)
{
    return ((double)a + (double)b) * (1 - 1e-6) > h;
}

/* The check of a propagation: w at the nodes of a lattice against the propagated inside bit
 * in[comp[x]]. The stride s is 8 when the shortest axis has at least 64 cells, 4 from 32, else
 * 2 (so at least 8 check nodes per axis, and 1/512 of the nodes of a large grid: 0.5-3% of
 * the time at 128^3); the lattice starts at node s/2 of each axis. Representatives are
 * skipped (their w decided their component). The propagation is exact only if no distance
 * overestimates the true one (a missed triangle lets the two balls of a crossed segment
 * overlap and joins an inside node to an outside one, flipping a whole region), so this is
 * the net under that assumption: a wrongly signed region containing a lattice node is
 * caught. Returns the disagreements; *evals gets the evaluations. Integer sums: the same for
 * any thread count. */
static size_t check_signs(const sdc_bvh *bvh, const sdc_grid *g, const uint32_t *comp,
                          const uint32_t *rep, const unsigned char *in, double beta,
                          int threads, size_t *evals)
{
    size_t n[3] = { g->nx, g->ny, g->nz }, first[3], cnt[3];
    size_t nmin = n[0] < n[1] ? n[0] : n[1];
    if (n[2] < nmin) nmin = n[2];
    const size_t S = nmin > 64 ? 8 : nmin > 32 ? 4 : 2;
    for (int a = 0; a < 3; a++) {
        first[a] = n[a] > S / 2 ? S / 2 : n[a] - 1;
        cnt[a] = (n[a] - 1 - first[a]) / S + 1;
    }
    long long rows = (long long)(cnt[0] * cnt[1]);
    size_t ev = 0, bad = 0;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4) reduction(+ : ev, bad)
    for (long long r = 0; r < rows; r++) {
        size_t i = first[0] + S * ((size_t)r / cnt[1]);
        size_t j = first[1] + S * ((size_t)r % cnt[1]);
        for (size_t c = 0; c < cnt[2]; c++) {
            size_t k = first[2] + S * c, x = sdc_grid_index(g, i, j, k);
            if (rep[comp[x]] == x) continue;
            double p[3];
            node_pos(g, i, j, k, p);
            ev++;
            bad += (sdc_bvh_winding(bvh, p, beta) >= 0.5) != (in[comp[x]] != 0);
        }
    }
    *evals = ev;
    return bad;
}

/* Joins nodes into sign components, evaluates w once per component, checks the result
 * (check_signs) and, if the check passed, signs g. If it failed, g is left unsigned and
 * st->check_failed > 0: the caller evaluates w at every node instead. */
static sdc_status propagate_signs(const sdc_bvh *bvh, sdc_grid *g, double beta, int threads,
                                  sdc_sdf_stats *st)
{
    size_t nx = g->nx, ny = g->ny, nz = g->nz, n = nx * ny * nz;
    uint32_t *parent = sdc__big_alloc(n, sizeof *parent);
    if (!parent) return SDC_ERR_NOMEM;
    const float *v = g->values;
    for (size_t x = 0; x < n; x++) parent[x] = (uint32_t)x;
    for (size_t i = 0; i < nx; i++)
        for (size_t j = 0; j < ny; j++)
            for (size_t k = 0; k < nz; k++) {
                size_t x = sdc_grid_index(g, i, j, k);
                if (k + 1 < nz && joined(v[x], v[x + 1], g->spacing[2]))
                    uf_union(parent, (uint32_t)x, (uint32_t)(x + 1));
                if (j + 1 < ny && joined(v[x], v[x + nz], g->spacing[1]))
                    uf_union(parent, (uint32_t)x, (uint32_t)(x + nz));
                if (i + 1 < nx && joined(v[x], v[x + ny * nz], g->spacing[0]))
                    uf_union(parent, (uint32_t)x, (uint32_t)(x + ny * nz));
            }
    /* Relabel in place, in increasing index order: a root (parent[x] == x) gets the next
     * component id; any other x has parent[x] = r < x, whose entry already holds the id of
     * the component (r and x share it), so parent[x] takes that id. */
    size_t nc = 0;
    for (size_t x = 0; x < n; x++) {
        uint32_t r = parent[x];
        if (r == x) parent[x] = (uint32_t)nc++;
        else parent[x] = parent[r];
    }
    uint32_t *rep = malloc(nc * sizeof *rep);
    unsigned char *in = malloc(nc ? nc : 1);
    if (!rep || !in) {
        free(parent);
        free(rep);
        free(in);
        return SDC_ERR_NOMEM;
    }
    for (size_t c = 0; c < nc; c++) rep[c] = UINT32_MAX;
    /* The representative of a component is its node farthest from the surface (first wins). */
    for (size_t x = 0; x < n; x++) {
        uint32_t c = parent[x];
        if (rep[c] == UINT32_MAX || v[x] > v[rep[c]]) rep[c] = (uint32_t)x;
    }
    long long ncl = (long long)nc;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 16)
    for (long long c = 0; c < ncl; c++) {
        size_t x = rep[c];
        size_t i = x / (ny * nz), j = (x / nz) % ny, k = x % nz;
        double p[3];
        node_pos(g, i, j, k, p);
        in[c] = sdc_bvh_winding(bvh, p, beta) >= 0.5;
    }
    st->components = nc;
    st->check_failed = check_signs(bvh, g, parent, rep, in, beta, threads, &st->checked);
    st->winding_evals = nc + st->checked;
    if (!st->check_failed) {
        size_t inside = 0;
        for (size_t x = 0; x < n; x++)
            if (in[parent[x]]) {
                inside++;
                if (g->values[x] > 0) g->values[x] = -g->values[x];
            }
        st->inside = inside;
    }
    free(parent);
    free(rep);
    free(in);
    return SDC_OK;
}

sdc_status sdc__sdf_sign_closed(const sdc_bvh *bvh, sdc_grid *g, double beta, int threads,
                                sdc_sdf_stats *s)
{
    s->sign_used = SDC_SDF_SIGN_AUTO;
    sdc_status st = propagate_signs(bvh, g, beta, threads, s);
    if (!st && s->check_failed) {
        /* Never answer wrongly: the propagation failed its check, so w decides every node
         * (the grid is still unsigned). */
        s->fell_back = 1;
        s->sign_used = SDC_SDF_SIGN_WINDING;
        winding_all(bvh, g, beta, threads, &s->inside, NULL, 0);
        s->winding_evals += g->nx * g->ny * g->nz;
    }
    return st;
}

sdc_status sdc_sdf_from_mesh(const sdc_mesh *m, const sdc_sdf_transform *xf,
                             const sdc_sdf_domain *dom, const sdc_sdf_options *opt,
                             sdc_grid *out, sdc_sdf_stats *stats, sdc_diag *diag)
{
    if (!out) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no output grid");
    memset(out, 0, sizeof *out);
    if (!dom) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no grid domain");
    sdc_sdf_options o;
    sdc_sdf_transform t;
    sdc_status st = sdc__sdf_resolve(opt, xf, &o, &t, diag);
    if (st) return st;
    xf = &t;
    st = sdc_sdf_domain_check(dom, diag);
    if (st) return st;
    double lo[3], hi[3];
    st = check_mesh(m, lo, hi, diag);
    if (st) return st;

    sdc_sdf_stats s;
    sdc_bvh bvh;
    st = sdc__sdf_build_bvh(m, xf, &bvh, &s, diag);
    if (st) return st;
    st = sdc_grid_init(out, dom->nodes[0], dom->nodes[1], dom->nodes[2]);
    if (st) {
        sdc_bvh_free(&bvh);
        return sdc__fail(diag, st, 0, -1, "cannot allocate a %zu x %zu x %zu grid: %s", dom->nodes[0],
                         dom->nodes[1], dom->nodes[2], sdc_status_str(st));
    }
    sdc_grid_set_bounds(out, dom->lo, dom->hi);
    sdc__bvh4 b4;
    st = sdc__bvh4_build(&b4, &bvh, -1);
    if (st) {
        sdc_bvh_free(&bvh);
        sdc_grid_free(out);
        return sdc__fail(diag, st, 0, -1, "cannot build the query tree: %s", sdc_status_str(st));
    }
    size_t nodes = out->nx * out->ny * out->nz;
    sdf_progress pr = { o.progress, o.progress_user,
                        o.sign == SDC_SDF_SIGN_NONE ? nodes : 2 * nodes };
    report(&pr, "distance", 0);
    float far = 0;
    if (o.band > 0) {
        double h = out->spacing[0];
        if (out->spacing[1] < h) h = out->spacing[1];
        if (out->spacing[2] < h) h = out->spacing[2];
        far = (float)(o.band * h);
        if (!(far > 0) || !isfinite(far)) far = o.band * h > 1 ? FLT_MAX : FLT_MIN;
    }
    size_t within = distance_pass(&b4, out, o.threads, far, &pr, 0);
    sdc__bvh4_free(&b4);

    s.sign_used = o.sign;
    s.band = o.band;
    s.band_nodes = o.band > 0 ? within : 0;
    if (o.sign != SDC_SDF_SIGN_NONE) {
        int closed = sdc__sdf_closed(m);
        s.closed = closed == 1;
        st = closed < 0 ? SDC_ERR_NOMEM : sdc_bvh_prepare_winding(&bvh);
        if (!st) {
            if (o.sign == SDC_SDF_SIGN_AUTO && s.closed) {
                st = sdc__sdf_sign_closed(&bvh, out, o.beta, o.threads, &s);
            } else {
                s.sign_used = SDC_SDF_SIGN_WINDING;
                winding_all(&bvh, out, o.beta, o.threads, &s.inside, &pr, nodes);
                s.winding_evals = out->nx * out->ny * out->nz;
            }
        }
        if (st) {
            sdc_bvh_free(&bvh);
            sdc_grid_free(out);
            return sdc__fail(diag, st, 0, -1, "out of memory computing signs");
        }
        report(&pr, "sign", 2 * nodes);
    }
    sdc_bvh_free(&bvh);
    if (stats) *stats = s;
    return SDC_OK;
}

/* ---- JSON sidecar ------------------------------------------------------------------------- */

typedef struct json_out { sdc_sink *sink; sdc_status st; } json_out;

static void jput(json_out *j, const char *fmt, ...) SDC__PRINTF(2, 3);

static void jput(json_out *j, const char *fmt, ...)
{
    if (j->st) return;
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= sizeof buf) {
        j->st = SDC_ERR_INVALID;
        return;
    }
    j->st = j->sink->write(j->sink->ctx, buf, (size_t)n);
}

static void jstring(json_out *j, const char *s)
{
    jput(j, "\"");
    for (const unsigned char *p = (const unsigned char *)s; *p && !j->st; p++) {
        if (*p == '"' || *p == '\\') jput(j, "\\%c", *p);
        else if (*p < 0x20) jput(j, "\\u%04x", *p);
        else j->st = j->sink->write(j->sink->ctx, p, 1);
    }
    jput(j, "\"");
}

static const char *sign_name(sdc_sdf_sign s)
{
    switch (s) {
    case SDC_SDF_SIGN_AUTO: return "winding-propagated";
    case SDC_SDF_SIGN_WINDING: return "winding";
    case SDC_SDF_SIGN_NONE: return "none";
    }
    return "unknown";
}

sdc_status sdc_sdf_write_meta_sink(const sdc_sdf_meta *meta, sdc_sink *sink)
{
    if (!meta || !sink) return SDC_ERR_INVALID;
    json_out j = { sink, SDC_OK };
    const sdc_sdf_domain *d = &meta->domain;
    const sdc_sdf_transform *x = &meta->transform;
    jput(&j, "{\n  \"format\": \"sdc-sdf-meta\",\n  \"version\": 1,\n  \"source\": ");
    if (meta->source) jstring(&j, meta->source);
    else jput(&j, "null");
    jput(&j, ",\n  \"triangles\": %zu,\n  \"vertices\": %zu,\n", meta->triangles, meta->vertices);
    jput(&j, "  \"res\": %zu,\n  \"nodes\": [%zu, %zu, %zu],\n", meta->res, d->nodes[0], d->nodes[1],
         d->nodes[2]);
    jput(&j, "  \"bounds\": [[%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g]],\n", d->lo[0], d->lo[1],
         d->lo[2], d->hi[0], d->hi[1], d->hi[2]);
    jput(&j, "  \"normalized\": %s,\n", meta->normalized ? "true" : "false");
    jput(&j, "  \"margin\": %.17g,\n", meta->normalized ? meta->margin : 0.0);
    jput(&j, "  \"scale\": %.17g,\n  \"translate\": [%.17g, %.17g, %.17g],\n", x->scale,
         x->translate[0], x->translate[1], x->translate[2]);
    if (meta->stats.band > 0)
        jput(&j, "  \"band\": %.17g,\n  \"band_nodes\": %zu,\n", meta->stats.band,
             meta->stats.band_nodes);
    jput(&j, "  \"sign\": \"%s\",\n  \"closed\": %s,\n  \"inside_nodes\": %zu\n}\n",
         sign_name(meta->stats.sign_used), meta->stats.closed ? "true" : "false",
         meta->stats.inside);
    return j.st;
}

static sdc_status emit_meta(sdc_sink *sink, const void *ctx)
{
    return sdc_sdf_write_meta_sink(ctx, sink);
}

sdc_status sdc_sdf_write_meta(const sdc_sdf_meta *meta, const char *path, sdc_diag *diag)
{
    if (!meta) return sdc__fail(diag, SDC_ERR_INVALID, 0, -1, "no metadata");
    return sdc_write_atomic(path, emit_meta, meta, diag);
}
