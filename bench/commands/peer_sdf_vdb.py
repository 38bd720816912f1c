#!/usr/bin/python3
"""OpenVDB's mesh to level set as a user writes it: read the binary STL (NumPy), weld its
corners by exact position, map it into the grid frame sdc used (OUT.json of an `sdc sdf` run:
x' = scale x + translate, voxel (i,j,k) at -0.5 + (i,j,k)/res), createLevelSetFromPolygons
with the given half width (in voxels), write the .vdb. One thread: the process is pinned to one
CPU before pyopenvdb (TBB sizes its pool from the affinity mask).
    peer_sdf_vdb.py MESH.stl SDC_META.json OUT.vdb HALFWIDTH"""
import json, os, sys, time

cpu = min(os.sched_getaffinity(0))
os.sched_setaffinity(0, {cpu})
import numpy as np
import pyopenvdb as vdb

t0 = time.perf_counter()   # after the imports: the in-process time
mesh, meta, out, hw = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
b = open(mesh, 'rb').read()
nt = int.from_bytes(b[80:84], 'little')
rec = np.frombuffer(b, dtype=[('n', '<f4', 3), ('v', '<f4', (3, 3)), ('a', '<u2')], count=nt,
                    offset=84)
corners = rec['v'].reshape(-1, 3)
pts, tri = np.unique(corners, axis=0, return_inverse=True)
m = json.load(open(meta))
res = m['res']
# index space: voxel (i,j,k) at -0.5 + (i,j,k)/res, i.e. world x' = -0.5 + i/res
p = (pts.astype(np.float64) * m['scale'] + np.array(m['translate'])).astype(np.float32)
xf = vdb.createLinearTransform(voxelSize=1.0 / res)
xf.translate((-0.5, -0.5, -0.5))    # post-scale, world space
g = vdb.FloatGrid.createLevelSetFromPolygons(p, triangles=tri.reshape(-1, 3).astype(np.int32),
                                             transform=xf, halfWidth=hw)
vdb.write(out, grids=[g])
print('inproc_s %.6f' % (time.perf_counter() - t0))
