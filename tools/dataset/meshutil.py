"""Mesh reading, welding, closedness/orientation checks and fingerprints for the dataset builder.

Pure numpy + scipy (Debian python3-numpy, python3-scipy). Triangles are (T,3) int64 arrays
indexing (V,3) float64 vertices.
"""
import hashlib
import io
import os

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


# ---------------------------------------------------------------------------------------------
# Readers and writers

def _fan(poly):
    return [(poly[0], poly[i], poly[i + 1]) for i in range(1, len(poly) - 1)]


def read_obj_bytes(data):
    """Vertices and triangles of a Wavefront OBJ (v and f lines only; polygons fan-triangulated;
    negative indices resolved; groups/materials/normals/uvs ignored)."""
    verts, faces = [], []
    for line in data.decode("latin-1").splitlines():
        if line.startswith("v "):
            p = line.split()
            verts.append((float(p[1]), float(p[2]), float(p[3])))
        elif line.startswith("f "):
            idx = []
            for tok in line.split()[1:]:
                i = int(tok.split("/")[0])
                idx.append(i - 1 if i > 0 else len(verts) + i)
            if len(idx) >= 3:
                faces.extend(_fan(idx))
    return np.asarray(verts, np.float64).reshape(-1, 3), np.asarray(faces, np.int64).reshape(-1, 3)


def read_off_bytes(data):
    toks = data.decode("latin-1").split("\n")
    words = []
    for line in toks:
        line = line.split("#")[0].strip()
        if line:
            words.extend(line.split())
    if not words[0].upper().endswith("OFF"):
        raise ValueError("not an OFF file")
    pos = 1
    nv, nf = int(words[pos]), int(words[pos + 1])
    pos += 3
    v = np.asarray(words[pos:pos + 3 * nv], np.float64).reshape(nv, 3)
    pos += 3 * nv
    faces = []
    for _ in range(nf):
        k = int(words[pos])
        faces.extend(_fan([int(w) for w in words[pos + 1:pos + 1 + k]]))
        pos += 1 + k
    return v, np.asarray(faces, np.int64).reshape(-1, 3)


def read_stl_bytes(data):
    if len(data) >= 84:
        n = int.from_bytes(data[80:84], "little")
        if 84 + 50 * n == len(data):
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                      ("a", "<u2")]), count=n, offset=84)
            tri = rec["v"].astype(np.float64).reshape(-1, 3)
            return weld_exact(tri, np.arange(3 * n, dtype=np.int64).reshape(n, 3))
    vs = [tuple(map(float, l.split()[1:4])) for l in data.decode("latin-1").splitlines()
          if l.strip().startswith("vertex")]
    tri = np.asarray(vs, np.float64).reshape(-1, 3)
    return weld_exact(tri, np.arange(len(tri), dtype=np.int64).reshape(-1, 3))


def read_mesh(path):
    with open(path, "rb") as f:
        data = f.read()
    if path.endswith(".gz"):
        import gzip
        data = gzip.decompress(data)
        path = path[:-3]
    ext = os.path.splitext(path)[1].lower()
    if ext == ".obj":
        return read_obj_bytes(data)
    if ext == ".off":
        return read_off_bytes(data)
    if ext == ".stl":
        return read_stl_bytes(data)
    raise ValueError("unknown mesh format: " + path)


def write_off_atomic(path, v, f):
    """Write an OFF file through a temp file + rename (all-or-nothing)."""
    buf = io.StringIO()
    buf.write("OFF\n%d %d 0\n" % (len(v), len(f)))
    np.savetxt(buf, v, fmt="%.9g")
    np.savetxt(buf, np.hstack([np.full((len(f), 1), 3, np.int64), f]), fmt="%d")
    atomic_write(path, buf.getvalue().encode())


def atomic_write(path, data):
    tmp = "%s.tmp.%d" % (path, os.getpid())
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------
# Cleaning

def weld_exact(v, f):
    """Merge bit-identical vertex positions and drop unreferenced vertices."""
    if len(v) == 0:
        return v, f
    u, inv = np.unique(v, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    return compact(u, inv[f])


def weld_tol(v, f, rel=1e-7):
    """Merge vertices that fall in the same cell of a grid with spacing rel * bbox diagonal."""
    d = float(np.linalg.norm(v.max(0) - v.min(0))) if len(v) else 0.0
    if d == 0:
        return v, f
    q = np.round((v - v.min(0)) / (rel * d)).astype(np.int64)
    _, first, inv = np.unique(q, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    return compact(v[first], inv[f])


def compact(v, f):
    used = np.zeros(len(v), bool)
    used[f.reshape(-1)] = True
    remap = np.cumsum(used) - 1
    return v[used], remap[f]


def drop_index_degenerate(f):
    bad = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    return f[~bad], int(bad.sum())


def tri_areas(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


# ---------------------------------------------------------------------------------------------
# Topology

def _edges(f):
    """Directed half-edges (a->b) of every triangle, face index of each."""
    he = f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    fid = np.repeat(np.arange(len(f)), 3)
    return he, fid


def face_components(f, nv):
    """Connected components of triangles joined across shared (undirected) edges."""
    he, fid = _edges(f)
    key = np.minimum(he[:, 0], he[:, 1]) * nv + np.maximum(he[:, 0], he[:, 1])
    order = np.argsort(key, kind="stable")
    ks, fs = key[order], fid[order]
    same = ks[1:] == ks[:-1]
    a, b = fs[:-1][same], fs[1:][same]
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(len(f), len(f)))
    return connected_components(g, directed=False)


def orient_consistently(f, nv):
    """Flip triangles so that every interior edge is traversed once in each direction.
    Assumes every undirected edge has exactly two incident faces. Returns (f, ok, flipped)."""
    he, fid = _edges(f)
    if len(np.unique(he[:, 0] * nv + he[:, 1])) == len(he):
        return f.copy(), True, 0  # already consistent: every directed edge appears once
    lo, hi = np.minimum(he[:, 0], he[:, 1]), np.maximum(he[:, 0], he[:, 1])
    fwd = he[:, 0] < he[:, 1]
    key = lo * nv + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    # pairs (faces sharing an edge) and whether they traverse it in the same direction
    p0, p1 = order[0::2], order[1::2]
    assert np.all(ks[0::2] == ks[1::2])
    fa, fb = fid[p0], fid[p1]
    same_dir = fwd[p0] == fwd[p1]  # same direction -> they need opposite flip states
    nf = len(f)
    adj = [[] for _ in range(nf)]
    for a, b, s in zip(fa.tolist(), fb.tolist(), same_dir.tolist()):
        adj[a].append((b, s))
        adj[b].append((a, s))
    state = np.full(nf, -1, np.int8)
    ok = True
    for s0 in range(nf):
        if state[s0] >= 0:
            continue
        state[s0] = 0
        stack = [s0]
        while stack:
            x = stack.pop()
            for y, s in adj[x]:
                want = state[x] ^ (1 if s else 0)
                if state[y] < 0:
                    state[y] = want
                    stack.append(y)
                elif state[y] != want:
                    ok = False
    flip = state == 1
    g = f.copy()
    g[flip] = g[flip][:, ::-1]
    return g, ok, int(flip.sum())


def signed_volume(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def winding_number(v, f, p):
    """Generalised winding number of point p with respect to triangles f (van Oosterom-Strackee)."""
    a, b, c = v[f[:, 0]] - p, v[f[:, 1]] - p, v[f[:, 2]] - p
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la \
        + np.einsum("ij,ij->i", c, a) * lb
    return float(np.arctan2(num, den).sum() / (2 * np.pi))


def nonmanifold_vertices(f, nv):
    """Vertices whose incident triangles form more than one edge-connected fan."""
    he, fid = _edges(f)
    nf = len(f)
    corner = np.arange(3 * nf).reshape(nf, 3)  # corner id of (face, local vertex)
    # half-edge i of face t goes from local vertex i to (i+1)%3
    src_c = corner.reshape(-1)
    dst_c = corner[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(he[:, 0], he[:, 1]), np.maximum(he[:, 0], he[:, 1])
    key = lo * nv + hi
    order = np.argsort(key, kind="stable")
    p0, p1 = order[0::2], order[1::2]
    # corners of the same vertex across the shared edge
    fwd0 = he[p0, 0] == lo[p0]
    fwd1 = he[p1, 0] == lo[p1]
    lo0 = np.where(fwd0, src_c[p0], dst_c[p0])
    hi0 = np.where(fwd0, dst_c[p0], src_c[p0])
    lo1 = np.where(fwd1, src_c[p1], dst_c[p1])
    hi1 = np.where(fwd1, dst_c[p1], src_c[p1])
    a = np.concatenate([lo0, hi0])
    b = np.concatenate([lo1, hi1])
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(3 * nf, 3 * nf))
    _, lab = connected_components(g, directed=False)
    vert_of_corner = f.reshape(-1)
    pairs = np.unique(np.stack([vert_of_corner, lab], 1), axis=0)
    fans = np.bincount(pairs[:, 0], minlength=nv)
    return int((fans > 1).sum())


def check_and_repair(v, f, max_components=256):
    """Closedness filter. Returns (v, f, info) with info['ok'] and info['reason'].

    closed := every undirected edge has exactly two incident triangles, no vertex is pinched
    (one fan per vertex), and the triangles can be oriented consistently; the mesh is then
    re-oriented consistently with outward normals (shells nested an odd number of times inside
    other shells face inward)."""
    info = {"ok": False, "reason": ""}
    v, f = weld_exact(v, f)
    f, ndeg = drop_index_degenerate(f)
    v, f = compact(v, f) if len(f) else (v, f)
    info["collapsed_triangles"] = ndeg
    nv, nf = len(v), len(f)
    info["vertices"], info["triangles"] = nv, nf
    if nf < 4:
        info["reason"] = "empty"
        return v, f, info
    if not np.all(np.isfinite(v)):
        info["reason"] = "non-finite"
        return v, f, info
    # duplicated triangles (same vertex set)
    sf = np.sort(f, axis=1)
    if len(np.unique(sf, axis=0)) != nf:
        info["reason"] = "duplicate-triangles"
        return v, f, info
    he, _ = _edges(f)
    key = np.minimum(he[:, 0], he[:, 1]) * nv + np.maximum(he[:, 0], he[:, 1])
    _, cnt = np.unique(key, return_counts=True)
    nb, nnm = int((cnt == 1).sum()), int((cnt > 2).sum())
    info["boundary_edges"], info["nonmanifold_edges"] = nb, nnm
    if nb or nnm:
        info["reason"] = "open" if nb else "nonmanifold-edges"
        return v, f, info
    nmv = nonmanifold_vertices(f, nv)
    info["nonmanifold_vertices"] = nmv
    if nmv:
        info["reason"] = "nonmanifold-vertices"
        return v, f, info
    area = tri_areas(v, f)
    diag = float(np.linalg.norm(v.max(0) - v.min(0)))
    if np.any(area <= 1e-14 * diag * diag):
        info["reason"] = "zero-area-triangles"
        info["zero_area_triangles"] = int((area <= 1e-14 * diag * diag).sum())
        return v, f, info
    g, ok, nflip = orient_consistently(f, nv)
    info["reoriented_triangles"] = nflip
    if not ok:
        info["reason"] = "non-orientable"
        return v, f, info
    ncomp, lab = face_components(g, nv)
    info["components"] = int(ncomp)
    if ncomp > max_components:
        info["reason"] = "too-many-components"
        return v, f, info
    # outward orientation per shell, accounting for nesting
    comps = [np.nonzero(lab == c)[0] for c in range(ncomp)]
    for c, idx in enumerate(comps):
        if signed_volume(v, g[idx]) < 0:
            g[idx] = g[idx][:, ::-1]
    if ncomp > 1:
        # shell c is nested in shell d when every probe vertex of c is inside d (overlapping
        # parts are not nested: some of their vertices are outside)
        depth = np.zeros(ncomp, int)
        for c, idx in enumerate(comps):
            vs = np.unique(g[idx])
            probes = v[vs[np.linspace(0, len(vs) - 1, min(16, len(vs))).astype(int)]]
            for d, jdx in enumerate(comps):
                if d != c and all(winding_number(v, g[jdx], p) > 0.5 for p in probes):
                    depth[c] += 1
        for c, idx in enumerate(comps):
            if depth[c] % 2 == 1:
                g[idx] = g[idx][:, ::-1]
        info["cavities"] = int((depth % 2 == 1).sum())
    vol = signed_volume(v, g)
    info["volume_rel"] = vol / diag ** 3
    if vol <= 1e-9 * diag ** 3:
        info["reason"] = "zero-volume"
        return v, g, info
    info["euler"] = int(nv - nf * 3 // 2 + nf)
    info["area_rel"] = float(area.sum() / diag ** 2)
    info["ok"] = True
    return v, g, info


# ---------------------------------------------------------------------------------------------
# Fingerprints (duplicate detection)

def normalised(v):
    lo, hi = v.min(0), v.max(0)
    d = float(np.linalg.norm(hi - lo)) or 1.0
    return (v - 0.5 * (lo + hi)) / d


def fingerprint(v, f):
    """Exact-geometry fingerprint, invariant to translation, uniform scale, vertex and face
    order: sha1 of the sorted quantised (1e-5 of the bbox diagonal) normalised vertices
    plus the triangle count."""
    q = np.round(normalised(v) * 1e5).astype(np.int64)
    q = q[np.lexsort(q.T[::-1])]
    h = hashlib.sha1(q.tobytes())
    h.update(str(len(f)).encode())
    return h.hexdigest()


def shape_signature(v, f):
    """Coarse signature for near-duplicate tests: counts, relative area and volume."""
    d = float(np.linalg.norm(v.max(0) - v.min(0))) or 1.0
    return (len(v), len(f), float(tri_areas(v, f).sum() / d ** 2),
            float(abs(signed_volume(v, f)) / d ** 3))
