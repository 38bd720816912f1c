/* Mesh file I/O throughput: writes and reads a generated torus (default 1M triangles) in every
 * format through memory buffers, checks the read-back mesh against the original, then prints
 * the median of several timed runs (after a warm-up) in ms and MB/s of file bytes.
 *   build/release/bench/bench_mesh_io [triangles] [runs] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "sdc/sdc.h"
#include "bench_util.h"

/* A closed torus grid of nu x nv quads, 2 triangles each. */
static int make_torus(sdc_mesh *m, size_t nu, size_t nv)
{
    memset(m, 0, sizeof *m);
    if (sdc_mesh_reserve(m, nu * nv, 2 * nu * nv)) return 0;
    for (size_t i = 0; i < nu; i++)
        for (size_t j = 0; j < nv; j++) {
            double u = 6.283185307179586 * (double)i / (double)nu, v = 6.283185307179586 * (double)j / (double)nv;
            double r = 0.3 + 0.1 * cos(v);
            sdc_mesh_push_vertex(m, (float)(r * cos(u)), (float)(r * sin(u)), (float)(0.1 * sin(v)));
        }
    for (size_t i = 0; i < nu; i++)
        for (size_t j = 0; j < nv; j++) {
            uint32_t a = (uint32_t)(i * nv + j), b = (uint32_t)(((i + 1) % nu) * nv + j);
            uint32_t c = (uint32_t)(((i + 1) % nu) * nv + (j + 1) % nv);
            uint32_t d = (uint32_t)(i * nv + (j + 1) % nv);
            sdc_mesh_push_triangle(m, a, b, c);
            sdc_mesh_push_triangle(m, a, c, d);
        }
    return 1;
}

static int same_geometry(const sdc_mesh *a, const sdc_mesh *b)
{
    if (a->nt != b->nt) return 0;
    for (size_t i = 0; i < 3 * a->nt; i++)
        if (memcmp(a->verts + 3 * (size_t)a->tris[i], b->verts + 3 * (size_t)b->tris[i], 12)) return 0;
    return 1;
}

int main(int argc, char **argv)
{
    size_t tris = argc > 1 ? strtoull(argv[1], NULL, 10) : 1000000;
    int runs = argc > 2 ? atoi(argv[2]) : 5;
    if (runs < 1) runs = 1;
    if (runs > 64) runs = 64;
    size_t nv = (size_t)sqrt((double)tris / 4);
    if (nv < 3) nv = 3;
    size_t nu = tris / (2 * nv);
    if (nu < 3) nu = 3;
    sdc_mesh m;
    if (!make_torus(&m, nu, nv)) return 1;
    printf("torus: %zu vertices, %zu triangles, %d runs (median)\n", m.nv, m.nt, runs);
    printf("%-4s %10s %10s %9s %10s %9s\n", "fmt", "MB", "write ms", "MB/s", "read ms", "MB/s");
    const sdc_mesh_format fmts[4] = { SDC_MESH_FORMAT_OBJ, SDC_MESH_FORMAT_PLY, SDC_MESH_FORMAT_STL,
                                      SDC_MESH_FORMAT_OFF };
    const char *names[4] = { "obj", "ply", "stl", "off" };
    int bad = 0;
    for (int f = 0; f < 4; f++) {
        double tw[64], tr[64];
        size_t bytes = 0;
        for (int r = -1; r < runs; r++) { /* r = -1: warm-up and correctness check */
            sdc_membuf buf = { 0 };
            sdc_sink s = sdc_membuf_sink(&buf);
            double t0 = bench_now_ms();
            if (sdc_mesh_write_sink(&m, fmts[f], &s)) return 1;
            double t1 = bench_now_ms();
            sdc_mesh back;
            sdc_diag d;
            if (sdc_mesh_read_mem(&back, fmts[f], buf.data, buf.size, &d)) {
                fprintf(stderr, "%s: %s\n", names[f], d.msg);
                return 1;
            }
            double t2 = bench_now_ms();
            if (r < 0 && !same_geometry(&m, &back)) {
                fprintf(stderr, "%s: read-back mesh differs\n", names[f]);
                bad = 1;
            }
            if (r >= 0) {
                tw[r] = t1 - t0;
                tr[r] = t2 - t1;
            }
            bytes = buf.size;
            sdc_mesh_free(&back);
            sdc_membuf_free(&buf);
        }
        qsort(tw, (size_t)runs, sizeof *tw, bench_cmp_double);
        qsort(tr, (size_t)runs, sizeof *tr, bench_cmp_double);
        double w = tw[runs / 2], rd = tr[runs / 2], mb = (double)bytes / 1e6;
        printf("%-4s %10.1f %10.1f %9.0f %10.1f %9.0f\n", names[f], mb, w, mb / (w * 1e-3), rd,
               mb / (rd * 1e-3));
    }
    sdc_mesh_free(&m);
    return bad;
}
