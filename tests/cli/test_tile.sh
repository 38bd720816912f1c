#!/bin/sh
# sdc mesh --tile: the network over tiles gives the bytes of the default (one tile per 64^3
# cells) for SDC and NDC; usage errors. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

expect 0 "$SDC" gen csg --res 40 -o "$T/c.npy"
for m in sdc ndc; do
    expect 0 "$SDC" mesh "$T/c.npy" -o "$T/$m-default.ply" --method $m --quiet
    for t in 1 5 16 1000; do
        expect 0 "$SDC" mesh "$T/c.npy" -o "$T/$m-$t.ply" --method $m --tile $t --threads 2 --quiet
        same "$T/$m-default.ply" "$T/$m-$t.ply"
    done
done
expect 2 "$SDC" mesh "$T/c.npy" -o "$T/x.ply" --tile 0; says "tile"
expect 2 "$SDC" mesh "$T/c.npy" -o "$T/x.ply" --tile; says "tile"
expect 2 "$SDC" mesh "$T/c.npy" -o "$T/x.ply" --tile 8x; says "tile"
expect 2 "$SDC" mesh "$T/c.npy" -o "$T/x.ply" --tile 8 --method mc; says "applies to"
[ -e "$T/x.ply" ] && bad "a usage error wrote an output" || ok
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
