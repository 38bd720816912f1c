/* Self-intersection removal for dual meshes (sdc/untangle.h, docs/untangle.md): the vertices of
 * intersecting or degenerate triangles move toward their cell's centre until the exact test of
 * sdc_si_count finds none.
 *
 * Why it terminates with none: with every vertex at its cell centre, a dual mesh is made of
 * faces of the dual lattice (each quad is the square of cell centres around a grid edge), and
 * two such squares meet only along lattice edges and corners they share by index, where the
 * test reports nothing (no coplanar fold, no crossing). Centres are computed per axis from the
 * index alone, so the float coordinates keep that structure exactly. A round moves only
 * vertices of flagged triangles; after SDC_UNTANGLE_SHRINK_ROUNDS rounds of shrinking their
 * offset from the centre by SDC_UNTANGLE_KEEP, each round puts every flagged vertex on its centre, so each round
 * either ends with no flagged triangle or centres at least one more vertex (a flagged pair
 * always has a vertex off its centre).
 *
 * Legend: d the dual connectivity, m its mesh (vertex c = cell c, world coordinates), ctr the
 * world centre of a cell, flags[t] sdc_si_count's per-triangle flags, mark[c] the vertices to
 * move this round. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/untangle.h"
#include "sdc/metrics.h"

static float centre(const sdc_grid *g, int a, uint32_t i)
{
    return (float)(g->origin[a] + g->spacing[a] * ((double)i + 0.5));
}

sdc_status sdc_dual_untangle(const sdc_grid *g, const sdc_dual *d, int threads, sdc_mesh *m,
                             sdc_untangle_stats *stats)
{
    return sdc_dual_untangle_to(g, d, NULL, threads, m, stats);
}

sdc_status sdc_dual_untangle_to(const sdc_grid *g, const sdc_dual *d, const float *targets,
                                int threads, sdc_mesh *m, sdc_untangle_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!g || !d || !m || (d->ncells && !d->cells)) return SDC_ERR_INVALID;
    if (m->nv != d->ncells || (m->nt && (!m->tris || !m->verts))) return SDC_ERR_INVALID;
    sdc_status st = sdc_grid_check_geometry(g, NULL);
    if (st) return st;
    size_t nv = m->nv, nt = m->nt;
    sdc_untangle_stats s;
    memset(&s, 0, sizeof s);
    uint8_t *flags = malloc(nt ? nt : 1), *mark = malloc(nv ? nv : 1);
    uint8_t *moved = calloc(nv ? nv : 1, 1);
    if (!flags || !mark || !moved) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    for (int round = 0;; round++) {
        sdc_si_result r;
        st = sdc_si_count(m, threads, &r, flags, NULL);
        if (st) goto done;
        if (round == 0) s.si_before = r.si;
        s.si_after = r.si;
        if (r.si == 0) break;
        memset(mark, 0, nv);
        for (size_t t = 0; t < nt; t++)
            if (flags[t])
                for (int k = 0; k < 3; k++) mark[m->tris[3 * t + k]] = 1;
        int snap = round >= SDC_UNTANGLE_SHRINK_ROUNDS;
        size_t changed = 0;
        for (size_t c = 0; c < nv; c++) {
            if (!mark[c]) continue;
            float *v = m->verts + 3 * c;
            int diff = 0;
            for (int a = 0; a < 3; a++) {
                uint32_t i = d->cells[3 * c + a];
                float ca = targets ? targets[3 * c + a] : centre(g, a, i);
                float x = ca;
                if (!snap) {
                    /* toward the centre, from the vertex clamped into its closed cell */
                    double lo = g->origin[a] + g->spacing[a] * (double)i;
                    double hi = lo + g->spacing[a], p = (double)v[a];
                    p = p < lo ? lo : p > hi ? hi : p;
                    x = (float)((double)ca + SDC_UNTANGLE_KEEP * (p - (double)ca));
                }
                diff |= x != v[a];
                v[a] = x;
            }
            if (diff) {
                changed++;
                if (!moved[c]) moved[c] = 1, s.moved++;
            }
        }
        s.rounds = round + 1;
        if (changed == 0) {
            /* Every flagged vertex is on its centre: only a geometry whose cells are narrower
             * than a float step gets here (centres of different cells round together). */
            break;
        }
    }
    for (size_t c = 0; c < nv; c++) {
        if (!moved[c]) continue;
        int at = 1;
        for (int a = 0; a < 3; a++)
            at &= m->verts[3 * c + a] ==
                  (targets ? targets[3 * c + a] : centre(g, a, d->cells[3 * c + a]));
        s.centred += (size_t)at;
    }
    if (stats) *stats = s;
done:
    free(flags);
    free(mark);
    free(moved);
    return st;
}

sdc_status sdc_dual_untangle_mesh(const sdc_grid *g, float level, int manifold, int threads,
                                  sdc_mesh *m, sdc_untangle_stats *stats)
{
    if (stats) memset(stats, 0, sizeof *stats);
    if (!g || !m) return SDC_ERR_INVALID;
    sdc_status st;
    if (!manifold) {
        /* The meshers' connectivity, rebuilt (deterministic: vertex c of m is cell c of d). */
        sdc_dual du;
        st = sdc_dual_build(g, level, threads, &du);
        if (st) return st;
        st = sdc_dual_untangle(g, &du, threads, m, stats);
        sdc_dual_free(&du);
        return st;
    }
    /* Vertex v of m is patch v (its cell) or a face vertex (the lower cell of its face): an
     * sdc_dual whose row v is that cell, which is all the pass reads; the targets are Dual
     * Marching Cubes' vertices (patch mass points; face vertices stay). */
    sdc_dual_manifold mf;
    st = sdc_dual_manifold_build(g, level, threads, &mf);
    if (st) return st;
    size_t nv = sdc_dual_manifold_nverts(&mf);
    uint32_t *vc = malloc((nv ? nv : 1) * 3 * sizeof *vc);
    float *tg = malloc((nv ? nv : 1) * 3 * sizeof *tg);
    if (!vc || !tg) {
        st = SDC_ERR_NOMEM;
        goto done;
    }
    for (size_t v = 0; v < nv; v++) {
        uint32_t c = v < mf.npatches ? mf.patch_cell[v] : mf.face[v - mf.npatches].cell;
        memcpy(vc + 3 * v, mf.dual.cells + 3 * (size_t)c, 3 * sizeof *vc);
    }
    sdc_dual view = mf.dual;
    view.ncells = nv;
    view.cells = vc;
    sdc_dc_options mo;
    sdc_dc_options_default(&mo);
    mo.level = level;
    mo.threads = threads;
    st = sdc_dc_mass_points_manifold(g, &mf, &mo, tg, NULL);
    if (!st) st = sdc_dual_untangle_to(g, &view, tg, threads, m, stats);
done:
    free(vc);
    free(tg);
    sdc_dual_manifold_free(&mf);
    return st;
}
