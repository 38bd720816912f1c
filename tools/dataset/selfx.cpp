// selfx: does a closed triangle mesh (OFF) self-intersect? Built by tools/dataset/build.
// Usage: selfx MESH.off   -> prints "selfx 0" or "selfx 1" (exit 0), exit 2 on read failure.
// Uses CGAL::Polygon_mesh_processing::does_self_intersect (exact predicates, Epick kernel):
// triangles that share a vertex or an edge count only if they meet elsewhere.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>
#include <iostream>

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef CGAL::Surface_mesh<K::Point_3> Mesh;
namespace PMP = CGAL::Polygon_mesh_processing;

int main(int argc, char **argv) {
    if (argc != 2) {
        std::cerr << "usage: selfx MESH.off\n";
        return 2;
    }
    Mesh m;
    if (!CGAL::IO::read_polygon_mesh(argv[1], m) || m.is_empty() || !CGAL::is_triangle_mesh(m)) {
        std::cerr << "selfx: cannot read a triangle mesh from " << argv[1] << "\n";
        return 2;
    }
    bool si = PMP::does_self_intersect(m);
    std::cout << "selfx " << (si ? 1 : 0) << "\n";
    return 0;
}
