#!/usr/bin/python3
"""scikit-image's whole MC pipeline: load the .npy, marching_cubes (Lewiner) at level 0 with
spacing 1/(n-1) on [-0.5, 0.5]^3, write a binary little-endian PLY with NumPy (skimage has no
writer). skimage is single-threaded.
    peer_mc_skimage.py IN.npy OUT.ply"""
import sys, time
import numpy as np
from skimage.measure import marching_cubes

t0 = time.perf_counter()   # after the imports: the in-process time
vol = np.load(sys.argv[1])
h = tuple(1.0 / (n - 1) for n in vol.shape)
v, f, _, _ = marching_cubes(vol, 0.0, spacing=h, method='lewiner')
v = (v - 0.5).astype('<f4')
faces = np.empty(len(f), dtype=[('n', 'u1'), ('i', '<i4', (3,))])
faces['n'] = 3
faces['i'] = f
with open(sys.argv[2], 'wb') as o:
    o.write(('ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\n'
             'property float y\nproperty float z\nelement face %d\n'
             'property list uchar int vertex_indices\nend_header\n' % (len(v), len(f))).encode())
    o.write(np.ascontiguousarray(v).tobytes())
    o.write(faces.tobytes())
print('inproc_s %.6f' % (time.perf_counter() - t0))
