#!/bin/sh
# End-to-end tests of 'sdc din' (the latent-conditioned SDF network, sdc/din.h): usage errors,
# bad inputs, sample files identical across thread counts, a short training run whose
# checkpoint resumes to the uninterrupted model's bytes, inference and grids ready for
# 'sdc mesh'. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

box 0.3 "$T/box.off"
box 0.2 "$T/small.off"
printf 'OFF\n0 0 0\n' >"$T/empty.off"
NET="--latent 4 --width 16 --depth 3 --skip 2 --shapes-per-batch 2 --points 200"

# ---- usage ------------------------------------------------------------------------------------
expect 0 "$SDC" din --help; prints "usage: sdc din sample"
expect 2 "$SDC" din; says "usage"
expect 2 "$SDC" din frob; says "unknown step"
expect 2 "$SDC" din sample "$T/box.off"; says "-o OUT"
expect 2 "$SDC" din sample "$T/box.off" -o "$T/a.sdcs" --count 0; says "--count"
expect 2 "$SDC" din train -o "$T/m.sdcdin"; says "no sample files"
expect 2 "$SDC" din train "$T/a.sdcs" -o "$T/m.sdcdin" --depth 1; says "--depth"
expect 2 "$SDC" din train "$T/a.sdcs" -o "$T/m.sdcdin" --frob; says "unknown option"
printf 'x' >"$T/one.sdcs"
expect 2 "$SDC" din train "$T/one.sdcs" -o "$T/m.sdcdin" --depth 2 --skip 3; says "architecture"
expect 2 "$SDC" din infer "$T/m.sdcdin" -o "$T/g.npy" --res 8; says "required"
expect 2 "$SDC" din grid "$T/m.sdcdin" -o "$T/g.npy" --res 8; says "required"
# ---- bad inputs (nothing written) ----------------------------------------------------------------
expect 1 "$SDC" din sample "$T/missing.off" -o "$T/a.sdcs"; says "missing.off"
expect 1 "$SDC" din sample "$T/empty.off" -o "$T/a.sdcs"; says "empty.off"
printf 'garbage' >"$T/bad.sdcs"
expect 1 "$SDC" din train "$T/bad.sdcs" -o "$T/m.sdcdin" $NET --epochs 1; says "bad.sdcs"
if [ ! -e "$T/a.sdcs" ] && [ ! -e "$T/m.sdcdin" ]; then ok; else bad "a failed step wrote output"; fi

# ---- samples, training, resume, inference -------------------------------------------------------
expect 0 "$SDC" din sample "$T/box.off" -o "$T/a.sdcs" --count 3000 --threads 1; prints "3000 samples"
expect 0 "$SDC" din sample "$T/box.off" -o "$T/a2.sdcs" --count 3000 --threads 2
same "$T/a.sdcs" "$T/a2.sdcs"
expect 0 "$SDC" din sample "$T/small.off" -o "$T/b.sdcs" --count 3000 --seed 2
expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/m.sdcdin" $NET --epochs 6 --csdf --threads 1 --quiet
expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/m3.sdcdin" $NET --epochs 6 --stop-at 3 --csdf --checkpoint "$T/ck" --threads 2 --quiet
expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/m6.sdcdin" $NET --epochs 6 --csdf --resume "$T/ck" --threads 2
prints "epochs 4..6"
same "$T/m.sdcdin" "$T/m6.sdcdin"
expect 1 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/mx.sdcdin" $NET --epochs 6 --seed 5 --resume "$T/ck"; says "seed"
expect 1 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/mx.sdcdin" $NET --epochs 7 --csdf --resume "$T/ck"; says "other training options"
# ---- regularisers: a plain checkpoint at epoch 3 branches into each, equal to the full run ----
expect 1 "$SDC" din train "$T/a.sdcs" -o "$T/m.sdcdin" --reg frob.sdcnn; says "frob.sdcnn"
expect 2 "$SDC" din train "$T/a.sdcs" -o "$T/m.sdcdin" --reg-res 2; says "--reg-res"
for R in eikonal sdc ndc; do
  expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/r-$R.sdcdin" $NET --epochs 6 --csdf --reg $R --reg-from 3 --reg-res 12 --reg-shapes 2 --reg-weight 0.5 --log "$T/r-$R.csv" --threads 1 --quiet
  expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/rb-$R.sdcdin" $NET --epochs 6 --csdf --reg $R --reg-from 3 --reg-res 12 --reg-shapes 2 --reg-weight 0.5 --resume "$T/ck" --log "$T/rb-$R.csv" --threads 2 --quiet
  same "$T/r-$R.sdcdin" "$T/rb-$R.sdcdin"
done
for S in surface near; do
  expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/r-$S.sdcdin" $NET --epochs 6 --csdf --reg sdc --reg-sampling $S --reg-points 300 --reg-from 3 --reg-res 12 --reg-shapes 2 --threads 1 --quiet
  expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/rb-$S.sdcdin" $NET --epochs 6 --csdf --reg sdc --reg-sampling $S --reg-points 300 --reg-from 3 --reg-res 12 --reg-shapes 2 --resume "$T/ck" --threads 2 --quiet
  same "$T/r-$S.sdcdin" "$T/rb-$S.sdcdin"
done
expect 2 "$SDC" din train "$T/a.sdcs" -o "$T/m.sdcdin" --reg sdc --reg-sampling edges; says "grid, surface or near"
# the log: a header and one row per epoch; the regulariser's column is 0 before epoch 4
if [ "$(wc -l <"$T/r-sdc.csv")" -eq 7 ] && [ "$(sed -n 2p "$T/r-sdc.csv" | cut -d, -f5)" = 0 ] &&
   [ "$(sed -n 5p "$T/r-eikonal.csv" | cut -d, -f5)" != 0 ]; then ok; else bad "din train --log"; cat "$T/r-sdc.csv"; fi
cmp -s "$T/r-sdc.sdcdin" "$T/r-ndc.sdcdin" && bad "SDC and NDC regularisers gave the same model" || ok
# --plot: a PNG after every epoch, on a resumed run from the log's earlier rows too
expect 0 "$SDC" din train "$T/a.sdcs" "$T/b.sdcs" -o "$T/p.sdcdin" $NET --epochs 6 --csdf --reg sdc --reg-from 3 --reg-res 12 --resume "$T/ck" --log "$T/r-sdc.csv" --plot "$T/loss.png" --threads 1 --quiet
if [ "$(head -c 4 "$T/loss.png" | od -An -c | tr -d ' ')" = "211PNG" ]; then ok; else bad "din train --plot"; fi
expect 0 "$SDC" din grid "$T/m.sdcdin" --shape 1 -o "$T/g1.npy" --res 12
expect 2 "$SDC" din grid "$T/m.sdcdin" --shape 2 -o "$T/g2.npy" --res 12; says "2 shapes"
expect 0 "$SDC" din infer "$T/m.sdcdin" "$T/b.sdcs" -o "$T/gi.npy" --res 12 --iters 20 --threads 1
expect 0 "$SDC" din infer "$T/m.sdcdin" "$T/b.sdcs" -o "$T/gi2.npy" --res 12 --iters 20 --threads 2
expect 2 "$SDC" din infer "$T/m.sdcdin" "$T/b.sdcs" -o "$T/gi3.npy" --res 12 --points 0; says "--points"
same "$T/gi.npy" "$T/gi2.npy"
expect 0 "$SDC" info "$T/gi.npy"; prints "13"
# reconstruct: the same code and grid, meshed as sdc mesh does (same bytes on 1 and 2 threads)
expect 0 "$SDC" din reconstruct "$T/m.sdcdin" "$T/b.sdcs" -o "$T/rec1.ply" --res 12 --iters 20 --threads 1; prints "triangles"
expect 0 "$SDC" din reconstruct "$T/m.sdcdin" "$T/b.sdcs" -o "$T/rec2.ply" --res 12 --iters 20 --threads 2
same "$T/rec1.ply" "$T/rec2.ply"
"$SDC" mesh "$T/gi.npy" -o "$T/rec3.ply" --threads 1 -q
same "$T/rec1.ply" "$T/rec3.ply"
expect 2 "$SDC" din reconstruct "$T/m.sdcdin" "$T/b.sdcs" -o "$T/rec.npy" --res 12; says "mesh file"
expect 1 "$SDC" din grid "$T/bad.sdcs" --shape 0 -o "$T/g3.npy" --res 12; says "bad.sdcs"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
