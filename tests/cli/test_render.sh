#!/bin/sh
# End-to-end tests of 'sdc render': usage errors, bad and empty meshes, unwritable outputs,
# one mesh, --si on two interpenetrating boxes, a labelled strip, determinism across thread
# counts. Where /usr/bin/python3 exists its zlib decodes every PNG written (chunk CRCs,
# the zlib stream and its Adler-32, the row filters) and checks sizes and colours; without it
# those checks are skipped. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

# box S DX: a box [-S, S]^3 shifted by DX along every axis, OFF vertices then faces (offset
# by the vertex base B) on stdout
box_verts() {
    for x in -$1 $1; do for y in -$1 $1; do for z in -$1 $1; do
        echo "$x $y $z" | awk -v d="$2" '{ print $1 + d, $2 + d, $3 + d }'
    done; done; done
}
box_faces() {
    for f in "0 1 3" "0 3 2" "4 6 7" "4 7 5" "0 4 5" "0 5 1" "2 3 7" "2 7 6" "0 2 6" "0 6 4" \
             "1 5 7" "1 7 3"; do
        echo "$f" | awk -v b="$1" '{ print 3, $1 + b, $2 + b, $3 + b }'
    done
}
{ printf 'OFF\n8 12 0\n'; box_verts 0.3 0; box_faces 0; } >"$T/box.off"
{ printf 'OFF\n16 24 0\n'; box_verts 0.3 0; box_verts 0.3 0.2; box_faces 0; box_faces 8; } >"$T/two.off"
printf 'OFF\n0 0 0\n' >"$T/empty.off"
printf 'OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n' >"$T/points.off"
printf 'this is not a mesh\n' >"$T/garbage.obj"

expect 0 "$SDC" render --help; prints "usage: sdc render"
expect 0 "$SDC" --help; prints "render"
expect 2 "$SDC" render; says "no input"
expect 2 "$SDC" render "$T/box.off"; says "-o"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --size 0x10; says "size"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --size 64xq; says "size"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --size 9000x64; says "8192"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --size 99999999999x64; says "size"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --view 10; says "view"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --view 10,95; says "view"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --ss 9; says "ss"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --up w; says "up"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --bg 12345g; says "bg"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --fov 0; says "fov"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --frob; says "unknown option"
expect 2 "$SDC" render "$T/box.off" -o "$T/x.png" --fit some; says "fit"
expect 2 "$SDC" render "$T/box.off" "$T/box.off" -o "$T/x.png" --label a; says "labels"
expect 2 "$SDC" render "$T/box.off" "$T/box.off" "$T/box.off" -o "$T/x.png" --size 8000; says "16384"
if [ -e "$T/x.png" ]; then bad "a failed render wrote x.png"; else ok; fi

expect 1 "$SDC" render "$T/missing.off" -o "$T/x.png"; says "missing.off"
expect 1 "$SDC" render "$T/garbage.obj" -o "$T/x.png"; says "garbage.obj"
expect 1 "$SDC" render "$T/empty.off" -o "$T/x.png"; says "empty"
expect 1 "$SDC" render "$T/points.off" -o "$T/x.png"; says "empty"
expect 1 "$SDC" render "$T/box.off" "$T/empty.off" -o "$T/x.png"; says "empty.off"
expect 1 "$SDC" render "$T/box.off" -o "$T/no/such/dir/x.png"; says "x.png"
mkdir -p "$T/adir"
expect 1 "$SDC" render "$T/box.off" -o "$T/adir"; says "adir"
if [ -z "$(ls "$T/adir")" ] && [ -z "$(ls "$T" | grep -i tmp)" ]; then ok; else bad "temporary files left"; ls -la "$T" >&2; fi

# One mesh; the output is replaced atomically and does not depend on the thread count.
expect 0 "$SDC" render "$T/box.off" -o "$T/box.png" --size 96x64 --threads 1; prints "96 x 64"
expect 0 "$SDC" render "$T/box.off" -o "$T/box2.png" --size 96x64 --threads 2 -q
same "$T/box.png" "$T/box2.png"
if [ -s "$T/out" ]; then bad "-q printed"; else ok; fi
expect 0 "$SDC" render "$T/two.off" -o "$T/two1.png" --si --wire --persp --ss 3 --threads 1 --size 120
expect 0 "$SDC" render "$T/two.off" -o "$T/two2.png" --si --wire --persp --ss 3 --threads 2 --size 120
same "$T/two1.png" "$T/two2.png"
prints "SI "
if grep -q "SI 0 " "$T/out"; then bad "interpenetrating boxes show no SI"; else ok; fi
expect 0 "$SDC" render "$T/box.off" -o "$T/label.png" --size 100x80 --label 'box\nSI %si' --si
expect 0 "$SDC" render "$T/box.off" "$T/two.off" "$T/box.off" -o "$T/strip.png" --size 100x80 \
    --si --labels 'a\nSI %si,b\nSI %si,c' --view 20,35 --up z --bg f0f0f0
prints "3 meshes"
expect 0 "$SDC" render "$T/box.off" "$T/two.off" "$T/box.off" -o "$T/grid.png" --size 50 --cols 2
# --fit each: the small box fills its own tile as the single render does
expect 0 "$SDC" render "$T/box.off" "$T/two.off" -o "$T/each.png" --size 96x64 --fit each
expect 0 "$SDC" render "$T/box.off" "$T/two.off" -o "$T/union.png" --size 96x64
if cmp -s "$T/each.png" "$T/union.png"; then bad "--fit each made no difference"; else ok; fi

PY=/usr/bin/python3
if ! [ -x "$PY" ] || ! "$PY" -c 'import zlib' >/dev/null 2>&1; then
    echo "test_render: /usr/bin/python3 with zlib missing; PNG decoding skipped"
else
    # decode FILE W H [COLOUR...]: decodes with zlib and checks the size; each COLOUR is
    # "x,y,r,g,b" (a pixel's exact value) or "red" (some clearly red pixel exists)
    decode() {
        if "$PY" - "$@" >"$T/py" 2>&1 <<'PYEOF'
import struct, sys, zlib
path, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
data = open(path, 'rb').read()
assert data[:8] == b'\x89PNG\r\n\x1a\n', 'signature'
pos, idat, pal, ihdr = 8, b'', None, None
while pos < len(data):
    n, = struct.unpack('>I', data[pos:pos + 4])
    typ, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
    crc, = struct.unpack('>I', data[pos + 8 + n:pos + 12 + n])
    assert zlib.crc32(typ + body) & 0xffffffff == crc, 'CRC of %r' % typ
    if typ == b'IHDR': ihdr = struct.unpack('>IIBBBBB', body)
    elif typ == b'PLTE': pal = body
    elif typ == b'IDAT': idat += body
    pos += 12 + n
assert pos == len(data) and typ == b'IEND', 'chunk layout'
W, H, depth, ctype = ihdr[:4]
assert (W, H, depth) == (w, h, 8) and ctype in (2, 3), 'IHDR %r' % (ihdr,)
raw = zlib.decompress(idat)          # checks the deflate stream and the Adler-32
bpp = 3 if ctype == 2 else 1
stride = W * bpp
assert len(raw) == H * (stride + 1), 'raw size'
rows, prev = [], bytearray(stride)
for y in range(H):
    f, cur = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
    for i in range(stride):
        a = cur[i - bpp] if i >= bpp else 0
        b = prev[i]
        c = prev[i - bpp] if i >= bpp else 0
        if f == 1: cur[i] = (cur[i] + a) & 255
        elif f == 2: cur[i] = (cur[i] + b) & 255
        elif f == 3: cur[i] = (cur[i] + (a + b) // 2) & 255
        elif f == 4:
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            cur[i] = (cur[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        else: assert f == 0, 'filter %d' % f
    rows.append(cur)
    prev = cur
def px(x, y):
    if ctype == 2: return tuple(rows[y][3 * x:3 * x + 3])
    k = rows[y][x]
    return tuple(pal[3 * k:3 * k + 3])
for spec in sys.argv[4:]:
    if spec == 'red':
        assert any(r > 150 and g < 90 and b < 90 for y in range(H) for x in range(W)
                   for (r, g, b) in [px(x, y)]), 'no red pixel'
    else:
        x, y, r, g, b = map(int, spec.split(','))
        assert px(x, y) == (r, g, b), 'pixel %d,%d is %r' % (x, y, px(x, y))
PYEOF
        then ok; else bad "decode $*"; cat "$T/py" >&2; fi
    }
    decode "$T/box.png" 96 64 0,0,255,255,255 95,63,255,255,255
    decode "$T/two1.png" 120 120 red 0,119,255,255,255
    decode "$T/label.png" 108 106
    # the strip: 3 tiles of 100 x 80 and 4 gaps of 4 px (text scale 1), 2 label lines of 9 px;
    # the grid: 2 columns, 2 rows of 50 x 50 tiles, labels (the file names) of one line
    decode "$T/strip.png" 316 106 red 0,0,240,240,240
    decode "$T/grid.png" 112 130 0,0,255,255,255
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
