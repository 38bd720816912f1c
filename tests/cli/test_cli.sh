#!/bin/sh
# End-to-end tests of the sdc program: usage errors, bad files, every output format, atomic
# outputs, determinism across thread counts. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

expect 0 "$SDC" --help
expect 2 "$SDC"
expect 2 "$SDC" frobnicate; says "unknown command"
expect 0 "$SDC" mesh --help
expect 0 "$SDC" info --help
expect 0 "$SDC" gen --help

expect 0 "$SDC" gen sphere --res 24 -o "$T/sphere.npy"
expect 0 "$SDC" gen torus --res 24 -o "$T/torus.sdf"
expect 2 "$SDC" gen blob --res 24 -o "$T/x.npy"; says "unknown shape"
expect 2 "$SDC" gen sphere --res 0 -o "$T/x.npy"; says "res"
expect 2 "$SDC" gen sphere --res 24 -o "$T/x.txt"

# usage errors of mesh
expect 2 "$SDC" mesh "$T/sphere.npy"; says "no output"
expect 2 "$SDC" mesh -o "$T/a.obj"; says "no input"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.xyz"; says "format"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --method xx; says "unknown method"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --level nan; says "level"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --threads 0; says "threads"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --bounds 0 0 0 1 1; says "bounds"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --bounds 1 0 0 0 1 1; says "bounds"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --clamp; says "clamp"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --bogus; says "unknown option"

# bad input files: missing, empty, garbage, truncated
expect 1 "$SDC" mesh "$T/missing.npy" -o "$T/a.obj"; says "missing.npy"
: > "$T/empty.npy"
expect 1 "$SDC" mesh "$T/empty.npy" -o "$T/a.obj"; says "empty.npy"
printf 'hello world\n' > "$T/garbage.npy"
expect 1 "$SDC" mesh "$T/garbage.npy" -o "$T/a.obj"; says "garbage.npy"
head -c 1000 "$T/sphere.npy" > "$T/trunc.npy"
expect 1 "$SDC" mesh "$T/trunc.npy" -o "$T/a.obj"; says "trunc.npy"
expect 1 "$SDC" mesh "$T" -o "$T/a.obj"

# every format, both methods
for m in mc dc; do
    for ext in obj ply stl off; do
        expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/s-$m.$ext" --method $m --quiet
        expect 0 "$SDC" info "$T/s-$m.$ext"
    done
done
expect 0 "$SDC" mesh "$T/torus.sdf" -o "$T/t.ply" --method dc --clamp
says "triangles"
expect 0 "$SDC" info "$T/sphere.npy"; grep -q "sign-chang" "$T/out" && ok || bad "info grid lacks sign-change count"
expect 0 "$SDC" info "$T/s-mc.obj"; grep -q "boundary" "$T/out" && ok || bad "info mesh lacks boundary edges"

# atomic output: a failing run leaves an existing output untouched
printf 'precious\n' > "$T/keep.obj"
expect 1 "$SDC" mesh "$T/garbage.npy" -o "$T/keep.obj"
if [ "$(cat "$T/keep.obj")" = "precious" ]; then ok; else bad "existing output was overwritten"; fi
expect 1 "$SDC" mesh "$T/sphere.npy" -o "$T/nodir/x.obj"; says "nodir"
if ls "$T" | grep -q tmp; then bad "temporary file left behind"; else ok; fi

# empty level set: a warning and an empty mesh, not a crash
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/e.obj" --level 5; says "empty"

# identical bytes for 1 and 2 threads
for m in mc dc; do
    "$SDC" mesh "$T/torus.sdf" -o "$T/t1-$m.ply" --method $m --threads 1 --quiet
    "$SDC" mesh "$T/torus.sdf" -o "$T/t2-$m.ply" --method $m --threads 2 --quiet
    if cmp -s "$T/t1-$m.ply" "$T/t2-$m.ply"; then ok; else bad "$m output differs between 1 and 2 threads"; fi
done

# the learned meshers: SDC (the default, built-in model) and NDC (built-in supervised model)
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/d.obj"; says "sdc:"
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/d2.obj" --method sdc --quiet; same "$T/d.obj" "$T/d2.obj"
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/n.obj" --method ndc; says "ndc:"
for m in sdc ndc; do
    "$SDC" mesh "$T/torus.sdf" -o "$T/t1-$m.ply" --method $m --threads 1 --quiet
    "$SDC" mesh "$T/torus.sdf" -o "$T/t2-$m.ply" --method $m --threads 2 --quiet
    same "$T/t1-$m.ply" "$T/t2-$m.ply"
done
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --method mc --model "$T/x.sdcnn"; says "--model"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --method dc --no-weld; says "no-weld"
expect 1 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --model "$T/missing.sdcnn"; says "missing.sdcnn"
printf 'not a model' > "$T/bad.sdcnn"
expect 1 "$SDC" mesh "$T/sphere.npy" -o "$T/a.obj" --model "$T/bad.sdcnn"; says "bad.sdcnn"
# any grid size: 129^3 with the model trained at 32^3 and 64^3
expect 0 "$SDC" gen torus --res 128 -o "$T/t128.npy"
expect 0 "$SDC" mesh "$T/t128.npy" -o "$T/t128.ply"; says "sdc:"
# MC welds nodes exactly on the level: a box on grid planes has no zero-area triangles
expect 0 "$SDC" gen box --res 16 -o "$T/box.npy"
expect 0 "$SDC" mesh "$T/box.npy" -o "$T/box-mc.obj" --method mc
expect 0 "$SDC" mesh "$T/box.npy" -o "$T/box-raw.obj" --method mc --no-weld; says "0 welded"

# --bounds moves the mesh
"$SDC" mesh "$T/sphere.npy" -o "$T/b.obj" --bounds 10 10 10 11 11 11 --quiet
"$SDC" info "$T/b.obj" > "$T/binfo" 2>&1
if grep -q "10\.[0-9]" "$T/binfo"; then ok; else bad "--bounds not applied"; cat "$T/binfo" >&2; fi

# the .json sidecar of 'sdc sdf' gives a bare .npy its geometry (mesh in the mesh's frame)
printf 'v 10 10 10\nv 12 10 10\nv 10 12 10\nv 10 10 12\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n' > "$T/tet.obj"
expect 0 "$SDC" sdf "$T/tet.obj" -o "$T/tet.npy" --res 16 --bounds 9 9 9 13 13 13
expect 0 "$SDC" info "$T/tet.npy"; grep -q "sidecar" "$T/out" && ok || bad "info ignores the sidecar"
expect 0 "$SDC" mesh "$T/tet.npy" -o "$T/tet-mc.obj" --method mc --quiet
"$SDC" info "$T/tet-mc.obj" > "$T/tinfo" 2>&1
if grep -q "bbox *\[10 10 10\]" "$T/tinfo"; then ok; else bad "sidecar bounds not applied"; cat "$T/tinfo" >&2; fi
# --band K: the sidecar records it; a bad K is refused
expect 0 "$SDC" sdf "$T/tet.obj" -o "$T/tetb.npy" --res 16 --bounds 9 9 9 13 13 13 --band 2
grep -q '"band": 2,' "$T/tetb.npy.json" && ok || bad "the sidecar lacks the band"
if grep -q '"band"' "$T/tet.npy.json"; then bad "a full grid's sidecar names a band"; else ok; fi
expect 2 "$SDC" sdf "$T/tet.obj" -o "$T/tetb.npy" --res 16 --band 0; says "--band needs"
echo '{"bounds": [[1, 2' > "$T/bad.npy.json"; cp "$T/sphere.npy" "$T/bad.npy"
expect 0 "$SDC" info "$T/bad.npy"; grep -q "default" "$T/out" && ok || bad "a broken sidecar must be ignored"

# ---- small defects (issue 16) -----------------------------------------------------------------
# A grid 2 nodes thick along x whose surface crosses x: the dual methods have no interior edge
# (a quad needs the 4 cells around a sign-changing edge), so 0 triangles, and the warning says
# so instead of calling a crossed level set empty; MC meshes it.
printf '2 2 2\n0 0 0\n1\n-1 1 -1 1 -1 1 -1 1\n' > "$T/thin.sdf"
expect 0 "$SDC" info "$T/thin.sdf"; prints "sign-change cells 1 of 1"
expect 0 "$SDC" mesh "$T/thin.sdf" -o "$T/thin-mc.obj" --method mc; says "2 triangles"
for m in dc ndc sdc; do
    expect 0 "$SDC" mesh "$T/thin.sdf" -o "$T/thin-$m.obj" --method $m
    says "crosses 1 cell"; says "no interior"; says "2 nodes along x"; says "too thin"
    if grep -q "is empty" "$T/err"; then bad "$m: false 'empty level set' warning"; else ok; fi
done
# a level set that really is empty still says so
expect 0 "$SDC" mesh "$T/thin.sdf" -o "$T/thin-e.obj" --method dc --level 7; says "is empty"
# an empty .npy is named as one (it was "empty .sdf input")
: > "$T/zero.npy"
expect 1 "$SDC" info "$T/zero.npy"; says "zero.npy"; says "empty .npy file"
if grep -q "\.sdf" "$T/err"; then bad "an empty .npy is blamed on .sdf"; else ok; fi
# geometry beyond the float32 coordinates of a mesh: a clear error naming the geometry, not
# "invalid argument" and not the output file
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/far.obj" --bounds 0 0 0 1e308 1 1
says "1e308"; says "float32 range"
expect 2 "$SDC" sdf "$T/tet.obj" -o "$T/far.npy" --res 8 --bounds -4e38 0 0 1 1 1; says "float32 range"
expect 1 "$SDC" mesh "$T/sphere.npy" -o "$T/far.obj" --bounds 0 0 0 1 1 1e-37 --method mc
says "sphere.npy"; says "--bounds"; says "spacing along z"; says "smallest normal float32"
printf '2 2 2\n1e39 0 0\n1\n-1 1 -1 1 -1 1 -1 1\n' > "$T/far.sdf"
for m in mc dc sdc; do
    expect 1 "$SDC" mesh "$T/far.sdf" -o "$T/far.obj" --method $m; says "far.sdf"; says "float32 range"
    if grep -q "far.obj" "$T/err"; then bad "$m: the input's geometry blamed on the output"; else ok; fi
done
expect 1 "$SDC" info "$T/far.sdf"; says "float32 range"
if [ -e "$T/far.obj" ]; then bad "a refused geometry wrote output"; else ok; fi
# binary or empty content in a .obj is a format error, like every other format
printf 'v 0 0 0\n\000\001\002binary' > "$T/bin.obj"
expect 1 "$SDC" info "$T/bin.obj"; says "bin.obj"; says "binary"
: > "$T/zero.obj"
expect 1 "$SDC" info "$T/zero.obj"; says "zero.obj"; says "empty"
expect 0 "$SDC" info "$T/e.obj"; prints "vertices *0"   # sdc's own empty mesh (a comment) reads
# numbers are decimal: no hex, inf or nan, no blanks
for v in 0x10 0X1p3 inf -inf infinity nan NAN 1e999 " 1" "1 " 1e "" . +; do
    expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/n.obj" --level "$v"; says "--level"
done
expect 2 "$SDC" info "$T/sphere.npy" --level 0x0; says "--level"
expect 2 "$SDC" gen sphere --res 0x10 -o "$T/n.npy"; says "res"
expect 2 "$SDC" gen sphere --res " 16" -o "$T/n.npy"; says "res"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/n.obj" --threads +0x2; says "threads"
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/n.obj" --level .25 --method mc --quiet
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/n.obj" --level -1.5e-1 --method mc --quiet
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/n.obj" --level 1. --method mc --quiet
# a repeated -o is a usage error in every command that takes one, and writes nothing
rm -f "$T"/o1.* "$T"/o2.*
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/o1.obj" -o "$T/o2.obj"; says "more than one output"
expect 2 "$SDC" mesh "$T/sphere.npy" -o "$T/o1.obj" --output "$T/o2.obj"; says "more than one output"
expect 2 "$SDC" gen sphere --res 8 -o "$T/o1.npy" -o "$T/o2.npy"; says "more than one output"
expect 2 "$SDC" sdf "$T/tet.obj" --res 8 -o "$T/o1.npy" -o "$T/o2.npy"; says "more than one output"
expect 2 "$SDC" field "$T/tet.obj" --res 8 -o "$T/o1.npy" -o "$T/o2.npy"; says "more than one output"
expect 2 "$SDC" noise "$T/sphere.npy" --std 0.3 -o "$T/o1.npy" -o "$T/o2.npy"; says "more than one output"
expect 2 "$SDC" render "$T/s-mc.obj" -o "$T/o1.png" -o "$T/o2.png"; says "more than one output"
expect 2 "$SDC" train --data "$T/none.tsv" -o "$T/o1" --out "$T/o2"; says "more than one output"
expect 2 "$SDC" mesh "$T/sphere.npy" -o; says "needs a file name"
if ls "$T" | grep -q '^o[12]'; then bad "a usage error wrote output"; else ok; fi
# a temporary left by a killed write of the same output is cleaned once stale (our exact
# pattern only, older than SDC_STALE_TEMP_SECONDS = 10 minutes)
: > "$T/keep2.obj.tmp-AbC123"; : > "$T/keep2.obj.tmp-fresh1"; : > "$T/other.obj.tmp-AbC123"
touch -d '@0' "$T/keep2.obj.tmp-AbC123" "$T/other.obj.tmp-AbC123"
expect 0 "$SDC" mesh "$T/sphere.npy" -o "$T/keep2.obj" --method mc --quiet
if [ -e "$T/keep2.obj.tmp-AbC123" ]; then bad "stale temporary left"; else ok; fi
if [ -e "$T/keep2.obj.tmp-fresh1" ] && [ -e "$T/other.obj.tmp-AbC123" ]; then ok
else bad "removed a temporary not ours to remove"; fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
