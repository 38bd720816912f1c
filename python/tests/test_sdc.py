"""Tests of the sdc Python package (run by tests/cli/test_python.sh, or by hand:
PYTHONPATH=build/release/python /usr/bin/python3 -m pytest python/tests).

The central check: sdc.mesh gives exactly the arrays `sdc mesh` writes for the same grid and
frame, for every method (the CLI is $SDC_CLI, default build/release/sdc)."""
import io
import json
import os
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest

import sdc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLI = os.environ.get("SDC_CLI", os.path.join(ROOT, "build", "release", "sdc"))
EXAMPLE = os.path.join(ROOT, "examples", "example001-64.npy")

needs_cli = pytest.mark.skipif(not os.access(CLI, os.X_OK), reason="no sdc program at " + CLI)


def cli(*args):
    r = subprocess.run([CLI] + [str(a) for a in args], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


def torus(shape, spacing, origin, noise=0.0, seed=1):
    """A torus SDF in world units over the grid origin + spacing * index."""
    axes = [origin[a] + spacing[a] * np.arange(shape[a]) for a in range(3)]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    cx, cy, cz = [origin[a] + spacing[a] * (shape[a] - 1) / 2.0 for a in range(3)]
    ext = min(spacing[a] * (shape[a] - 1) for a in range(3))
    R, r = 0.3 * ext, 0.12 * ext
    q = np.sqrt((x - cx) ** 2 + (y - cy) ** 2) - R
    v = np.sqrt(q ** 2 + (z - cz) ** 2) - r
    if noise:
        v = v + noise * min(spacing) * np.random.default_rng(seed).standard_normal(v.shape)
    return v.astype(np.float32)


def bounds_args(shape, spacing, origin):
    lo = [origin[a] for a in range(3)]
    hi = [origin[a] + spacing[a] * (shape[a] - 1) for a in range(3)]
    return ["--bounds"] + lo + hi


def assert_same_mesh(a, b):
    (va, fa), (vb, fb) = a, b
    assert va.dtype == vb.dtype == np.float32
    assert va.shape == vb.shape and fa.shape == fb.shape
    assert np.array_equal(va.view(np.uint32), vb.view(np.uint32))  # bitwise
    assert np.array_equal(fa, fb)


# ---- identical to the CLI --------------------------------------------------------------------

# spacing/origin exact in binary, so the CLI's --bounds gives the very same doubles.
FRAMES = [((1.0, 1.0, 1.0), (0.0, 0.0, 0.0)), ((0.5, 0.25, 0.125), (1.0, -2.0, 3.5))]


@needs_cli
@pytest.mark.parametrize("method", ["sdc", "ndc", "mc", "dc"])
@pytest.mark.parametrize("frame", FRAMES)
def test_mesh_equals_cli(tmp_path, method, frame):
    spacing, origin = frame
    shape = (20, 26, 23)
    vol = torus(shape, spacing, origin, noise=0.05)
    np.save(tmp_path / "g.npy", vol)
    out = tmp_path / "cli.ply"
    cli("mesh", tmp_path / "g.npy", "-o", out, "--method", method, "--quiet",
        *bounds_args(shape, spacing, origin))
    got = sdc.mesh(vol, spacing=spacing, origin=origin, method=method)
    assert got[0].shape[0] > 100
    assert_same_mesh(got, sdc.read_mesh(out))
    # and the file sdc.write_mesh writes has the CLI's bytes
    sdc.write_mesh(tmp_path / "py.ply", *got)
    assert (tmp_path / "py.ply").read_bytes() == out.read_bytes()


@needs_cli
@pytest.mark.parametrize("args,kw", [
    (["--level", "0.3"], {"level": 0.3}),
    (["--refine", "5"], {"refine": 5}),
    (["--method", "dc", "--clamp"], {"method": "dc", "clamp": True}),
    (["--gate", "off"], {"gate": False}),
    (["--gate", "1:20"], {"gate": (1, 20)}),
    (["--method", "mc", "--no-weld", "--level", "0"], {"method": "mc", "weld": False}),
])
def test_mesh_options_equal_cli(tmp_path, args, kw):
    shape, spacing, origin = (18, 18, 18), (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)
    vol = np.round(torus(shape, spacing, origin, noise=0.02) * 4) / 4  # nodes on the level too
    np.save(tmp_path / "g.npy", vol)
    cli("mesh", tmp_path / "g.npy", "-o", tmp_path / "cli.obj", "--quiet", "--refine-noisy"
        if "refine" in kw else "--quiet", *args, *bounds_args(shape, spacing, origin))
    if "refine" in kw:
        kw = dict(kw, refine_noisy=True)
    assert_same_mesh(sdc.mesh(vol, **kw), sdc.read_mesh(tmp_path / "cli.obj"))


@needs_cli
def test_mesh_file_frame_equals_cli(tmp_path):
    """A .npy with the sidecar `sdc sdf` writes, and a bare one ([-0.5, 0.5]^3): read_grid's
    geometry is the frame `sdc mesh FILE` uses."""
    bare = tmp_path / "bare.npy"
    vol = torus((24, 24, 24), (1, 1, 1), (0, 0, 0))
    np.save(bare, vol / 23.0)
    for path in (EXAMPLE, str(bare)):
        arr, geo = sdc.read_grid(path, with_geometry=True)
        assert geo["source"] == ("sidecar" if path == EXAMPLE else "default")
        assert (geo["transform"] is not None) == (path == EXAMPLE)
        cli("mesh", path, "-o", tmp_path / "cli.ply", "--quiet")
        got = sdc.mesh(arr, spacing=geo["spacing"], origin=geo["origin"])
        assert_same_mesh(got, sdc.read_mesh(tmp_path / "cli.ply"))


@needs_cli
def test_noncubic_default_frame_and_spacing_equal_cli(tmp_path):
    """A bare non-cubic array: cubic cells by default (read_grid's geometry is the CLI's), and
    `--spacing/--origin` as sdc.mesh's spacing/origin, byte for byte."""
    vol = torus((29, 17, 23), (1, 1, 1), (0, 0, 0))
    np.save(tmp_path / "nc.npy", vol / 28.0)
    arr, geo = sdc.read_grid(tmp_path / "nc.npy", with_geometry=True)
    h = 1.0 / 28.0
    assert geo["source"] == "default" and geo["spacing"] == (h, h, h)
    assert geo["origin"] == (-0.5 * h * 28, -0.5 * h * 16, -0.5 * h * 22)
    cli("mesh", tmp_path / "nc.npy", "-o", tmp_path / "cli.ply", "--quiet")
    got = sdc.mesh(arr, spacing=geo["spacing"], origin=geo["origin"])
    assert_same_mesh(got, sdc.read_mesh(tmp_path / "cli.ply"))
    sp, org = (0.5, 0.25, 2.0), (3.0, -1.0, 0.5)
    cli("mesh", tmp_path / "nc.npy", "-o", tmp_path / "cli2.ply", "--quiet", "--method", "mc",
        "--spacing", *sp, "--origin", *org)
    got = sdc.mesh(arr, spacing=sp, origin=org, method="mc")
    assert_same_mesh(got, sdc.read_mesh(tmp_path / "cli2.ply"))


@needs_cli
@pytest.mark.parametrize("args,kw", [
    (["--manifold"], dict(manifold=True)),
    (["--method", "dc", "--manifold"], dict(method="dc", manifold=True)),
    (["--method", "dmc"], dict(method="dmc")),
    (["--no-self-intersections"], dict(no_self_intersections=True)),
    (["--method", "dc", "--no-self-intersections"], dict(method="dc", no_self_intersections=True)),
    (["--manifold", "--no-self-intersections"], dict(manifold=True, no_self_intersections=True)),
])
def test_manifold_and_untangle_equal_cli(tmp_path, args, kw):
    """Two sheets close together (two tori) and noise: multi-patch cells and intersections."""
    t = torus((40, 40, 40), (1, 1, 1), (0, 0, 0), noise=0.3)
    vol = np.minimum(t, np.roll(t, 3, axis=0)).astype(np.float32)
    np.save(tmp_path / "g.npy", vol / 39.0)
    arr, geo = sdc.read_grid(tmp_path / "g.npy", with_geometry=True)
    cli("mesh", tmp_path / "g.npy", "-o", tmp_path / "cli.ply", "--quiet", *args)
    got = sdc.mesh(arr, spacing=geo["spacing"], origin=geo["origin"], **kw)
    assert_same_mesh(got, sdc.read_mesh(tmp_path / "cli.ply"))
    if "no_self_intersections" in kw:
        _, _, st = sdc.mesh(arr, spacing=geo["spacing"], origin=geo["origin"], return_stats=True,
                            **kw)
        assert st["si_before"] > 0 and st["si_after"] == 0, st


def plate(n=17, z0=0.3, t=0.15):
    """The exact distance to a sheet t cells thick, z0 cells above node plane n // 2 (unit
    spacing): no node inside, so no sign change."""
    z = np.arange(n, dtype=np.float64) - n // 2
    v = np.abs(z - z0) - 0.5 * t
    return np.broadcast_to(v, (n, n, n)).astype(np.float32).copy()


@needs_cli
@pytest.mark.parametrize("args,kw", [
    ([], {}),
    (["--no-thin"], {"thin": False}),
    (["--method", "mc", "--thin"], {"method": "mc", "thin": True}),
    (["--method", "dc", "--thin"], {"method": "dc", "thin": True}),
])
def test_thin_equals_cli(tmp_path, args, kw):
    shape, spacing, origin = (17, 17, 17), (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)
    vol = plate()
    before = vol.copy()
    np.save(tmp_path / "g.npy", vol)
    cli("mesh", tmp_path / "g.npy", "-o", tmp_path / "cli.ply", "--quiet", *args,
        *bounds_args(shape, spacing, origin))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the empty mesh of thin=False
        v, f, st = sdc.mesh(vol, return_stats=True, **kw)
    assert_same_mesh((v, f), sdc.read_mesh(tmp_path / "cli.ply"))
    assert np.array_equal(vol, before)  # the caller's volume is never written
    closes = kw.get("thin", True)
    assert st["thin"] == int(closes)
    assert st["thin_closed"] == (17 * 17 if closes else 0)
    assert (len(f) > 0) == closes
    if kw.get("method") in ("mc", "dc"):
        assert abs(v[:, 2] - (8 + 0.3)).max() < 0.5  # within half a cell of the sheet


def test_thin_defaults():
    vol = plate()
    # the classical methods leave it open unless asked; a noisy grid is left open by SDC
    for m in ("mc", "dc", "ndc"):
        with pytest.warns(sdc.MeshWarning):
            v, f, st = sdc.mesh(vol, method=m, return_stats=True)
        assert len(f) == 0 and st["thin"] == 0
    noisy = vol + 0.33 * np.random.default_rng(0).standard_normal(vol.shape).astype(np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = sdc.mesh(noisy, return_stats=True)[2]
        assert st["thin"] == 0 and st["noise_sigma"] > 0.1
        st = sdc.mesh(noisy, thin=True, return_stats=True)[2]
        assert st["thin"] == 1 and st["thin_closed"] > 0
        # field="density": off by default (a distance estimate, not a distance)
        st = sdc.mesh(vol, field="density", return_stats=True)[2]
        assert st["thin"] == 0
    # beside a thick slab (a surface to measure the gradient on): closed; 4x flatter than a
    # distance (as a decoder's prediction): left open unless asked
    z = np.arange(17, dtype=np.float64)
    slab = np.broadcast_to(np.abs(z - 3.0) - 1.5, (17, 17, 17))
    both = np.minimum(vol, slab).astype(np.float32)
    assert sdc.mesh(both, return_stats=True)[2]["thin_closed"] == 17 * 17
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = sdc.mesh(both * 0.25, return_stats=True)[2]
        assert st["thin"] == 0 and st["gradient_scale"] < 0.3
        assert sdc.mesh(both * 0.25, thin=True, return_stats=True)[2]["thin"] == 1
    # a thick solid: nothing to close, the same mesh either way
    t = torus((20, 20, 20), (1, 1, 1), (0, 0, 0))
    a = sdc.mesh(t, return_stats=True)
    assert a[2]["thin"] == 1 and a[2]["thin_closed"] == 0
    assert_same_mesh(a[:2], sdc.mesh(t, thin=False))


@needs_cli
def test_gate_noise_equals_cli(tmp_path):
    """The gate's noise fade: default, off and explicit, byte for byte as `--gate-noise`."""
    rng = np.random.default_rng(3)
    t = torus((33, 33, 33), (1, 1, 1), (0, 0, 0)) / 32.0
    vol = (t + rng.normal(0.0, 0.15 / 32.0, t.shape)).astype(np.float32)
    np.save(tmp_path / "n.npy", vol)
    arr, geo = sdc.read_grid(tmp_path / "n.npy", with_geometry=True)
    kw = dict(spacing=geo["spacing"], origin=geo["origin"])
    meshes = []
    for args, gn in (([], None), (["--gate-noise", "off"], False),
                     (["--gate-noise", "0.3:0.5"], (0.3, 0.5))):
        cli("mesh", tmp_path / "n.npy", "-o", tmp_path / "c.ply", "--quiet", *args)
        got = sdc.mesh(arr, gate_noise=gn, **kw)
        assert_same_mesh(got, sdc.read_mesh(tmp_path / "c.ply"))
        meshes.append(got[0])
    assert not np.array_equal(meshes[0], meshes[1])  # the estimate (~0.15) fades the gate
    with pytest.raises(ValueError):
        sdc.mesh(arr, gate_noise=(0.2, 0.1), **kw)
    with pytest.raises(ValueError):
        sdc.mesh(arr, method="mc", gate_noise=(0.1, 0.2), **kw)


@needs_cli
def test_sdc_is_self_intersection_free_by_default(tmp_path):
    """As `sdc mesh`: an SDC model's mesh is untangled unless no_self_intersections=False
    (`--self-intersections`); the baselines keep their vertices."""
    t = torus((40, 40, 40), (1, 1, 1), (0, 0, 0), noise=0.3)
    vol = np.minimum(t, np.roll(t, 3, axis=0)).astype(np.float32) / 39.0
    np.save(tmp_path / "g.npy", vol)
    arr, geo = sdc.read_grid(tmp_path / "g.npy", with_geometry=True)
    kw = dict(spacing=geo["spacing"], origin=geo["origin"], return_stats=True)
    v, f, st = sdc.mesh(arr, **kw)
    assert st["si_before"] > 0 and st["si_after"] == 0, st
    v2, f2, st2 = sdc.mesh(arr, no_self_intersections=True, **kw)
    assert np.array_equal(v, v2) and np.array_equal(f, f2)
    v3, f3, st3 = sdc.mesh(arr, no_self_intersections=False, **kw)
    assert "si_before" not in st3 and not np.array_equal(v, v3)
    cli("mesh", tmp_path / "g.npy", "-o", tmp_path / "k.ply", "--quiet", "--self-intersections")
    assert_same_mesh((v3, f3), sdc.read_mesh(tmp_path / "k.ply"))
    for method in ("ndc", "dc"):
        _, _, s = sdc.mesh(arr, method=method, **kw)
        assert "si_before" not in s, (method, s)


@needs_cli
def test_field_density_equals_cli(tmp_path):
    vol = torus((33, 33, 33), (1, 1, 1), (0, 0, 0)) / 32.0
    dens = (1.0 / (1.0 + np.exp(vol / (1.5 / 32.0)))).astype(np.float32)
    np.save(tmp_path / "d.npy", dens)
    for method in ("sdc", "mc", "dc"):
        cli("mesh", tmp_path / "d.npy", "-o", tmp_path / "cli.ply", "--quiet", "--method", method,
            "--inside", "positive", "--level", "0.5", "--field", "density")
        got = sdc.mesh(dens, level=0.5, inside="positive", field="density", method=method,
                       spacing=1.0 / 32.0, origin=-0.5)
        assert_same_mesh(got, sdc.read_mesh(tmp_path / "cli.ply"))
    with pytest.raises(ValueError):
        sdc.mesh(dens, field="occupancy")
    with pytest.raises(ValueError):
        sdc.mesh(dens, method="mc", manifold=True)


@needs_cli
def test_bounds_equal_cli(tmp_path):
    vol = torus((21, 17, 19), (1, 1, 1), (0, 0, 0))
    np.save(tmp_path / "g.npy", vol / 20.0)
    b = ((-0.3, 0.1, -1.7), (0.9, 0.7, 0.3))  # spacing not exact in binary
    cli("mesh", tmp_path / "g.npy", "-o", tmp_path / "cli.ply", "--quiet", "--bounds", *b[0], *b[1])
    assert_same_mesh(sdc.mesh(vol / 20.0, bounds=b), sdc.read_mesh(tmp_path / "cli.ply"))


def cli_has(option):
    r = subprocess.run([CLI, "mesh", "--help"], capture_output=True, text=True)
    return option in r.stdout


@needs_cli
def test_inside_positive_and_to_source_equal_cli(tmp_path):
    if not (cli_has("--inside") and cli_has("--to-source")):
        pytest.skip("this sdc program has no --inside/--to-source yet")
    vol, geo = sdc.read_grid(EXAMPLE, with_geometry=True)
    np.save(tmp_path / "pos.npy", -vol)
    for method in ("sdc", "mc"):
        cli("mesh", tmp_path / "pos.npy", "-o", tmp_path / "cli.ply", "--quiet", "--method",
            method, "--inside", "positive", "--level", "0.01")
        got = sdc.mesh(-vol, level=0.01, inside="positive", method=method, spacing=1 / 64,
                       origin=-0.5)
        assert_same_mesh(got, sdc.read_mesh(tmp_path / "cli.ply"))
    cli("mesh", EXAMPLE, "-o", tmp_path / "src.ply", "--quiet", "--to-source")
    v, f = sdc.mesh(vol, spacing=geo["spacing"], origin=geo["origin"])
    assert_same_mesh((sdc.to_source(v, geo["transform"]), f), sdc.read_mesh(tmp_path / "src.ply"))


def test_inside_positive():
    ref = sdc.mesh(GOOD, method="mc")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = sdc.mesh(-GOOD, inside="positive", method="mc")
    assert_same_mesh(got, ref)
    occ = (GOOD < 0).astype(np.float32)
    v, f = sdc.mesh(occ, level=0.5, inside="positive", method="mc")
    assert len(f) > 0
    with pytest.raises(ValueError):
        sdc.mesh(GOOD, inside="outside")


def test_dtype_and_order_do_not_matter():
    vol = torus((16, 20, 18), (1, 1, 1), (0, 0, 0), noise=0.05)
    ref = sdc.mesh(vol)
    assert_same_mesh(sdc.mesh(np.asfortranarray(vol)), ref)
    assert_same_mesh(sdc.mesh(vol.astype(np.float64)), ref)
    assert_same_mesh(sdc.mesh(vol.astype(">f4")), ref)
    assert_same_mesh(sdc.mesh(vol.tolist()), ref)


def test_no_copy_for_float32_c_order():
    vol = torus((8, 8, 8), (1, 1, 1), (0, 0, 0))
    assert sdc._volume(vol) is vol
    assert sdc._volume(np.asfortranarray(vol)) is not vol


def test_threads_do_not_change_the_output():
    vol = torus((30, 30, 30), (1, 1, 1), (0, 0, 0), noise=0.1)
    for method in sdc.METHODS:
        assert_same_mesh(sdc.mesh(vol, method=method, threads=1),
                         sdc.mesh(vol, method=method, threads=2))


def test_stats_and_frame():
    spacing, origin = (0.5, 0.5, 0.5), (10.0, 0.0, -4.0)
    shape = (24, 24, 24)
    vol = torus(shape, spacing, origin)
    v, f, st = sdc.mesh(vol, spacing=spacing, origin=origin, return_stats=True)
    assert st["method"] == "sdc" and st["vertices"] == len(v) and st["triangles"] == len(f)
    assert st["cells"] == len(v) and st["time_s"] > 0 and st["spacing"] == spacing
    assert v.dtype == np.float32 and f.dtype == np.int32 and v.flags.c_contiguous
    lo, hi = np.array(origin), np.array(origin) + np.array(spacing) * (np.array(shape) - 1)
    assert (v >= lo).all() and (v <= hi).all()
    # the vertices are near the zero set: the torus's exact SDF at them is small
    ref = sdc.mesh(vol, spacing=spacing, origin=origin, method="mc")[0]
    assert abs(v.mean(0) - ref.mean(0)).max() < 0.05
    assert f.min() == 0 and f.max() == len(v) - 1
    for method in ("mc", "dc", "ndc"):
        st = sdc.mesh(vol, spacing=spacing, origin=origin, method=method, return_stats=True)[2]
        assert st["method"] == method


def test_arrays_own_their_memory():
    vol = torus((20, 20, 20), (1, 1, 1), (0, 0, 0))
    v, f = sdc.mesh(vol)
    del vol
    v2 = v.copy()
    import gc
    gc.collect()
    assert np.array_equal(v, v2) and v.base is not None


# ---- the GIL ---------------------------------------------------------------------------------

def test_gil_is_released():
    vol = torus((96, 96, 96), (1, 1, 1), (0, 0, 0), noise=0.05)
    count = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=spin)
    t.start()
    try:
        time.sleep(0.05)
        c0, t0 = count[0], time.perf_counter()
        time.sleep(0.1)
        rate = (count[0] - c0) / (time.perf_counter() - t0)  # the spinner alone
        c0 = count[0]
        _, _, st = sdc.mesh(vol, threads=1, return_stats=True)
        during = count[0] - c0
    finally:
        stop.set()
        t.join()
    # Holding the GIL for the whole library call, the spinner would get at most a switch
    # interval or two (5 ms each); released, it runs for most of the call.
    # (the call must be long against a switch interval for the count to mean anything)
    assert st["time_s"] > 0.02, st["time_s"]
    assert during > 0.2 * rate * st["time_s"], (during, rate, st["time_s"])


def test_concurrent_calls_agree():
    vol = torus((32, 32, 32), (1, 1, 1), (0, 0, 0), noise=0.05)
    ref = sdc.mesh(vol, threads=1)
    out = [None] * 4

    def run(i):
        out[i] = sdc.mesh(vol, threads=1)

    ts = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for o in out:
        assert_same_mesh(o, ref)


# ---- bad input never crashes ------------------------------------------------------------------

GOOD = torus((8, 8, 8), (1, 1, 1), (0, 0, 0))


@pytest.mark.parametrize("vol", [
    np.zeros((4, 4)), np.zeros((2, 2, 2, 2)), np.zeros((0, 5, 5), np.float32),
    np.zeros((1, 5, 5), np.float32), np.zeros((5, 5, 5), np.complex64), np.array("abc"),
    np.zeros((3, 3, 3), object), [], 3.0,
])
def test_bad_volumes(vol):
    with pytest.raises(ValueError):
        sdc.mesh(vol)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e39])
def test_non_finite_values(bad):
    vol = GOOD.astype(np.float64)
    vol[2, 3, 4] = bad
    for method in sdc.METHODS:
        with pytest.raises(sdc.NumericError, match=r"volume\[2, 3, 4\]") as e:
            sdc.mesh(vol, method=method)
        assert isinstance(e.value, ValueError) and e.value.status == "SDC_ERR_NUMERIC"


def test_absurd_size_is_refused_before_allocating():
    huge = np.broadcast_to(np.float32(1), (2000, 2000, 2000))  # 8e9 nodes, 4 bytes of memory
    with pytest.raises(sdc.RangeError):
        sdc.mesh(huge)


@pytest.mark.parametrize("kw", [
    {"method": "marching"}, {"spacing": (0, 1, 1)}, {"spacing": (-1, 1, 1)},
    {"spacing": (np.nan, 1, 1)}, {"spacing": (1, 1)}, {"origin": (np.inf, 0, 0)},
    {"origin": (1e38, 0, 0), "spacing": 1e38}, {"level": np.nan}, {"level": 1e300},
    {"bounds": ((0, 0, 0), (1, -1, 1))}, {"bounds": ((0, 0, 0),)},
    {"bounds": ((0, 0, 0), (1, 1, 1)), "spacing": 2}, {"method": "mc", "clamp": True},
    {"method": "mc", "refine": 3}, {"method": "sdc", "weld": False}, {"refine": -1},
    {"refine_lr": 2.0}, {"method": "dc", "model": "x.sdcnn"},
])
def test_bad_arguments(kw):
    with pytest.raises(ValueError):
        sdc.mesh(GOOD, **kw)


def test_bad_model_files(tmp_path):
    with pytest.raises(OSError) as e:
        sdc.mesh(GOOD, model=tmp_path / "missing.sdcnn")
    assert isinstance(e.value, sdc.FileError) and e.value.filename == str(tmp_path / "missing.sdcnn")
    assert "missing.sdcnn" in str(e.value)
    (tmp_path / "junk.sdcnn").write_bytes(b"not a model at all" * 10)
    with pytest.raises(sdc.FormatError):
        sdc.mesh(GOOD, model=tmp_path / "junk.sdcnn")


def test_warnings():
    with pytest.warns(sdc.MeshWarning, match="occupancy"):
        sdc.mesh((GOOD < 0).astype(np.float32))
    with pytest.warns(sdc.MeshWarning, match="inside out"):
        sdc.mesh(-GOOD)
    with pytest.warns(sdc.MeshWarning, match="empty"):
        v, f = sdc.mesh(np.ones((5, 5, 5), np.float32))
    assert v.shape == (0, 3) and f.shape == (0, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sdc.mesh(GOOD)
        sdc.mesh(np.ones((5, 5, 5), np.float32), warn=False)
    # a field flatter than a distance (a decoder's clamped prediction): the learned methods warn,
    # with the measured steepness in stats; not with field='density', mc or warn=False
    flat = (GOOD * 0.25).astype(np.float32)
    with pytest.warns(sdc.MeshWarning, match="flatter than a distance field"):
        v, f, st = sdc.mesh(flat, return_stats=True)
    assert 0.2 < st["gradient_scale"] < 0.35
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sdc.mesh(flat, field="density")
        sdc.mesh(flat, method="mc")
        sdc.mesh(flat, warn=False)
        v, f, st = sdc.mesh(GOOD, return_stats=True)
        assert 0.95 < st["gradient_scale"] < 1.2


# ---- files ------------------------------------------------------------------------------------

def test_grid_files(tmp_path):
    vol = torus((9, 7, 5), (1, 1, 1), (0, 0, 0))
    sdc.write_grid(tmp_path / "g.npy", vol)
    buf = io.BytesIO()
    np.save(buf, vol)
    assert (tmp_path / "g.npy").read_bytes() == buf.getvalue()
    assert np.array_equal(sdc.read_grid(tmp_path / "g.npy"), vol)
    sdc.write_grid(tmp_path / "g.sdf", vol.astype(np.float64))
    assert np.array_equal(sdc.read_grid(tmp_path / "g.sdf"), vol)
    # numpy's other layouts read as the same values
    np.save(tmp_path / "f.npy", np.asfortranarray(vol.astype(">f8")))
    assert np.array_equal(sdc.read_grid(tmp_path / "f.npy"), vol)
    arr, geo = sdc.read_grid(tmp_path / "g.npy", with_geometry=True)
    # a non-cubic bare array: cubic cells, the longest axis spanning [-0.5, 0.5]
    assert geo["source"] == "default" and geo["origin"] == (-0.5, -0.375, -0.25)
    assert geo["spacing"] == (1 / 8, 1 / 8, 1 / 8)


def test_grid_file_errors(tmp_path):
    with pytest.raises(OSError) as e:
        sdc.read_grid(tmp_path / "none.npy")
    assert e.value.filename == str(tmp_path / "none.npy")
    data = (io.BytesIO(), )[0]
    np.save(data, GOOD)
    raw = data.getvalue()
    for n in (0, 5, 60, len(raw) - 1):
        (tmp_path / "t.npy").write_bytes(raw[:n])
        with pytest.raises(ValueError) as e:
            sdc.read_grid(tmp_path / "t.npy")
        assert isinstance(e.value, sdc.Error)
    np.save(tmp_path / "i.npy", np.zeros((3, 3, 3), np.int32))
    with pytest.raises(sdc.UnsupportedError):
        sdc.read_grid(tmp_path / "i.npy")
    with pytest.raises(OSError) as e:
        sdc.write_grid(tmp_path / "no" / "dir" / "g.npy", GOOD)
    assert e.value.filename == str(tmp_path / "no" / "dir" / "g.npy")
    with pytest.raises(ValueError):
        sdc.write_grid(tmp_path / "g.txt", GOOD)
    bad = GOOD.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(sdc.NumericError):
        sdc.write_grid(tmp_path / "g.npy", bad)
    assert not (tmp_path / "g.npy").exists()


@pytest.mark.parametrize("ext", ["obj", "ply", "off", "stl"])
def test_mesh_files(tmp_path, ext):
    v, f = sdc.mesh(torus((16, 16, 16), (0.1, 0.1, 0.1), (0, 0, 0)), spacing=0.1)
    p = tmp_path / ("m." + ext)
    sdc.write_mesh(p, v, f.astype(np.int64))
    v2, f2 = sdc.read_mesh(p)
    if ext == "stl":  # STL stores corners; the reader welds them by position
        assert v2.shape == v.shape and f2.shape == f.shape
        assert np.array_equal(np.sort(v2.view(np.uint32), 0), np.sort(v.view(np.uint32), 0))
    else:
        assert_same_mesh((v2, f2), (v, f))


def test_mesh_file_errors(tmp_path):
    v = np.zeros((3, 3), np.float32)
    v[1, 0] = v[2, 1] = 1
    for f in ([[0, 1, 3]], [[0, 1, -1]], np.array([[0, 1, 2**40]], np.uint64)):
        with pytest.raises(ValueError, match="not a vertex index"):
            sdc.write_mesh(tmp_path / "m.obj", v, f)
    with pytest.raises(ValueError):
        sdc.write_mesh(tmp_path / "m.obj", v, [[0.0, 1.0, 2.0]])
    with pytest.raises(ValueError):
        sdc.write_mesh(tmp_path / "m.obj", v[:, :2], [[0, 1, 2]])
    with pytest.raises(ValueError):
        sdc.write_mesh(tmp_path / "m.xyz", v, [[0, 1, 2]])
    bad = v.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError):
        sdc.write_mesh(tmp_path / "m.obj", bad, [[0, 1, 2]])
    assert not (tmp_path / "m.obj").exists()
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    with pytest.raises(sdc.FormatError) as e:
        sdc.read_mesh(tmp_path / "bad.obj")
    assert e.value.line == 3
    with pytest.raises(OSError):
        sdc.read_mesh(tmp_path / "none.obj")
    sdc.write_mesh(tmp_path / "empty.obj", np.zeros((0, 3)), [])
    v0, f0 = sdc.read_mesh(tmp_path / "empty.obj")
    assert v0.shape == (0, 3) and f0.shape == (0, 3)


# ---- sdf and eval ------------------------------------------------------------------------------

def box_mesh(s=0.3):
    v = np.array([[x, y, z] for x in (-s, s) for y in (-s, s) for z in (-s, s)], np.float32)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.int32)
    return v + np.float32(0.1), f


@needs_cli
def test_sdf_equals_cli(tmp_path):
    v, f = box_mesh()
    sdc.write_mesh(tmp_path / "box.off", v, f)
    cli("sdf", tmp_path / "box.off", "--res", 20, "-o", tmp_path / "b.npy", "--quiet")
    grid, st = sdc.sdf(v, f, res=20, return_stats=True)
    ref = np.load(tmp_path / "b.npy")
    assert grid.shape == (21, 21, 21) and np.array_equal(grid, ref)
    meta = json.loads((tmp_path / "b.npy.json").read_text())
    assert st["scale"] == meta["scale"] and list(st["translate"]) == meta["translate"]
    assert st["closed"] == 1 and st["inside"] == meta["inside_nodes"]
    b = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    cli("sdf", tmp_path / "box.off", "--res", 16, "-o", tmp_path / "c.npy", "--quiet",
        "--bounds", *b[0], *b[1])
    assert np.array_equal(sdc.sdf(v, f, res=16, bounds=b), np.load(tmp_path / "c.npy"))
    # mesh the grid back in the mesh's own frame: vertices on the box
    grid = sdc.sdf(v, f, res=16, bounds=b)
    mv, mf = sdc.mesh(grid, bounds=b, method="dc")
    assert abs(mv.min(0) - v.min(0)).max() < 0.01 and abs(mv.max(0) - v.max(0)).max() < 0.01


def test_sdf_options_and_errors():
    v, f = box_mesh()
    g = sdc.sdf(v, f, res=(4, 6, 8), sign="none")
    assert g.shape == (5, 7, 9) and (g >= 0).all()
    with pytest.raises(ValueError):
        sdc.sdf(v, f, res=0)
    with pytest.raises(ValueError):
        sdc.sdf(v, f, sign="maybe")
    with pytest.raises(ValueError):
        sdc.sdf(v, np.zeros((0, 3), np.int32))  # no triangles
    with pytest.raises(ValueError):
        sdc.sdf(v, f, res=2000)  # 2001^3 nodes
    bad = v.copy()
    bad[0, 0] = np.inf
    with pytest.raises(ValueError):
        sdc.sdf(bad, f)


@needs_cli
def test_eval(tmp_path):
    v, f = box_mesh()
    grid, st = sdc.sdf(v, f, res=24, bounds=((-0.5,) * 3, (0.5,) * 3), return_stats=True)
    pv, pf = sdc.mesh(grid, spacing=st["spacing"], origin=st["origin"])
    m = sdc.eval(pv, pf, v, f, samples=5000, threads=1)
    # (cd has a sampling floor at 5000 samples; p2s has none)
    assert m["samples"] == 5000 and 0 < m["p2s"] < 0.005 and m["nc"] > 0.9 and m["iou"] > 0.99
    assert m["si_pred"]["si"] == 0 and m["topology_pred"]["boundary_edges"] == 0
    m2 = sdc.eval(pv, pf, v, f, samples=5000, threads=2)
    m2["time_s"] = m["time_s"]
    assert repr(m2) == repr(m)  # repr: NaN equal to NaN, floats exact
    sdc.write_mesh(tmp_path / "p.ply", pv, pf)
    sdc.write_mesh(tmp_path / "g.off", v, f)
    r = cli("eval", tmp_path / "p.ply", tmp_path / "g.off", "--samples", 5000, "--json")
    j = json.loads(r.stdout)
    assert j["cd"] == pytest.approx(1e3 * m["cd"], rel=1e-7)
    assert j["f1"] == pytest.approx(100 * m["f1"], rel=1e-7)
    assert j["iou"] == pytest.approx(100 * m["iou"], rel=1e-7)
    skipped = sdc.eval(pv, pf, v, f, samples=1000, si=False, iou=False)
    assert skipped["si_pred"] is None and np.isnan(skipped["iou"])
    with pytest.raises(ValueError):
        sdc.eval(pv, pf, v, f, normalize="unit")
    with pytest.raises(ValueError):
        sdc.eval(pv, pf, v, f, samples=0)
    with pytest.raises(ValueError):
        sdc.eval(pv, pf, v, [[0, 1, 99]])
    with pytest.raises(ValueError):
        sdc.eval(np.zeros((0, 3)), [], v, f)


# ---- differentiable vertices -------------------------------------------------------------------

@pytest.mark.parametrize("method", ["sdc", "ndc"])
def test_sdc_vertices_match_the_mesher(method):
    spacing, origin = (0.5, 0.5, 0.5), (1.0, 2.0, 3.0)
    vol = torus((20, 20, 20), spacing, origin, noise=0.05)
    v, f = sdc.sdc_vertices(vol, spacing, origin, method=method)
    mv, mf = sdc.mesh(vol, spacing=spacing, origin=origin, method=method,
                      gate=False if method == "sdc" else None)
    assert np.array_equal(f, mf) and v.shape == mv.shape
    # sdc.mesh only applies the head's test-time rule: SDC's vertices are kept 1e-6 cell inside
    # their cells, NDC's clipped to their closed cells (so those differ on a cell face)
    same = (abs(v - mv) < 1e-4).all(1)
    if method == "sdc":
        assert same.all()
    else:
        cell = (mv[~same] - np.array(origin)) / np.array(spacing)
        assert (abs(cell - np.round(cell)) < 1e-5).any(1).all() and same.mean() > 0.5


@pytest.mark.parametrize("method", ["sdc", "ndc"])
def test_sdc_vertices_backward_finite_differences(method):
    """dL/dvalue at single nodes by central differences, L = sum(w * verts) for random w,
    against sdc_vertices_backward: at the 5 nodes of largest gradient and 5 random nodes of
    the network's band, skipping nodes that could change sign (the connectivity has no
    gradient). The built-in models have sigmoid (SDC) and linear (NDC) heads, for which the
    gradient is exact; a residual head's QEF base is held constant (not tested here)."""
    spacing, origin = (0.5, 0.5, 0.5), (0.0, 0.0, 0.0)
    vol = torus((16, 16, 16), spacing, origin, noise=0.1).astype(np.float64)
    head = sdc.mesh(vol, spacing=spacing, method=method, return_stats=True)[2]["head"]
    if head == "residual":
        pytest.skip("the residual head's base is held constant: not the full derivative")
    rng = np.random.default_rng(7)
    v0, f0 = sdc.sdc_vertices(vol.astype(np.float32), spacing, origin, method=method)
    w = rng.standard_normal(v0.shape).astype(np.float32)
    g = sdc.sdc_vertices_backward(vol.astype(np.float32), w, spacing, origin, method=method)
    assert g.shape == vol.shape and g.dtype == np.float32 and np.isfinite(g).all()
    # world units, 4e-3 cell: the float32 rounding of the moved vertices (ulp ~5e-7 here) is
    # then ~1e-3 in the difference quotient, the curvature error ~1% of the gradient
    h = 2e-3
    g = g.ravel()
    band = np.flatnonzero((g != 0) & (np.abs(vol.ravel()) > 4 * h))
    nodes = list(band[np.argsort(-np.abs(g[band]))[:5]]) + list(rng.choice(band, 5, replace=False))

    def L(idx, t):
        x = vol.copy().ravel()
        x[idx] += t
        vt, ft = sdc.sdc_vertices(x.reshape(vol.shape).astype(np.float32), spacing, origin,
                                  method=method)
        assert np.array_equal(ft, f0)  # the same connectivity
        return float(np.dot(w.ravel().astype(np.float64), vt.ravel().astype(np.float64)))

    for idx in nodes:
        fd = (L(idx, h) - L(idx, -h)) / (2 * h)
        assert abs(fd - g[idx]) <= 3e-2 * abs(g[idx]) + 5e-3, (idx, fd, g[idx])


def test_sdc_vertices_errors():
    v, f = sdc.sdc_vertices(GOOD)
    with pytest.raises(ValueError, match="rows"):
        sdc.sdc_vertices_backward(GOOD, np.zeros((len(v) + 1, 3)))
    with pytest.raises(ValueError):
        sdc.sdc_vertices_backward(GOOD, np.zeros((len(v), 2)))
    with pytest.raises(ValueError):
        sdc.sdc_vertices_backward(GOOD, np.full((len(v), 3), np.nan))
    with pytest.raises(ValueError):
        sdc.sdc_vertices(GOOD, method="mc")
    bad = GOOD.copy()
    bad[1, 1, 1] = np.nan
    with pytest.raises(sdc.NumericError):
        sdc.sdc_vertices(bad)


def test_import_without_torch():
    """`import sdc` never imports torch; without torch, `import sdc.torch` fails with a message
    that says what to install (torch is hidden here by a None entry in sys.modules)."""
    code = ("import sys; sys.modules['torch'] = None\n"
            "import sdc\n"
            "assert 'torch' not in sys.modules or sys.modules['torch'] is None\n"
            "try:\n"
            "    import sdc.torch\n"
            "except ImportError as e:\n"
            "    print(e)\n")
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert "sdc.torch needs PyTorch" in r.stdout and "python3-torch" in r.stdout


# ---- the extension's wrappers under sdc.torch ------------------------------------------------

def _closest_brute(p, a, b, c):
    """Closest point of triangle abc to p by projecting onto the plane and the three edges
    (numpy, double): the reference for _nearest."""
    best = None
    n = np.cross(b - a, c - a)
    nn = n @ n
    if nn > 0:
        q = p - ((p - a) @ n) / nn * n
        w = np.array([np.cross(c - b, q - b) @ n, np.cross(a - c, q - c) @ n,
                      np.cross(b - a, q - a) @ n]) / nn
        if (w >= 0).all():
            best = q
    cands = [] if best is None else [best]
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip((p - u) @ (v - u) / max((v - u) @ (v - u), 1e-300), 0, 1)
        cands.append(u + t * (v - u))
    d = [np.sum((p - q) ** 2) for q in cands]
    return min(d)


def test_nearest_wrapper_against_brute_force():
    rng = np.random.default_rng(11)
    verts = rng.uniform(-1, 1, (40, 3))
    faces = rng.integers(0, 40, (25, 3)).astype(np.int64)
    pts = rng.uniform(-1.5, 1.5, (300, 3))
    for threads in (1, 3):
        tri, bary, cl, d2 = sdc._sdc._nearest(verts, faces, pts, threads)
        assert tri.dtype == np.int64 and bary.shape == cl.shape == (300, 3) and d2.shape == (300,)
        if threads == 1:
            ref = (tri, bary, cl, d2)
        else:
            assert all(np.array_equal(x, y) for x, y in zip(ref, (tri, bary, cl, d2)))
    for q in range(len(pts)):
        brute = min(_closest_brute(pts[q], *verts[f]) for f in faces)
        assert d2[q] == pytest.approx(brute, rel=1e-9, abs=1e-14)
        t = verts[faces[tri[q]]]
        assert np.allclose(bary[q] @ t, cl[q], atol=1e-12) and abs(bary[q].sum() - 1) < 1e-12
        assert np.sum((cl[q] - pts[q]) ** 2) == pytest.approx(d2[q], rel=1e-9, abs=1e-14)


def test_nearest_and_loss_eval_wrappers_refuse_bad_arguments():
    v = np.zeros((3, 3))
    f = np.array([[0, 1, 2]], np.int64)
    p = np.zeros((2, 3))
    with pytest.raises(TypeError):
        sdc._sdc._nearest(v.astype(np.float32), f, p, 1)
    with pytest.raises(TypeError):
        sdc._sdc._nearest(v, f.astype(np.int32), p, 1)
    with pytest.raises(TypeError):
        sdc._sdc._nearest(v, f, p[:, :2].copy(), 1)
    with pytest.raises(ValueError, match="empty"):
        sdc._sdc._nearest(v, f[:0], p, 1)
    with pytest.raises(sdc.InvalidError):
        sdc._sdc._nearest(v, f - 1, p, 1)
    with pytest.raises(sdc.InvalidError):
        sdc._sdc._nearest(v, f + 1, p, 1)
    bad = p.copy()
    bad[1, 2] = np.nan
    with pytest.raises(sdc.NumericError, match=r"points\[1, 2\]"):
        sdc._sdc._nearest(v, f, bad, 1)
    tri, bary, cl, d2 = sdc._sdc._nearest(v, f, p[:0], 1)  # no query
    assert tri.shape == (0,)
    vv, ff = sdc.sdc_vertices(GOOD)
    with pytest.raises(ValueError, match="active cells"):
        sdc._sdc._loss_eval(GOOD, vv[:-1].copy(), (0, 0, 0), (1, 1, 1), 1.5, 0.0, 1)
    with pytest.raises(TypeError):
        sdc._sdc._loss_eval(GOOD, vv.astype(np.float64), (0, 0, 0), (1, 1, 1), 1.5, 0.0, 1)
    terms, g = sdc._sdc._loss_eval(GOOD, vv, (0, 0, 0), (1, 1, 1), 1.5, 0.01, 1)
    assert terms["band_nodes"] > 0 and terms["alpha"] == 0.01 and g.shape == vv.shape
    assert terms["total"] == pytest.approx(terms["dist"] + 0.01 * terms["normal"])
