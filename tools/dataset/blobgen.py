#!/usr/bin/python3
"""Procedural smooth, organic solids for the training set (the 'blob' source).

The CAD-heavy sources (kicad, csg, occt) are almost all planes, cylinders and sharp edges; a
mesher trained only on them smooths curved surfaces badly. This generator makes smooth shapes
with organic structure from a seed, deterministically:

  creature  a body (ellipsoid) with 2-7 tapered limbs (capsules whose radius varies along them),
            each attached to the body or to an earlier limb, joined by a smooth minimum, so the
            joints are fillets rather than creases; sometimes a head (sphere) at a limb's end
  blob      a star-shaped solid: the unit sphere with 3-12 Gaussian bumps and dents of random
            width on its radius, scaled to an ellipsoid

Every kind gets a low-amplitude smooth displacement (two sinusoidal octaves) so no surface is
exactly quadric, and a random rotation. The implicit function (not a distance; only its zero
set matters) is sampled on a 160^3 grid over a cube around the shape and meshed by
'sdc mesh --method mc' (MC33, closed and manifold away from the grid boundary); the dataset
pipeline then checks closedness, connectivity and self-intersections as for every source.

Usage: blobgen.py SEED OUT.off --sdc PATH   (or: blobgen.py SEED  -- prints the parameters)
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

RES = 160


def _rot(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _smin(a, b, k):
    """Polynomial smooth minimum (fillet radius about k)."""
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1 - h) + a * h - k * h * (1 - h)


def _capsule(p, a, b, ra, rb):
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    q = a + t[..., None] * ab
    return np.linalg.norm(p - q, axis=-1) - (ra + (rb - ra) * t)


def _ellipsoid(p, c, R, radii):
    # first-order distance estimate of an ellipsoid (exact zero set)
    q = (p - c) @ R
    k0 = np.linalg.norm(q / radii, axis=-1)
    k1 = np.linalg.norm(q / (radii * radii), axis=-1)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)


def params(seed):
    rng = np.random.default_rng(1000003 + seed)
    kind = ["creature", "creature", "blob"][seed % 3]
    P = {"seed": seed, "kind": kind, "R": _rot(rng).tolist()}
    if kind == "creature":
        radii = rng.uniform(0.25, 0.55, 3)
        P["body"] = radii.tolist()
        R = _rot(rng)
        P["bodyR"] = R.tolist()
        limbs, ends = [], []
        for i in range(int(rng.integers(2, 8))):
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            if ends and rng.random() < 0.35:
                a, ra0 = ends[int(rng.integers(len(ends)))]
                ra = ra0 * rng.uniform(0.7, 1.0)
            else:
                a = R @ (d * radii * 0.8)
                ra = rng.uniform(0.06, 0.16)
            ln = rng.uniform(0.25, 0.6)
            dd = d + rng.normal(scale=0.5, size=3)
            dd /= np.linalg.norm(dd)
            b = a + ln * dd
            rb = ra * rng.uniform(0.3, 1.1)
            limbs.append([a.tolist(), b.tolist(), ra, rb])
            ends.append((b, rb))
        P["limbs"] = limbs
        P["head"] = None
        if rng.random() < 0.5:
            b, rb = ends[int(rng.integers(len(ends)))]
            P["head"] = [b.tolist(), float(max(rb * 2.0, 0.12))]
        P["k"] = float(rng.uniform(0.05, 0.14))
    elif kind == "blob":
        n = int(rng.integers(3, 13))
        dirs = rng.normal(size=(n, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        P["bumps"] = [[dirs[i].tolist(), float(rng.uniform(-0.35, 0.6)),
                       float(rng.uniform(0.25, 0.9))] for i in range(n)]
        P["scale"] = rng.uniform(0.5, 1.0, 3).tolist()
    P["disp"] = [[rng.normal(size=3).tolist(), float(rng.uniform(0, 6.3))] for _ in range(4)]
    P["disp_amp"] = float(rng.uniform(0.0, 0.025))
    return P


def field(P, p):
    """Implicit function of the shape at points p (..., 3), negative inside."""
    p = p @ np.array(P["R"])
    kind = P["kind"]
    if kind == "creature":
        f = _ellipsoid(p, np.zeros(3), np.array(P["bodyR"]), np.array(P["body"]))
        for a, b, ra, rb in P["limbs"]:
            f = _smin(f, _capsule(p, np.array(a), np.array(b), ra, rb), P["k"])
        if P["head"]:
            c, r = P["head"]
            f = _smin(f, np.linalg.norm(p - np.array(c), axis=-1) - r, P["k"])
    elif kind == "blob":
        q = p / np.array(P["scale"])
        r = np.linalg.norm(q, axis=-1)
        u = q / np.maximum(r, 1e-12)[..., None]
        rad = np.ones(r.shape)
        for d, amp, w in P["bumps"]:
            rad += amp * np.exp(-(1.0 - u @ np.array(d)) / (w * w * 0.5))
        rad = np.maximum(rad, 0.3)
        f = (r - rad) * np.min(P["scale"])
    for k, ph in P["disp"]:
        f = f + P["disp_amp"] * np.sin(p @ (np.array(k) * 3.0) + ph)
    return f


def make(seed, out, sdc):
    P = params(seed)
    # bounding cube: sample coarsely, find the inside region, pad
    g = np.linspace(-2.0, 2.0, 48)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1)
    inside = field(P, pts) < 0
    if not inside.any():
        raise RuntimeError("empty shape")
    idx = np.argwhere(inside)
    lo, hi = g[idx.min(0)], g[idx.max(0)]
    c = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo).max() + 0.2
    lo, hi = c - half, c + half
    ax = [np.linspace(lo[i], hi[i], RES) for i in range(3)]
    grid = np.empty((RES, RES, RES), np.float32)
    for i in range(RES):  # slab by slab: bounded memory
        pts = np.stack(np.meshgrid(ax[0][i:i + 1], ax[1], ax[2], indexing="ij"), -1)
        grid[i] = field(P, pts)[0]
    # keep every node off the zero level by 1/500 cell: a crossing at (or within float
    # rounding of) a node makes coincident MC vertices and zero-area triangles
    small = 0.002 * (hi - lo).max() / (RES - 1)
    grid = np.where(np.abs(grid) < small, np.where(grid < 0, -small, small), grid).astype(np.float32)
    with tempfile.TemporaryDirectory() as td:
        npy = os.path.join(td, "g.npy")
        np.save(npy, grid)
        r = subprocess.run([sdc, "mesh", npy, "-o", out, "--method", "mc", "--quiet",
                            "--threads", "1", "--bounds"] + ["%.9g" % x for x in (*lo, *hi)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("sdc mesh failed: " + r.stderr.strip()[-200:])
    return P


if __name__ == "__main__":
    if len(sys.argv) == 2:
        print(json.dumps(params(int(sys.argv[1]))))
    elif len(sys.argv) == 5 and sys.argv[3] == "--sdc":
        make(int(sys.argv[1]), sys.argv[2], sys.argv[4])
    else:
        sys.exit(__doc__)
