#!/bin/sh
# sdc mesh warns (on stderr, not an error, silent with --quiet) when a grid looks inside out
# (a positive-inside SDF, an occupancy grid at --level 0.5) or like an occupancy grid at level 0,
# with every method; an ordinary SDF gets no warning.
set -u
. "$(dirname "$0")/lib/harness.sh"

# grid MODE FILE: a sphere of radius 0.3 on 17^3 nodes over [-0.5,0.5]^3 as an SDFGen text
# .sdf: sdf (negative inside), pos (positive inside) or occ (1 inside, 0 outside)
grid() {
    awk -v mode="$1" 'BEGIN { n = 17; print n, n, n; print -0.5, -0.5, -0.5; print 1 / (n - 1)
        for (k = 0; k < n; k++) for (j = 0; j < n; j++) for (i = 0; i < n; i++) {
            x = -0.5 + i / (n - 1); y = -0.5 + j / (n - 1); z = -0.5 + k / (n - 1)
            d = sqrt(x * x + y * y + z * z) - 0.3
            print (mode == "pos" ? -d : mode == "occ" ? (d < 0 ? 1 : 0) : d) } }' >"$2"
}
# lacks WORD: the last expect's stderr does not mention WORD
lacks() { if grep -q -- "$1" "$T/err"; then bad "stderr has '$1'"; cat "$T/err" >&2; else ok; fi; }

grid sdf "$T/sdf.sdf"; grid pos "$T/pos.sdf"; grid occ "$T/occ.sdf"
for m in sdc ndc mc dc; do
    expect 0 "$SDC" mesh "$T/sdf.sdf" -o "$T/o.obj" --method $m; lacks "warning"
    expect 0 "$SDC" mesh "$T/pos.sdf" -o "$T/o.obj" --method $m
    says "warning: .*pos.sdf: the grid looks inside out"; says "100.0% of its boundary nodes"
    says "use --inside positive"; says "level 0.5"
    expect 0 "$SDC" mesh "$T/pos.sdf" -o "$T/o.obj" --method $m --quiet; lacks "warning"
    expect 0 "$SDC" mesh "$T/occ.sdf" -o "$T/o.obj" --method $m --level 0.5
    says "looks inside out"
    expect 0 "$SDC" mesh "$T/occ.sdf" -o "$T/o.obj" --method $m
    says "looks like an occupancy or density grid"; says "--inside positive --level 0.5"
    lacks "inside out"
    expect 0 "$SDC" mesh "$T/occ.sdf" -o "$T/o.obj" --method $m --quiet; lacks "occupancy"
done
# The warning's advice works: the negated occupancy grid at --level -0.5 meshes quietly, and
# --inside positive --level 0.5 gives the same mesh from the grid itself, for every method; a
# positive-inside SDF with --inside positive is the SDF's mesh.
awk 'NR <= 3 { print; next } { print -$1 }' "$T/occ.sdf" >"$T/neg.sdf"
for m in sdc ndc mc dc; do
    # (a 0/1 grid is no distance field: the learned methods are told so, and to use mc)
    expect 0 "$SDC" mesh "$T/neg.sdf" -o "$T/neg.obj" --level -0.5 --method $m
    lacks "inside out"; lacks "occupancy or density"; says "triangles"
    expect 0 "$SDC" mesh "$T/occ.sdf" -o "$T/occp.obj" --inside positive --level 0.5 --method $m
    lacks "inside out"; lacks "occupancy or density"; same "$T/neg.obj" "$T/occp.obj"
    case $m in
        sdc|ndc) says "steeper than a distance field"; says "use --method mc" ;;
        *) lacks "warning" ;;
    esac
    expect 0 "$SDC" mesh "$T/sdf.sdf" -o "$T/a.obj" --method $m
    expect 0 "$SDC" mesh "$T/pos.sdf" -o "$T/b.obj" --inside positive --method $m; lacks "warning"
    same "$T/a.obj" "$T/b.obj"
    expect 0 "$SDC" mesh "$T/sdf.sdf" -o "$T/c.obj" --inside negative --method $m
    same "$T/a.obj" "$T/c.obj"
done
# a field flatter than a distance (a decoder's clamped prediction) warns with the learned
# methods only, and not with --field density or --quiet
awk 'NR <= 3 { print; next } { print $1 / 4 }' "$T/sdf.sdf" >"$T/flat.sdf"
for m in sdc ndc; do
    expect 0 "$SDC" mesh "$T/flat.sdf" -o "$T/f.obj" --method $m
    says "change by 0.2"; says "flatter than a distance field"; says "use --field density"
    expect 0 "$SDC" mesh "$T/flat.sdf" -o "$T/f.obj" --method $m --field density; lacks "warning"
    expect 0 "$SDC" mesh "$T/flat.sdf" -o "$T/f.obj" --method $m --quiet; lacks "warning"
done
expect 0 "$SDC" mesh "$T/flat.sdf" -o "$T/f.obj" --method mc; lacks "warning"
# --field density: the distance estimate (v - level) / |grad v| first, every method; on an SDF
# it is the SDF itself near the surface, so DC's mesh barely moves
for m in sdc ndc mc dc; do
    expect 0 "$SDC" mesh "$T/occ.sdf" -o "$T/fd.obj" --inside positive --level 0.5 --field density --method $m
    says "triangles"; lacks "warning"
done
expect 0 "$SDC" mesh "$T/sdf.sdf" -o "$T/fd1.obj" --field density --threads 1
expect 0 "$SDC" mesh "$T/sdf.sdf" -o "$T/fd2.obj" --field density --threads 2
same "$T/fd1.obj" "$T/fd2.obj"
expect 2 "$SDC" mesh "$T/sdf.sdf" -o "$T/o.obj" --field occupancy; says "--field needs"
expect 2 "$SDC" mesh "$T/sdf.sdf" -o "$T/o.obj" --inside up; says "--inside needs"
expect 2 "$SDC" mesh "$T/sdf.sdf" -o "$T/o.obj" --inside; says "--inside needs"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
