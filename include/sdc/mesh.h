/* sdc/mesh.h - indexed triangle meshes, their file formats and topology statistics.
 *
 * An sdc_mesh holds nv float32 vertices (xyz interleaved) and nt triangles of uint32 vertex
 * indices, counter-clockwise seen from outside (outward normals by the right-hand rule).
 *
 * Formats read (safe for untrusted input; every failure fills `diag` with line/offset):
 *  - OBJ: v and f records; polygons fan-triangulated; negative (relative) indices; v/vt/vn
 *    forms; vt, vn, groups, materials and other records ignored. Binary content (a NUL or
 *    another control byte but tab, LF, VT, FF, CR) and an empty or all-blank file are
 *    SDC_ERR_FORMAT; a file of comments only is an empty mesh.
 *  - PLY: ascii, binary_little_endian, binary_big_endian; any vertex property order (x, y, z
 *    picked by name, any scalar type); face list "vertex_indices" or "vertex_index" with any
 *    count and index types; other elements and properties skipped.
 *  - STL: ascii and binary (told apart by content, not by the "solid" prefix alone); vertices
 *    welded by exact position.
 *  - OFF: optional comments, polygons fan-triangulated, optional colour columns ignored.
 * Formats written: OBJ (text), binary little-endian PLY, binary STL, OFF (text).
 * Index out of range, non-finite coordinates and more than 2^32-1 vertices are errors. Faces
 * with fewer than 3 vertices are errors; degenerate triangles (repeated index) are kept. */
#ifndef SDC_MESH_H
#define SDC_MESH_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/status.h"
#include "sdc/io.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sdc_mesh {
    size_t nv;          /* vertex count */
    size_t nt;          /* triangle count */
    float *verts;       /* nv*3 floats, owned */
    uint32_t *tris;     /* nt*3 indices < nv, owned */
    size_t cap_v, cap_t; /* allocated capacity (vertices, triangles) */
} sdc_mesh;

/* Zero-initialising an sdc_mesh gives a valid empty mesh. Functions that fill one follow the
 * output-struct rule of sdc/status.h. */
void sdc_mesh_free(sdc_mesh *m);
/* Ensures capacity for at least nv vertices and nt triangles (keeps contents). */
sdc_status sdc_mesh_reserve(sdc_mesh *m, size_t nv, size_t nt);
/* Appends; amortised O(1). Index validity is the caller's contract. */
sdc_status sdc_mesh_push_vertex(sdc_mesh *m, float x, float y, float z);
sdc_status sdc_mesh_push_triangle(sdc_mesh *m, uint32_t a, uint32_t b, uint32_t c);
/* Bounding box of the vertices; returns SDC_ERR_INVALID for an empty mesh. */
sdc_status sdc_mesh_bounds(const sdc_mesh *m, double lo[3], double hi[3]);

typedef enum sdc_mesh_format {
    SDC_MESH_FORMAT_UNKNOWN = 0,
    SDC_MESH_FORMAT_OBJ,
    SDC_MESH_FORMAT_PLY,
    SDC_MESH_FORMAT_STL,
    SDC_MESH_FORMAT_OFF
} sdc_mesh_format;

/* Format from a path's extension (case-insensitive .obj .ply .stl .off), else UNKNOWN. */
sdc_mesh_format sdc_mesh_format_from_path(const char *path);

/* Format from the first bytes of a file's content: "ply" magic; binary STL (84 + 50 n bytes)
 * or a "solid" line; an [ST][C][N]OFF keyword; OBJ records (v, vn, vt, f, o, g, #, ...);
 * else UNKNOWN. Reads at most `size` bytes. */
sdc_mesh_format sdc_mesh_format_from_content(const void *data, size_t size);

/* Checks what every writer requires: nv < 2^32, every index < nv, every coordinate finite.
 * Returns SDC_OK, SDC_ERR_INVALID (with diag naming the first bad triangle or vertex) or
 * SDC_ERR_RANGE. */
sdc_status sdc_mesh_validate(const sdc_mesh *m, sdc_diag *diag);

/* Readers. On success *m owns new storage (its previous contents are not freed: pass an empty
 * or zeroed mesh); on failure *m is zeroed. `data` need not be NUL-terminated; nothing outside
 * [data, data + size) is read. Text-format messages start with "line N: ". */
sdc_status sdc_mesh_read_obj_mem(sdc_mesh *m, const void *data, size_t size, sdc_diag *diag);
sdc_status sdc_mesh_read_ply_mem(sdc_mesh *m, const void *data, size_t size, sdc_diag *diag);
sdc_status sdc_mesh_read_stl_mem(sdc_mesh *m, const void *data, size_t size, sdc_diag *diag);
sdc_status sdc_mesh_read_off_mem(sdc_mesh *m, const void *data, size_t size, sdc_diag *diag);
sdc_status sdc_mesh_read_mem(sdc_mesh *m, sdc_mesh_format fmt, const void *data, size_t size,
                             sdc_diag *diag);
/* Reads a file; the format comes from the extension, else from the content. */
sdc_status sdc_mesh_read(sdc_mesh *m, const char *path, sdc_diag *diag);

/* Writers (sink front ends, and an atomic path front end choosing by extension). Each refuses
 * a mesh failing sdc_mesh_validate before writing anything. Text floats use the fewest of 7,
 * 8 or 9 significant digits that read back to the same float, so every format round-trips
 * vertices bit-exactly. PLY: binary_little_endian, float x y z, "list uchar int
 * vertex_indices" (so nv <= 2^31). STL: binary, per-face normals from the vertices (zero for
 * degenerate triangles), 80-byte header not starting with "solid". sdc_mesh_write fails with
 * SDC_ERR_INVALID for an extension other than .obj .ply .stl .off. */
sdc_status sdc_mesh_write_obj_sink(const sdc_mesh *m, sdc_sink *sink);
sdc_status sdc_mesh_write_ply_sink(const sdc_mesh *m, sdc_sink *sink);
sdc_status sdc_mesh_write_stl_sink(const sdc_mesh *m, sdc_sink *sink);
sdc_status sdc_mesh_write_off_sink(const sdc_mesh *m, sdc_sink *sink);
sdc_status sdc_mesh_write_sink(const sdc_mesh *m, sdc_mesh_format fmt, sdc_sink *sink);
sdc_status sdc_mesh_write(const sdc_mesh *m, const char *path, sdc_diag *diag);

/* Topology statistics, by undirected edge (a pair of vertex indices):
 *  boundary edges: used by exactly one triangle; nonmanifold edges: used by three or more;
 *  misoriented edges: used by exactly two triangles traversing it in the same direction;
 *  components: connected components of triangles sharing a vertex (isolated vertices are not
 *  counted); euler: V - E + F over referenced vertices; degenerate: triangles with a repeated
 *  index. A closed, oriented 2-manifold has boundary = nonmanifold = misoriented = 0. */
typedef struct sdc_mesh_topology {
    size_t edges;
    size_t boundary_edges;
    size_t nonmanifold_edges;
    size_t misoriented_edges;
    size_t components;
    size_t degenerate_triangles;
    size_t referenced_vertices;
    long long euler;
} sdc_mesh_topology;

sdc_status sdc_mesh_topology_compute(const sdc_mesh *m, sdc_mesh_topology *out);

/* ---- Welding ------------------------------------------------------------------------------
 * sdc_mesh_weld merges vertices at exactly the same position (bitwise, except that -0 and +0
 * are the same) into the first of them, keeping the vertices in order of first occurrence, and
 * drops the triangles that then have two equal corners (zero-area slivers), keeping the order
 * of the others. Marching Cubes puts a vertex exactly on every grid node whose value equals the
 * level, once per crossed edge at that node, so its mesh holds coincident vertices and
 * zero-area triangles there (docs/mc.md); `sdc mesh --method mc` welds them by default.
 * Errors: SDC_ERR_INVALID (NULL, a triangle index >= nv; the mesh is then unchanged),
 * SDC_ERR_NOMEM (unchanged). In place; no reallocation of the mesh's arrays. */
typedef struct sdc_mesh_weld_stats {
    size_t merged_vertices;   /* vertices removed as duplicates of an earlier one */
    size_t dropped_triangles; /* triangles removed for two equal corners */
} sdc_mesh_weld_stats;

sdc_status sdc_mesh_weld(sdc_mesh *m, sdc_mesh_weld_stats *stats);

/* sdc_mesh_weld for a Marching Cubes mesh of a grid of dims nodes at origin + spacing * n
 * (sdc_grid's geometry), as sdc_mc_extract makes it, free_vertices being its interior
 * vertices (sdc_mc_stats.interior_vertices): the same result and stats, but only the vertices
 * that can have a twin are hashed, those with all three coordinates on node coordinates (a
 * node on the level, or a crossing rounded onto one) or exactly one (an interior vertex on a
 * cell face), so a mesh without exact-level nodes costs a pass over its vertices (weld.c gives
 * the proof). The function checks what the proof needs (node coordinates strictly increasing
 * in float32 per axis, exactly nv - free_vertices vertices with >= 2 node coordinates) and
 * otherwise welds as sdc_mesh_weld does; for a mesh that is not MC's output of that grid the
 * result may differ from sdc_mesh_weld's. Errors as sdc_mesh_weld's (also SDC_ERR_INVALID for
 * NULL dims, origin or spacing); in place. */
sdc_status sdc_mesh_weld_grid(sdc_mesh *m, const size_t dims[3], const double origin[3],
                              const double spacing[3], size_t free_vertices,
                              sdc_mesh_weld_stats *stats);

#ifdef __cplusplus
}
#endif
#endif
