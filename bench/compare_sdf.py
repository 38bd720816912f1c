#!/usr/bin/python3
"""Side-by-side mesh to SDF on the same mesh and grid in the same run: sdc (bench_sdf) against
OpenVDB's mesh-to-level-set (pyopenvdb FloatGrid.createLevelSetFromPolygons).

    make bench && /usr/bin/python3 bench/compare_sdf.py [--runs R] [--res N] [--halfwidths 3,wide]
                                                        [--cpus 0|all] [--mesh PATH] [--keep DIR]

Needs Debian's python3-openvdb (OpenVDB 10) and python3-numpy (/usr/bin/python3). bench_sdf
builds the benchmark mesh (default occt-mal_ecrou.stl subdivided once, 46,176 triangles,
normalised into [-0.5, 0.5]^3), verifies sdc's grid against brute force, times
sdc_sdf_from_mesh with one thread and writes the mesh (grid coordinates, binary PLY) and its
exact grid (.npy); this script loads both and times OpenVDB on the same triangles: one warm-up,
then the median of R runs of createLevelSetFromPolygons (mesh already in NumPy arrays).
OpenVDB's index space is aligned with our nodes: voxel (i,j,k) sits at -0.5 + (i,j,k)/N, voxel
size 1/N. "wide" is a half width (in voxels) large enough to cover every node of the grid:
ceil(max |d_sdc| * N) + 1.

Threads: OpenVDB runs on TBB, which pyopenvdb gives no knob for; TBB sizes its pool from the
process's CPU affinity mask, so --cpus 0 (the default) pins this process (and bench_sdf, which
inherits it) to core 0 before pyopenvdb is imported. The CPU time / wall time ratio is printed
as a check. --cpus all leaves the affinity alone (TBB then uses every core; sdc stays at 1).

Comparison against sdc's exact grid, at all (N+1)^3 nodes: a node is "in band" if OpenVDB made
it active; the others hold OpenVDB's background, +-halfWidth/N, whose sign is its inside/outside
answer. Sign disagreement: (d_vdb < 0) != (d_sdc < 0), not counting nodes on the surface
(|d_sdc| < 1e-6 of the bbox diagonal, listed apart). Distance error: |d_vdb - d_sdc| over the
in-band nodes."""
import argparse, math, os, re, subprocess, sys, tempfile, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_ply(path):
    """Binary little-endian PLY as sdc writes it: float x y z, 'list uchar int' faces."""
    import numpy as np
    b = open(path, 'rb').read()
    end = b.index(b'end_header\n') + len(b'end_header\n')
    nv = nf = 0
    for line in b[:end].decode('ascii').split('\n'):
        w = line.split()
        if w[:2] == ['element', 'vertex']: nv = int(w[2])
        if w[:2] == ['element', 'face']: nf = int(w[2])
    v = np.frombuffer(b, dtype='<f4', count=3 * nv, offset=end).reshape(nv, 3)
    f = np.frombuffer(b, dtype=[('n', 'u1'), ('i', '<i4', (3,))], count=nf, offset=end + 12 * nv)
    if not (f['n'] == 3).all():
        sys.exit('compare_sdf: expected a triangle mesh')
    return np.ascontiguousarray(v, dtype=np.float32), np.ascontiguousarray(f['i'], dtype=np.int32)


def brute_distance(p, tv):
    """Exact distance (float64) from point p to the nearest of the triangles tv (T x 3 x 3):
    closest point by Voronoi region (Ericson, Real-Time Collision Detection 5.1.5), vectorised."""
    import numpy as np
    a, b, c = tv[:, 0], tv[:, 1], tv[:, 2]
    ab, ac, ap = b - a, c - a, p - a
    dot = lambda x, y: np.einsum('ij,ij->i', x, y)
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp, cp = p - b, p - c
    d3, d4, d5, d6 = dot(ab, bp), dot(ac, bp), dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide='ignore', invalid='ignore'):
        den = va + vb + vc
        v, w = vb / den, vc / den                          # face
        q = a + ab * v[:, None] + ac * w[:, None]
        t = d1 / (d1 - d3); e = (vc <= 0) & (d1 >= 0) & (d3 <= 0)      # edge ab
        q[e] = (a + ab * t[:, None])[e]
        t = d2 / (d2 - d6); e = (vb <= 0) & (d2 >= 0) & (d6 <= 0)      # edge ac
        q[e] = (a + ac * t[:, None])[e]
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        e = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)                # edge bc
        q[e] = (b + (c - b) * t[:, None])[e]
        e = (d1 <= 0) & (d2 <= 0); q[e] = a[e]                          # vertices
        e = (d3 >= 0) & (d4 <= d3); q[e] = b[e]
        e = (d6 >= 0) & (d5 <= d6); q[e] = c[e]
    r = np.linalg.norm(q - p, axis=1)
    return float(np.nanmin(r))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--runs', type=int, default=5)
    ap.add_argument('--res', type=int, default=64)
    ap.add_argument('--halfwidths', default='3,wide', help="comma list of voxel counts or 'wide'")
    ap.add_argument('--cpus', default='0', help="CPU list to pin to (e.g. 0 or 0,1), or 'all'")
    ap.add_argument('--mesh', help='mesh for bench_sdf (default: its own)')
    ap.add_argument('--brute', type=int, default=20,
                    help="brute-force check of sdc at OpenVDB's N worst in-band nodes")
    ap.add_argument('--keep', help='keep the mesh and grid in this folder')
    a = ap.parse_args()
    if a.cpus != 'all':
        os.sched_setaffinity(0, {int(c) for c in a.cpus.split(',')})
    import numpy as np
    import pyopenvdb as vdb  # after the affinity: TBB reads the mask when it starts

    bench = os.path.join(ROOT, 'build', 'release', 'bench', 'bench_sdf')
    if not os.path.exists(bench):
        sys.exit('compare_sdf: build the benchmark first: make bench')
    n = a.res
    tmp = tempfile.TemporaryDirectory()
    d = a.keep or tmp.name
    os.makedirs(d, exist_ok=True)
    mesh_path, grid_path = os.path.join(d, 'mesh.ply'), os.path.join(d, 'sdc.npy')
    cmd = [bench, '--res', str(n), '--runs', str(a.runs), '--threads', '1',
           '--write-mesh', mesh_path, '--write-grid', grid_path]
    if a.mesh: cmd += ['--mesh', os.path.abspath(a.mesh)]
    print('$ (cd bench &&', ' '.join(os.path.relpath(c, os.path.join(ROOT, 'bench'))
                                     if c.startswith(ROOT) else c for c in cmd) + ')')
    out = subprocess.run(cmd, cwd=os.path.join(ROOT, 'bench'), capture_output=True, text=True)
    sys.stdout.write(out.stdout)
    if out.returncode:
        sys.stdout.write(out.stderr)
        sys.exit('compare_sdf: bench_sdf failed')
    m = re.search(r'res %d .*median ([\d.]+) ms \(min ([\d.]+), max ([\d.]+)' % n, out.stdout)
    sdc_ms = tuple(float(x) for x in m.groups())
    margin = float(re.search(r'margin ([\d.e+-]+)', out.stdout).group(1))
    diag = 2 * (0.5 - margin)  # bbox diagonal of the normalised mesh

    pts, tris = read_ply(mesh_path)
    tv = pts.astype(np.float64)[tris]
    ref = np.load(grid_path)
    assert ref.shape == (n + 1,) * 3, ref.shape
    h = 1.0 / n
    xf = vdb.createLinearTransform([[h, 0, 0, 0], [0, h, 0, 0], [0, 0, h, 0], [-0.5, -0.5, -0.5, 1]])
    assert np.allclose(xf.indexToWorld((n, 1, 2)), (0.5, -0.5 + h, -0.5 + 2 * h))
    surf = np.abs(ref) < 1e-6 * diag
    ref_in = ref < 0
    wide = int(math.ceil(float(np.abs(ref).max()) * n)) + 1

    print('mesh: %d triangles, %d vertices; grid %d^3 cells, %d nodes (%d on the surface); '
          'affinity %s' % (len(tris), len(pts), n, ref.size, surf.sum(),
                           sorted(os.sched_getaffinity(0))))
    rows = [('sdc (exact, full grid)', '-', sdc_ms, None, ref.size, ref.size, 0, 0, 0.0, 0.0)]
    for hw_s in a.halfwidths.split(','):
        hw = wide if hw_s == 'wide' else float(hw_s)
        run = lambda: vdb.FloatGrid.createLevelSetFromPolygons(pts, triangles=tris, transform=xf,
                                                               halfWidth=hw)
        g = run()  # warm-up
        ts, cpu = [], []
        for _ in range(a.runs):
            c0, t0 = os.times(), time.perf_counter()
            g = run()
            t1, c1 = time.perf_counter(), os.times()
            ts.append(t1 - t0)
            cpu.append((c1.user - c0.user + c1.system - c0.system) / (t1 - t0))
        ts.sort()
        val = np.zeros(ref.shape, np.float32)
        g.copyToArray(val, ijk=(0, 0, 0))
        mask = g.deepCopy()
        mask.mapOff(lambda x: float('nan'))  # inactive values (tiles and voxels) -> NaN
        act = np.zeros(ref.shape, np.float32)
        mask.copyToArray(act, ijk=(0, 0, 0))
        band = ~np.isnan(act)
        wrong = ((val < 0) != ref_in) & ~surf
        err = np.abs(val[band].astype(np.float64) - ref[band])
        rows.append(('OpenVDB halfWidth %g%s' % (hw, ' (wide)' if hw_s == 'wide' else ''),
                     '%g' % hw, (1e3 * ts[len(ts) // 2], 1e3 * ts[0], 1e3 * ts[-1]),
                     float(np.median(cpu)), int(band.sum()), g.activeVoxelCount(),
                     int((wrong & band).sum()), int((wrong & ~band).sum()),
                     float(err.max()) if err.size else 0.0, float(err.mean()) if err.size else 0.0))
        big = err > 1e-6 * diag
        if big.any():
            over = (np.abs(val[band].astype(np.float64)) > np.abs(ref[band]))[big].sum()
            print('  halfWidth %g: %d in-band nodes off by > 1e-6 diag (%d of them with |d_vdb| > '
                  '|d_sdc|); error percentiles 50/99/99.9 %% = %.3g / %.3g / %.3g' % (
                      hw, big.sum(), over, *np.percentile(err, [50, 99, 99.9])))
            # Independent check of sdc at OpenVDB's worst nodes: brute force over all triangles.
            idx = np.argwhere(band)[np.argsort(err)[::-1][:a.brute]]
            worst = 0.0
            for i, j, k in idx:
                p = np.array([-0.5 + i * h, -0.5 + j * h, -0.5 + k * h])
                db = brute_distance(p, tv)
                worst = max(worst, abs(db - abs(float(ref[i, j, k]))))
            if len(idx):
                print('  brute force at the %d worst nodes: max |d_brute - |d_sdc|| = %.3g; '
                      'worst node %s: d_sdc %.7g, d_vdb %.7g' % (
                          len(idx), worst, tuple(int(x) for x in idx[0]), ref[tuple(idx[0])],
                          val[tuple(idx[0])]))

    print('\n| method | runs | median ms (min - max) | CPU/wall | in-band nodes (active voxels in all) '
          '| wrong signs in band | wrong signs outside (background) | max abs(d - d_sdc) (of diag) '
          '| mean abs(d - d_sdc) |')
    print('|---|---|---|---|---|---|---|---|---|')
    for name, hw, (med, lo, hi), cw, nb, na, wb, wo, emax, emean in rows:
        print('| %s | %d | **%.1f** (%.1f - %.1f) | %s | %d (%d) | %d | %d | %.3g (%.2g) | %.3g |' % (
            name, a.runs, med, lo, hi, '-' if cw is None else '%.2f' % cw, nb, na, wb, wo,
            emax, emax / diag, emean))
    print('(sdc row: bench_sdf in-process timing, 1 thread; its exactness is bench_sdf\'s '
          'verification above)')


if __name__ == '__main__':
    main()
