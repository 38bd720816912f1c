#!/bin/sh
# .npy interoperability with NumPy, both ways: sdc's writer must give the bytes np.save gives
# and load in numpy; files numpy writes (versions 1-3, both byte orders, float32/64, C and
# Fortran order) must read in sdc with the same values. Skipped (0 passed) without numpy.
set -u
PY=/usr/bin/python3
BIN=${SDC_BUILD:-build/release}/tests/test_grid_io
if ! [ -x "$PY" ] || ! "$PY" -c 'import numpy' >/dev/null 2>&1; then
    echo "npy_interop: /usr/bin/python3 has no numpy, skipped"
    echo "0 passed, 0 failed"
    exit 0
fi
if ! [ -x "$BIN" ]; then
    echo "npy_interop: $BIN not built"
    echo "0 passed, 1 failed"
    exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM
"$PY" - "$BIN" "$tmp" <<'PYEOF'
import io, os, subprocess, sys
import numpy as np

binary, tmp = sys.argv[1], sys.argv[2]
passed = failed = 0

def check(ok, what):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
        print("FAIL", what)

def known(shape):
    i, j, k = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij")
    return (i * 100.0 + j * 10.0 + k + 0.25 - 50.0).astype(np.float32)

# sdc writes, numpy reads (and the bytes equal np.save's).
for shape in [(3, 4, 5), (65, 2, 7), (2, 2, 12345)]:
    path = os.path.join(tmp, "sdc_%d_%d_%d.npy" % shape)
    r = subprocess.run([binary, "--write-npy", path] + [str(n) for n in shape])
    check(r.returncode == 0, "sdc --write-npy %s" % (shape,))
    if r.returncode:
        continue
    a = np.load(path)
    check(a.dtype == np.dtype("<f4") and a.shape == shape and a.flags.c_contiguous,
          "numpy loads %s as float32 C order" % (shape,))
    check(np.array_equal(a, known(shape)), "values of %s" % (shape,))
    buf = io.BytesIO()
    np.save(buf, known(shape))
    with open(path, "rb") as f:
        check(f.read() == buf.getvalue(), "bytes of %s equal np.save's" % (shape,))

# numpy writes, sdc reads.
def sdc_dump(path):
    r = subprocess.run([binary, "--dump", path], capture_output=True, text=True)
    return r.returncode, r.stdout, r.stderr

base = known((4, 3, 5)) + np.float32(0.125)
cases = []
for ver in [(1, 0), (2, 0), (3, 0)]:
    for dt in ["<f4", ">f4", "<f8", ">f8"]:
        for fortran in [False, True]:
            a = base.astype(dt)
            if fortran:
                a = np.asfortranarray(a)
            cases.append(("v%d %s %s" % (ver[0], dt, "F" if fortran else "C"), ver, a))
for name, ver, a in cases:
    path = os.path.join(tmp, "np.npy")
    with open(path, "wb") as f:
        np.lib.format.write_array(f, a, version=ver)
    rc, out, err = sdc_dump(path)
    ok = rc == 0
    if ok:
        lines = out.split()
        dims = tuple(int(x) for x in lines[:3])
        vals = np.array([float(x) for x in lines[4:]], dtype=np.float32)
        ok = dims == a.shape and lines[3] == "0" and \
            np.array_equal(vals, np.ascontiguousarray(a).astype(np.float32).ravel())
    check(ok, "sdc reads numpy's %s (%s)" % (name, err.strip()))

# np.save of plain arrays, and what sdc refuses.
path = os.path.join(tmp, "plain.npy")
np.save(path, np.random.default_rng(1).standard_normal((6, 7, 8)))
rc, out, err = sdc_dump(path)
check(rc == 0 and out.split()[:3] == ["6", "7", "8"], "np.save float64 (%s)" % err.strip())
for arr, sub in [(np.zeros((3, 3, 3), np.int64), "'<i8'"), (np.zeros((3, 3), np.float32), "2-D"),
                 (np.zeros((3, 3, 3), np.complex64), "'<c8'"),
                 (np.zeros((3, 3, 3), np.float16), "'<f2'"),
                 (np.full((3, 3, 3), np.nan, np.float32), "(0,0,0)")]:
    np.save(path, arr)
    rc, out, err = sdc_dump(path)
    check(rc != 0 and sub in err and path in err, "sdc refuses %s with '%s' (%s)" % (arr.dtype, sub, err.strip()))

print("%d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
PYEOF
