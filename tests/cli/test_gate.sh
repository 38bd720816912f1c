#!/bin/sh
# sdc mesh --gate (the smooth-region gate of SDC, docs/gate.md): on by default for SDC models,
# 'off' and LO:HI change the mesh, thread-independent bytes, never applied to NDC, its fade on
# noisy grids (--gate-noise), usage errors.
# Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

expect 0 "$SDC" gen sphere --res 32 --center 0.013 0.007 0.003 -o "$T/s.npy"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/a.ply"; says "gated"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/b.ply" --gate 20:45 --threads 1
if cmp -s "$T/a.ply" "$T/b.ply"; then ok; else bad "the default is not --gate 20:45"; fi
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/c.ply" --gate 20:45 --threads 2
if cmp -s "$T/b.ply" "$T/c.ply"; then ok; else bad "gated mesh differs between 1 and 2 threads"; fi
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/d.ply" --gate off
if grep -q "gated" "$T/err"; then bad "--gate off still gates"; else ok; fi
if cmp -s "$T/a.ply" "$T/d.ply"; then bad "the gate changed nothing"; else ok; fi
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/e.ply" --gate 0:0.5
if cmp -s "$T/a.ply" "$T/e.ply"; then bad "--gate 0:0.5 is the default's mesh"; else ok; fi
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/f.ply" --refine 4; says "gated"; says "refined 4 steps"
# NDC is the supervised baseline: not gated, and --gate is refused for it
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/g.ply" --method ndc
if grep -q "gated" "$T/err"; then bad "ndc was gated"; else ok; fi
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --method ndc --gate 3:10; says "applies to SDC"
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --method mc --gate 3:10; says "applies to SDC"
# usage errors
for bad_gate in 10:3 3 -1:3 3:200 a:b 3:0x10 ""; do
    expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --gate "$bad_gate"; says "--gate needs"
done
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --gate; says "--gate needs"
# --gate-noise: the gate fades out on noisy grids (in full at a noise estimate <= 0.1 cell,
# off from 0.2); on 1/3-cell noise the default mesh is the network's alone
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/g.ply" --gate-noise off --threads 1
if cmp -s "$T/b.ply" "$T/g.ply"; then ok; else bad "--gate-noise off changed a clean mesh"; fi
expect 0 "$SDC" noise "$T/s.npy" --std 0.3333333 --seed 0 -o "$T/n.npy"
expect 0 "$SDC" mesh "$T/n.npy" -o "$T/n1.ply" --self-intersections; says "gate off"
expect 0 "$SDC" mesh "$T/n.npy" -o "$T/n2.ply" --gate off --self-intersections
if cmp -s "$T/n1.ply" "$T/n2.ply"; then ok; else bad "a noisy grid was gated"; fi
expect 0 "$SDC" mesh "$T/n.npy" -o "$T/n3.ply" --gate-noise off --self-intersections; says "gated"
if cmp -s "$T/n1.ply" "$T/n3.ply"; then bad "--gate-noise off did not gate the noisy grid"; else ok; fi
expect 0 "$SDC" noise "$T/s.npy" --std 0.15 --seed 0 -o "$T/m.npy"
expect 0 "$SDC" mesh "$T/m.npy" -o "$T/m1.ply"; says "gate faded"
for bad_fade in 0.2:0.1 0.1 -1:0.2 a:b 0.1:inf ""; do
    expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --gate-noise "$bad_fade"; says "--gate-noise needs"
done
expect 2 "$SDC" mesh "$T/s.npy" -o "$T/x.ply" --method ndc --gate-noise 0.1:0.2; says "applies to SDC"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
