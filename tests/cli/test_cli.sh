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
echo '{"bounds": [[1, 2' > "$T/bad.npy.json"; cp "$T/sphere.npy" "$T/bad.npy"
expect 0 "$SDC" info "$T/bad.npy"; grep -q "default" "$T/out" && ok || bad "a broken sidecar must be ignored"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
