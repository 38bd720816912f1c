#!/usr/bin/python3
"""What the Python package adds over the C call (issue 12's bar: < 5% at 256^3).

    make python && PYTHONPATH=build/release/python /usr/bin/python3 bench/python_mesh.py \
        [--res 255] [--runs 7] [--method sdc] [--threads 0]

Meshes the analytic CSG grid of `sdc gen csg --res N` ((N+1)^3 nodes, default 256^3), first
checking that sdc.mesh gives exactly the mesh `sdc mesh` writes for the same grid (same
frame: [-0.5, 0.5]^3), then times, after a warm-up, `runs` calls of sdc.mesh: the wall time of
the whole Python call against the library call's own wall time, measured inside the extension
around sdc_sdc_extract with the GIL released (stats["time_s"]). The difference is everything
the package adds: argument conversion (none for a float32 C-order array), the finiteness
check, loading the built-in model, the orientation check and the output arrays (which take
over the library's buffers, no copy). Medians of the runs; `sdc mesh`'s own timing of the same
library call is printed beside them. Exit status 1 if the overhead is 5% or more.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import sdc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--res", type=int, default=255, help="cells per axis (nodes = res + 1)")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--method", default="sdc", choices=sdc.METHODS)
    ap.add_argument("--threads", type=int, default=0, help="0: every processor")
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "release", "sdc"))
    a = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        grid = os.path.join(tmp, "csg.npy")
        subprocess.run([a.cli, "gen", "csg", "--res", str(a.res), "-o", grid], check=True)
        vol, geo = sdc.read_grid(grid, with_geometry=True)
        assert vol.dtype == np.float32 and vol.flags.c_contiguous
        kw = dict(spacing=geo["spacing"], origin=geo["origin"], method=a.method,
                  threads=a.threads)
        # The reference first: the CLI's mesh of the same grid, byte for byte.
        out = os.path.join(tmp, "cli.ply")
        threads = ["--threads", str(a.threads)] if a.threads > 0 else []
        r = subprocess.run([a.cli, "mesh", grid, "-o", out, "--method", a.method] + threads,
                           check=True, capture_output=True, text=True)
        v, f = sdc.mesh(vol, **kw)
        cv, cf = sdc.read_mesh(out)
        same = (np.array_equal(v.view(np.uint32), cv.view(np.uint32)) and
                np.array_equal(f, cf))
        print("grid %s (%d nodes), method %s: %d vertices, %d triangles; identical to `sdc "
              "mesh`: %s" % (vol.shape, vol.size, a.method, len(v), len(f),
                             "yes" if same else "NO"))
        if not same:
            return 1
        cli_ms = []
        for _ in range(max(3, a.runs // 2)):
            r = subprocess.run([a.cli, "mesh", grid, "-o", out, "--method", a.method] + threads,
                               check=True, capture_output=True, text=True)
            cli_ms.append(float(r.stderr.rsplit(" in ", 1)[1].split(" ms")[0]))
    del v, f, cv, cf

    sdc.mesh(vol, **kw)  # warm-up
    total, lib = [], []
    for _ in range(a.runs):
        t0 = time.perf_counter()
        _, _, st = sdc.mesh(vol, return_stats=True, **kw)
        total.append(time.perf_counter() - t0)
        lib.append(st["time_s"])
    mt, ml = statistics.median(total), statistics.median(lib)
    per_run = statistics.median(t / l - 1.0 for t, l in zip(total, lib))
    print("threads %d, %d runs: sdc.mesh %.1f ms, library call inside it %.1f ms (`sdc mesh` "
          "times the same call at %.1f ms, median of %d)"
          % (st["threads"], a.runs, 1e3 * mt, 1e3 * ml, statistics.median(cli_ms), len(cli_ms)))
    overhead = mt / ml - 1.0
    print("overhead: %.2f%% (%.1f ms; median of the per-run ratios %.2f%%): %s"
          % (100 * overhead, 1e3 * (mt - ml), 100 * per_run,
             "< 5%: PASS" if overhead < 0.05 else ">= 5%: FAIL"))
    return 0 if overhead < 0.05 else 1


if __name__ == "__main__":
    sys.exit(main())
