/* Thin features closed for the meshers (sdc/grid.h, sdc_grid_thin_close).
 *
 * A sheet or wire thinner than a cell can lie between the nodes: every node around it is
 * outside, no edge changes sign, and every contouring method drops it. On a distance field the
 * nodes next to it still see it: their values are small (within half a cell), none of their
 * axis neighbours is inside (for a surface that is part of a thick solid, the neighbour toward
 * it would be: a node within h / sqrt(3) of a flat surface always has one), and the field rises
 * on both sides of the node along some axis (a valley across the sheet, one or two nodes wide).
 * Such a node is moved just inside (level - depth cells), so the sheet gets a sign change on
 * each side of it.
 *
 * Every decision reads the original values (the valleys look two nodes each way): the scan runs
 * over x-slabs in order, keeps the previous two slabs' original values in buffers, and changes
 * a slab only after deciding it; the slabs after it are still unchanged. The rows of a slab are decided in parallel; each row's marks are its
 * own, so the result does not depend on the thread count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/grid.h"

/* The slabs around slab x (NULL: outside the grid), original values. */
typedef struct thin_slabs {
    const float *m2, *m1, *cur, *p1, *p2;
} thin_slabs;

/* Whether the node closes along one axis, from its values v[0..4] = f at offsets -2..2 along
 * it (have[k]: that node exists), flat = the tolerance of a flat step:
 *   a valley one node wide: both neighbours higher by more than flat; or
 *   a valley two nodes wide (the sheet near the midpoint between them: their values within
 *   flat of each other, both outer neighbours higher by more than flat): the lower of the two
 *   closes, the upper one on a tie. */
static int axis_closes(const float v[5], const int have[5], float flat)
{
    if (!have[1] || !have[3]) return 0;
    float up = v[3] - v[2], down = v[1] - v[2];
    if (down > flat && up > flat) return 1;
    if (fabsf(up) <= flat && v[2] < v[3] && down > flat && have[4] && v[4] - v[3] > flat)
        return 1; /* the lower of (n, n + e) */
    if (fabsf(down) <= flat && v[2] <= v[1] && up > flat && have[0] && v[0] - v[1] > flat)
        return 1; /* the lower of (n - e, n), or on a tie the upper */
    return 0;
}

static int node_closes(const thin_slabs *S, size_t ny, size_t nz, size_t y, size_t z, float lvl,
                       float radius, float flat)
{
    const size_t i = y * nz + z;
    const float f = S->cur[i] - lvl;
    if (!(f > 0.0f) || !(f < radius)) return 0;
    /* v[a][k]: f at offset k - 2 along axis a */
    float v[3][5];
    int have[3][5];
    const float *xs[5] = { S->m2, S->m1, S->cur, S->p1, S->p2 };
    for (int k = 0; k < 5; k++) {
        long d = k - 2;
        have[0][k] = xs[k] != NULL;
        v[0][k] = xs[k] ? xs[k][i] - lvl : 0.0f;
        have[1][k] = (long)y + d >= 0 && (long)y + d < (long)ny;
        v[1][k] = have[1][k] ? S->cur[(size_t)((long)i + d * (long)nz)] - lvl : 0.0f;
        have[2][k] = (long)z + d >= 0 && (long)z + d < (long)nz;
        v[2][k] = have[2][k] ? S->cur[(size_t)((long)i + d)] - lvl : 0.0f;
    }
    for (int a = 0; a < 3; a++)
        for (int k = 1; k <= 3; k += 2)
            if (have[a][k] && !(v[a][k] > 0.0f)) return 0; /* a neighbour on or inside */
    for (int a = 0; a < 3; a++)
        if (axis_closes(v[a], have[a], flat)) return 1;
    return 0;
}

/* The checks shared by both entry points; *h the smallest spacing. */
static sdc_status thin_check(const sdc_grid *g, double level, double radius, double depth,
                             double *h)
{
    if (!g || !g->values || !isfinite(level) || !(radius > 0.0) || !(radius <= 1.0) ||
        !(depth > 0.0) || !(depth <= 1.0))
        return SDC_ERR_INVALID;
    *h = INFINITY;
    for (int a = 0; a < 3; a++) {
        if (!(g->spacing[a] > 0.0) || !isfinite(g->spacing[a])) return SDC_ERR_INVALID;
        if (g->spacing[a] < *h) *h = g->spacing[a];
    }
    const size_t nn = g->nx * g->ny * g->nz;
    for (size_t i = 0; i < nn; i++)
        if (!isfinite(g->values[i])) return SDC_ERR_NUMERIC;
    if (!((float)(level - depth * *h) < (float)level)) return SDC_ERR_RANGE;
    return SDC_OK;
}

/* Decides slab x's nodes into mark (ny * nz bytes); m2, m1: slabs x-2 and x-1, original
 * values (NULL for none). */
static size_t thin_slab(const sdc_grid *g, size_t x, const float *m2, const float *m1, float lvl,
                        float rad, float flat, int nt, unsigned char *mark)
{
    const size_t nx = g->nx, ny = g->ny, nz = g->nz, ns = ny * nz;
    thin_slabs S;
    S.cur = g->values + x * ns;
    S.m2 = x > 1 ? m2 : NULL;
    S.m1 = x > 0 ? m1 : NULL;
    S.p1 = x + 1 < nx ? S.cur + ns : NULL; /* not yet changed */
    S.p2 = x + 2 < nx ? S.cur + 2 * ns : NULL;
    size_t count = 0;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(+ : count)
    for (size_t y = 0; y < ny; y++)
        for (size_t z = 0; z < nz; z++) {
            unsigned char m = (unsigned char)node_closes(&S, ny, nz, y, z, lvl, rad, flat);
            mark[y * nz + z] = m;
            count += m;
        }
    return count;
}

sdc_status sdc_grid_thin_count(const sdc_grid *g, double level, double radius, double depth,
                               int threads, size_t *closed)
{
    if (closed) *closed = 0;
    double h;
    sdc_status st = thin_check(g, level, radius, depth, &h);
    if (st) return st;
    const size_t ns = g->ny * g->nz;
    unsigned char *mark = malloc(ns ? ns : 1);
    if (!mark) return SDC_ERR_NOMEM;
    size_t total = 0;
    for (size_t x = 0; x < g->nx; x++)
        total += thin_slab(g, x, x > 1 ? g->values + (x - 2) * ns : NULL,
                           x > 0 ? g->values + (x - 1) * ns : NULL, (float)level,
                           (float)(radius * h), (float)(SDC_THIN_FLAT * h),
                           threads > 0 ? threads : 1, mark);
    free(mark);
    if (closed) *closed = total;
    return SDC_OK;
}

sdc_status sdc_grid_thin_close(sdc_grid *g, double level, double radius, double depth,
                               int threads, size_t *closed)
{
    if (closed) *closed = 0;
    double h;
    sdc_status st = thin_check(g, level, radius, depth, &h);
    if (st) return st;
    const size_t ns = g->ny * g->nz;
    const float inside = (float)(level - depth * h);
    /* the original values of the last two slabs, alternating */
    float *prev = malloc(2 * (ns ? ns : 1) * sizeof *prev);
    unsigned char *mark = malloc(ns ? ns : 1);
    if (!prev || !mark) {
        free(prev);
        free(mark);
        return SDC_ERR_NOMEM;
    }
    size_t total = 0;
    for (size_t x = 0; x < g->nx; x++) {
        float *cur = g->values + x * ns;
        float *m1 = prev + ((x + 1) % 2) * ns, *m2 = prev + (x % 2) * ns;
        size_t count = thin_slab(g, x, m2, m1, (float)level, (float)(radius * h),
                                 (float)(SDC_THIN_FLAT * h), threads > 0 ? threads : 1, mark);
        memcpy(m2, cur, ns * sizeof *prev); /* slab x's originals: x-1 for slab x+1 */
        if (count)
            for (size_t i = 0; i < ns; i++)
                if (mark[i]) cur[i] = inside;
        total += count;
    }
    free(prev);
    free(mark);
    if (closed) *closed = total;
    return SDC_OK;
}
