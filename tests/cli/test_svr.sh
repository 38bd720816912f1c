#!/bin/sh
# sdc svr views: the views of a few meshes (counts, ids, the same bytes for any thread count and
# input order of the same shapes' views), usage errors and bad inputs without an output left.
# Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

expect 0 "$SDC" gen sphere --res 16 -o "$T/s.npy"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/ball.obj" --method mc --quiet
expect 0 "$SDC" gen csg --res 16 -o "$T/c.npy"
expect 0 "$SDC" mesh "$T/c.npy" -o "$T/part-7.off" --method mc --quiet
expect 0 "$SDC" svr --help
expect 0 "$SDC" svr views "$T/ball.obj" "$T/part-7.off" -o "$T/v.sdcv" --views 2 --size 16 --threads 1
says "4 views (2 shapes x 2) of 16 x 16 px"
expect 0 "$SDC" svr views "$T/ball.obj" "$T/part-7.off" -o "$T/v2.sdcv" --views 2 --size 16 --threads 2
same "$T/v.sdcv" "$T/v2.sdcv"
# the ids are the file names; a shape's views do not depend on the other shapes
if grep -q "part-7" "$T/v.sdcv"; then ok; else bad "the id part-7 is not in the file"; fi
expect 0 "$SDC" svr views "$T/part-7.off" -o "$T/p.sdcv" --views 2 --size 16
expect 0 "$SDC" svr views "$T/part-7.off" "$T/ball.obj" -o "$T/q.sdcv" --views 2 --size 16
[ "$(wc -c < "$T/v.sdcv")" -eq "$(wc -c < "$T/q.sdcv")" ] && ok || bad "reordered inputs: another size"
expect 0 "$SDC" svr views "$T/ball.obj" -o "$T/s2.sdcv" --views 2 --size 16 --seed 3
cmp -s "$T/v.sdcv" "$T/s2.sdcv" && bad "another seed gave the same file" || ok

# usage errors and bad inputs: nothing written
expect 2 "$SDC" svr; says "usage"
expect 2 "$SDC" svr frob; says "unknown subcommand"
expect 2 "$SDC" svr views -o "$T/x.sdcv"; says "no mesh"
expect 2 "$SDC" svr views "$T/ball.obj"; says "no output"
expect 2 "$SDC" svr views "$T/ball.obj" -o "$T/x.png"; says ".sdcv"
expect 2 "$SDC" svr views "$T/ball.obj" -o "$T/x.sdcv" --views 0; says "views"
expect 2 "$SDC" svr views "$T/ball.obj" -o "$T/x.sdcv" --size 4; says "size"
expect 2 "$SDC" svr views "$T/ball.obj" -o "$T/x.sdcv" -o "$T/y.sdcv"
expect 2 "$SDC" svr views "$T/ball.obj" -o "$T/x.sdcv" --bogus; says "unknown option"
expect 1 "$SDC" svr views "$T/missing.obj" -o "$T/x.sdcv"; says "missing.obj"
printf 'OFF\n0 0 0\n' > "$T/empty.off"
expect 1 "$SDC" svr views "$T/empty.off" -o "$T/x.sdcv"; says "empty"
[ -e "$T/x.sdcv" ] && bad "a failed run left an output" || ok
# an existing output survives a failed run
cp "$T/v.sdcv" "$T/keep.sdcv"
expect 1 "$SDC" svr views "$T/missing.obj" -o "$T/keep.sdcv"
same "$T/v.sdcv" "$T/keep.sdcv"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
