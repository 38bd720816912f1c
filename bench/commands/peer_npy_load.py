#!/usr/bin/python3
"""Reads the .npy into memory (numpy.load) and touches nothing else: the floor of any tool
that reads the grid.    peer_npy_load.py IN.npy"""
import sys, time
import numpy as np

t0 = time.perf_counter()   # after the imports: the in-process time
a = np.load(sys.argv[1])
assert a.ndim == 3
print('inproc_s %.6f' % (time.perf_counter() - t0))
