#!/usr/bin/python3
"""Peer of `sdc mesh --method sdc` for bench/commands/run: PyTorch (Debian's python3-torch) runs
the same network (the .sdcnn's weights, NDC's preprocessing) densely over the whole grid, as the
paper's code does, and writes the vertices of the sign-changing cells as a binary PLY point
cloud (no faces, no gate: a lower bound on the peer's work). Prints 'inproc_s S', its time
after the imports.

    peer_net_torch.py GRID.npy MODEL.sdcnn OUT.ply THREADS
"""
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "tools", "convert"))
import sdc_model  # noqa: E402


def main():
    grid_path, model_path, out, threads = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    torch.set_num_threads(threads)
    t0 = time.perf_counter()
    m = sdc_model.read(model_path)
    g = np.load(grid_path).astype(np.float32, copy=False)
    n = max(g.shape)
    scale = float(n - 1)  # cell units: the default .npy frame spans [-0.5, 0.5]
    K = sum(1 for L in m["layers"] if L["kernel"] == 3)
    with torch.no_grad():
        x = torch.from_numpy(g)[None, None] * scale
        pad = -m["pad_value"] if g.flat[0] < 0 else m["pad_value"]
        x = F.pad(x, (K,) * 6, mode="constant", value=pad)
        x = torch.clamp(x, -m["input_clip"], m["input_clip"])
        for i, L in enumerate(m["layers"]):
            x = F.conv3d(x, torch.from_numpy(L["weight"]), torch.from_numpy(L["bias"]))
            if i < len(m["layers"]) - 1:
                x = F.leaky_relu(x, negative_slope=m["leaky_slope"])
        if m["head"] == "sigmoid":
            x = torch.sigmoid(m["head_scale"] * x)
        y = x[0].numpy()
    # sign-changing cells: the 8 corners not all of one sign
    inside = g < 0
    c = [inside[i:i + g.shape[0] - 1, j:j + g.shape[1] - 1, k:k + g.shape[2] - 1]
         for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    s = sum(v.astype(np.uint8) for v in c)
    cells = np.argwhere((s > 0) & (s < 8))
    off = y[:, cells[:, 0], cells[:, 1], cells[:, 2]].T
    verts = ((cells + off) / (n - 1) - 0.5).astype("<f4")
    with open(out, "wb") as f:
        f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex %d\n"
                b"property float x\nproperty float y\nproperty float z\nend_header\n" % len(verts))
        f.write(verts.tobytes())
    print("inproc_s %.6f" % (time.perf_counter() - t0))


if __name__ == "__main__":
    main()
