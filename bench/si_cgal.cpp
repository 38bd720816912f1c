// si_cgal: cross-check of sdc_si_count against CGAL's Polygon_mesh_processing::
// self_intersections (the reference the paper's SI numbers can be compared with).
//
// C++ is confined to this program; the library stays C11. Built by tests/cli/test_si_cgal.sh
// with g++ when the CGAL headers (Debian libcgal-dev) are present:
//   g++ -O2 -std=c++17 -Iinclude bench/si_cgal.cpp build/release/libsdc.a -fopenmp -lgmp -lmpfr
//
// usage: si_cgal [--perturb EPS SEED] FILE...     meshes (read with sdc_mesh_read)
//        si_cgal --lattice N SEED                 a random soup of small triangles on an N^3
//                                                 integer lattice (N^3 / 2 triangles)
//
// For each mesh: the triangles become a polygon soup, CGAL orients it and builds a
// Surface_mesh (duplicating vertices at non-manifold edges and vertices, as
// orient_polygon_soup does), and self_intersections lists the intersecting face pairs. The
// Surface_mesh is then copied back to an sdc_mesh with the same vertex and face numbering and
// sdc_si_count runs on that, so both see the same adjacency; the pair lists must be equal,
// CGAL's (f, f) entries (degenerate faces) must equal sdc's degenerate count, and the distinct
// faces must equal sdc's si. sdc's count on the original indexing is printed too (it differs
// only where CGAL had to split a non-manifold vertex or edge). Exit status 1 on disagreement.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <vector>

extern "C" {
#include "sdc/mesh.h"
#include "sdc/metrics.h"
}

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef K::Point_3 Point;
typedef CGAL::Surface_mesh<Point> Mesh;
namespace PMP = CGAL::Polygon_mesh_processing;

static int check(const std::string &name, std::vector<Point> pts,
                 std::vector<std::array<std::size_t, 3>> faces, const sdc_mesh *orig)
{
    // sdc on the original indexing (if given)
    sdc_si_result ro = {};
    if (orig && sdc_si_count(orig, 1, &ro, nullptr, nullptr)) {
        std::printf("%s: sdc_si_count failed on the original mesh\n", name.c_str());
        return 1;
    }
    std::vector<std::vector<std::size_t>> soup(faces.size());
    for (std::size_t i = 0; i < faces.size(); i++) soup[i] = { faces[i][0], faces[i][1], faces[i][2] };
    bool manifold_input = PMP::is_polygon_soup_a_polygon_mesh(soup);
    if (!manifold_input) PMP::orient_polygon_soup(pts, soup);
    Mesh sm;
    PMP::polygon_soup_to_polygon_mesh(pts, soup, sm);
    if (sm.number_of_faces() != faces.size()) {
        std::printf("%s: CGAL kept %zu of %zu faces; skipped\n", name.c_str(),
                    (size_t)sm.number_of_faces(), faces.size());
        return 0;
    }
    std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> out;
    PMP::self_intersections(sm, std::back_inserter(out));
    std::set<std::pair<uint32_t, uint32_t>> cg;
    std::set<uint32_t> cg_faces;
    std::size_t cg_self = 0;
    for (auto &p : out) {
        uint32_t a = (uint32_t)p.first.idx(), b = (uint32_t)p.second.idx();
        cg_faces.insert(a);
        cg_faces.insert(b);
        if (a == b) { cg_self++; continue; }
        cg.insert({ std::min(a, b), std::max(a, b) });
    }
    // Copy CGAL's mesh back with its numbering (Surface_mesh indices are dense here).
    sdc_mesh m = {};
    sdc_mesh_reserve(&m, sm.number_of_vertices(), sm.number_of_faces());
    for (Mesh::Vertex_index v : sm.vertices()) {
        const Point &p = sm.point(v);
        if (v.idx() != m.nv) { std::printf("%s: non-dense vertex indices\n", name.c_str()); return 1; }
        sdc_mesh_push_vertex(&m, (float)p.x(), (float)p.y(), (float)p.z());
    }
    for (Mesh::Face_index f : sm.faces()) {
        uint32_t t[3], k = 0;
        for (Mesh::Vertex_index v : CGAL::vertices_around_face(sm.halfedge(f), sm)) t[k++] = (uint32_t)v.idx();
        sdc_mesh_push_triangle(&m, t[0], t[1], t[2]);
    }
    sdc_si_result r = {};
    uint32_t *pairs = nullptr;
    if (sdc_si_count(&m, 2, &r, nullptr, &pairs)) {
        std::printf("%s: sdc_si_count failed\n", name.c_str());
        return 1;
    }
    std::set<std::pair<uint32_t, uint32_t>> ours;
    for (std::size_t i = 0; i < r.pairs; i++) ours.insert({ pairs[2 * i], pairs[2 * i + 1] });
    bool same = ours == cg && cg_self == r.degenerate && cg_faces.size() == r.si;
    std::printf("%-34s nt %6zu %-9s | CGAL pairs %6zu degenerate %4zu faces %6zu | sdc pairs %6zu "
                "degenerate %4zu si %6zu | sdc original si %6zu pairs %6zu | %s\n",
                name.c_str(), faces.size(), manifold_input ? "manifold" : "reoriented", cg.size(),
                cg_self, cg_faces.size(), r.pairs, r.degenerate, r.si, orig ? ro.si : r.si,
                orig ? ro.pairs : r.pairs, same ? "AGREE" : "DISAGREE");
    if (!same) {
        int shown = 0;
        for (auto &p : cg)
            if (!ours.count(p) && shown++ < 5) std::printf("  only CGAL: %u %u\n", p.first, p.second);
        for (auto &p : ours)
            if (!cg.count(p) && shown++ < 10) std::printf("  only sdc:  %u %u\n", p.first, p.second);
    }
    free(pairs);
    sdc_mesh_free(&m);
    return same ? 0 : 1;
}

int main(int argc, char **argv)
{
    double eps = 0;
    unsigned seed = 1;
    int bad = 0, i = 1;
    if (argc >= 4 && !std::strcmp(argv[1], "--lattice")) {
        int n = std::atoi(argv[2]);
        seed = (unsigned)std::atoi(argv[3]);
        std::mt19937 rng(seed);
        // All points of an n^3 integer lattice; each face joins a random point to two points
        // at most 2 steps away per axis: small triangles sharing vertices and edges, with
        // coplanar, collinear, touching and crossing configurations galore.
        std::vector<Point> pts;
        for (int x = 0; x < n; x++)
            for (int y = 0; y < n; y++)
                for (int z = 0; z < n; z++) pts.push_back(Point(x, y, z));
        auto near = [&](std::size_t p) {
            int c[3] = { (int)(p / (n * n)), (int)(p / n % n), (int)(p % n) };
            for (int a = 0; a < 3; a++) c[a] = std::min(n - 1, std::max(0, c[a] + (int)(rng() % 5) - 2));
            return (std::size_t)((c[0] * n + c[1]) * n + c[2]);
        };
        std::vector<std::array<std::size_t, 3>> faces;
        std::set<std::array<std::size_t, 3>> seen;
        std::size_t want = (std::size_t)n * n * n / 2;
        while (faces.size() < want) {
            std::size_t p0 = rng() % pts.size();
            std::array<std::size_t, 3> f = { p0, near(p0), near(p0) };
            if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
            std::array<std::size_t, 3> s = f;
            std::sort(s.begin(), s.end());
            if (seen.count(s)) continue;
            seen.insert(s);
            faces.push_back(f);
        }
        char name[64];
        std::snprintf(name, sizeof name, "lattice n=%d seed=%u", n, seed);
        return check(name, pts, faces, nullptr);
    }
    if (argc >= 4 && !std::strcmp(argv[1], "--perturb")) {
        eps = std::atof(argv[2]);
        seed = (unsigned)std::atoi(argv[3]);
        i = 4;
    }
    for (; i < argc; i++) {
        sdc_mesh m = {};
        sdc_diag d = {};
        if (sdc_mesh_read(&m, argv[i], &d)) {
            std::printf("%s: cannot read: %s\n", argv[i], d.msg);
            bad = 1;
            continue;
        }
        std::mt19937 rng(seed);
        std::uniform_real_distribution<float> u(-1.0f, 1.0f);
        if (eps > 0)
            for (std::size_t k = 0; k < 3 * m.nv; k++) m.verts[k] += (float)eps * u(rng);
        std::vector<Point> pts;
        for (std::size_t k = 0; k < m.nv; k++)
            pts.push_back(Point(m.verts[3 * k], m.verts[3 * k + 1], m.verts[3 * k + 2]));
        std::vector<std::array<std::size_t, 3>> faces;
        bool repeated = false;
        for (std::size_t k = 0; k < m.nt; k++) {
            uint32_t *t = m.tris + 3 * k;
            if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) repeated = true;
            faces.push_back({ t[0], t[1], t[2] });
        }
        std::string name = argv[i];
        std::size_t slash = name.rfind('/');
        if (slash != std::string::npos) name = name.substr(slash + 1);
        if (eps > 0) name += " +noise";
        if (repeated) std::printf("%s: has triangles with a repeated index; skipped\n", name.c_str());
        else bad |= check(name, pts, faces, &m);
        sdc_mesh_free(&m);
    }
    return bad;
}
