"""sdc: signed distance grids to triangle meshes, from Python.

A thin numpy layer over the sdc C library (docs/python.md is the manual):

    verts, faces = sdc.mesh(volume)                      # SDC, the built-in learned mesher
    verts, faces = sdc.mesh(volume, method="mc")         # Marching Cubes (MC33)
    grid = sdc.sdf(verts, faces, res=64)                 # exact SDF of a mesh
    metrics = sdc.eval(verts, faces, gt_verts, gt_faces) # CD, F1, NC, ECD, IoU, ...

Frame: node (i, j, k) of a volume lies at origin + spacing * (i, j, k) (scikit-image's
convention; default spacing 1, origin 0), and the returned vertices are in that frame. The
values are distances in the same units as the spacing (negative inside): the learned methods
feed the network values / spacing, i.e. in cells. Vertices are float32 (V, 3); faces are int32
(F, 3) counter-clockwise seen from outside (int64 only for meshes of more than 2^31 - 1
vertices). Every library call releases the GIL. Failures raise sdc.Error subclasses that are
also ValueError, OSError or MemoryError (see sdc.Error).
"""
import json
import math
import os
import warnings

import numpy as np

from ._errors import (Error, FileError, FormatError, InvalidError, NoMemoryError,  # noqa: F401
                      NumericError, RangeError, UnsupportedError)
from . import _sdc

for _cls in (Error, InvalidError, FormatError, NumericError, UnsupportedError, RangeError,
             FileError, NoMemoryError):
    _cls.__module__ = "sdc"  # shown as sdc.FormatError, not sdc._errors.FormatError

__all__ = ["mesh", "sdf", "eval", "read_grid", "write_grid", "read_mesh", "write_mesh",
           "builtin_models", "sdc_vertices", "sdc_vertices_backward", "to_source", "Error", "InvalidError", "FormatError", "NumericError",
           "UnsupportedError", "RangeError", "FileError", "NoMemoryError", "MeshWarning"]
__version__ = "0.1.0"

METHODS = ("sdc", "ndc", "mc", "dc", "dmc")
MAX_NODES = _sdc.MAX_NODES


class MeshWarning(UserWarning):
    """What `sdc mesh` prints as a warning: an inside-out looking grid, an empty mesh, a
    refinement skipped on a noisy grid."""


# ---- argument conversion --------------------------------------------------------------------

def _volume(volume, name="volume"):
    """A 3-D float32 C-contiguous view of volume: the array itself when it already is one."""
    a = np.asarray(volume)
    if a.ndim != 3:
        raise ValueError("%s must be a 3-D array (got %d-D, shape %s)" % (name, a.ndim, a.shape))
    if a.dtype.kind not in "fiub":
        raise ValueError("%s has dtype %s: sdc needs real numbers (float32 preferred)"
                         % (name, a.dtype))
    if min(a.shape) < 2:
        raise ValueError("%s has shape %s: sdc needs at least 2 nodes on every axis"
                         % (name, a.shape))
    if math.prod(a.shape) > MAX_NODES:
        raise RangeError("%s has shape %s: more than the %d nodes sdc accepts"
                         % (name, a.shape, MAX_NODES))
    if a.dtype == np.float32 and a.flags.c_contiguous and a.flags.aligned:
        return a
    # float64 beyond the float32 range becomes inf here and is refused with its index.
    with np.errstate(over="ignore", invalid="ignore"):
        return np.ascontiguousarray(a, dtype=np.float32)


def _vec3(v, name):
    if np.ndim(v) == 0:
        v = (v, v, v)
    t = tuple(float(x) for x in np.asarray(v, dtype=np.float64).ravel())
    if len(t) != 3:
        raise ValueError("%s must be a number or 3 numbers (x, y, z)" % name)
    return t


def _mesh_arrays(verts, faces, name):
    """(float32 (V, 3), integer (F, 3)) C-contiguous native arrays for the extension."""
    v = np.asarray(verts)
    if v.dtype.kind not in "fiu":
        raise ValueError("%s vertices have dtype %s: need real numbers" % (name, v.dtype))
    if v.size == 0:
        v = np.zeros((0, 3), np.float32)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError("%s vertices must have shape (V, 3) (got %s)" % (name, v.shape))
    with np.errstate(over="ignore", invalid="ignore"):
        v = np.ascontiguousarray(v, dtype=np.float32)
    f = np.asarray(faces)
    if f.size == 0:
        f = np.zeros((0, 3), np.int32)
    if f.dtype.kind not in "iu":
        raise ValueError("%s faces have dtype %s: need integers" % (name, f.dtype))
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError("%s faces must have shape (F, 3) (got %s)" % (name, f.shape))
    native = (np.int32, np.uint32, np.int64, np.uint64)
    if not any(f.dtype == t for t in native):
        f = f.astype(np.int64)
    return v, np.ascontiguousarray(f)


def _path(path):
    return os.fspath(path)


# ---- meshing --------------------------------------------------------------------------------

def _range_arg(value, name, unit, bound):
    """(lo, hi) of a gate-like argument: None -> the default (-1, -1), False or "off" -> (0, 0),
    else a pair with 0 <= lo (the library checks lo < hi and the upper bound)."""
    if value is None:
        return -1.0, -1.0
    if value is False or value == "off":
        return 0.0, 0.0
    if len(value) != 2:
        raise ValueError("%s must be (lo, hi) in %s, False (off) or None (default)" % (name, unit))
    lo, hi = float(value[0]), float(value[1])
    if not lo >= 0.0:
        raise ValueError("%s must be (lo, hi) with 0 <= lo < hi%s" % (name, bound))
    return lo, hi


def mesh(volume, level=0.0, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), method="sdc",
         threads=0, model=None, refine=0, *, bounds=None, refine_lr=0.0, refine_noisy=False,
         clamp=False, weld=True, gate=None, gate_noise=None, inside="negative",
         return_stats=False, warn=True,
         manifold=False, no_self_intersections=None, field="sdf", thin=None):
    """Meshes the level set of a signed distance grid (negative inside).

    volume: 3-D array (nx, ny, nz), any real dtype, C or Fortran order (converted to float32
        C order; a float32 C-contiguous array is used in place, without a copy). At least 2
        nodes per axis, all values finite.
    level: iso-level (default 0).
    inside: "negative" (values below the level are inside: an SDF, the default) or "positive"
        (values above it are: a positive-inside SDF, or an occupancy/density grid with
        level=0.5); as `sdc mesh --inside positive`, the negated volume is meshed at -level,
        so the faces still face outward.
    spacing, origin: node (i, j, k) lies at origin + spacing * (i, j, k) (numbers or 3-tuples);
        the values are distances in the same units (the learned methods see value / spacing).
    bounds: ((xmin, ymin, zmin), (xmax, ymax, zmax)), instead of spacing/origin: node 0 at the
        min corner, the last node at the max corner, exactly as `sdc mesh --bounds`.
    method: "sdc" (the built-in self-supervised model, default), "ndc" (the built-in
        supervised model), "mc" (Marching Cubes, MC33), "dc" (Dual Contouring), "dmc" (Dual
        Marching Cubes: the manifold dual connectivity with mass points).
    manifold: dual methods: one vertex per surface patch of a cell, a closed 2-manifold on a
        closed surface (`--manifold`, docs/manifold.md).
    no_self_intersections: dual methods: move the vertices of self-intersecting triangles
        toward safe positions in their cells until none is left (`--no-self-intersections`,
        docs/untangle.md); stats gain si_before, si_after and moved. None (the default): on for
        an SDC model (method "sdc", as `sdc mesh`), off for the baselines (ndc, dc, dmc);
        False keeps the mesher's own vertices (`--self-intersections`).
    thin: close thin features first: a node just outside a sheet or wire thinner than a cell
        (no sign change around it) is moved just inside, so the feature is meshed (`--thin`,
        docs/thin.md; the volume passed in is not changed). None (the default): on for an SDC
        model (method "sdc") of a grid that reads as a distance field (noise estimate < 0.1
        cell, gradient scale 0.75-2.5, field "sdf"), off for the other methods; True: always; False: never (`--no-thin`). stats gain
        thin (applied) and thin_closed (nodes moved).
    field: "sdf" (the values are signed distances, default) or "density" (any smooth monotone
        field, meshed from its distance estimate (v - level) / |grad v|: `--field density`).
    threads: OpenMP threads, 0 = every processor; the output is identical for any count.
    model: sdc/ndc only: path of another trained model (.sdcnn).
    refine: sdc/ndc only: steps of test-time refinement (True: 30), skipped with a MeshWarning
        on a grid whose noise estimate is >= 0.1 cell unless refine_noisy; refine_lr the first
        step size in cells (0: 0.02).
    gate: sdc only: the smooth-region gate (docs/gate.md): None = the library's default (as
        `sdc mesh`), False = off, (lo, hi) in degrees = `--gate LO:HI`.
    gate_noise: sdc only: the gate's fade with the grid's noise estimate (docs/gate.md): None =
        the default (0.1, 0.2) cells, False = no fade, (lo, hi) in cells = `--gate-noise LO:HI`.
    clamp: dc only: keep every vertex inside its cell. weld: mc only: merge the coincident
        vertices MC makes at nodes exactly on the level (default True, as the CLI).
    return_stats: also return the library's statistics as a dict (time_s is the library
        call's wall time).
    warn: issue MeshWarning where `sdc mesh` prints a warning (False also skips the
        orientation check, a pass over the grid's boundary faces, and for sdc/ndc the gradient
        check: stats["gradient_scale"], the field's steepness at its surface, 1 for an SDF).

    Returns (verts, faces): float32 (V, 3) in the frame above and int32 (F, 3) (int64 beyond
    2^31 - 1 vertices), counter-clockwise seen from outside; with return_stats, (verts, faces,
    stats). The bytes equal those `sdc mesh` writes for the same grid and frame.
    """
    if method not in METHODS:
        raise ValueError("unknown method %r (use 'sdc', 'ndc', 'mc', 'dc' or 'dmc')" % (method,))
    if field not in ("sdf", "density"):
        raise ValueError("field must be 'sdf' or 'density' (got %r)" % (field,))
    if inside not in ("negative", "positive"):
        raise ValueError("inside must be 'negative' (an SDF) or 'positive' (got %r)" % (inside,))
    vol = _volume(volume)
    if inside == "positive":
        vol = np.negative(vol)  # a new float32 array: the caller's volume is left alone
        level = -float(level)
    if bounds is not None:
        if _vec3(spacing, "spacing") != (1.0, 1.0, 1.0) or _vec3(origin, "origin") != (0.0, 0.0, 0.0):
            raise ValueError("give either bounds or spacing/origin, not both")
        if len(bounds) != 2:
            raise ValueError("bounds must be ((xmin, ymin, zmin), (xmax, ymax, zmax))")
        bounds = (_vec3(bounds[0], "bounds[0]"), _vec3(bounds[1], "bounds[1]"))
    if refine is True:
        refine = _sdc.REFINE_DEFAULT_ITERS
    elif refine is False or refine is None:
        refine = 0
    if model is not None:
        model = _path(model)
    gate_lo, gate_hi = _range_arg(gate, "gate", "degrees", " <= 180")
    gnoise_lo, gnoise_hi = _range_arg(gate_noise, "gate_noise", "cells", "")
    verts, faces, stats = _sdc._mesh(vol, float(level), _vec3(origin, "origin"),
                                     _vec3(spacing, "spacing"), method, int(threads), model,
                                     int(refine), float(refine_lr), bool(refine_noisy),
                                     bool(clamp), bool(weld), bounds, gate_lo, gate_hi,
                                     bool(warn) and inside == "negative", bool(manifold),
                                     -1 if no_self_intersections is None
                                     else int(bool(no_self_intersections)), field == "density",
                                     gnoise_lo, gnoise_hi,
                                     -1 if thin is None else int(bool(thin)))
    if warn:
        _mesh_warnings(stats, level, vol.shape, method)
    if return_stats:
        return verts, faces, stats
    return verts, faces


def _mesh_warnings(stats, level, shape, method):
    if stats["occupancy"]:
        warnings.warn("all values lie in [0, 1] and the level is 0: this looks like an occupancy "
                      "or density grid, which has no node inside (value < 0): pass "
                      "inside='positive', level=0.5", MeshWarning, stacklevel=3)
    elif stats["inside_out"]:
        warnings.warn("the grid looks inside out (most boundary nodes are inside, value < level, "
                      "while interior nodes are outside): sdc takes values below the level as "
                      "inside: pass inside='positive' (and level=0.5 for an occupancy or "
                      "density grid)", MeshWarning,
                      stacklevel=3)
    gs = stats.get("gradient_scale", float("nan"))
    if gs == gs and not 0.75 <= gs <= 2.5:
        warnings.warn("the values change by %.3g per unit length at the surface, a signed distance "
                      "field's by 1: %s, and the learned methods, which read values as distances, "
                      "misplace their vertices on it; %s"
                      % (gs, "this is steeper than a distance field in the grid's units (an "
                         "occupancy grid?)" if gs > 2.5 else "this is flatter than a distance field "
                         "in the grid's units (a decoder's prediction trained with a clamped loss, a "
                         "density?)", "use method='mc' for a 0/1 occupancy grid" if gs > 2.5 else
                         "pass field='density' (meshes the distance estimate (v - level) / |grad v|) "
                         "or method='mc'"), MeshWarning, stacklevel=3)
    if stats["refine_skipped"]:
        warnings.warn("the grid looks noisy (noise estimate %.3f cell >= 0.1): refinement would "
                      "fit the noise; not refining (refine_noisy=True refines anyway)"
                      % stats["noise_sigma"], MeshWarning, stacklevel=3)
    if stats["triangles"] == 0:
        if stats["active_cells"] == 0:
            why = "the level set is empty (no sign change at level %g)" % level
        elif method == "mc":
            why = "every triangle was degenerate and welded away (weld=False keeps them)"
        else:
            why = ("the level set crosses cells but no interior grid edge (dual methods need "
                   "the 4 cells around a sign-changing edge; method='mc' meshes it)")
        warnings.warn(why + "; the mesh is empty", MeshWarning, stacklevel=3)


# ---- differentiable SDC vertices ------------------------------------------------------------

def sdc_vertices(volume, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), method="sdc",
                 model=None, threads=0):
    """The learned mesher's vertices as a differentiable function of the grid values: the
    network's vertex of every active cell at level 0, in the frame origin + spacing * index,
    WITHOUT the test-time rules of sdc.mesh (no clamping to the cell's interior, no gate, no
    refinement), so that sdc_vertices_backward is its exact gradient. Returns (verts float32
    (V, 3), faces int32 (F, 3)), the faces those of sdc.mesh(volume, method=method). Vertex c
    belongs to active cell c (x-slowest order). A PyTorch autograd.Function can wrap the pair
    (docs/python.md)."""
    if method not in ("sdc", "ndc"):
        raise ValueError("method must be 'sdc' or 'ndc'")
    return _sdc._sdc_vertices(_volume(volume), _vec3(origin, "origin"), _vec3(spacing, "spacing"),
                              method, None if model is None else _path(model), int(threads),
                              None)


def sdc_vertices_backward(volume, grad_verts, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0),
                          method="sdc", model=None, threads=0):
    """dL/dvolume (float32, the volume's shape) for grad_verts = dL/dverts ((V, 3), the
    vertices sdc_vertices returns for the same arguments), back through the network: the
    gradient of sum(grad_verts * sdc_vertices(volume)[0]) with respect to every grid value.
    The set of active cells changes only where a value crosses the level and has no gradient;
    for a residual-head model the cell's QEF base is held constant. Recomputes the forward
    pass (stateless), deterministic for any thread count."""
    if method not in ("sdc", "ndc"):
        raise ValueError("method must be 'sdc' or 'ndc'")
    g = np.asarray(grad_verts)
    if g.dtype.kind not in "fiu" or g.ndim != 2 or g.shape[1] != 3:
        raise ValueError("grad_verts must be a real (V, 3) array (got %s %s)" % (g.dtype, g.shape))
    with np.errstate(over="ignore", invalid="ignore"):
        g = np.ascontiguousarray(g, dtype=np.float32)
    if not np.isfinite(g).all():
        raise ValueError("grad_verts must be finite")
    return _sdc._sdc_vertices(_volume(volume), _vec3(origin, "origin"), _vec3(spacing, "spacing"),
                              method, None if model is None else _path(model), int(threads), g)


# ---- mesh -> SDF -----------------------------------------------------------------------------

def sdf(verts, faces, res=64, bounds=None, normalize=None, margin=1.0 / 32.0, sign="auto",
        threads=0, return_stats=False):
    """The exact signed distance of a triangle mesh on a grid (sdc/sdf.h), negative inside
    (generalised winding number >= 0.5), float32 of shape (res + 1,) * 3.

    res: cells per axis, an int or 3 ints (nodes = res + 1).
    bounds: ((xmin, ymin, zmin), (xmax, ymax, zmax)) the grid spans, in the mesh's coordinates;
        default [-0.5, 0.5]^3 (NDC's convention, `sdc sdf`'s grid).
    normalize: map the mesh first so its bounding sphere has radius 0.5 - margin around the
        origin (`sdc sdf`'s default); default True without bounds, False with them.
    sign: "auto" (propagated on closed meshes, checked against the winding number), "winding"
        (every node) or "none" (unsigned).
    return_stats: also return a dict: scale and translate (x' = scale * x + translate, the
        normalisation), origin and spacing of the grid (mesh it back with
        sdc.mesh(grid, spacing=..., origin=...)), closed, sign_used, inside, fell_back, ...
    """
    v, f = _mesh_arrays(verts, faces, "mesh")
    if np.ndim(res) == 0:
        res = (res, res, res)
    res = tuple(int(r) for r in res)
    if len(res) != 3 or any(r < 1 or r >= MAX_NODES for r in res):
        raise ValueError("res must be an int >= 1 or 3 of them (cells per axis)")
    if bounds is None:
        lo, hi = (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)
    else:
        if len(bounds) != 2:
            raise ValueError("bounds must be ((xmin, ymin, zmin), (xmax, ymax, zmax))")
        lo, hi = _vec3(bounds[0], "bounds[0]"), _vec3(bounds[1], "bounds[1]")
    if normalize is None:
        normalize = bounds is None
    grid, stats = _sdc._sdf(v, f, tuple(r + 1 for r in res), lo, hi, bool(normalize),
                            float(margin), str(sign), int(threads))
    if stats["fell_back"]:
        warnings.warn("sign propagation disagreed with the winding number at %d of %d check "
                      "nodes; the signs were recomputed with the winding number at every node"
                      % (stats["check_failed"], stats["checked"]), MeshWarning, stacklevel=2)
    if return_stats:
        return grid, stats
    return grid


# ---- evaluation -----------------------------------------------------------------------------

def eval(pred_verts, pred_faces, gt_verts, gt_faces, samples=100000, seed=0, threads=0,
         normalize="none", margin=0.0, f1_tau=0.0, edge_radius=0.0, edge_cos=0.0, lsdp_res=0,
         iou_res=0, si=True, gt_si=True, iou=True, lsdp=True):
    """Metrics of a predicted mesh against a ground truth (sdc/metrics.h, docs/metrics.md).

    Returns a dict of the library's numbers in raw units: distances (cd, cd_pred_to_gt, ecd,
    p2s, lsd_a, lsd_p, ...) in the meshes' units after the optional normalisation, fractions
    (f1, precision, recall, nc, iou, ...) in [0, 1] (`sdc eval` prints CD/ECD/LSD x 1e3 and
    the fractions in %); si_pred/si_gt (None when skipped), angles_*, topology_*.
    normalize: "none" (the meshes' coordinates, default), "diag" (both mapped so the GT's box
    is centred with diagonal 1), "sdf" (only the GT, by `sdc sdf`'s normalisation with margin).
    0 for f1_tau, edge_radius, edge_cos, lsdp_res, iou_res, margin means the library default.
    si, gt_si, iou, lsdp: False skips that metric. The same inputs and seed give the same
    numbers for any thread count.
    """
    pv, pf = _mesh_arrays(pred_verts, pred_faces, "pred")
    gv, gf = _mesh_arrays(gt_verts, gt_faces, "gt")
    skip = ((0 if si else _sdc.SKIP_SI) | (0 if gt_si else _sdc.SKIP_GT_SI) |
            (0 if iou else _sdc.SKIP_IOU) | (0 if lsdp else _sdc.SKIP_LSDP))
    return _sdc._eval(pv, pf, gv, gf, int(samples), int(seed), int(threads), str(normalize),
                      float(margin), float(f1_tau), float(edge_radius), float(edge_cos),
                      int(lsdp_res), int(iou_res), skip)


# ---- files ----------------------------------------------------------------------------------

def _sidecar(path):
    """PATH.json (written by `sdc sdf`) as a dict, or None."""
    try:
        with open(path + ".json", "rb") as f:
            meta = json.loads(f.read(1 << 20).decode("utf-8", "replace"))
    except (OSError, ValueError):
        return None
    return meta if isinstance(meta, dict) else None


def _sidecar_bounds(meta):
    """The sidecar's "bounds", as the CLI reads them, or None."""
    try:
        lo, hi = meta["bounds"]
        lo, hi = tuple(float(x) for x in lo), tuple(float(x) for x in hi)
    except (ValueError, KeyError, TypeError):
        return None
    if len(lo) != 3 or len(hi) != 3:
        return None
    if not all(math.isfinite(a) and math.isfinite(b) and b > a for a, b in zip(lo, hi)):
        return None
    return lo, hi


def _sidecar_transform(meta):
    """The sidecar's normalisation (scale, translate): x' = scale * x + translate, or None."""
    try:
        sc = float(meta["scale"])
        tr = tuple(float(x) for x in meta["translate"])
    except (ValueError, KeyError, TypeError):
        return None
    if len(tr) != 3 or not (math.isfinite(sc) and sc > 0) or not all(map(math.isfinite, tr)):
        return None
    return sc, tr


def read_grid(path, with_geometry=False, sidecar=True):
    """Reads a grid file (.npy float32/float64 of any byte order and C/Fortran order, NDC's
    binary .sdf, SDFGen's text .sdf) through the library's validated readers: float32 array
    (nx, ny, nz), x slowest. Malformed files raise FormatError/UnsupportedError (ValueError),
    unreadable ones FileError (OSError).

    with_geometry: return (array, geometry), geometry a dict of origin, spacing (node (i,j,k)
    at origin + spacing * (i,j,k)), has_geometry and source: "file" (SDFGen text .sdf),
    "sidecar" (the bounds in PATH.json, written by `sdc sdf`, when sidecar is true) or
    "default" ([-0.5, 0.5]^3, NDC's convention; a non-cubic array gets cubic cells, its
    longest axis spanning [-0.5, 0.5], centred) -- the frame `sdc mesh PATH` meshes in, so
    sdc.mesh(a, spacing=g["spacing"], origin=g["origin"]) writes what the CLI writes -- and
    transform: the sidecar's normalisation (scale, translate), x' = scale * x + translate, or
    None; sdc.to_source(verts, g["transform"]) maps vertices back to the source mesh's frame.
    """
    path = _path(path)
    arr, origin, spacing, has_geometry = _sdc._read_grid(path)
    if not with_geometry:
        return arr
    source = "file" if has_geometry else "default"
    meta = _sidecar(path) if sidecar else None
    transform = _sidecar_transform(meta) if meta is not None else None
    if not has_geometry and meta is not None:
        b = _sidecar_bounds(meta)
        if b is not None:
            lo, hi = b
            # sdc_grid_set_bounds's arithmetic, in the same doubles.
            origin = lo
            spacing = tuple((h - l) / float(n - 1) for l, h, n in zip(lo, hi, arr.shape))
            source = "sidecar"
    if source == "default" and len(set(arr.shape)) > 1:
        # `sdc mesh`'s default for a bare non-cubic array: cubic cells, the longest axis
        # spanning [-0.5, 0.5], centred (cli_read_grid's arithmetic, in the same doubles).
        h = 1.0 / float(max(arr.shape) - 1)
        spacing = (h, h, h)
        origin = tuple(-0.5 * h * float(n - 1) for n in arr.shape)
    return arr, {"origin": tuple(origin), "spacing": tuple(spacing),
                 "has_geometry": bool(has_geometry), "source": source, "transform": transform}


def to_source(verts, transform):
    """Vertices of a mesh of a normalised grid back in the source mesh's coordinates:
    x = (x' - translate) / scale in double, rounded to float32 (`sdc mesh --to-source`).
    transform: (scale, translate), e.g. read_grid(..., with_geometry=True)[1]["transform"]
    or sdc.sdf(..., return_stats=True)[1]'s scale and translate."""
    sc, tr = transform
    v = np.asarray(verts, dtype=np.float64)
    return ((v - np.asarray(tr, dtype=np.float64)) / float(sc)).astype(np.float32)


def write_grid(path, volume):
    """Writes a 3-D grid atomically (a failed write leaves no partial file): .npy (version
    1.0, '<f4', C order: the bytes np.save writes) or NDC's binary .sdf, by the extension.
    Values must be finite; neither format stores geometry."""
    path = _path(path)
    low = path.lower()
    if not (low.endswith(".npy") or low.endswith(".sdf")):
        raise ValueError("grid output %r must end in .npy or .sdf" % path)
    _sdc._write_grid(path, _volume(volume), low.endswith(".sdf"))


def read_mesh(path):
    """Reads a mesh (.obj .ply .stl .off; format from the extension, else the content) through
    the library's validated readers: (verts float32 (V, 3), faces int32 (F, 3)); polygons are
    fan-triangulated, STL vertices welded by position."""
    return _sdc._read_mesh(_path(path))


def write_mesh(path, verts, faces):
    """Writes a mesh atomically, the format by the extension: .obj (text), .ply (binary
    little-endian), .stl (binary), .off (text); every format round-trips float32 vertices
    exactly. Faces must index the vertices; coordinates must be finite."""
    v, f = _mesh_arrays(verts, faces, "mesh")
    _sdc._write_mesh(_path(path), v, f)


def ssim(a, b, data_range=255.0, threads=0):
    """SSIM of two greyscale images (2-D arrays of the same shape, at least 11 x 11): Wang et
    al.'s index with an 11x11 Gaussian window of sigma 1.5, K1 = 0.01, K2 = 0.03, the mean over
    the windows that lie inside the image (scikit-image's structural_similarity with
    gaussian_weights=True, sigma=1.5, use_sample_covariance=False). RGB arrays (H, W, 3) are
    compared on their luma (0.299 R + 0.587 G + 0.114 B). Returns a float (1 = identical)."""
    def gray(x, name):
        x = np.asarray(x)
        if x.ndim == 3 and x.shape[2] == 3:
            x = x[..., 0] * 0.299 + x[..., 1] * 0.587 + x[..., 2] * 0.114
        if x.ndim != 2:
            raise InvalidError("%s must be a 2-D image or an (H, W, 3) RGB image" % name)
        return np.ascontiguousarray(x, dtype=np.float32)
    return _sdc._ssim(gray(a, "a"), gray(b, "b"), float(data_range), int(threads))


def builtin_models():
    """Names of the models built into the library ("sdc-default", "ndc-default", ...)."""
    return _sdc._builtin_models()
