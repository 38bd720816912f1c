"""Tests of sdc.torch (python/sdc/torch.py): the learned mesher's vertices and the distance
loss L_SDR as PyTorch autograd functions. Skipped, with the reason, where torch is missing.

Gradients are checked with torch.autograd.gradcheck in float64 (fast mode: a random projection
of the inputs and the outputs, several seeds) against central differences; forward values
against sdc.sdc_vertices, sdc.mesh and the library's own L_D (sdc_loss_eval)."""
import numpy as np
import pytest

torch = pytest.importorskip(
    "torch", reason="PyTorch is not installed (Debian: apt-get install python3-torch, or "
    "tools/setup --test-deps): sdc.torch is not tested")

import sdc  # noqa: E402
import sdc.torch as st  # noqa: E402
from torch.autograd import gradcheck  # noqa: E402

N = 12
H = 1.0 / (N - 1)
SP = (H, H, H)


def sphere(n=N, centre=(0.52, 0.47, 0.51), radius=0.31, spacing=SP, origin=(0.0, 0.0, 0.0)):
    """A sphere's SDF (float64, world units) on origin + spacing * index."""
    axes = [origin[a] + spacing[a] * np.arange(n) for a in range(3)]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    return np.sqrt((x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2) - radius


def box(n=N, centre=(0.49, 0.53, 0.5), half=(0.27, 0.22, 0.3), spacing=SP):
    axes = [spacing[a] * np.arange(n) for a in range(3)]
    p = np.stack(np.meshgrid(*axes, indexing="ij"), -1) - np.array(centre)
    q = np.abs(p) - np.array(half)
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)


def check_margins(vol, h, eps, band=1.5):
    """The finite differences must not move a node across 0 (the connectivity) or across the
    band's edge (the node set): both are constants of the values with no gradient."""
    a = np.abs(vol) / h
    assert a.min() > 2 * eps / h and np.abs(a - band).min() > 2 * eps / h


def t64(a, grad=True):
    return torch.tensor(np.asarray(a, np.float64), requires_grad=grad)


# ---- forward values -----------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["sdc", "ndc"])
def test_vertices_equal_sdc_vertices_and_mesh(method):
    spacing, origin = (0.05, 0.05, 0.05), (1.0, -2.0, 0.5)
    vol = sphere(20, (1.47, -1.52, 0.98), 0.3, spacing, origin).astype(np.float32)
    v, f = st.vertices(torch.from_numpy(vol), spacing, origin, method=method)
    rv, rf = sdc.sdc_vertices(vol, spacing, origin, method=method)
    assert v.dtype == torch.float32 and f.dtype == torch.int64 and len(v) > 100
    assert np.array_equal(v.numpy().view(np.uint32), rv.view(np.uint32))
    mv, mf = sdc.mesh(vol, spacing=spacing, origin=origin, method=method,
                      gate=False if method == "sdc" else None)
    assert np.array_equal(f.numpy(), mf)
    # float64 in: the same values (the network runs in float32), returned as float64
    v64, f64 = st.vertices(torch.from_numpy(vol.astype(np.float64)), spacing, origin,
                           method=method)
    assert v64.dtype == torch.float64 and torch.equal(v64.float(), v) and torch.equal(f64, f)


def test_distance_loss_equals_library_L_D():
    """With M the SDC mesh of the same grid, distance_loss is the library's L_D (sdc_loss_eval,
    input = target, alpha 0), and its gradient to the vertices is the library's dL/dverts."""
    spacing, origin = (0.04, 0.04, 0.04), (-0.3, 0.2, 0.1)
    vol = box(24, (0.47, 0.45, 0.5), (0.25, 0.2, 0.28), spacing)
    vol = vol.astype(np.float32)
    for band in (1.5, 2.5):
        v, f = sdc.sdc_vertices(vol, spacing, origin)
        verts = torch.from_numpy(v).requires_grad_(True)
        loss = st.distance_loss(torch.from_numpy(vol), verts, f, spacing, origin, band=band)
        loss.backward()
        terms, g = sdc._sdc._loss_eval(vol, v, origin, spacing, band, 0.0, 1)
        assert terms["band_nodes"] > 500
        assert loss.item() == pytest.approx(terms["dist"], rel=1e-5)
        # the library takes the vertices in float32 cell units ((v - origin) / spacing,
        # rounded: ulp 2e-6 cell), this function in double world units
        assert np.allclose(verts.grad.numpy(), g, rtol=1e-3, atol=2e-5 * np.abs(g).max())


def test_distance_loss_by_hand():
    """A single triangle and three nodes: the loss and both gradients from the formulas."""
    verts = t64([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0]])
    faces = torch.tensor([[0, 1, 2]])
    vals = np.full((2, 2, 2), 10.0)  # outside the band except the nodes set below
    vals[1, 1, 1] = 0.5              # node (1,1,1): closest point (1,1,0), d = 1
    vals[1, 1, 0] = -0.25            # node (1,1,0): on the triangle, d = 0
    vals[0, 0, 1] = 1.2              # node (0,0,1): closest point (0,0,0), a vertex, d = 1
    values = t64(vals)
    loss = st.distance_loss(values, verts, faces)
    r = np.array([0.5 - 1.0, 0.25 - 0.0, 1.2 - 1.0])
    assert loss.item() == pytest.approx(np.mean(r ** 2), rel=1e-14)
    loss.backward()
    gv = np.zeros((2, 2, 2))
    gv[1, 1, 1], gv[1, 1, 0], gv[0, 0, 1] = 2 * r[0] / 3, -2 * r[1] / 3, 2 * r[2] / 3
    assert np.allclose(values.grad.numpy(), gv, rtol=1e-14, atol=0)
    # node (1,1,1): -2 r b_i (c - g) / d / 3 with c - g = (0,0,-1), b = (1/2, 1/4, 1/4);
    # node (0,0,1): all on vertex 0; node (1,1,0): d = 0, no gradient
    e = np.zeros((3, 3))
    e[:, 2] = -2 * r[0] * np.array([0.5, 0.25, 0.25]) * -1.0 / 3
    e[0, 2] += -2 * r[2] * -1.0 / 3
    assert np.allclose(verts.grad.numpy(), e, rtol=1e-12, atol=1e-15)


def test_empty_mesh_and_empty_band():
    vol = t64(np.full((6, 6, 6), 3.0))  # no surface: no vertex, no face
    v, f = st.vertices(vol)
    assert v.shape == (0, 3) and f.shape == (0, 3)
    loss = st.sdr_loss(vol)
    assert loss.item() == 0.0
    loss.backward()
    assert torch.count_nonzero(vol.grad) == 0
    # a mesh, but no node within the band
    verts = t64([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    loss = st.distance_loss(vol, verts, torch.tensor([[0, 1, 2]]), band=1.0)
    loss.backward()
    assert loss.item() == 0.0 and torch.count_nonzero(verts.grad) == 0


# ---- gradients against finite differences -------------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradcheck_distance_loss(seed):
    """Exact in double: tight tolerances. Vertices moved off the SDC mesh at random, so the
    gradient to the vertices is not near 0."""
    torch.manual_seed(seed)
    vol = sphere()
    check_margins(vol, H, 1e-6)
    v, f = sdc.sdc_vertices(vol, SP)
    rng = np.random.default_rng(seed)
    verts = t64(v + 0.1 * H * rng.standard_normal(v.shape))
    assert gradcheck(lambda a, b: st.distance_loss(a, b, f, SP), (t64(vol), verts), eps=1e-6,
                     atol=1e-8, rtol=1e-6, fast_mode=True)


def test_gradcheck_distance_loss_full_small():
    """The full Jacobian (every value and every vertex coordinate) on a small box grid, in a
    frame with an origin and unequal spacing."""
    spacing, origin = (0.2, 0.25, 0.3), (0.1, -0.2, 0.3)
    n = 6
    axes = [origin[a] + spacing[a] * np.arange(n) for a in range(3)]
    p = np.stack(np.meshgrid(*axes, indexing="ij"), -1) - np.array([0.63, 0.41, 1.02])
    q = np.abs(p) - np.array([0.37, 0.43, 0.51])
    vol = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)
    h = np.mean(spacing)
    check_margins(vol, h, 1e-6)
    v, f = sdc.sdc_vertices(vol, spacing, origin)
    assert 10 < len(v) < 200
    verts = t64(v + 0.05 * h * np.random.default_rng(3).standard_normal(v.shape))
    assert gradcheck(lambda a, b: st.distance_loss(a, b, f, spacing, origin), (t64(vol), verts),
                     eps=1e-6, atol=1e-8, rtol=1e-6)


@pytest.mark.parametrize("method", ["sdc", "ndc"])
@pytest.mark.parametrize("seed", [0, 1])
def test_gradcheck_vertices(method, seed):
    """Through the float32 network: differences of 1e-3 cell (the rounding of the float32
    outputs, ulp 6e-8 here, is then ~1e-4 of the quotient) and a tolerance of 1%."""
    torch.manual_seed(seed)
    vol = sphere()
    eps = 1e-3 * H
    check_margins(vol, H, eps)
    assert gradcheck(lambda a: st.vertices(a, SP, method=method)[0], (t64(vol),), eps=eps,
                     atol=1e-4, rtol=1e-2, fast_mode=True)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradcheck_sdr_loss(seed):
    """The composition: d(L_SDR)/d(values) directly and through the mesh. The mesh path is
    checked to matter (it is not a small correction), so dropping it would fail here."""
    torch.manual_seed(seed)
    vol = box() if seed == 2 else sphere()
    eps = 1e-3 * H
    check_margins(vol, H, eps)
    assert gradcheck(lambda a: st.sdr_loss(a, SP), (t64(vol),), eps=eps, atol=1e-5, rtol=1e-2,
                     fast_mode=True)
    a = t64(vol)
    st.sdr_loss(a, SP).backward()
    b = t64(vol)
    st.sdr_loss(b, SP, through_mesh=False).backward()
    assert (a.grad - b.grad).norm() > 0.2 * a.grad.norm()


def test_sdr_loss_trains_a_field():
    """A few steps of gradient descent on a field (here the grid values themselves, standing
    in for a network's outputs at the nodes) lower L_SDR: a noisy sphere grows closer to the
    distance to its own SDC mesh."""
    rng = np.random.default_rng(5)
    vol = t64(sphere() + 0.3 * H * rng.standard_normal((N, N, N)))
    opt = torch.optim.SGD([vol], lr=0.5)
    losses = []
    for _ in range(8):
        opt.zero_grad()
        loss = st.sdr_loss(vol, SP)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.3 * losses[0], losses


# ---- determinism ----------------------------------------------------------------------------------

def test_thread_count_independent():
    vol = sphere(24, (0.5, 0.52, 0.47), 0.3, (1 / 23,) * 3)
    out = []
    for threads in (1, 2, 3):
        a = t64(vol)
        loss, v, f = st.sdr_loss(a, (1 / 23,) * 3, threads=threads, return_mesh=True)
        loss.backward()
        out.append((loss.item(), v.detach().numpy().copy(), f.numpy().copy(), a.grad.numpy()))
    for o in out[1:]:
        assert o[0] == out[0][0]
        for x, y in zip(o[1:], out[0][1:]):
            assert np.array_equal(x, y)


# ---- errors -------------------------------------------------------------------------------------

def test_errors():
    vol = torch.from_numpy(sphere().astype(np.float32))
    v, f = st.vertices(vol, SP)
    # faces as any integer tensor or array
    ref = st.distance_loss(vol, v, f, SP)
    for ff in (f.int(), f.numpy().astype(np.uint32), f.numpy().tolist()):
        assert st.distance_loss(vol, v, ff, SP).item() == ref.item()
    with pytest.raises(ValueError, match="CPU only"):
        st.vertices(torch.empty((4, 4, 4), device="meta"))
    with pytest.raises(ValueError, match="CPU only"):
        st.distance_loss(vol, v.to("meta"), f)
    with pytest.raises(TypeError, match="float32 or float64"):
        st.vertices(vol.half())
    with pytest.raises(TypeError, match="float32 or float64"):
        st.vertices(vol.int())
    with pytest.raises(TypeError, match="torch.Tensor"):
        st.vertices(vol.numpy())
    with pytest.raises(ValueError, match="3-D"):
        st.vertices(vol[0])
    with pytest.raises(ValueError, match="at least 2 nodes"):
        st.vertices(vol[:1])
    with pytest.raises(ValueError, match="method"):
        st.vertices(vol, method="mc")
    with pytest.raises(ValueError, match="spacing"):
        st.vertices(vol, spacing=(1, 0, 1))
    bad = vol.clone()
    bad[3, 4, 5] = float("nan")
    with pytest.raises(sdc.NumericError):
        st.vertices(bad)
    with pytest.raises(sdc.NumericError, match=r"values\[3, 4, 5\]"):
        st.distance_loss(bad, v, f)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        st.distance_loss(vol, v[:, :2], f)
    with pytest.raises(TypeError, match="integers"):
        st.distance_loss(vol, v, f.double())
    with pytest.raises(sdc.InvalidError, match="not a vertex index"):
        st.distance_loss(vol, v, f.clamp(max=len(v)) + 1)
    with pytest.raises(sdc.InvalidError, match="not a vertex index"):
        st.distance_loss(vol, v, f - 1)
    vn = v.clone()
    vn[0, 0] = float("inf")
    with pytest.raises(sdc.NumericError, match="verts"):
        st.distance_loss(vol, vn, f)
    with pytest.raises(ValueError, match="band"):
        st.distance_loss(vol, v, f, band=0)
    # the backward of the vertices needs the same connectivity; double backward is refused
    a = vol.double().requires_grad_(True)
    loss = st.sdr_loss(a, SP)
    (g,) = torch.autograd.grad(loss, a, create_graph=True)
    with pytest.raises(RuntimeError):
        g.sum().backward()


def test_in_place_change_is_detected():
    """The vertices' backward re-reads the volume (saved for backward): changing it in place
    between forward and backward is torch's usual error, not a wrong gradient."""
    a = t64(sphere())
    b = a * 1.0
    v, f = st.vertices(b, SP)
    with torch.no_grad():
        b.add_(0.01)
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        v.sum().backward()
