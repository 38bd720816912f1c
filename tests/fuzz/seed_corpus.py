#!/usr/bin/env python3
"""Writes the seed corpora tests/fuzz/corpus/<target>/ (docs/fuzzing.md): small valid files made
by the sdc program, hand-made variants of each format's options, and edge cases (empty,
truncated, wrong magic, bad CRC). Deterministic; run from the repository root after `make`:

    python3 tests/fuzz/seed_corpus.py [build/release/sdc]

It replaces the files it names and leaves any other file in the corpus folders alone."""
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

SDC = sys.argv[1] if len(sys.argv) > 1 else "build/release/sdc"
ROOT = "tests/fuzz/corpus"


def sdc(*args):
    subprocess.run([SDC, *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)


def put(target, name, data):
    d = os.path.join(ROOT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def read(path):
    with open(path, "rb") as f:
        return f.read()


def flip(b, i):
    return b[:i] + bytes([b[i] ^ 0x55]) + b[i + 1:]


def npy(descr, shape, fortran, values, version=1):
    hdr = "{'descr': '%s', 'fortran_order': %s, 'shape': (%s), }" % (
        descr, "True" if fortran else "False", ", ".join(str(s) for s in shape) +
        ("," if len(shape) == 1 else ""))
    lenfmt, pre = ("<H", 10) if version == 1 else ("<I", 12)
    pad = (-(pre + len(hdr) + 1)) % 64
    hdr = hdr + " " * pad + "\n"
    fmt = {"<f4": "<%df", ">f4": ">%df", "<f8": "<%dd", ">f8": ">%dd"}[descr]
    return (b"\x93NUMPY" + bytes([version, 0]) + struct.pack(lenfmt, len(hdr)) + hdr.encode()
            + struct.pack(fmt % len(values), *values))


def main():
    t = tempfile.mkdtemp(prefix="sdc-seed-")
    try:
        seeds(t)
    finally:
        shutil.rmtree(t)


def seeds(t):
    p = lambda n: os.path.join(t, n)
    # ---- grids
    sdc("gen", "sphere", "--res", "4", "-o", p("sphere4.npy"))
    sdc("gen", "torus", "--res", "6", "-o", p("torus6.npy"))
    sdc("gen", "csg", "--res", "3", "-o", p("csg3.npy"))
    sdc("gen", "sphere", "--res", "4", "-o", p("sphere4.sdf"))
    sdc("gen", "box", "--res", "3", "-o", p("box3.sdf"))
    s4 = read(p("sphere4.npy"))
    put("npy", "sphere4.npy", s4)
    put("npy", "torus6.npy", read(p("torus6.npy")))
    put("npy", "csg3.npy", read(p("csg3.npy")))
    vals = [float(i) - 5.5 for i in range(12)]
    put("npy", "f8-be-fortran.npy", npy(">f8", (2, 2, 3), True, vals))
    put("npy", "f4-v2.npy", npy("<f4", (3, 2, 2), False, vals, version=2))
    put("npy", "f4-v3.npy", npy("<f4", (2, 3, 2), False, vals, version=3))
    put("npy", "empty.npy", b"")
    put("npy", "truncated.npy", s4[:200])
    put("npy", "header-only.npy", s4[:128])
    put("npy", "wrong-magic.npy", flip(s4, 1))
    put("npy", "one-node-axis.npy", npy("<f4", (1, 2, 6), False, vals))
    put("npy", "2d.npy", npy("<f4", (3, 4), False, vals))
    put("npy", "nan.npy", npy("<f4", (2, 2, 3), False, vals[:11] + [float("nan")]))

    b4 = read(p("sphere4.sdf"))
    put("sdf", "sphere4-ndc.sdf", b4)
    put("sdf", "box3-ndc.sdf", read(p("box3.sdf")))
    txt = "3 3 2\n-1 -1 -1\n0.5\n" + "\n".join("%g" % (v / 4) for v in range(-9, 9)) + "\n"
    put("sdf", "sdfgen.sdf", txt)
    put("sdf", "sdfgen-crlf.sdf", txt.replace("\n", "\r\n"))
    put("sdf", "sdfgen-truncated.sdf", txt[:len(txt) // 2])
    put("sdf", "sdfgen-origin-1e38.sdf", txt.replace("-1 -1 -1", "1e38 0 0"))
    put("sdf", "sdfgen-huge-dims.sdf", "100000 100000 100000\n0 0 0\n1\n1 2 3\n")
    put("sdf", "empty.sdf", b"")
    put("sdf", "truncated-ndc.sdf", b4[:len(b4) // 2])
    put("sdf", "wrong-magic.sdf", flip(b4, 0))

    # ---- meshes (Marching Cubes of the 4^3 sphere: 30 vertices, 56 triangles)
    for e in ("obj", "ply", "stl", "off"):
        sdc("mesh", p("sphere4.npy"), "-o", p("s4." + e), "--method", "mc")
        m = read(p("s4." + e))
        put(e, "sphere4-mc." + e, m)
        put(e, "truncated." + e, m[:len(m) // 2])
        put(e, "empty." + e, b"")
    put("obj", "forms.obj", "# quads, negative indices, v/vt/vn forms\no cube\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\ng side\nusemtl m\n"
        "f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -2//1 -3//1\nf 1/1 3/1 4/1\ns off\n")
    put("obj", "comments-only.obj", "# nothing but a comment\n\n")
    put("obj", "binary.obj", b"v 0 0 0\n\x00\x01\x02f 1 1 1\n")
    put("obj", "index-out-of-range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n")
    put("obj", "nonfinite.obj", "v 0 0 inf\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")

    tri = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    asc = ("ply\nformat ascii 1.0\ncomment tetrahedron\nelement vertex 4\n"
           "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
           "element face 4\nproperty list uchar int vertex_indices\n"
           "element edge 0\nproperty int vertex1\nend_header\n" +
           "".join("%g %g %g 255\n" % v for v in tri) +
           "".join("3 %d %d %d\n" % f for f in faces))
    put("ply", "tetra-ascii.ply", asc)
    be = ("ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double z\n"
          "property double y\nproperty double x\nelement face 4\n"
          "property list ushort uint vertex_index\nend_header\n").encode()
    be += b"".join(struct.pack(">3d", v[2], v[1], v[0]) for v in tri)
    be += b"".join(struct.pack(">H3I", 3, *f) for f in faces)
    put("ply", "tetra-be.ply", be)
    put("ply", "quad-le.ply", ("ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
        "property float x\nproperty float y\nproperty float z\nelement face 1\n"
        "property list uchar ushort vertex_indices\nend_header\n").encode() +
        b"".join(struct.pack("<3f", *v) for v in tri) + struct.pack("<B4H", 4, 0, 1, 2, 3))
    put("ply", "wrong-magic.ply", "plx\n" + asc[4:])

    stl_asc = "solid tetra\n" + "".join(
        "  facet normal 0 0 0\n    outer loop\n" +
        "".join("      vertex %g %g %g\n" % tri[i] for i in f) +
        "    endloop\n  endfacet\n" for f in faces) + "endsolid tetra\n"
    put("stl", "tetra-ascii.stl", stl_asc)
    sb = b"solid but binary".ljust(80, b" ") + struct.pack("<I", len(faces))
    sb += b"".join(struct.pack("<12fH", 0, 0, 0, *tri[f[0]], *tri[f[1]], *tri[f[2]], 0)
                   for f in faces)
    put("stl", "tetra-solid-binary.stl", sb)
    put("stl", "count-too-large.stl", sb[:80] + struct.pack("<I", 1000) + sb[84:])

    put("off", "tetra-comments.off", "OFF\n# a tetrahedron\n4 4 6\n" +
        "".join("%g %g %g\n" % v for v in tri) +
        "".join("3 %d %d %d 255 0 0\n" % f for f in faces))
    put("off", "quad-coff.off", "COFF\n4 1 0\n" +
        "".join("%g %g %g 1 1 1 1\n" % v for v in tri) + "4 0 1 2 3\n")
    put("off", "one-line-header.off", "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    put("off", "index-out-of-range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")

    # ---- training: a width-2 network trained one epoch on two 8^3 grids
    sdc("gen", "sphere", "--res", "8", "-o", p("a.npy"))
    sdc("gen", "torus", "--res", "8", "-o", p("b.npy"))
    man = "id\tsplit\tgrid_8\nsa\ttrain\ta.npy\ntb\tval\tb.npy\n"
    with open(p("m.tsv"), "w") as f:
        f.write(man)
    sdc("train", "--data", p("m.tsv"), "--out", p("run"), "--width", "2", "--epochs", "1",
        "--threads", "1", "--seed", "3", "--set", "resolutions=8", "--set",
        "val_metric_shapes=0", "--quiet")
    model = read(p("run/model.sdcnn"))
    ck = read(p("run/checkpoint.sdct"))
    head = 16 + 8 * 13 + 8
    mlen = struct.unpack_from("<Q", ck, head - 8)[0]
    put("model", "width2.sdcnn", model)
    put("model", "width2-adam.sdcnn", ck[head:head + mlen])
    put("model", "truncated.sdcnn", model[:len(model) // 2])
    put("model", "bad-crc.sdcnn", flip(model, len(model) // 2))
    put("model", "wrong-magic.sdcnn", flip(model, 0))
    put("model", "empty.sdcnn", b"")

    put("checkpoint", "width2.sdct", ck)
    v1 = bytearray(ck[:head + mlen])
    struct.pack_into("<I", v1, 8, 1)
    v1 += struct.pack("<I", zlib.crc32(bytes(v1)))
    put("checkpoint", "width2-v1.sdct", bytes(v1))
    put("checkpoint", "truncated.sdct", ck[:len(ck) // 2])
    put("checkpoint", "bad-crc.sdct", flip(ck, 100))
    put("checkpoint", "wrong-magic.sdct", flip(ck, 0))
    v3 = bytearray(ck)
    struct.pack_into("<I", v3, 8, 3)
    put("checkpoint", "version3.sdct", bytes(v3))
    put("checkpoint", "empty.sdct", b"")

    put("manifest", "train-val.tsv", man)
    put("manifest", "mesh-columns.tsv",
        "id\tsource\tsplit\tmesh\tgrid_32\tgrid_64\tgrid_abc\n"
        "a\tkicad\ttrain\tmeshes/a.stl\tg32/a.npy\tg64/a.npy\tx\n"
        "b\tcsg\tvalidation\t/abs/b.obj\t\tg64/b.npy\ty\n"
        "c\tblob\ttest\t\tg32/c.npy\t\tz\n\nd\tcgal\tother\tm/d.ply\t\t\t\n")
    put("manifest", "crlf.tsv", man.replace("\n", "\r\n"))
    put("manifest", "many-res.tsv", "split\tid\tgrid_8\tgrid_16\tgrid_32\tgrid_64\tgrid_128\n"
        "train\tx\ta\tb\tc\td\te\n")
    put("manifest", "no-split.tsv", "id\tgrid_8\na\ta.npy\n")
    put("manifest", "short-row.tsv", "id\tsplit\tgrid_8\na\ttrain\n")
    put("manifest", "empty-id.tsv", "id\tsplit\n\ttrain\n")
    put("manifest", "empty.tsv", b"")

    cfg = read(p("run/config.txt"))
    put("config", "run.txt", cfg)
    put("config", "small.txt", "# a comment\nwidth = 8\n\nresolutions = 16,32\nlr=1e-3\n"
        "epochs = 3 # trailing\nsupervised = 1\nseed = 18446744073709551615\n")
    put("config", "unknown-key.txt", "widht = 8\n")
    put("config", "repeated-key.txt", "width = 8\nwidth = 9\n")
    put("config", "bad-value.txt", "lr = 0x10\nwidth = -1\n")
    put("config", "empty.txt", b"")
    views_seeds(t)
    encoder_seeds()


def encoder_seeds():
    """The image encoder's model file (.sdcenc): a 1-stage encoder of width 2 (188 parameters:
    stem 7x7 1->2 and its group norm, one basic block 2->2, the linear head 2->2), written here
    by the format's definition (docs/svr.md), plus a bad-CRC and a truncated copy."""
    cfg = struct.pack("<6If", 1, 2, 1, 1, 1, 2, 1e-5)
    n = 98 + 4 + 36 + 4 + 36 + 4 + 4 + 2
    params = struct.pack("<%df" % n, *[((i * 37) % 17 - 8) / 40.0 for i in range(n)])
    body = b"SDCENCMD" + struct.pack("<II", 1, 0) + cfg + struct.pack("<Q", n) + params
    e = body + struct.pack("<I", zlib.crc32(body) & 0xffffffff)
    put("encoder", "width2.sdcenc", e)
    put("encoder", "bad-crc.sdcenc", flip(e, len(e) - 2))
    put("encoder", "truncated.sdcenc", e[:60])
    put("encoder", "empty.sdcenc", b"")


def views_seeds(t):
    """The single-view reconstruction views (.sdcv): two shapes, two 8 x 8 views each."""
    p = lambda n: os.path.join(t, n)
    sdc("gen", "sphere", "--res", "8", "-o", p("s8.npy"))
    sdc("mesh", p("s8.npy"), "-o", p("ball.obj"), "--method", "mc", "--quiet")
    sdc("gen", "box", "--res", "8", "-o", p("b8.npy"))
    sdc("mesh", p("b8.npy"), "-o", p("cube-1.obj"), "--method", "mc", "--quiet")
    sdc("svr", "views", p("ball.obj"), p("cube-1.obj"), "-o", p("v.sdcv"), "--views", "2",
        "--size", "8")
    v = read(p("v.sdcv"))
    put("views", "two-shapes.sdcv", v)
    put("views", "bad-crc.sdcv", flip(v, len(v) - 1))
    put("views", "truncated.sdcv", v[:40])
    put("views", "empty.sdcv", b"")


if __name__ == "__main__":
    main()
