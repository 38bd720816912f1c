#!/bin/sh
# End-to-end tests of 'sdc eval': usage errors, bad and empty meshes, one pair (text, JSON,
# CSV), determinism across thread counts, vertex offsets, batch mode over folders and a
# manifest with bad entries reported and skipped. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

box 0.3 "$T/a.off"
box 0.31 "$T/b.off"
printf 'OFF\n0 0 0\n' >"$T/empty.off"
printf 'this is not a mesh\n' >"$T/garbage.obj"
FAST="--samples 5000 --iou-res 16 --lsdp-res 16 --quiet"

expect 0 "$SDC" eval --help; prints "usage: sdc eval"
expect 2 "$SDC" eval; says "no meshes"
expect 2 "$SDC" eval "$T/a.off"; says "no ground-truth"
expect 2 "$SDC" eval "$T/a.off" "$T/b.off" --frob; says "unknown option"
expect 2 "$SDC" eval "$T/a.off" "$T/b.off" --samples 0; says "samples"
expect 2 "$SDC" eval "$T/a.off" "$T/b.off" --normalize xx; says "normalize"
expect 2 "$SDC" eval --pred-dir "$T"; says "gt-dir"
expect 2 "$SDC" eval --manifest x --pred-dir "$T" --gt-dir "$T"; says "exclude"
expect 1 "$SDC" eval "$T/empty.off" "$T/a.off" $FAST; says "empty"
expect 1 "$SDC" eval "$T/a.off" "$T/garbage.obj" $FAST; says "garbage.obj"
expect 1 "$SDC" eval "$T/a.off" "$T/missing.off" $FAST; says "missing.off"

# One pair: a box against itself, then against a slightly larger box.
expect 0 "$SDC" eval "$T/a.off" "$T/a.off" $FAST --json
prints '"iou": 100'; prints '"si": 0'; prints '"lsd_p": 0'; prints '"watertight": 1'
if grep -q -E '"p2s": (0|[0-9.]+e-1[0-9])[,}]' "$T/out"; then ok; else bad "p2s of a mesh against itself"; fi
expect 0 "$SDC" eval "$T/b.off" "$T/a.off" $FAST --threads 1 --json
sed 's/"seconds": [^,}]*//' "$T/out" >"$T/j1"
expect 0 "$SDC" eval "$T/b.off" "$T/a.off" $FAST --threads 2 --json
sed 's/"seconds": [^,}]*//' "$T/out" >"$T/j2"
if cmp -s "$T/j1" "$T/j2"; then ok; else bad "JSON differs between 1 and 2 threads"; fi
# The boxes are 0.01 apart: LSD-A = 10 (x 1e-3).
if grep -q '"lsd_a": 10[,.]' "$T/j1" || grep -q '"lsd_a": 9\.99' "$T/j1"; then ok; else bad "lsd_a of the boxes"; cat "$T/j1" >&2; fi
expect 0 "$SDC" eval "$T/b.off" "$T/a.off" $FAST --csv "$T/one.csv"
prints "lsd_a"
if [ "$(wc -l <"$T/one.csv")" -eq 2 ] && head -1 "$T/one.csv" | grep -q '^name,pred,gt,status,error,cd,'; then ok; else bad "single-pair CSV"; fi

# Vertex offsets: every vertex of b (the corners of the 0.31 box) is 0.01 sqrt(3) outside a,
# at a's corners, on its 12 sharp edges; the other way round a's corners are 0.01 inside b's
# faces, within r (the LSD-P cell, no --voff-res) of b's edges.
expect 2 "$SDC" eval "$T/b.off" "$T/a.off" --voff-res 64; says "vertex-offsets"
expect 2 "$SDC" eval "$T/b.off" "$T/a.off" --vertex-offsets --voff-curved 90; says "below 90"
expect 0 "$SDC" eval "$T/b.off" "$T/a.off" $FAST --vertex-offsets --voff-res 64 --json
prints '"voff_sharp_edges": 12'; prints '"voff_sharp_n": 8'; prints '"voff_flat_n": 0'
prints '"voff_sharp_bias": 17.320'; prints '"voff_sharp_std": 0[,}]'; prints '"voff_sharp_bias_cells": 1.1085'
prints '"voff_radius": 15.625'
expect 0 "$SDC" eval "$T/a.off" "$T/b.off" $FAST --vertex-offsets --threads 1 --json
sed 's/"seconds": [^,}]*//' "$T/out" >"$T/v1"
prints '"voff_all_bias": -9.9999'; prints '"voff_all_bias_cells": null'
expect 0 "$SDC" eval "$T/a.off" "$T/b.off" $FAST --vertex-offsets --threads 2 --json
sed 's/"seconds": [^,}]*//' "$T/out" >"$T/v2"
same "$T/v1" "$T/v2"
expect 0 "$SDC" eval "$T/a.off" "$T/b.off" $FAST --vertex-offsets --voff-cell 0.01
prints "vertex offsets"; prints "sharp GT edges"; prints "bias cells"
# --normalize diag scales both meshes by 1 / a's diagonal (0.6 sqrt(3)): the offset becomes
# 1/60, the cell scales with it and the offset in cells stays.
expect 0 "$SDC" eval "$T/b.off" "$T/a.off" $FAST --vertex-offsets --voff-res 64 --normalize diag --json
prints '"voff_sharp_bias_cells": 1.1085'; prints '"voff_sharp_bias": 16.666'

# Batch over folders: a (ok), b (ok), bad (garbage prediction), lonely (no GT).
mkdir -p "$T/pred" "$T/gt"
# (gt/a.ply.off has the stem "a.ply": only the last extension is dropped, so it does not match)
cp "$T/a.off" "$T/pred/a.off"; cp "$T/b.off" "$T/gt/a.ply.off"
cp "$T/b.off" "$T/pred/b.off"; cp "$T/a.off" "$T/gt/b.off"
cp "$T/a.off" "$T/gt/a.off"
cp "$T/garbage.obj" "$T/pred/bad.obj"; cp "$T/a.off" "$T/gt/bad.off"
cp "$T/a.off" "$T/pred/lonely.off"
echo "readme" >"$T/pred/README.txt"
expect 0 "$SDC" eval --pred-dir "$T/pred" --gt-dir "$T/gt" --csv "$T/batch.csv" $FAST
prints "4 pairs: 2 evaluated, 2 failed"; prints "lonely: no ground-truth"; says "bad: skipped"
if [ "$(wc -l <"$T/batch.csv")" -eq 5 ] && grep -q '^bad,.*,failed,' "$T/batch.csv" && grep -q '^a,.*,ok,' "$T/batch.csv"; then ok; else bad "batch CSV"; cat "$T/batch.csv" >&2; fi
expect 0 "$SDC" eval --pred-dir "$T/pred" --gt-dir "$T/gt" --json $FAST
prints '"ok": 2, "failed": 2'
expect 0 "$SDC" eval --pred-dir "$T/pred" --gt-dir "$T/gt" --csv "$T/voff.csv" --vertex-offsets $FAST
prints "voff_sharp_bias"
if head -1 "$T/voff.csv" | grep -q ',voff_flat_n,voff_flat_bias,voff_flat_std,' &&
   grep -q '^b,.*,ok,' "$T/voff.csv" && ! head -1 "$T/batch.csv" | grep -q voff_; then ok; else bad "batch CSV with vertex offsets"; head -2 "$T/voff.csv" >&2; fi

# Manifest: paths relative to its folder, comments, a line without a TAB.
printf '# pred\tgt\npred/a.off\tgt/a.off\npred/b.off\tgt/b.off\nno-tab-here\n\n' >"$T/list.tsv"
expect 0 "$SDC" eval --manifest "$T/list.tsv" $FAST
prints "3 pairs: 2 evaluated, 1 failed"; prints "TAB"
expect 1 "$SDC" eval --manifest "$T/nope.tsv" $FAST
printf '# nothing\n' >"$T/none.tsv"
expect 1 "$SDC" eval --manifest "$T/none.tsv" $FAST; says "no pairs"

# Shards: 3 parts of the manifest's 3 pairs, merged, give the whole batch's rows (the seconds
# column aside); bad --shard, a merge of files with other columns, a missing part.
expect 0 "$SDC" eval --manifest "$T/list.tsv" $FAST --csv "$T/whole.csv"
for i in 0 1 2; do expect 0 "$SDC" eval --manifest "$T/list.tsv" $FAST --shard $i/3 --csv "$T/part$i.csv"; done
expect 0 "$SDC" eval --merge "$T/part0.csv" "$T/part1.csv" "$T/part2.csv" --csv "$T/merged.csv"
prints "3 rows from 3 parts (1 failed)"
strip() { awk -F, -v OFS=, '{ $NF = ""; print }' "$1"; }
if [ "$(strip "$T/whole.csv")" = "$(strip "$T/merged.csv")" ]; then ok; else bad "merged shards differ from the whole batch"; fi
expect 2 "$SDC" eval --manifest "$T/list.tsv" $FAST --shard 3/3; says "0 <= I < N"
expect 2 "$SDC" eval --manifest "$T/list.tsv" $FAST --shard x; says "I/N"
expect 1 "$SDC" eval --merge "$T/part0.csv" "$T/voff.csv" --csv "$T/m2.csv"; says "columns differ"
expect 1 "$SDC" eval --merge "$T/part0.csv" "$T/missing.csv" --csv "$T/m2.csv"; says "missing.csv"
expect 2 "$SDC" eval --merge "$T/part0.csv"; says "--csv OUT"
if [ ! -e "$T/m2.csv" ]; then ok; else bad "a failed merge wrote its output"; fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
