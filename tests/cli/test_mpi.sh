#!/bin/sh
# Data-parallel `sdc train` over MPI (sdc-mpi, `make mpi`; docs/training.md): with 2 ranks the
# model has the bytes of one process with the same batch; a 2-rank run stopped by max_steps and
# resumed on 2 ranks, or on 1 (plain sdc), gives them too; a rank's error ends the job with a
# non-zero status. Skipped, with a message, where Open MPI or sdc-mpi is missing.
# Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"
MPI_SDC=${SDC_MPI:-$(dirname "$SDC")/sdc-mpi}
if ! command -v mpirun >/dev/null 2>&1 || [ ! -x "$MPI_SDC" ]; then
    echo "test_mpi: skipped (no mpirun or no $MPI_SDC: install openmpi-bin and libopenmpi-dev, then 'make mpi')"
    echo "0 passed, 0 failed"
    exit 0
fi
# root in a container, more ranks than cores on a small machine; Open MPI's own allocations
# are not ours to leak-check under the sanitize build
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl=self,vader
export ASAN_OPTIONS="${ASAN_OPTIONS:-}:detect_leaks=0"
MPIRUN="mpirun -np 2 --oversubscribe"
# a machine where Open MPI itself cannot start two processes (no shared memory, a sandbox)
# is not a failure of this code: say so and skip
if ! $MPIRUN true >"$T/probe" 2>&1; then
    echo "test_mpi: skipped (mpirun cannot start 2 processes here: $(head -c 300 "$T/probe" | tr '\n' ' '))"
    echo "0 passed, 0 failed"
    exit 0
fi

mkdir -p "$T/d/g"
for s in sphere torus box csg; do "$SDC" gen $s --res 16 -o "$T/d/g/$s.npy" >/dev/null || bad "gen $s"; done
printf 'id\tsplit\tgrid_16\nsphere\ttrain\tg/sphere.npy\ntorus\ttrain\tg/torus.npy\n' > "$T/d/m.tsv"
printf 'box\ttrain\tg/box.npy\ncsg\tval\tg/csg.npy\n' >> "$T/d/m.tsv"
cat > "$T/cfg.txt" <<CFG
width = 8
resolutions = 16
epochs = 4
lr = 1e-3
batch = 2
checkpoint_steps = 3
checkpoint_seconds = 0
val_metric_shapes = 1
val_samples = 500
CFG
TR="train --data $T/d/m.tsv --config $T/cfg.txt --threads 1 --quiet"

expect 0 "$SDC" $TR --out "$T/one"
expect 0 $MPIRUN "$MPI_SDC" $TR --out "$T/two"
same "$T/one/model.sdcnn" "$T/two/model.sdcnn"
same "$T/one/model.sdcnn" "$T/two/.rank-1/model.sdcnn"
# stopped at step 3 (max_steps), resumed on 2 ranks and on 1
expect 0 $MPIRUN "$MPI_SDC" $TR --out "$T/stop" --set max_steps=3
cp -r "$T/stop" "$T/stop1"
expect 0 $MPIRUN "$MPI_SDC" train --data "$T/d/m.tsv" --out "$T/stop" --resume --set max_steps=0 --threads 1 --quiet
same "$T/one/model.sdcnn" "$T/stop/model.sdcnn"
expect 0 "$SDC" train --data "$T/d/m.tsv" --out "$T/stop1" --resume --set max_steps=0 --threads 1 --quiet
same "$T/one/model.sdcnn" "$T/stop1/model.sdcnn"
# the log of the 2-rank run: rank 0's, one row per step (4 epochs x 2 steps)
if [ "$(tail -n +2 "$T/two/log.csv" | wc -l)" -eq 8 ]; then ok; else bad "log rows"; cat "$T/two/log.csv" >&2; fi
# an error on the ranks: a missing manifest
expect 1 $MPIRUN "$MPI_SDC" train --data "$T/nope.tsv" --out "$T/bad" --config "$T/cfg.txt" --quiet
says "nope.tsv"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
