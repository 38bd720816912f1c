#!/usr/bin/python3
"""Side-by-side Marching Cubes timings on the same grids in the same run: sdc (bench_mc),
VTK's vtkFlyingEdges3D and skimage's marching_cubes(method='lewiner').

    make bench && /usr/bin/python3 bench/compare_mc.py [--runs R] [--sizes 64,128,256]
                                                       [--shapes sphere,torus,csg] [--threads 1]

Needs Debian's python3-skimage, python3-vtk9 and python3-numpy (/usr/bin/python3). bench_mc
writes each grid as .npy (n nodes per axis on [-0.5, 0.5]^3, level 0) and times sdc; this
script loads the same files and times the others: one warm-up, then the median of R runs.
VTK runs on its sequential SMP backend for --threads 1 (TBB otherwise); normals, gradients and
scalars are off. skimage is single-threaded and always computes normals. Triangle counts differ
between VTK (classic MC cases, no ambiguity resolution) and the MC33 pair, which must agree."""
import argparse, os, subprocess, sys, tempfile, time
import numpy as np
import vtk
from vtk.util import numpy_support
from skimage.measure import marching_cubes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

def median_ms(fn, runs):
    fn()
    t = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        t.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(t))

def vtk_fe(vol):
    nx, ny, nz = vol.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nz, ny, nx)          # VTK's x is the fastest axis: numpy's last
    arr = numpy_support.numpy_to_vtk(vol.ravel(order='C'), deep=1, array_type=vtk.VTK_FLOAT)
    img.GetPointData().SetScalars(arr)
    fe = vtk.vtkFlyingEdges3D()
    fe.SetInputData(img)
    fe.SetValue(0, 0.0)
    fe.ComputeNormalsOff()
    fe.ComputeGradientsOff()
    fe.ComputeScalarsOff()
    def run():
        fe.Modified()
        fe.Update()
    return fe, run

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--runs', type=int, default=5)
    ap.add_argument('--sizes', default='64,128,256')
    ap.add_argument('--shapes', default='sphere,torus,csg')
    ap.add_argument('--threads', type=int, default=1)
    a = ap.parse_args()
    bench = os.path.join(ROOT, 'build', 'release', 'bench', 'bench_mc')
    if not os.path.exists(bench):
        sys.exit('compare_mc: build the benchmark first: make bench')
    vtk.vtkSMPTools.SetBackend('Sequential' if a.threads == 1 else 'TBB')
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([bench, '--runs', str(a.runs), '--sizes', a.sizes, '--shapes',
                              a.shapes, '--threads', str(a.threads), '--npy', d],
                             check=True, capture_output=True, text=True).stdout
        sdc = {}
        for line in out.splitlines()[1:]:
            f = line.split()
            sdc[(f[0], int(f[1]))] = (float(f[3]), int(f[6]), int(f[7]))
        print('# threads %d, median of %d runs after one warm-up; VTK %s (%s backend), skimage lewiner'
              % (a.threads, a.runs, vtk.vtkVersion.GetVTKVersion(), vtk.vtkSMPTools.GetBackend()))
        print('%-7s %5s | %9s %9s %9s | %8s %8s | %9s %9s %9s' % (
            'shape', 'n', 'sdc_ms', 'vtkFE_ms', 'skim_ms', 'vs_vtk', 'vs_skim',
            'sdc_tris', 'vtk_tris', 'skim_tris'))
        for shape in a.shapes.split(','):
            for n in map(int, a.sizes.split(',')):
                vol = np.load(os.path.join(d, '%s_%d.npy' % (shape, n)))
                fe, run = vtk_fe(vol)
                t_vtk = median_ms(run, a.runs)
                vtk_tris = fe.GetOutput().GetNumberOfCells()
                res = {}
                def sk():
                    res['r'] = marching_cubes(vol, level=0.0, method='lewiner')
                t_sk = median_ms(sk, a.runs)
                sk_v, sk_t = len(res['r'][0]), len(res['r'][1])
                t_sdc, v_sdc, tr_sdc = sdc[(shape, n)]
                flag = '' if (v_sdc, tr_sdc) == (sk_v, sk_t) else '  COUNTS DIFFER'
                print('%-7s %5d | %9.2f %9.2f %9.2f | %7.2fx %7.2fx | %9d %9d %9d%s' % (
                    shape, n, t_sdc, t_vtk, t_sk, t_vtk / t_sdc, t_sk / t_sdc, tr_sdc, vtk_tris,
                    sk_t, flag))
                sys.stdout.flush()

if __name__ == '__main__':
    main()
