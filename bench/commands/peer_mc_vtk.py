#!/usr/bin/python3
"""VTK's whole MC pipeline as a user writes it: load the .npy, vtkFlyingEdges3D at level 0,
write a binary PLY. One thread (VTK's sequential SMP backend). The grid spans [-0.5, 0.5]^3
like sdc's default geometry for a bare cubic .npy, so the vertices are the same world points.
    peer_mc_vtk.py IN.npy OUT.ply"""
import sys, time
import numpy as np
import vtk
from vtk.util import numpy_support

t0 = time.perf_counter()   # after the imports: the in-process time
vol = np.load(sys.argv[1])
nx, ny, nz = vol.shape
vtk.vtkSMPTools.SetBackend('Sequential')
img = vtk.vtkImageData()
img.SetDimensions(nz, ny, nx)                 # VTK's x is the fastest axis: numpy's last
img.SetSpacing(1.0 / (nz - 1), 1.0 / (ny - 1), 1.0 / (nx - 1))
img.SetOrigin(-0.5, -0.5, -0.5)
img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(vol.ravel(order='C'), deep=0,
                                                         array_type=vtk.VTK_FLOAT))
fe = vtk.vtkFlyingEdges3D()
fe.SetInputData(img)
fe.SetValue(0, 0.0)
fe.ComputeNormalsOff()
fe.ComputeGradientsOff()
fe.ComputeScalarsOff()
w = vtk.vtkPLYWriter()
w.SetInputConnection(fe.GetOutputPort())
w.SetFileTypeToBinary()
w.SetFileName(sys.argv[2])
w.Write()
print('inproc_s %.6f' % (time.perf_counter() - t0))
