"""Checks of the dataset builder's closedness filter and repairs: /usr/bin/python3 test_meshutil.py"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import csggen  # noqa: E402
import meshutil as m  # noqa: E402

CUBE_V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
CUBE_F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                   [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])


def cube(lo, size):
    return CUBE_V * size + lo, CUBE_F.copy()


def cat(*ms):
    vs, fs, n = [], [], 0
    for v, f in ms:
        vs.append(v)
        fs.append(f + n)
        n += len(v)
    return np.vstack(vs), np.vstack(fs)


def main():
    v, f = cube(0, 1)
    sv = m.signed_volume(v, f)
    if sv < 0:  # make the fixture outward
        f = f[:, ::-1]
    v2, f2, i = m.check_and_repair(v, f)
    assert i["ok"] and i["components"] == 1 and abs(m.signed_volume(v2, f2) - 1) < 1e-12, i
    # flipped triangle -> re-oriented
    g = f.copy()
    g[3] = g[3][::-1]
    _, f2, i = m.check_and_repair(v, g)
    assert i["ok"] and i["reoriented_triangles"] in (1, 11), i
    # everything inward -> outward
    v2, f2, i = m.check_and_repair(v, f[:, ::-1])
    assert i["ok"] and m.signed_volume(v2, f2) > 0
    # open
    _, _, i = m.check_and_repair(v, f[1:])
    assert not i["ok"] and i["reason"] == "open", i
    # duplicated triangle
    _, _, i = m.check_and_repair(v, np.vstack([f, f[:1]]))
    assert not i["ok"] and i["reason"] == "duplicate-triangles", i
    # split vertices (as in STL) are welded
    tri = v[f].reshape(-1, 3)
    _, _, i = m.check_and_repair(tri, np.arange(len(tri)).reshape(-1, 3))
    assert i["ok"] and i["vertices"] == 8, i
    # nested cube: a cavity, faces inward; volume 1 - 0.125
    outer = (v, f)
    inner = (CUBE_V * 0.5 + 0.25, f.copy())
    v2, f2, i = m.check_and_repair(*cat(outer, inner))
    assert i["ok"] and i["cavities"] == 1 and abs(m.signed_volume(v2, f2) - 0.875) < 1e-12, i
    # overlapping cubes: not nested, both outward
    v2, f2, i = m.check_and_repair(*cat(outer, (CUBE_V + 0.5, f.copy())))
    assert i["ok"] and i["cavities"] == 0 and abs(m.signed_volume(v2, f2) - 2) < 1e-12, i
    # two cubes sharing an edge -> non-manifold edge
    _, _, i = m.check_and_repair(*cat(outer, (CUBE_V + [1, 1, 0], f.copy())))
    assert not i["ok"] and i["reason"] in ("nonmanifold-edges", "nonmanifold-vertices"), i
    # two cubes sharing a corner only -> pinched vertex
    _, _, i = m.check_and_repair(*cat(outer, (CUBE_V + [1, 1, 1], f.copy())))
    assert not i["ok"] and i["reason"] == "nonmanifold-vertices", i
    # fingerprint: invariant to translation, scale and order
    a = m.fingerprint(v, f)
    perm = np.random.default_rng(0).permutation(8)
    inv = np.argsort(perm)
    assert m.fingerprint(v[perm] * 3 + 7, inv[f]) == a
    assert m.fingerprint(v * [1, 1, 2], f) != a
    # OBJ parser: quads, negative indices, v/vt/vn
    v3, f3 = m.read_obj_bytes(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1/1 2/2/2 3 4\nf -4 -2 -1\n")
    assert len(v3) == 4 and f3.tolist() == [[0, 1, 2], [0, 2, 3], [0, 2, 3]]
    # the CSG generator is deterministic
    assert csggen.part_scad(5) == csggen.part_scad(5) != csggen.part_scad(6)
    print("test_meshutil: ok")


if __name__ == "__main__":
    main()
