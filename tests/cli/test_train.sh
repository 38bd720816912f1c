#!/bin/sh
# End-to-end tests of `sdc train`: usage errors, missing files, determinism across thread
# counts, and a kill -9 at a random moment followed by --resume (and a --time-limit stop),
# which must give the same model bytes as an uninterrupted run. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

# the tiny dataset: 3 train grids, 1 val grid, one listed file missing
mkdir -p "$T/d/g"
for s in sphere torus box csg; do "$SDC" gen $s --res 16 -o "$T/d/g/$s.npy" || bad "gen $s"; done
printf 'id\tsplit\tgrid_16\n' > "$T/d/m.tsv"
printf 'sphere\ttrain\tg/sphere.npy\ntorus\ttrain\tg/torus.npy\nlost\ttrain\tg/lost.npy\n' >> "$T/d/m.tsv"
printf 'box\ttrain\tg/box.npy\ncsg\tval\tg/csg.npy\n' >> "$T/d/m.tsv"
cat > "$T/cfg.txt" <<EOF
# tiny run: 3 items per epoch
width = 8
resolutions = 16
epochs = 6
lr = 1e-3
checkpoint_steps = 3
checkpoint_seconds = 0
val_metric_shapes = 1
val_samples = 500
EOF
TR="$SDC train --data $T/d/m.tsv --config $T/cfg.txt"

# usage errors
expect 0 "$SDC" train --help
expect 2 "$SDC" train --out "$T/x"; says "no manifest"
expect 2 "$SDC" train --data "$T/d/m.tsv"; says "no run folder"
expect 2 $TR --out "$T/x" --bogus; says "unknown option"
expect 2 $TR --out "$T/x" --set nokey=3; says "unknown key"
expect 2 $TR --out "$T/x" --set width=0; says "width"
expect 2 $TR --out "$T/x" --threads 0; says "threads"
expect 1 "$SDC" train --data "$T/d/m.tsv" --out "$T/x" --resume; says "no checkpoint"
expect 1 "$SDC" train --data "$T/nope.tsv" --out "$T/x" --set resolutions=16; says "nope.tsv"
printf 'width = 8\nwidth = 9\n' > "$T/badcfg.txt"
expect 2 "$SDC" train --data "$T/d/m.tsv" --out "$T/x" --config "$T/badcfg.txt"; says "badcfg.txt:2"

# a straight run (threads 1): the reference; a missing file is a warning, not an error
expect 0 $TR --out "$T/a" --threads 1
says "lost.npy"; says "val epoch 6"
for f in config.txt checkpoint.sdct model.sdcnn log.csv val.csv loss.png; do
    [ -s "$T/a/$f" ] && ok || bad "run folder lacks $f"
done
[ "$(wc -l < "$T/a/log.csv")" -eq 19 ] && ok || bad "log.csv should have 18 rows"
[ "$(wc -l < "$T/a/val.csv")" -eq 7 ] && ok || bad "val.csv should have 6 rows"
head -c 8 "$T/a/loss.png" | od -An -c | grep -q "P   N   G" && ok || bad "loss.png is not a PNG"
# an existing run is not overwritten without --resume; --resume cannot change the run
expect 2 $TR --out "$T/a"; says "resume"
expect 2 "$SDC" train --data "$T/d/m.tsv" --out "$T/a" --resume --width 16; says "resume"
# the model works with sdc mesh when the mesher knows --model
if "$SDC" mesh --help 2>&1 | grep -q -- "--model"; then
    expect 0 "$SDC" mesh "$T/d/g/csg.npy" -o "$T/csg.obj" --method sdc --model "$T/a/model.sdcnn" --quiet
fi

# the same seed and config with 2 threads: the same model bytes (a shorter run)
expect 0 $TR --out "$T/t1" --threads 1 --set max_steps=4 --quiet
expect 0 $TR --out "$T/t2" --threads 2 --set max_steps=4 --quiet
same "$T/t1/model.sdcnn" "$T/t2/model.sdcnn"
expect 0 $TR --out "$T/t3" --threads 1 --set max_steps=4 --seed 2 --quiet
cmp -s "$T/t1/model.sdcnn" "$T/t3/model.sdcnn" && bad "another seed gave the same model" || ok

# kill -9 at a random moment after the first checkpoint (on a loaded machine the run may not
# have written one within a fixed delay, and there is nothing to resume before it), then resume
# (first with a time limit that stops it cleanly)
delay=$(awk 'BEGIN { srand(); printf "%.2f", rand() * 0.35 }')
$TR --out "$T/k" --threads 1 --quiet 2>"$T/k.err" &
pid=$!
n=0
while [ ! -f "$T/k/checkpoint.sdct" ] && [ "$n" -lt 600 ] && kill -0 "$pid" 2>/dev/null; do
    sleep 0.02; n=$((n + 1))
done
sleep "$delay"
kill -9 "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
expect 0 "$SDC" train --data "$T/d/m.tsv" --out "$T/k" --resume --threads 1 --time-limit 0.3
start=$(sed -n 's/.*starting at step \([0-9]*\).*/\1/p' "$T/err")
if [ -n "$start" ] && [ $((start % 3)) -eq 0 ]; then ok; else bad "resumed at step '$start' (killed after ${delay}s): not a checkpoint step"; fi
expect 0 "$SDC" train --data "$T/d/m.tsv" --out "$T/k" --resume --threads 2
same "$T/a/model.sdcnn" "$T/k/model.sdcnn"
# the log has every step exactly once, in order
awk -F, 'NR > 1 && $1 != NR - 1 { bad = 1 } END { exit bad || NR != 19 }' "$T/k/log.csv" && ok ||
    bad "log.csv after kill + resume is not steps 1..18 in order"
awk -F, 'NR > 1 && $1 != NR - 2 { bad = 1 } END { exit bad || NR != 7 }' "$T/k/val.csv" && ok ||
    bad "val.csv after kill + resume is not epochs 0..5 in order"
# a longer run continues from the finished one
expect 0 "$SDC" train --data "$T/d/m.tsv" --out "$T/k" --resume --epochs 7 --quiet
[ "$(wc -l < "$T/k/log.csv")" -eq 22 ] && ok || bad "resume with more epochs did not continue"

# a grid file rewritten since the checkpoint (another shape, the same size) is refused,
# naming it; with the original back the run continues
cp "$T/d/g/torus.npy" "$T/torus.keep"
"$SDC" gen box --res 16 -o "$T/d/g/torus.npy" || bad "gen box"
[ "$(wc -c < "$T/d/g/torus.npy")" -eq "$(wc -c < "$T/torus.keep")" ] && ok || bad "box and torus differ in size"
expect 1 "$SDC" train --data "$T/d/m.tsv" --out "$T/k" --resume --epochs 8 --quiet
says "torus.npy"; says "changed since the checkpoint"
cp "$T/torus.keep" "$T/d/g/torus.npy"
expect 0 "$SDC" train --data "$T/d/m.tsv" --out "$T/k" --resume --epochs 8 --quiet
[ "$(wc -l < "$T/k/log.csv")" -eq 25 ] && ok || bad "resume after restoring the grid did not continue"

# a checkpoint with a valid CRC but epoch -3 or step 2^64-1 is refused (python3 recomputes
# the CRC: u64 step at offset 16, epoch at 24, CRC-32 of everything before the last 4 bytes)
if [ -x /usr/bin/python3 ]; then
    for field in "24 -3 epoch" "16 -1 step"; do
        set -- $field
        cp "$T/k/checkpoint.sdct" "$T/ck.keep"
        /usr/bin/python3 - "$T/k/checkpoint.sdct" "$1" "$2" <<'PY' || bad "python3 crafting failed"
import struct, sys, zlib
p, off, v = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
b = bytearray(open(p, "rb").read())
b[off:off + 8] = struct.pack("<q", v)
b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])) & 0xffffffff)
open(p, "wb").write(b)
PY
        expect 1 "$SDC" train --data "$T/d/m.tsv" --out "$T/k" --resume --epochs 9 --quiet
        says "checkpoint field $3"; says "out of range"
        cp "$T/ck.keep" "$T/k/checkpoint.sdct"
    done
else
    echo "test_train: no /usr/bin/python3: crafted-checkpoint checks skipped"
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
