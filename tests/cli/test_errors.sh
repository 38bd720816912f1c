#!/bin/sh
# Errors about a file name it exactly once ("x.npy: why", not "x.npy: 'x.npy': why"), in every
# command and for every reader: grids, meshes, models, missing files and folders.
set -u
. "$(dirname "$0")/lib/harness.sh"

# once NAME: the last expect's stderr names NAME exactly once
once() {
    n=$(grep -o -- "$1" "$T/err" | wc -l)
    if [ "$n" -eq 1 ]; then ok; else bad "stderr names '$1' $n times, not once"; cat "$T/err" >&2; fi
}

case $SDC in /*) ;; *) SDC=$PWD/$SDC ;; esac
# lacks WORD: the last expect's stderr does not mention WORD
lacks() { if grep -q -- "$1" "$T/err"; then bad "stderr has '$1'"; cat "$T/err" >&2; else ok; fi; }

cd "$T" || exit 1
: >empty.npy
printf '\223NUMPY\001\000v\000{' >trunc.npy
echo junk >junk.sdf
: >empty.obj
echo "v 1 2" >bad.obj
echo junk >bad.sdcnn
mkdir folder.npy folder.obj
"$SDC" gen sphere --res 8 -o sphere.npy >/dev/null 2>&1 || bad "gen"
"$SDC" mesh sphere.npy -o sphere.obj --quiet || bad "mesh"

for f in empty.npy trunc.npy junk.sdf missing.npy folder.npy; do
    expect 1 "$SDC" info "$f"; once "$f"
    expect 1 "$SDC" mesh "$f" -o out.obj; once "$f"
    expect 1 "$SDC" mesh "$f" -o out.obj --method mc; once "$f"
    expect 1 "$SDC" noise "$f" --std 0.1 -o out.npy; once "$f"
done
expect 1 "$SDC" info empty.npy; says "empty.npy: empty .npy file"
expect 1 "$SDC" mesh trunc.npy -o out.obj; says "trunc.npy: truncated .npy"
expect 1 "$SDC" info missing.npy; says "cannot open 'missing.npy'"

for f in empty.obj bad.obj missing.obj folder.obj; do
    expect 1 "$SDC" info "$f"; once "$f"
    expect 1 "$SDC" sdf "$f" --res 8 -o out.npy; once "$f"
    expect 1 "$SDC" field "$f" --res 8 -o out.npy; once "$f"
    expect 1 "$SDC" render "$f" -o out.png; once "$f"
    expect 1 "$SDC" eval "$f" bad.obj; once "$f"
    expect 1 "$SDC" eval sphere.obj "$f"; once "$f"
done
expect 1 "$SDC" eval bad.obj bad.obj; says "bad.obj: line 1: missing vertex coordinate"

for f in bad.sdcnn missing.sdcnn empty.obj; do
    expect 1 "$SDC" mesh sphere.npy -o out.obj --model "$f"; once "$f"
done
for f in missing.txt bad.obj; do
    expect 1 "$SDC" train --data "$f" --out run; once "$f"
done
expect 1 "$SDC" train --data bad.obj --out run; once ":1:"; lacks "line 1: bad.obj:1"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
