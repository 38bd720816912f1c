#!/usr/bin/env python3
"""Dense PyTorch baseline for bench_nn: NDC's CNN_3d_rec7 on the whole grid, same weights.

Run by build/release/bench/bench_nn (it writes DIR/model.sdcnn, DIR/grid.npy, DIR/meta.txt
with the input scale, DIR/cells.u32 and DIR/ours.f32: our sparse outputs at those cells).
Prints the dense time (median of --reps after one warm-up) and the largest difference from
ours. Needs Debian's python3-torch: run with /usr/bin/python3.
"""
import argparse
import os
import statistics
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools",
                                "convert"))
import sdc_model  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", required=True)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    m = sdc_model.read(os.path.join(args.dir, "model.sdcnn"))
    grid = np.load(os.path.join(args.dir, "grid.npy")).astype(np.float32)
    scale = float(open(os.path.join(args.dir, "meta.txt")).read().split()[0])
    cells = np.fromfile(os.path.join(args.dir, "cells.u32"), dtype="<u4").reshape(-1, 3)
    ours = np.fromfile(os.path.join(args.dir, "ours.f32"), dtype="<f4").reshape(len(cells), -1)
    K = sum(1 for L in m["layers"] if L["kernel"] == 3)
    params = [(torch.from_numpy(L["weight"]), torch.from_numpy(L["bias"])) for L in m["layers"]]

    def net(x):
        # NDC's preprocessing: SDF in cell units, pad K nodes with +-pad by node 0's sign, clip.
        x = x * scale
        pad = -m["pad_value"] if grid.flat[0] < 0 else m["pad_value"]
        x = F.pad(x, (K,) * 6, mode="constant", value=pad)
        x = torch.clamp(x, -m["input_clip"], m["input_clip"])
        for i, (w, b) in enumerate(params):
            x = F.conv3d(x, w, b)
            if i < len(params) - 1:
                x = F.leaky_relu(x, negative_slope=m["leaky_slope"])
        if m["head"] == "sigmoid":
            x = torch.sigmoid(m["head_scale"] * x)
        return x

    x = torch.from_numpy(grid)[None, None]
    times = []
    with torch.no_grad():
        net(x)  # warm-up
        for _ in range(args.reps):
            t0 = time.perf_counter()
            y = net(x)
            times.append(time.perf_counter() - t0)
    y = y[0].numpy()  # [OC, nx, ny, nz]
    ref = y[:, cells[:, 0], cells[:, 1], cells[:, 2]].T
    diff = float(np.max(np.abs(ref - ours))) if len(cells) else 0.0
    print("torch dense: grid %s, %d threads, median %.3f s over %d runs (min %.3f), "
          "max |torch - sdc| = %.3g at %d cells" %
          ("x".join(map(str, grid.shape)), args.threads, statistics.median(times), len(times),
           min(times), diff, len(cells)))
    print("TORCH_MEDIAN_S %.6f" % statistics.median(times))
    print("TORCH_MAXDIFF %.6g" % diff)


if __name__ == "__main__":
    main()
