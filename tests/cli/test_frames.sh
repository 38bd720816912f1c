#!/bin/sh
# Frames (issue 12): `sdc mesh --to-source` writes the mesh in the source mesh's coordinates
# from the sidecar of `sdc sdf`; `sdc eval` says which frame it measured in, refuses meshes whose
# boxes do not overlap and warns when they look like different frames. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

box 5 "$T/big.off"                      # a source mesh far from the unit cube: [-5, 5]^3
expect 0 "$SDC" sdf "$T/big.off" --res 16 -o "$T/big.npy" --quiet
for m in sdc mc dc; do
    expect 0 "$SDC" mesh "$T/big.npy" -o "$T/n-$m.obj" --method $m --quiet
    expect 0 "$SDC" mesh "$T/big.npy" -o "$T/s-$m.obj" --method $m --to-source --quiet
    # the source frame: the box spans about [-5, 5] (the normalised one about [-0.47, 0.47])
    expect 0 "$SDC" info "$T/s-$m.obj"
    if awk '/bbox/ { gsub(/[][]/, " "); for (i = 2; i <= NF; i++) if ($i != "-") v[++n] = $i }
            END { for (i = 1; i <= 3; i++) if (v[i] > -4.5 || v[i] < -5.5) exit 1
                  for (i = 4; i <= 6; i++) if (v[i] < 4.5 || v[i] > 5.5) exit 1 }' "$T/out"
    then ok; else bad "--to-source ($m): bbox not about [-5, 5]^3: $(grep bbox "$T/out")"; fi
    expect 0 "$SDC" eval "$T/s-$m.obj" "$T/big.off" --samples 2000 --no-iou --no-lsdp
    prints "frame: the meshes' own coordinates"
    if grep -q warning "$T/err"; then bad "warning on the same frame: $(cat "$T/err")"; else ok; fi
    # the normalised mesh against the source: nested boxes of different sizes, a warning
    expect 0 "$SDC" eval "$T/n-$m.obj" "$T/big.off" --samples 2000 --no-iou --no-lsdp
    says "differ"; says "--normalize sdf"
    expect 0 "$SDC" eval "$T/n-$m.obj" "$T/big.off" --samples 2000 --no-iou --no-lsdp --normalize sdf
    prints "frame: the GT normalised as 'sdc sdf' does"
    if grep -q warning "$T/err"; then bad "warning with --normalize sdf: $(cat "$T/err")"; else ok; fi
done
# disjoint boxes are refused, naming both files and the fix
box 0.3 "$T/small.off"
awk '/^OFF/ || NF != 3 || NR == 2 { print; next } { print $1 + 20, $2, $3 }' "$T/small.off" >"$T/far.off"
expect 1 "$SDC" eval "$T/far.off" "$T/small.off" --samples 2000; says "do not overlap"
says "far.off"; says "small.off"
# no sidecar, or a broken one: --to-source says what it needs
expect 0 "$SDC" gen sphere --res 8 -o "$T/s.npy"
expect 1 "$SDC" mesh "$T/s.npy" -o "$T/x.obj" --to-source; says "s.npy.json"; says "sdc sdf"
echo '{ "scale": -1, "translate": [0, 0, 0] }' >"$T/s.npy.json"
expect 1 "$SDC" mesh "$T/s.npy" -o "$T/x.obj" --to-source; says "positive scale"
if [ -e "$T/x.obj" ]; then bad "an output was written after the error"; else ok; fi
# sdc sdf --no-normalize samples only the grid's box: a mesh reaching outside is warned about
expect 0 "$SDC" sdf "$T/big.off" --res 8 -o "$T/cut.npy" --no-normalize
says "reaches outside the grid"; says "drop --no-normalize"
expect 0 "$SDC" sdf "$T/big.off" --res 8 -o "$T/cut.npy" --bounds -1 -1 -1 1 1 1; says "widen --bounds"
expect 0 "$SDC" sdf "$T/big.off" --res 8 -o "$T/cut.npy" --bounds -6 -6 -6 6 6 6
if grep -q warning "$T/err"; then bad "warned with the mesh inside --bounds"; else ok; fi
expect 0 "$SDC" sdf "$T/big.off" --res 8 -o "$T/cut.npy"
if grep -q warning "$T/err"; then bad "warned on a normalised mesh"; else ok; fi
# a bare non-cubic .npy gets cubic cells; --spacing/--origin place node (i,j,k) at o + s*(i,j,k)
/usr/bin/python3 -c 'import numpy' 2>/dev/null && {
    /usr/bin/python3 -c "
import numpy as np
i, j, k = np.meshgrid(np.arange(33), np.arange(17), np.arange(25), indexing='ij')
d = np.sqrt((i - 16.0) ** 2 + (j - 8.0) ** 2 + (k - 12.0) ** 2) - 6.0
np.save('$T/nc.npy', (d / 32.0).astype(np.float32)); np.save('$T/nc1.npy', d.astype(np.float32))"
    expect 0 "$SDC" info "$T/nc.npy"; prints "0.03125 0.03125 0.03125"; prints "-0.25"
    expect 0 "$SDC" mesh "$T/nc1.npy" -o "$T/sp.obj" --spacing 1 1 1 --origin 100 0 0 --method mc --quiet
    expect 0 "$SDC" info "$T/sp.obj"
    if awk '/bbox/ { gsub(/[][]/, " "); n = 0; for (i = 2; i <= NF; i++) if ($i != "-") v[++n] = $i
            exit !(v[1] > 109.9 && v[1] < 110.1 && v[4] > 121.9 && v[4] < 122.1) }' "$T/out"
    then ok; else bad "--spacing/--origin: $(grep bbox "$T/out")"; fi
    expect 2 "$SDC" mesh "$T/nc1.npy" -o "$T/x.obj" --spacing 1 0 1; says "positive"
    expect 2 "$SDC" mesh "$T/nc1.npy" -o "$T/x.obj" --spacing 1 1 1 --bounds 0 0 0 1 1 1
    says "give one"
    expect 2 "$SDC" mesh "$T/nc1.npy" -o "$T/x.obj" --origin 1 2; says "three numbers"
    # an SDF in world units with its world geometry meshes as the normalised one, scaled (the
    # learned methods read value / spacing; the gate's unit-gradient test holds in any unit)
    expect 0 "$SDC" gen csg --res 32 -o "$T/c.npy"
    /usr/bin/python3 -c "import numpy as np; np.save('$T/c10.npy', (np.load('$T/c.npy') * 10).astype(np.float32))"
    expect 0 "$SDC" mesh "$T/c.npy" -o "$T/c.obj" --quiet
    expect 0 "$SDC" mesh "$T/c10.npy" -o "$T/c10.obj" --bounds -5 -5 -5 5 5 5 --quiet
    if /usr/bin/python3 - "$T/c.obj" "$T/c10.obj" <<'PY'
import sys
def verts(p):
    return [list(map(float, l.split()[1:4])) for l in open(p) if l.startswith("v ")]
a, b = verts(sys.argv[1]), verts(sys.argv[2])
sys.exit(not (len(a) == len(b) and max(abs(q / 10 - p) for u, v in zip(a, b) for p, q in zip(u, v)) < 1e-6))
PY
    then ok; else bad "a world-unit SDF with world bounds is not the normalised mesh scaled"; fi
}
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
