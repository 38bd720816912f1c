#!/bin/sh
# Runs every benchmark behind docs/RESULTS.md, in order, on the same machine in one session.
# Usage: bench/run_all.sh [OUTDIR]   (default out/bench; each benchmark's output goes to a log)
# Needs: make bench; /usr/bin/python3 with numpy, skimage, vtk (python3-skimage, python3-vtk9)
# for the MC side-by-side and python3-torch for the network side-by-side (tools/setup does not
# install these: apt-get install python3-skimage python3-vtk9 python3-torch).
set -eu
cd "$(dirname "$0")/.."
out=${1:-out/bench}
mkdir -p "$out"
B=build/release
make -s -j2 bench >/dev/null
log() { echo "== $*" >&2; }
{ uptime; nproc; grep -m1 "model name" /proc/cpuinfo; } > "$out/machine.txt"

log "Marching Cubes vs vtkFlyingEdges3D and skimage (single thread)"
/usr/bin/python3 bench/compare_mc.py --runs 7 --sizes 64,128,256 --threads 1 > "$out/mc.txt" 2>&1
log "Dual Contouring"
$B/bench/bench_dc --runs 7 --sizes 64,128,256 --threads 1,2 > "$out/dc.txt" 2>&1
log "mesh to SDF"
(cd bench && ../$B/bench/bench_sdf --runs 5 --threads 1) > "$out/sdf.txt" 2>&1
log "sparse CNN vs PyTorch on a real mesh's SDF"
mkdir -p "$out/grids"
for n in 128 256; do
    [ -f "$out/grids/example001-$n.npy" ] ||
        $B/sdc sdf ../shared/data/meshes/openscad-example001.stl --res $n -o "$out/grids/example001-$n.npy"
done
for t in 1 2; do
    $B/bench/bench_nn --sizes 64 --grid examples/example001-64.npy --reps 5 --threads $t --no-train > "$out/nn64-t$t.txt" 2>&1
done
$B/bench/bench_nn --sizes 64 --grid examples/example001-64.npy --reps 5 --threads 2 --no-torch > "$out/nn64-train.txt" 2>&1
for n in 128 256; do
    $B/bench/bench_nn --sizes $n --grid "$out/grids/example001-$n.npy" --reps 3 --threads 2 --no-torch --no-train > "$out/nn$n.txt" 2>&1
done
log "metrics"
$B/bench/bench_metrics 1 5 > "$out/metrics.txt" 2>&1
log "mesh I/O"
$B/bench/bench_mesh_io > "$out/mesh_io.txt" 2>&1
log "done: $out"
