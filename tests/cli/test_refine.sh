#!/bin/sh
# sdc mesh --refine, --refine-lr and --refine-noisy (refinement skipped on grids whose noise
# estimate says they are noisy). Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

expect 0 "$SDC" gen sphere --res 32 --center 0.013 0.007 0.003 -o "$T/s.npy"
expect 0 "$SDC" noise "$T/s.npy" --std 0.3333333 --seed 0 -o "$T/n.npy"
# clean: refinement runs and moves the vertices
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/a.ply" --refine 8; says "refined 8 steps"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/b.ply" --refine 8 --threads 1
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/c.ply" --refine 8 --threads 2
if cmp -s "$T/b.ply" "$T/c.ply"; then ok; else bad "refined mesh differs between 1 and 2 threads"; fi
# (without the gate: on this sphere the gated start is already at the loss's floor, and
# refinement keeps the best iterate, the start included)
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/a0.ply" --refine 8 --gate off
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/d.ply" --gate off
if cmp -s "$T/a0.ply" "$T/d.ply"; then bad "refinement changed nothing"; else ok; fi
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/e.ply" --refine --refine-lr 0.01; says "refined 30 steps"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/f.ply" --method ndc --refine 4; says "refined 4 steps"
# noisy: refinement would fit the noise, so it is skipped with a warning unless forced
expect 0 "$SDC" mesh "$T/n.npy" -o "$T/g.ply" --refine; says "looks noisy"
if grep -q "refined" "$T/err"; then bad "refined a noisy grid without --refine-noisy"; else ok; fi
expect 0 "$SDC" mesh "$T/n.npy" -o "$T/h.ply" --refine 4 --refine-noisy; says "refined 4 steps"
# usage errors
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --method dc --refine; says "refine"
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --refine-lr 0; says "refine-lr"
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --refine-lr 2; says "refine-lr"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
