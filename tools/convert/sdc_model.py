"""Read and write sdc model files (docs/model-format.md) from Python, with numpy only.

Layers are returned as a list of dicts: kernel (1 or 3), in_ch, out_ch, weight (numpy
float32, PyTorch Conv3d layout [OC, C, k, k, k]) and bias [OC]. The file stores weights as
[k^3][C][OC] with kernel offset o = (a*3 + b)*3 + e for the PyTorch kernel index (a, b, e).
"""
import struct
import zlib

import numpy as np

MAGIC = b"SDCNNMOD"
VERSION = 1
HEADS = {"linear": 0, "sigmoid": 1}


def torch_to_file_layout(w):
    """[OC, C, k, k, k] -> flat [k^3][C][OC]."""
    oc, c = w.shape[0], w.shape[1]
    return np.ascontiguousarray(np.transpose(w, (2, 3, 4, 1, 0)).reshape(-1, c, oc))


def file_to_torch_layout(flat, k, c, oc):
    w = np.asarray(flat, dtype=np.float32).reshape(k, k, k, c, oc)
    return np.ascontiguousarray(np.transpose(w, (4, 3, 0, 1, 2)))


def write(path, layers, head="sigmoid", head_scale=10.0, leaky_slope=0.01, input_clip=2.0,
          pad_value=10.0):
    out = bytearray()
    out += MAGIC
    out += struct.pack("<IIII", VERSION, 0, len(layers), 1)
    for L in layers:
        out += struct.pack("<II", L["kernel"], L["out_ch"])
    out += struct.pack("<Iffff", HEADS[head], head_scale, leaky_slope, input_clip, pad_value)
    flat = []
    for L in layers:
        w = np.asarray(L["weight"], dtype=np.float32)
        assert w.shape == (L["out_ch"], L["in_ch"], L["kernel"], L["kernel"], L["kernel"]), w.shape
        flat.append(torch_to_file_layout(w).ravel())
        flat.append(np.asarray(L["bias"], dtype=np.float32).ravel())
    flat = np.concatenate(flat).astype("<f4")
    out += struct.pack("<Q", flat.size)
    out += flat.tobytes()
    out += struct.pack("<I", zlib.crc32(bytes(out)) & 0xFFFFFFFF)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(out)
    import os
    os.replace(tmp, path)


def read(path):
    data = open(path, "rb").read()
    if data[:8] != MAGIC:
        raise ValueError("not an sdc model file")
    if zlib.crc32(data[:-4]) & 0xFFFFFFFF != struct.unpack("<I", data[-4:])[0]:
        raise ValueError("checksum mismatch")
    version, flags, nlayers, c0 = struct.unpack_from("<IIII", data, 8)
    if version != VERSION:
        raise ValueError("unsupported version %d" % version)
    off = 24
    ks, ocs = [], []
    for _ in range(nlayers):
        k, oc = struct.unpack_from("<II", data, off)
        ks.append(k)
        ocs.append(oc)
        off += 8
    head, head_scale, leaky, clip, pad = struct.unpack_from("<Iffff", data, off)
    off += 20
    (nparams,) = struct.unpack_from("<Q", data, off)
    off += 8
    flat = np.frombuffer(data, dtype="<f4", count=nparams, offset=off).astype(np.float32)
    layers, p, c = [], 0, c0
    for k, oc in zip(ks, ocs):
        nw = k * k * k * c * oc
        w = file_to_torch_layout(flat[p:p + nw], k, c, oc)
        p += nw
        b = flat[p:p + oc].copy()
        p += oc
        layers.append({"kernel": k, "in_ch": c, "out_ch": oc, "weight": w, "bias": b})
        c = oc
    return {"layers": layers, "head": "sigmoid" if head == 1 else "linear",
            "head_scale": head_scale, "leaky_slope": leaky, "input_clip": clip,
            "pad_value": pad, "has_optimizer": bool(flags & 1)}
