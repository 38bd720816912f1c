#!/bin/sh
# Signs of 'sdc sdf' and the IoU of 'sdc eval' on an SDC mesh (issue 12): the SDC mesh of the
# analytic box (faces off the grid planes) at 64^3 is closed, manifold and free of
# self-intersections, yet propagation used to leak at many resolutions (22^3: 70 inside
# instead of 1,483, no warning) and eval's IoU against the exact box was ~40% at --iou-res
# 40..64. Now the propagated grid equals the winding-number grid byte for byte, without a
# fallback warning, and the IoU is ~100%. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

expect 0 "$SDC" gen box --res 64 --center 0.0123 0.0271 -0.0317 -o "$T/box.npy"
expect 0 "$SDC" mesh "$T/box.npy" -o "$T/box.obj" --quiet

inside() { sed -n 's/.* \([0-9][0-9]*\) inside.*/\1/p' "$T/out"; }
for r in 22 28 32 40 44; do
    expect 0 "$SDC" sdf "$T/box.obj" --res "$r" -o "$T/a.npy" -v
    prints "closed mesh, sign propagated"
    if [ -s "$T/err" ]; then bad "res $r: stderr not empty"; cat "$T/err" >&2; else ok; fi
    a=$(inside)
    expect 0 "$SDC" sdf "$T/box.obj" --res "$r" -o "$T/w.npy" --sign winding -v
    prints "sign winding at every node"
    w=$(inside)
    if [ -n "$a" ] && [ "$a" = "$w" ]; then ok; else bad "res $r: $a inside propagated, $w by winding"; fi
    same "$T/a.npy" "$T/w.npy"
done

# The exact box: half extents 0.30, 0.25, 0.20 about the same centre (sdc/analytic.h).
cat >"$T/gt.off" <<'F'
OFF
8 12 0
-0.2877 -0.2229 -0.2317
0.3123 -0.2229 -0.2317
-0.2877 0.2771 -0.2317
0.3123 0.2771 -0.2317
-0.2877 -0.2229 0.1683
0.3123 -0.2229 0.1683
-0.2877 0.2771 0.1683
0.3123 0.2771 0.1683
3 0 2 3
3 0 3 1
3 4 5 7
3 4 7 6
3 0 1 5
3 0 5 4
3 2 6 7
3 2 7 3
3 0 4 6
3 0 6 2
3 1 3 7
3 1 7 5
F
for r in 40 64; do
    expect 0 "$SDC" eval "$T/box.obj" "$T/gt.off" --samples 2000 --no-si --no-lsdp --iou-res "$r" --json --quiet
    iou=$(sed -n 's/.*"iou": \([0-9.]*\).*/\1/p' "$T/out")
    if [ -n "$iou" ] && awk "BEGIN { exit !($iou >= 99.5) }"; then ok; else bad "IoU at --iou-res $r: '$iou' (want >= 99.5)"; fi
done

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
