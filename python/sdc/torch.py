"""sdc.torch: the learned mesher and the distance-to-mesh loss as PyTorch autograd functions.

    import sdc.torch
    verts, faces = sdc.torch.vertices(volume, spacing, origin)    # d(verts)/d(volume): the network
    loss = sdc.torch.distance_loss(volume, verts, faces, spacing, origin)   # L_SDR, both paths
    loss = sdc.torch.sdr_loss(volume, spacing, origin)            # the two composed
    loss.backward()                                               # volume.grad

The regulariser of a deep implicit network (a DeepSDF f trained so that its SDF agrees with the
distance to the mesh a frozen SDC extracts from it): volume = f(grid nodes), and

    L_SDR = (1/|B|) sum_{g in B} ((|f(g)| - d(g, M(f))) / h)^2,   B = {g : |f(g)| < band * h},

M(f) the mesh of sdc.torch.vertices, h the spacing (cell units, the units of the library's L_D,
sdc/loss.h). Its gradient reaches f(g) directly (through |f(g)|) and through the mesh vertices
and the network (through d). docs/python.md is the manual.

CPU tensors only, float32 or float64 (the network runs in float32; gradients come back in the
input's dtype). The C calls release the GIL; every result is the same for any `threads`.
Importing this module needs torch; `import sdc` does not.
"""
try:
    import torch
    from torch.autograd.function import once_differentiable
except ImportError as e:  # pragma: no cover - exercised where torch is absent
    raise ImportError("sdc.torch needs PyTorch (Debian: apt-get install python3-torch, or "
                      "tools/setup --test-deps); the rest of sdc works without it") from e

import numpy as np

from . import _sdc, _vec3, _path, sdc_vertices, sdc_vertices_backward
from ._errors import NumericError

__all__ = ["vertices", "distance_loss", "sdr_loss"]

_FLOATS = (torch.float32, torch.float64)


# ---- argument checks ----------------------------------------------------------------------------

def _tensor(x, name, ndim, floats=True):
    if not isinstance(x, torch.Tensor):
        raise TypeError("%s must be a torch.Tensor (got %s)" % (name, type(x).__name__))
    if x.device.type != "cpu":
        raise ValueError("%s is on %s: sdc.torch runs on the CPU only; pass %s.cpu() and move "
                         "the result back with .to(device)" % (name, x.device, name))
    if x.layout != torch.strided:
        raise TypeError("%s must be a dense (strided) tensor (got %s)" % (name, x.layout))
    if floats and x.dtype not in _FLOATS:
        raise TypeError("%s has dtype %s: sdc.torch takes float32 or float64"
                        % (name, x.dtype))
    if x.ndim != ndim:
        raise ValueError("%s must be %d-D (got shape %s)" % (name, ndim, tuple(x.shape)))
    return x


def _rows3(x, name, floats=True):
    _tensor(x, name, 2, floats)
    if x.shape[1] != 3:
        raise ValueError("%s must have shape (N, 3) (got %s)" % (name, tuple(x.shape)))
    return x


def _volume(volume, name="volume"):
    _tensor(volume, name, 3)
    if min(volume.shape) < 2:
        raise ValueError("%s has shape %s: sdc needs at least 2 nodes on every axis"
                         % (name, tuple(volume.shape)))
    return volume


def _np(t, dtype):
    """A C-contiguous numpy array of t's values in dtype (a view when it already is one)."""
    return np.ascontiguousarray(t.detach().numpy(), dtype=dtype)


def _spacing(spacing):
    s = _vec3(spacing, "spacing")
    if not all(np.isfinite(a) and a > 0 for a in s):
        raise ValueError("spacing must be positive and finite (got %s)" % (s,))
    return s


def _cell_size(s):
    """h, the library's unit of the losses (sdc_nn_grid_scale): the spacing when it is the
    same on all axes, else their mean."""
    if abs(s[1] - s[0]) <= 1e-6 * s[0] and abs(s[2] - s[0]) <= 1e-6 * s[0]:
        return s[0]
    return (s[0] + s[1] + s[2]) / 3.0


def _first_nonfinite(a, name):
    bad = np.flatnonzero(~np.isfinite(a.ravel()))
    if bad.size:
        idx = np.unravel_index(bad[0], a.shape)
        raise NumericError("%s[%s] is %s: sdc needs finite values"
                           % (name, ", ".join(str(int(i)) for i in idx), a.ravel()[bad[0]]))


# ---- the learned mesher's vertices ------------------------------------------------------------

class _Vertices(torch.autograd.Function):
    """verts = SDC(volume): forward sdc.sdc_vertices, backward sdc.sdc_vertices_backward."""

    @staticmethod
    def forward(ctx, volume, spacing, origin, method, model, threads):
        vol = _np(volume, np.float32)
        v, f = sdc_vertices(vol, spacing, origin, method, model, threads)
        ctx.save_for_backward(volume)
        ctx.args = (spacing, origin, method, model, threads)
        faces = torch.from_numpy(f.astype(np.int64))
        ctx.mark_non_differentiable(faces)
        return torch.from_numpy(v).to(volume.dtype), faces

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_verts, grad_faces):
        (volume,) = ctx.saved_tensors
        if grad_verts is None or not ctx.needs_input_grad[0]:
            return (None,) * 6
        g = sdc_vertices_backward(_np(volume, np.float32), _np(grad_verts, np.float32),
                                  *ctx.args)
        return (torch.from_numpy(g).to(volume.dtype),) + (None,) * 5


def vertices(volume, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), method="sdc", model=None,
             threads=0):
    """The learned mesher's vertices as a differentiable function of the grid values.

    volume: a CPU tensor (nx, ny, nz), float32 or float64, signed distances in the units of the
        spacing (negative inside); node (i, j, k) lies at origin + spacing * (i, j, k).
    method: "sdc" (the built-in self-supervised model) or "ndc"; model: the path of another.
    Returns (verts, faces): verts (V, 3) in the volume's dtype, one per active cell (the
    network's vertex, unclipped, no gate or refinement: sdc.sdc_vertices), differentiable
    with respect to volume through the network; faces (F, 3) int64, not differentiable, the
    faces of sdc.mesh(volume, method=method). The set of active cells changes only where a
    value crosses 0 and has no gradient. The network runs in float32."""
    _volume(volume)
    if method not in ("sdc", "ndc"):
        raise ValueError("method must be 'sdc' or 'ndc' (got %r)" % (method,))
    return _Vertices.apply(volume, _spacing(spacing), _vec3(origin, "origin"), method,
                           None if model is None else _path(model), int(threads))


# ---- the distance-to-mesh loss ------------------------------------------------------------------

class _DistanceLoss(torch.autograd.Function):
    """L = (1/|B|) sum_B ((|f(g)| - d(g, M)) / h)^2 and its gradient to f and to the vertices.

    d(g, M) = |c - g|, c = sum_i b_i v_i the closest point of the nearest triangle T (the
    library's exact BVH search). By the envelope theorem, where T and b are unique,
    dd/dv_i = b_i (c - g) / d for the three vertices of T (0 at d = 0, as the library's L_D),
    so with r = (|f| - d) / h:  dL/df(g) = 2 r sign(f) / (h |B|),  dL/dv_i = -2 r b_i (c - g)
    / (d h |B|), summed over the band nodes in a fixed order (np.bincount)."""

    @staticmethod
    def forward(ctx, values, verts, faces, spacing, origin, band, threads):
        f = _np(values, np.float64)
        _first_nonfinite(f, "values")
        s = np.asarray(spacing)
        h = _cell_size(spacing)
        flat = f.ravel()
        idx = np.flatnonzero(np.abs(flat) < band * h)
        ctx.shape, ctx.nv = f.shape, verts.shape[0]
        ctx.dtypes = (values.dtype, verts.dtype)
        ctx.empty = idx.size == 0 or faces.shape[0] == 0
        out_dtype = torch.promote_types(values.dtype, verts.dtype)
        if ctx.empty:  # no triangle or no band node: nothing to move (the library's L_D = 0)
            return torch.zeros((), dtype=out_dtype)
        ijk = np.stack(np.unravel_index(idx, f.shape), axis=1).astype(np.float64)
        g = np.asarray(origin) + s * ijk
        v = _np(verts, np.float64)
        fc = _np(faces, np.int64)
        tri, bary, cl, d2 = _sdc._nearest(v, fc, g, int(threads))
        d = np.sqrt(d2)
        sg = np.sign(flat[idx])
        r = (np.abs(flat[idx]) - d) / h
        nb = idx.size
        loss = float(np.dot(r, r)) / nb
        ctx.saved = (idx, sg, r, d, fc[tri], bary, cl - g, h, nb)
        return torch.tensor(loss, dtype=out_dtype)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_out):
        need_f, need_v = ctx.needs_input_grad[0], ctx.needs_input_grad[1]
        gf = torch.zeros(ctx.shape, dtype=ctx.dtypes[0]) if need_f else None
        gv = torch.zeros((ctx.nv, 3), dtype=ctx.dtypes[1]) if need_v else None
        if ctx.empty:
            return gf, gv, None, None, None, None, None
        idx, sg, r, d, tv, bary, dirn, h, nb = ctx.saved
        go = float(grad_out)
        if need_f:
            a = np.zeros(int(np.prod(ctx.shape)), np.float64)
            a[idx] = go * 2.0 * r * sg / (h * nb)
            gf = torch.from_numpy(a.reshape(ctx.shape)).to(ctx.dtypes[0])
        if need_v:
            with np.errstate(divide="ignore", invalid="ignore"):
                coef = np.where(d > 0, go * -2.0 * r / (h * nb * d), 0.0)
            a = np.zeros((ctx.nv, 3), np.float64)
            for i in range(3):
                w = coef * bary[:, i]
                for ax in range(3):
                    a[:, ax] += np.bincount(tv[:, i], weights=w * dirn[:, ax], minlength=ctx.nv)
            gv = torch.from_numpy(a).to(ctx.dtypes[1])
        return gf, gv, None, None, None, None, None


def distance_loss(values, verts, faces, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0),
                  band=1.5, threads=0):
    """L_SDR = mean over the grid nodes g with |f(g)| < band * h of ((|f(g)| - d(g, M)) / h)^2.

    values: a CPU tensor (nx, ny, nz), float32/float64, the signed distances f at the nodes
        origin + spacing * (i, j, k) (world units; h = the spacing, or the mean spacing when
        it differs per axis). verts: (V, 3) float32/float64, world coordinates; faces: (F, 3)
        integer (tensor or array) of any triangle mesh M (not only an SDC one).
    band: the half-width of the node band in cells (1.5: the library's L_D).
    Returns a 0-D tensor (cell units: the library's L_D when M is the dual mesh of values),
    differentiable with respect to values and verts; 0 when M has no triangle or no node is
    in the band. d is exact (the library's BVH, in double); the band is a constant of the
    values (no gradient through it)."""
    _volume(values, "values")
    _rows3(verts, "verts")
    if not isinstance(faces, torch.Tensor):
        a = np.asarray(faces)
        if a.dtype.kind not in "iu":
            raise TypeError("faces has dtype %s: need integers" % a.dtype)
        faces = torch.from_numpy(a.astype(np.int64))
    _rows3(faces, "faces", floats=False)
    if faces.dtype.is_floating_point or faces.dtype.is_complex or faces.dtype == torch.bool:
        raise TypeError("faces has dtype %s: need integers" % faces.dtype)
    band = float(band)
    if not (band > 0 and np.isfinite(band)):
        raise ValueError("band must be positive and finite (got %r)" % band)
    return _DistanceLoss.apply(values, verts, faces, _spacing(spacing), _vec3(origin, "origin"),
                               band, int(threads))


def sdr_loss(volume, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), band=1.5, method="sdc",
             model=None, threads=0, through_mesh=True, return_mesh=False):
    """distance_loss(volume, *vertices(volume)): the distance of the grid values to the mesh a
    frozen SDC extracts from them, with d(L)/d(volume) flowing both directly and through the
    mesh vertices (the network). through_mesh=False detaches the vertices (the direct path
    only). return_mesh=True returns (loss, verts, faces)."""
    verts, faces = vertices(volume, spacing, origin, method, model, threads)
    loss = distance_loss(volume, verts if through_mesh else verts.detach(), faces, spacing,
                         origin, band, threads)
    return (loss, verts, faces) if return_mesh else loss
