// selfx: self-intersection filter (and optional repair by union) for closed triangle meshes.
// Built by tools/dataset/build with g++ against Debian's header-only libcgal-dev.
//
//   selfx MESH.off                -> "selfx 0" (no self-intersection) or "selfx 1"
//   selfx MESH.off --union OUT.off
//       as above, but when the mesh self-intersects only because several closed, outward,
//       individually non-self-intersecting shells overlap, replace it by their union
//       (CGAL corefinement, exact predicates) and print "selfx union K" (K shells merged)
//       after checking that the union itself does not self-intersect; OUT.off is written
//       to OUT.off.tmp.off first and renamed.
// Exit status 0 when a verdict was printed, 2 when the mesh cannot be read.
// CGAL::Polygon_mesh_processing::does_self_intersect: triangles sharing a vertex or an edge
// count only if they also meet elsewhere.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef CGAL::Surface_mesh<K::Point_3> Mesh;
namespace PMP = CGAL::Polygon_mesh_processing;

static int verdict(const char *v) {
    std::cout << "selfx " << v << "\n";
    return 0;
}

int main(int argc, char **argv) {
    std::string out;
    if (argc == 4 && std::string(argv[2]) == "--union") {
        out = argv[3];
    } else if (argc != 2) {
        std::cerr << "usage: selfx MESH.off [--union OUT.off]\n";
        return 2;
    }
    Mesh m;
    if (!CGAL::IO::read_polygon_mesh(argv[1], m) || m.is_empty() || !CGAL::is_triangle_mesh(m)) {
        std::cerr << "selfx: cannot read a triangle mesh from " << argv[1] << "\n";
        return 2;
    }
    if (!PMP::does_self_intersect(m))
        return verdict("0");
    if (out.empty())
        return verdict("1");

    std::vector<Mesh> parts;
    PMP::split_connected_components(m, parts);
    if (parts.size() < 2) {
        std::cerr << "selfx: no union: one shell\n";
        return verdict("1");
    }
    for (const Mesh &p : parts) {
        if (!CGAL::is_closed(p) || PMP::does_self_intersect(p) || PMP::volume(p) <= 0) {
            std::cerr << "selfx: no union: a shell " << (!CGAL::is_closed(p) ? "is open"
                : PMP::volume(p) <= 0 ? "is a cavity" : "self-intersects") << "\n";
            return verdict("1");  // a shell that is itself broken, or a cavity: no repair
        }
    }
    Mesh acc = parts[0];
    for (size_t i = 1; i < parts.size(); ++i) {
        Mesh res;
        Mesh b = parts[i];
        bool ok = false;
        try {
            ok = PMP::corefine_and_compute_union(acc, b, res);
        } catch (...) {
            ok = false;
        }
        if (!ok) {
            std::cerr << "selfx: no union: corefinement failed\n";
            return verdict("1");
        }
        acc = std::move(res);
    }
    acc.collect_garbage();
    if (!CGAL::is_closed(acc) || PMP::does_self_intersect(acc)) {
        std::cerr << "selfx: no union: the union is open or self-intersects\n";
        return verdict("1");
    }
    std::string tmp = out + ".tmp.off";  // the writer picks the format by extension
    if (!CGAL::IO::write_polygon_mesh(tmp, acc, CGAL::parameters::stream_precision(17))) {
        std::remove(tmp.c_str());
        return verdict("1");
    }
    if (std::rename(tmp.c_str(), out.c_str()) != 0)
        return verdict("1");
    std::cout << "selfx union " << parts.size() << "\n";
    return 0;
}
