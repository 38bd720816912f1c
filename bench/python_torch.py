"""Cost of sdc.torch (docs/python.md): forward + backward of sdr_loss on a 64^3 grid, its
parts, and what `import sdc.torch` adds. Medians of 7 runs after a warm-up.

    make python && PYTHONPATH=build/release/python /usr/bin/python3 bench/python_torch.py [GRID.npy]

GRID defaults to examples/example001-64.npy (65^3 nodes, the frame `sdc mesh` uses)."""
import os
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
# python/sdc (the sources, without the compiled extension) must not shadow the built package
sys.path = [p for p in sys.path if os.path.abspath(p or ".") != HERE]


def median_ms(fn, runs=7):
    fn()
    t = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(t)


def import_ms(stmt, runs=7):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    t = []
    for _ in range(runs + 1):
        r = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); %s; "
                            "print(time.perf_counter() - t)" % stmt],
                           capture_output=True, text=True, env=env, check=True)
        t.append(float(r.stdout))
    return 1e3 * statistics.median(t[1:])


def main():
    import sdc
    import torch
    import sdc.torch as st

    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "examples",
                                                               "example001-64.npy")
    vol, g = sdc.read_grid(path, with_geometry=True)
    sp, org = g["spacing"], g["origin"]
    print("grid %s: %s nodes, torch %s, %d torch threads, load %.1f"
          % (os.path.basename(path), "x".join(map(str, vol.shape)), torch.__version__,
             torch.get_num_threads(), os.getloadavg()[0]))
    for threads in (1, 2):
        x = torch.tensor(vol, dtype=torch.float32, requires_grad=True)
        loss, v, f = st.sdr_loss(x, sp, org, threads=threads, return_mesh=True)
        print("threads %d: %d vertices, %d faces, L_SDR %.6g" % (threads, len(v), len(f),
                                                                 loss.item()))

        def full():
            x.grad = None
            st.sdr_loss(x, sp, org, threads=threads).backward()

        def verts_fwd():
            st.vertices(x.detach(), sp, org, threads=threads)

        vd = v.detach()
        gw = torch.ones_like(vd)

        def verts_bwd():
            sdc.sdc_vertices_backward(vol, gw.numpy(), sp, org, threads=threads)

        vr = vd.clone().requires_grad_(True)

        def loss_fb():
            x.grad = None
            vr.grad = None
            st.distance_loss(x, vr, f, sp, org, threads=threads).backward()

        def numpy_pair():
            sdc.sdc_vertices(vol, sp, org, threads=threads)
            sdc.sdc_vertices_backward(vol, gw.numpy(), sp, org, threads=threads)

        print("  sdr_loss forward+backward   %8.1f ms" % median_ms(full))
        print("  vertices forward            %8.1f ms" % median_ms(verts_fwd))
        print("  vertices backward (numpy)   %8.1f ms" % median_ms(verts_bwd))
        print("  numpy sdc_vertices+backward %8.1f ms" % median_ms(numpy_pair))
        print("  distance_loss fwd+bwd       %8.1f ms" % median_ms(loss_fb))
    a = import_ms("import numpy")
    b = import_ms("import sdc")
    c = import_ms("import torch")
    d = import_ms("import sdc.torch")
    print("import (fresh interpreter, median of 7): numpy %.1f ms, sdc %.1f ms, torch %.1f ms, "
          "sdc.torch %.1f ms (sdc.torch - torch: %.1f ms)" % (a, b, c, d, d - c))


if __name__ == "__main__":
    main()
