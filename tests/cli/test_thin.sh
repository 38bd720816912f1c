#!/bin/sh
# sdc mesh --thin / --no-thin (docs/thin.md): a plate 0.15 cell thick between two node planes
# changes no sign at 32^3, so no mesher sees it; the default SDC closes it (and meshes it
# within half a cell of the plate), --no-thin and the classical methods leave it open unless
# --thin; a noisy grid is left open unless --thin; the grid file is never changed; output is
# the same for 1 and 2 threads; a thick solid meshes to the same bytes either way. Prints
# "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

# the plate [-0.4, 0.4]^2 x [0.0078, 0.0125] (nodes at z = 0 and 1/32 = 0.03125)
cuboid -0.4 0.4 -0.4 0.4 0.0078 0.0125 "$T/plate.off"
expect 0 "$SDC" sdf "$T/plate.off" -o "$T/p.npy" --res 32 --no-normalize --quiet
cp "$T/p.npy" "$T/p0.npy"
expect 0 "$SDC" info "$T/p.npy"; prints "inside nodes      0 of"
expect 0 "$SDC" mesh "$T/p.npy" -o "$T/open.ply" --no-thin; says "level set is empty"
expect 0 "$SDC" mesh "$T/p.npy" -o "$T/mc.ply" --method mc; says "level set is empty"
expect 0 "$SDC" mesh "$T/p.npy" -o "$T/dc.ply" --method dc; says "level set is empty"
expect 0 "$SDC" mesh "$T/p.npy" -o "$T/s1.ply" --threads 1; says "thin-feature nodes closed"
if grep -q "level set is empty" "$T/err"; then bad "the default SDC left the plate open"; else ok; fi
expect 0 "$SDC" mesh "$T/p.npy" -o "$T/s2.ply" --threads 2
same "$T/s1.ply" "$T/s2.ply"
same "$T/p.npy" "$T/p0.npy" # the input is read, not changed
expect 0 "$SDC" mesh "$T/p.npy" -o "$T/mct.ply" --method mc --thin; says "thin-feature nodes closed"
expect 0 "$SDC" mesh "$T/p.npy" -o "$T/dct.ply" --method dc --thin; says "thin-feature nodes closed"
# every vertex within half a cell (1/64) of the plate's mid-plane z = 0.01015 (SDC: on
# average; its vertices stay in the cells either side of the closed nodes)
for m in "mc --thin" "dc --thin" "sdc"; do
    expect 0 "$SDC" mesh "$T/p.npy" -o "$T/v.obj" --method $m --quiet
    if awk -v mean="$([ "$m" = sdc ] && echo 1 || echo 0)" '
        $1 == "v" { d = $4 - 0.01015; d = d < 0 ? -d : d; s += d; n++; if (d > w) w = d }
        END { exit !(n > 0 && (mean ? s / n : w) < 1 / 64) }' "$T/v.obj"; then ok
    else bad "$m: the closed plate is not within half a cell"; fi
done
# noisy: left open by default, closed when asked
expect 0 "$SDC" noise "$T/p.npy" --std 0.3333333 --seed 0 -o "$T/n.npy"
expect 0 "$SDC" mesh "$T/n.npy" -o "$T/n.ply"; says "thin features left open: noise estimate"
expect 0 "$SDC" mesh "$T/n.npy" -o "$T/n2.ply" --thin; says "thin-feature nodes closed"
# the plate beside a thick box (z in [-0.4, -0.2]): a surface to measure the gradient on; read
# with 4x the spacing the field is 4x flatter than a distance (a decoder's prediction is
# 1.5-4x flatter): left open, as its radius would reach 2 cells
awk 'NR == 2 { print "16 24 0"; next } NR >= 3 && NR <= 10 { print; v[NR] = $0; next }
     NR > 10 { f[NR] = $0 }
     END { for (i = 3; i <= 10; i++) { split(v[i], c, " "); print c[1] / 2, c[2] / 2, (c[3] > 0.01 ? -0.2 : -0.4) }
           for (i = 11; i <= 22; i++) print f[i]
           for (i = 11; i <= 22; i++) { split(f[i], c, " "); print 3, c[2] + 8, c[3] + 8, c[4] + 8 } }
     NR == 1 { print }' "$T/plate.off" >"$T/two.off"
expect 0 "$SDC" sdf "$T/two.off" -o "$T/two.npy" --res 32 --no-normalize --quiet
expect 0 "$SDC" mesh "$T/two.npy" -o "$T/two.ply"; says "thin-feature nodes closed"
expect 0 "$SDC" mesh "$T/two.npy" -o "$T/flat.ply" --spacing 0.125 0.125 0.125 --origin -2 -2 -2
says "thin features left open: gradient scale 0.25"
expect 0 "$SDC" mesh "$T/two.npy" -o "$T/flat2.ply" --spacing 0.125 0.125 0.125 --origin -2 -2 -2 --thin
says "thin-feature nodes closed"
# a thick solid: nothing closes, the same bytes with and without
expect 0 "$SDC" gen sphere --res 32 --center 0.013 0.007 0.003 -o "$T/s.npy"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/a.ply"; says "0 thin-feature nodes closed"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/b.ply" --no-thin
same "$T/a.ply" "$T/b.ply"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
