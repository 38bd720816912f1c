"""Tessellate a STEP/BREP/IGES model with gmsh (python3-gmsh) into a surface triangle mesh.

usage: /usr/bin/python3 step2mesh.py IN.step OUT.npz [--curv N] [--max-rel R] [--min-rel R]

Solids are fused into one (OCC boolean union) so touching or overlapping bodies (a package and
its pins) become one closed surface; then the boundary surfaces are meshed with element sizes
from curvature (N elements per 2*pi), capped to [min-rel, max-rel] x bbox diagonal. Writes
vertices (V,3) float64 and triangles (T,3) int64 to OUT.npz (temp file + rename) and prints
one JSON line of diagnostics. Run as a subprocess: gmsh/OCC can crash or hang on bad input.
"""
import json
import os
import sys
import time

import numpy as np


def main(argv):
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("inp")
    ap.add_argument("out")
    ap.add_argument("--curv", type=int, default=24)
    ap.add_argument("--max-rel", type=float, default=1.0 / 16)
    ap.add_argument("--min-rel", type=float, default=1.0 / 200)
    a = ap.parse_args(argv)
    import gmsh
    t0 = time.time()
    info = {}
    gmsh.initialize(["step2mesh", "-nopopup"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.model.occ.importShapes(a.inp)
        gmsh.model.occ.synchronize()
        vols = gmsh.model.getEntities(3)
        info["solids"] = len(vols)
        info["surfaces_in"] = len(gmsh.model.getEntities(2))
        if len(vols) > 1:
            try:
                gmsh.model.occ.fuse(vols[:1], vols[1:])
                gmsh.model.occ.removeAllDuplicates()
                gmsh.model.occ.synchronize()
                info["fused"] = True
            except Exception as e:  # keep the unfused solids; the filters decide
                info["fused"] = False
                info["fuse_error"] = str(e)[:200]
        vols = gmsh.model.getEntities(3)
        info["solids_out"] = len(vols)
        bb = gmsh.model.getBoundingBox(-1, -1)
        diag = float(np.linalg.norm(np.subtract(bb[3:], bb[:3])))
        if not np.isfinite(diag) or diag <= 0:
            raise RuntimeError("empty model")
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", a.curv)
        gmsh.option.setNumber("Mesh.MeshSizeMax", diag * a.max_rel)
        gmsh.option.setNumber("Mesh.MeshSizeMin", diag * a.min_rel)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
        # only the surfaces bounding solids when there are solids (no stray faces)
        if vols:
            bnd = gmsh.model.getBoundary(vols, combined=False, oriented=False, recursive=False)
            keep = sorted({abs(t) for _, t in bnd})
            allsurf = [t for _, t in gmsh.model.getEntities(2)]
            info["stray_surfaces"] = len(set(allsurf) - set(keep))
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        xyz = np.asarray(xyz, np.float64).reshape(-1, 3)
        tags = np.asarray(tags, np.int64)
        lut = np.full(int(tags.max()) + 1, -1, np.int64)
        lut[tags] = np.arange(len(tags))
        tris = []
        surfs = keep if vols else [t for _, t in gmsh.model.getEntities(2)]
        for s in surfs:
            et, nt = gmsh.model.mesh.getElementsByType(2, s)
            if len(et):
                tris.append(lut[np.asarray(nt, np.int64).reshape(-1, 3)])
        f = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
        if (f < 0).any():
            raise RuntimeError("dangling node tags")
        tmp = a.out + ".tmp.%d.npz" % os.getpid()
        np.savez(tmp, v=xyz, f=f)
        os.replace(tmp, a.out)
        info.update(vertices=int(len(xyz)), triangles=int(len(f)), seconds=time.time() - t0)
        print(json.dumps(info))
    finally:
        gmsh.finalize()


if __name__ == "__main__":
    main(sys.argv[1:])
