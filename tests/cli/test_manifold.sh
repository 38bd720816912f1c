#!/bin/sh
# sdc mesh --manifold (docs/manifold.md): the bundled example, non-manifold with one vertex per
# cell, is watertight with it for sdc, ndc and dc; thread-independent bytes; a grid with one
# patch per cell gives the same bytes as without; with --no-self-intersections; SDC untangled by
# default, the baselines not; usage errors.
# Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

G=examples/example001-64.npy
expect 0 "$SDC" mesh "$G" -o "$T/a.ply" --method dc
if grep -q " 0 non-manifold" "$T/err"; then bad "the example is manifold without --manifold"; else ok; fi
for m in sdc ndc dc; do
    expect 0 "$SDC" mesh "$G" -o "$T/$m-1.ply" --method "$m" --manifold --threads 1
    says "watertight (0 boundary, 0 non-manifold, 0 misoriented"; says "patches"
    expect 0 "$SDC" mesh "$G" -o "$T/$m-2.ply" --method "$m" --manifold --threads 2
    same "$T/$m-1.ply" "$T/$m-2.ply"
done
expect 0 "$SDC" mesh "$G" -o "$T/u.ply" --manifold --no-self-intersections; says "untangled"
says "0 self-intersecting triangles"
says "0 non-manifold"
# a sphere: one patch per cell, so the same bytes as the per-cell connectivity
expect 0 "$SDC" gen sphere --res 32 --center 0.013 0.007 0.003 -o "$T/s.npy"
for m in sdc dc; do
    expect 0 "$SDC" mesh "$T/s.npy" -o "$T/s-$m.ply" --method "$m"
    expect 0 "$SDC" mesh "$T/s.npy" -o "$T/s-$m-m.ply" --method "$m" --manifold
    same "$T/s-$m.ply" "$T/s-$m-m.ply"
done
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --method mc --manifold; says "applies to the dual"
# DMC: the manifold connectivity with mass points; the same connectivity as dc --manifold
expect 0 "$SDC" mesh "$G" -o "$T/dmc.ply" --method dmc; says "dmc:"; says "0 non-manifold"
says "watertight"
expect 0 "$SDC" mesh "$G" -o "$T/dmc2.ply" --method dmc --threads 2
same "$T/dmc.ply" "$T/dmc2.ply"
expect 0 "$SDC" gen torus --res 32 --center 0.013 0.007 0.003 -o "$T/t.npy"
expect 0 "$SDC" mesh "$T/t.npy" -o "$T/t.ply" --method dmc; says "Euler characteristic 0"
expect 2 "$SDC" mesh "$T/t.npy" -o "$T/x.ply" --method dmc --clamp; says "clamp"
# Self-intersections: removed by default for an SDC model, kept by --self-intersections and by
# the baselines (NDC, DC) unless --no-self-intersections is given
expect 0 "$SDC" noise "$T/t.npy" --std 0.3333333 --seed 0 -o "$T/tn.npy"
expect 0 "$SDC" mesh "$T/tn.npy" -o "$T/si-d.ply"; says "untangled"; says " 0 self-intersecting"
expect 0 "$SDC" mesh "$T/tn.npy" -o "$T/si-n.ply" --no-self-intersections
same "$T/si-d.ply" "$T/si-n.ply"
expect 0 "$SDC" mesh "$T/tn.npy" -o "$T/si-k.ply" --self-intersections; says "removes them"
if grep -q "untangled" "$T/err"; then bad "--self-intersections still untangled"; else ok; fi
for m in ndc dc; do
    expect 0 "$SDC" mesh "$T/tn.npy" -o "$T/si-$m.ply" --method "$m"; says "removes them"
    if grep -q "untangled" "$T/err"; then bad "$m untangled by default"; else ok; fi
done
expect 0 "$SDC" mesh "$T/tn.npy" -o "$T/si-q.ply" --quiet
same "$T/si-d.ply" "$T/si-q.ply"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
