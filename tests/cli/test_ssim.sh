#!/bin/sh
# 'sdc ssim': usage errors, a mesh against itself (100 %), an MC mesh of a box against the box
# (below 100), an empty prediction (lower), thread independence. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

box 0.3 "$T/box.off"
printf 'OFF\n0 0 0\n' >"$T/empty.off"
expect 0 "$SDC" ssim --help; prints "usage: sdc ssim"
expect 2 "$SDC" ssim "$T/box.off"; says "PRED and GT"
expect 2 "$SDC" ssim "$T/box.off" "$T/box.off" --views 0; says "--views"
expect 2 "$SDC" ssim "$T/box.off" "$T/box.off" --size 5; says "--size"
expect 2 "$SDC" ssim "$T/box.off" "$T/box.off" --normalize diag; says "none or sdf"
expect 1 "$SDC" ssim "$T/box.off" "$T/missing.off"; says "missing.off"
expect 1 "$SDC" ssim "$T/box.off" "$T/empty.off"; says "empty"
expect 0 "$SDC" ssim "$T/box.off" "$T/box.off" --size 64 --views 3; prints "ssim 100.0000 %"
"$SDC" sdf "$T/box.off" -o "$T/box.npy" --res 24 >/dev/null 2>&1
"$SDC" mesh "$T/box.npy" -o "$T/mc.ply" --method mc -q
v1=$("$SDC" ssim "$T/mc.ply" "$T/box.off" --normalize sdf --size 64 --json --threads 1 | sed 's/.*"ssim": \([0-9.]*\).*/\1/')
v2=$("$SDC" ssim "$T/mc.ply" "$T/box.off" --normalize sdf --size 64 --json --threads 2 | sed 's/.*"ssim": \([0-9.]*\).*/\1/')
ve=$("$SDC" ssim "$T/empty.off" "$T/box.off" --size 64 --json | sed 's/.*"ssim": \([0-9.-]*\).*/\1/')
if [ "$v1" = "$v2" ]; then ok; else bad "threads change the SSIM: $v1 vs $v2"; fi
if awk -v a="$v1" -v e="$ve" 'BEGIN { exit !(a < 100 && a > 75 && e < a) }'; then ok
else bad "ssim: box MC $v1, empty $ve"; fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
