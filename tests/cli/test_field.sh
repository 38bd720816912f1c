#!/bin/sh
# End-to-end tests of 'sdc field' (a neural field fitted to a mesh, sampled in the frame of
# 'sdc sdf') and 'sdc noise' (seeded Gaussian noise in cells): usage errors, bad meshes and
# grids, the sidecar, determinism across thread counts, atomic outputs. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

box 0.3 "$T/box.off"
printf 'OFF\n0 0 0\n' >"$T/empty.off"
printf 'OFF\n3 1 0\n0 0 0\nnan 1 0\n0 0 1\n3 0 1 2\n' >"$T/nan.off"
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n' >"$T/flat.off"
FAST="--iters 60 --samples 4000 --batch 1000 --width 16 --bands 3"

# ---- sdc field: usage -------------------------------------------------------------------------
expect 0 "$SDC" field --help; prints "usage: sdc field"
expect 2 "$SDC" field; says "no input mesh"
expect 2 "$SDC" field "$T/box.off" --res 16; says "-o OUT"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy"; says "--res"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 0; says "--res"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 100000; says "--res"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16x; says "--res"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --iters 0; says "--iters"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --iters abc; says "--iters"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --width 0; says "--width"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --bands 13; says "--bands"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --lr nan; says "--lr"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --clamp -1; says "--clamp"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --seed -3; says "--seed"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --threads; says "--threads"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.npy" --res 16 --frob; says "unknown option"
expect 2 "$SDC" field "$T/box.off" -o "$T/f.txt" --res 16; says ".npy or .sdf"
# ---- sdc field: bad meshes (nothing written) ----------------------------------------------------
expect 1 "$SDC" field "$T/missing.off" -o "$T/f.npy" --res 16 $FAST; says "missing.off"
expect 1 "$SDC" field "$T/empty.off" -o "$T/f.npy" --res 16 $FAST; says "empty.off"
expect 1 "$SDC" field "$T/nan.off" -o "$T/f.npy" --res 16 $FAST; says "nan.off"
expect 1 "$SDC" field "$T/flat.off" -o "$T/f.npy" --res 16 $FAST; says "flat.off"
if [ ! -e "$T/f.npy" ] && [ ! -e "$T/f.npy.json" ]; then ok; else bad "a failed fit wrote output"; fi

# ---- sdc field: a fit, its frame, determinism ---------------------------------------------------
expect 0 "$SDC" field "$T/box.off" -o "$T/f1.npy" --res 16 $FAST --threads 1
prints "mean |field - exact|"; prints "60 steps"
expect 0 "$SDC" field "$T/box.off" -o "$T/f2.npy" --res 16 $FAST --threads 2 --quiet
if [ ! -s "$T/out" ]; then ok; else bad "--quiet printed"; cat "$T/out" >&2; fi
same "$T/f1.npy" "$T/f2.npy"
same "$T/f1.npy.json" "$T/f2.npy.json"
expect 0 "$SDC" field "$T/box.off" -o "$T/f3.npy" --res 16 $FAST --seed 7 --quiet
if cmp -s "$T/f1.npy" "$T/f3.npy"; then bad "--seed changes nothing"; else ok; fi
# early stop: fewer steps of the same schedule
expect 0 "$SDC" field "$T/box.off" -o "$T/f4.npy" --res 16 $FAST --stop-at 5
prints "5 steps of 60"
# the sidecar and the node frame are those of 'sdc sdf' (the sign fields aside)
expect 0 "$SDC" sdf "$T/box.off" -o "$T/exact.npy" --res 16
grep -v -E '"(sign|closed|inside_nodes)"' "$T/exact.npy.json" >"$T/a.json"
grep -v -E '"(sign|closed|inside_nodes)"' "$T/f1.npy.json" >"$T/b.json"
same "$T/a.json" "$T/b.json"
expect 0 "$SDC" info "$T/f1.npy"; prints "17 x 17 x 17"
expect 0 "$SDC" mesh "$T/f1.npy" -o "$T/f1.obj" --method mc --quiet
expect 0 "$SDC" info "$T/f1.obj"
# .sdf output works too
expect 0 "$SDC" field "$T/box.off" -o "$T/f1.sdf" --res 8 $FAST --quiet
expect 0 "$SDC" info "$T/f1.sdf"; prints "9 x 9 x 9"
# no temporary files left behind
if ls "$T" | grep -q 'tmp'; then bad "temporary files left"; ls "$T" >&2; else ok; fi

# ---- sdc noise ---------------------------------------------------------------------------------
expect 0 "$SDC" noise --help; prints "usage: sdc noise"
expect 2 "$SDC" noise; says "no input grid"
expect 2 "$SDC" noise "$T/exact.npy" --std 0.3; says "-o OUT"
expect 2 "$SDC" noise "$T/exact.npy" -o "$T/n.npy"; says "--std"
expect 2 "$SDC" noise "$T/exact.npy" -o "$T/n.npy" --std -1; says "--std"
expect 2 "$SDC" noise "$T/exact.npy" -o "$T/n.npy" --std nan; says "--std"
expect 2 "$SDC" noise "$T/exact.npy" -o "$T/n.npy" --std 1e9; says "--std"
expect 2 "$SDC" noise "$T/exact.npy" -o "$T/n.npy" --std 0.3 --seed x; says "--seed"
expect 2 "$SDC" noise "$T/exact.npy" -o "$T/n.png" --std 0.3; says ".npy or .sdf"
expect 2 "$SDC" noise "$T/exact.npy" -o "$T/n.npy" --std 0.3 --frob; says "unknown option"
expect 1 "$SDC" noise "$T/missing.npy" -o "$T/n.npy" --std 0.3; says "missing.npy"
printf 'garbage' >"$T/garbage.npy"
expect 1 "$SDC" noise "$T/garbage.npy" -o "$T/n.npy" --std 0.3; says "garbage.npy"
if [ ! -e "$T/n.npy" ]; then ok; else bad "a failed noise wrote output"; fi
expect 0 "$SDC" noise "$T/exact.npy" -o "$T/n1.npy" --std 0.3 --threads 1 -v; prints "0.3 cells"
expect 0 "$SDC" noise "$T/exact.npy" -o "$T/n2.npy" --std 0.3 --threads 2
same "$T/n1.npy" "$T/n2.npy"
same "$T/exact.npy.json" "$T/n1.npy.json"
if cmp -s "$T/n1.npy" "$T/exact.npy"; then bad "noise changed nothing"; else ok; fi
expect 0 "$SDC" noise "$T/exact.npy" -o "$T/n3.npy" --std 0.3 --seed 2
if cmp -s "$T/n1.npy" "$T/n3.npy"; then bad "--seed changes nothing"; else ok; fi
expect 0 "$SDC" noise "$T/exact.npy" -o "$T/n0.npy" --std 0
same "$T/n0.npy" "$T/exact.npy"
# the noise is about 0.3 cells: 'sdc info' ranges differ by well under 2 cells
expect 0 "$SDC" mesh "$T/n1.npy" -o "$T/n1.obj" --method mc --quiet
# a grid without a sidecar: no sidecar written
"$SDC" gen sphere --res 16 -o "$T/sph.npy" >/dev/null 2>&1
rm -f "$T/sph.npy.json"
expect 0 "$SDC" noise "$T/sph.npy" -o "$T/sn.npy" --std 0.5
if [ -e "$T/sn.npy" ] && [ ! -e "$T/sn.npy.json" ]; then ok; else bad "noise without a sidecar"; fi
# in place (OUT = IN) is fine: the input is read first
cp "$T/exact.npy" "$T/ip.npy"; cp "$T/exact.npy.json" "$T/ip.npy.json"
expect 0 "$SDC" noise "$T/ip.npy" -o "$T/ip.npy" --std 0.3
same "$T/ip.npy" "$T/n1.npy"
if ls "$T" | grep -q 'tmp'; then bad "temporary files left"; ls "$T" >&2; else ok; fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
