#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "check.h"
#include "fixtures.h"

uint64_t fixture_splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double fixture_unit(uint64_t *s)
{
    return (double)(fixture_splitmix64(s) >> 11) / 9007199254740992.0;
}

double fixture_signed_volume(const sdc_mesh *m)
{
    double vol = 0.0;
    for (size_t t = 0; t < m->nt; t++) {
        const float *a = m->verts + 3 * m->tris[3 * t], *b = m->verts + 3 * m->tris[3 * t + 1],
                    *c = m->verts + 3 * m->tris[3 * t + 2];
        vol += (double)a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) -
               (double)a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0]) +
               (double)a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0]);
    }
    return vol / 6.0;
}

void fixture_cubic_bounds(sdc_grid *g)
{
    size_t m = g->nx > g->ny ? g->nx : g->ny;
    m = m > g->nz ? m : g->nz;
    double h = 1.0 / (double)(m - 1), lo[3], hi[3];
    size_t n[3] = { g->nx, g->ny, g->nz };
    for (int a = 0; a < 3; a++) {
        lo[a] = -0.5 * h * (double)(n[a] - 1);
        hi[a] = lo[a] + h * (double)(n[a] - 1);
    }
    sdc_grid_set_bounds(g, lo, hi);
}

void fixture_icosphere(int level, double r, const double ctr[3], double **pv, size_t *pnv,
                       uint32_t **pt, size_t *pnt)
{
    const double t = (1 + sqrt(5.0)) / 2;
    double v0[12][3] = { { -1, t, 0 }, { 1, t, 0 },  { -1, -t, 0 }, { 1, -t, 0 },
                         { 0, -1, t }, { 0, 1, t },  { 0, -1, -t }, { 0, 1, -t },
                         { t, 0, -1 }, { t, 0, 1 },  { -t, 0, -1 }, { -t, 0, 1 } };
    uint32_t f0[20][3] = { { 0, 11, 5 }, { 0, 5, 1 },  { 0, 1, 7 },   { 0, 7, 10 }, { 0, 10, 11 },
                           { 1, 5, 9 },  { 5, 11, 4 }, { 11, 10, 2 }, { 10, 7, 6 }, { 7, 1, 8 },
                           { 3, 9, 4 },  { 3, 4, 2 },  { 3, 2, 6 },   { 3, 6, 8 },  { 3, 8, 9 },
                           { 4, 9, 5 },  { 2, 4, 11 }, { 6, 2, 10 },  { 8, 6, 7 },  { 9, 8, 1 } };
    size_t nv = 12, nt = 20, maxv = 12, maxt = 20;
    for (int l = 0; l < level; l++) {
        maxv += maxt * 3 / 2;
        maxt *= 4;
    }
    double *v = malloc(maxv * 3 * sizeof *v);
    uint32_t *f = malloc(maxt * 3 * sizeof *f);
    memcpy(v, v0, sizeof v0);
    memcpy(f, f0, sizeof f0);
    for (int l = 0; l < level; l++) {
        /* One midpoint per edge, numbered in order of first use, found through a per-vertex
         * list of (neighbour, midpoint) keyed by the lower vertex of the edge. */
        uint32_t *head = malloc(nv * sizeof *head), *next = malloc(nt * 3 * sizeof *next);
        uint32_t *nb = malloc(nt * 3 * sizeof *nb), *mid = malloc(nt * 3 * sizeof *mid);
        size_t ne = 0;
        for (size_t i = 0; i < nv; i++) head[i] = UINT32_MAX;
        uint32_t *nf = malloc(nt * 12 * sizeof *nf);
        for (size_t q = 0; q < nt; q++) {
            uint32_t mm[3];
            for (int e = 0; e < 3; e++) {
                uint32_t a = f[3 * q + e], b = f[3 * q + (e + 1) % 3];
                uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
                uint32_t z = head[lo];
                while (z != UINT32_MAX && nb[z] != hi) z = next[z];
                if (z == UINT32_MAX) {
                    z = (uint32_t)ne++;
                    nb[z] = hi;
                    mid[z] = (uint32_t)nv;
                    next[z] = head[lo];
                    head[lo] = z;
                    for (int i = 0; i < 3; i++) v[3 * nv + i] = 0.5 * (v[3 * a + i] + v[3 * b + i]);
                    nv++;
                }
                mm[e] = mid[z];
            }
            uint32_t a = f[3 * q], b = f[3 * q + 1], c = f[3 * q + 2];
            uint32_t tri[12] = { a,     mm[0], mm[2], mm[0], b,     mm[1],
                                 mm[2], mm[1], c,     mm[0], mm[1], mm[2] };
            memcpy(nf + 12 * q, tri, sizeof tri);
        }
        free(head);
        free(next);
        free(nb);
        free(mid);
        free(f);
        f = nf;
        nt *= 4;
    }
    for (size_t i = 0; i < nv; i++) {
        double l =
            sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]);
        for (int a = 0; a < 3; a++) v[3 * i + a] = ctr[a] + r * v[3 * i + a] / l;
    }
    *pv = v;
    *pnv = nv;
    *pt = f;
    *pnt = nt;
}

void fixture_mesh_from(sdc_mesh *m, const double *v, size_t nv, const uint32_t *t, size_t nt)
{
    memset(m, 0, sizeof *m);
    CHECK(sdc_mesh_reserve(m, nv, nt) == SDC_OK);
    for (size_t i = 0; i < nv; i++)
        sdc_mesh_push_vertex(m, (float)v[3 * i], (float)v[3 * i + 1], (float)v[3 * i + 2]);
    for (size_t i = 0; i < nt; i++) sdc_mesh_push_triangle(m, t[3 * i], t[3 * i + 1], t[3 * i + 2]);
}

void fixture_icosphere_mesh(sdc_mesh *m, int level, double r, const double ctr[3])
{
    double *v;
    uint32_t *f;
    size_t nv, nt;
    fixture_icosphere(level, r, ctr, &v, &nv, &f, &nt);
    fixture_mesh_from(m, v, nv, f, nt);
    free(v);
    free(f);
}

void fixture_box_mesh(sdc_mesh *m, const double lo[3], const double hi[3])
{
    double v[24];
    for (int i = 0; i < 8; i++) {
        v[3 * i + 0] = (i & 4) ? hi[0] : lo[0];
        v[3 * i + 1] = (i & 2) ? hi[1] : lo[1];
        v[3 * i + 2] = (i & 1) ? hi[2] : lo[2];
    }
    /* each face as a quad a,b,c,d (cyclic), then oriented outward */
    static const int faces[6][4] = { { 0, 1, 3, 2 }, { 4, 6, 7, 5 }, { 0, 4, 5, 1 },
                                     { 2, 3, 7, 6 }, { 0, 2, 6, 4 }, { 1, 5, 7, 3 } };
    uint32_t t[36];
    double ctr[3] = { 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]) };
    for (int f = 0; f < 6; f++) {
        const int *q = faces[f];
        double e1[3], e2[3], n[3], fc[3] = { 0, 0, 0 }, dot = 0;
        for (int a = 0; a < 3; a++) {
            e1[a] = v[3 * q[1] + a] - v[3 * q[0] + a];
            e2[a] = v[3 * q[2] + a] - v[3 * q[0] + a];
            for (int k = 0; k < 4; k++) fc[a] += 0.25 * v[3 * q[k] + a];
        }
        n[0] = e1[1] * e2[2] - e1[2] * e2[1];
        n[1] = e1[2] * e2[0] - e1[0] * e2[2];
        n[2] = e1[0] * e2[1] - e1[1] * e2[0];
        for (int a = 0; a < 3; a++) dot += n[a] * (fc[a] - ctr[a]);
        int o[4] = { q[0], q[1], q[2], q[3] };
        if (dot < 0) o[1] = q[3], o[3] = q[1];
        uint32_t *tt = t + 6 * f;
        tt[0] = (uint32_t)o[0], tt[1] = (uint32_t)o[1], tt[2] = (uint32_t)o[2];
        tt[3] = (uint32_t)o[0], tt[4] = (uint32_t)o[2], tt[5] = (uint32_t)o[3];
    }
    fixture_mesh_from(m, v, 8, t, 12);
}

void fixture_rm_rf(const char *dir)
{
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
}

int fixture_temp_dir(char *dir, size_t n, const char *name)
{
    snprintf(dir, n, "/tmp/sdc-test-%s-XXXXXX", name);
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return -1;
    }
    return 0;
}

int fixture_same_file(const char *a, const char *b)
{
    unsigned char *x = NULL, *y = NULL;
    size_t nx = 0, ny = 0;
    int same = sdc_read_file(a, (size_t)1 << 30, &x, &nx, NULL) == SDC_OK &&
               sdc_read_file(b, (size_t)1 << 30, &y, &ny, NULL) == SDC_OK && nx == ny &&
               memcmp(x, y, nx) == 0;
    free(x);
    free(y);
    return same;
}

int fixture_din_sphere_samples(sdc_din_samples *s, double r, size_t count, int threads)
{
    sdc_mesh m;
    memset(&m, 0, sizeof m);
    const double c[3] = { 0, 0, 0 };
    fixture_icosphere_mesh(&m, 4, r, c);
    sdc_din_sample_options o;
    sdc_din_sample_options_default(&o);
    o.count = count;
    o.threads = threads;
    sdc_sdf_transform id = { 1, { 0, 0, 0 } };
    sdc_status st = sdc_din_sample_mesh(&m, &id, &o, s, NULL);
    sdc_mesh_free(&m);
    return st != SDC_OK;
}
