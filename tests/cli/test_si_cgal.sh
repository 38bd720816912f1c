#!/bin/sh
# Cross-check of the self-intersection count (sdc_si_count) against CGAL's
# Polygon_mesh_processing::self_intersections, with bench/si_cgal.cpp. Runs only where the CGAL
# headers (Debian libcgal-dev) and g++ are present; otherwise it reports nothing to check.
# Meshes: every shared test mesh, some of them perturbed, Dual Contouring meshes of the analytic
# shapes (clamped and not, which self-intersect), and random soups on an integer lattice
# (coplanar, collinear and touching configurations). Prints "N passed, N failed" (one per mesh).
set -u
BUILD=${SDC_BUILD:-build/release}
SDC=${SDC:-$BUILD/sdc}
if [ ! -d /usr/include/CGAL ] || ! command -v g++ >/dev/null 2>&1; then
    echo "test_si_cgal: CGAL headers or g++ missing; skipped"
    echo "0 passed, 0 failed"
    exit 0
fi
# The CGAL templates take a minute to compile: the object is cached and rebuilt only when the
# source changes; it is relinked against the current library every run.
OBJ=$BUILD/si_cgal.o
BIN=$BUILD/si_cgal
if [ ! -f "$OBJ" ] || [ bench/si_cgal.cpp -nt "$OBJ" ]; then
    g++ -O2 -std=c++17 -Iinclude -c bench/si_cgal.cpp -o "$OBJ" || { echo "0 passed, 1 failed"; exit 1; }
fi
SAN=""
case "$BUILD" in *sanitize*) SAN="-fsanitize=address,undefined" ;; esac
g++ -o "$BIN" "$OBJ" "$BUILD/libsdc.a" $SAN -fopenmp -lgmp -lmpfr || { echo "0 passed, 1 failed"; exit 1; }

T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
log=$T/log
: >"$log"
D=
for base in "${SDC_SHARED:-}" ../shared ../../shared; do
    [ -n "$base" ] && [ -d "$base/data/meshes" ] && { D=$base/data/meshes; break; }
done
if [ -n "$D" ]; then
    "$BIN" "$D"/*.off "$D"/*.obj "$D"/*.stl >>"$log" 2>&1
    "$BIN" --perturb 0.002 7 "$D/cgal-knot1.off" "$D/npm-bunny.obj" "$D/sh3d-smart-car.obj" \
        "$D/occt-screw.stl" >>"$log" 2>&1
fi
for shape in csg box torus sphere; do
    "$SDC" gen $shape --res 40 -o "$T/$shape.npy" >/dev/null 2>&1 || continue
    "$SDC" mesh "$T/$shape.npy" -o "$T/$shape-dc.off" --method dc --quiet >/dev/null 2>&1
    "$SDC" mesh "$T/$shape.npy" -o "$T/$shape-dcclamp.off" --method dc --clamp --quiet >/dev/null 2>&1
    "$SDC" mesh "$T/$shape.npy" -o "$T/$shape-mc.off" --method mc --quiet >/dev/null 2>&1
done
"$BIN" "$T"/*-dc*.off "$T"/*-mc.off >>"$log" 2>&1
"$BIN" --perturb 0.004 3 "$T/csg-dc.off" "$T/torus-dcclamp.off" >>"$log" 2>&1
for s in 1 2 3 4 5 6; do "$BIN" --lattice 6 $s >>"$log" 2>&1; done
for s in 1 2; do "$BIN" --lattice 10 $s >>"$log" 2>&1; done
cat "$log"
pass=$(grep -c "AGREE$" "$log")
fail=$(grep -c -E "DISAGREE|cannot read|failed" "$log")
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
