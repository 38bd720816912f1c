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

# svr train: a decoder fitted to the two shapes, the encoder trained through it; a run stopped
# at step 30 and resumed to 60 gives the bytes of an uninterrupted 60-step run
expect 0 "$SDC" din sample "$T/ball.obj" -o "$T/ball.sdcs" --count 2000
expect 0 "$SDC" din sample "$T/part-7.off" -o "$T/part-7.sdcs" --count 2000
expect 0 "$SDC" din train "$T/ball.sdcs" "$T/part-7.sdcs" -o "$T/dec.sdcdin" --epochs 60 \
    --latent 8 --width 32 --depth 3 --skip 1 --shapes-per-batch 2 --points 512 --lr-net 3e-3 \
    --lr-code 3e-3 --quiet
expect 0 "$SDC" svr views "$T/ball.obj" "$T/part-7.off" -o "$T/v32.sdcv" --views 2 --size 32
TR="--batch 3 --points 256 --lr 3e-3 --width 4 --stages 2 --blocks 1 --clamp 0.05"
expect 0 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" "$T/part-7.sdcs" \
    -o "$T/full.sdcenc" --steps 60 $TR --log "$T/full.csv" --threads 1
says "step 60/60"
[ -s "$T/full.sdcenc" ] && [ -s "$T/full.sdcenc.ckpt" ] && ok || bad "no encoder or checkpoint"
[ "$(wc -l < "$T/full.csv")" -eq 7 ] && ok || bad "the log has not 1 + 6 rows"
[ -s "$T/full.png" ] && ok || bad "no loss plot beside the log"
expect 0 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" "$T/part-7.sdcs" \
    -o "$T/part.sdcenc" --steps 30 $TR --threads 2
expect 0 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" "$T/part-7.sdcs" \
    -o "$T/part.sdcenc" --steps 60 $TR --resume --threads 1
same "$T/full.sdcenc" "$T/part.sdcenc"
# another run's options are refused on resume; missing samples; usage errors
expect 1 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" "$T/part-7.sdcs" \
    -o "$T/part.sdcenc" --steps 90 --batch 2 --points 256 --lr 3e-3 --width 4 --stages 2 \
    --blocks 1 --clamp 0.05 --resume
says "another run"
expect 1 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" -o "$T/x.sdcenc" $TR
says "part-7"
expect 2 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" -o "$T/x.sdcenc"; says "needed"
expect 2 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" -o "$T/x.pt"; says ".sdcenc"
expect 2 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" -o "$T/x.sdcenc" --width 3
expect 2 "$SDC" svr train "$T/v32.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" -o "$T/x.sdcenc" --lr 0
expect 1 "$SDC" svr train "$T/v.sdcv" "$T/dec.sdcdin" "$T/ball.sdcs" "$T/part-7.sdcs" \
    -o "$T/x.sdcenc" --stages 4; says "too small"
[ -e "$T/x.sdcenc" ] && bad "a failed run left an encoder" || ok

# svr predict: a view's shape as a grid and as a mesh; the same grid for 1 and 2 threads
expect 0 "$SDC" svr predict "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" --view 1 -o "$T/p1.npy" --res 16 --threads 1
expect 0 "$SDC" svr predict "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" --view 1 -o "$T/p2.npy" --res 16 --threads 2
same "$T/p1.npy" "$T/p2.npy"
expect 0 "$SDC" info "$T/p1.npy"; prints "17 x 17 x 17"
expect 0 "$SDC" svr predict "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" --view 0 -o "$T/p.obj" --res 16
[ -s "$T/p.obj" ] && ok || bad "no predicted mesh"
expect 2 "$SDC" svr predict "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" --view 9 -o "$T/q.obj" --res 16; says "has 4 views"
expect 2 "$SDC" svr predict "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" -o "$T/q.obj" --res 16; says "needed"
expect 2 "$SDC" svr predict "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" --view 0 -o "$T/q.txt" --res 16
expect 1 "$SDC" svr predict "$T/v32.sdcv" "$T/dec.sdcdin" "$T/dec.sdcdin" --view 0 -o "$T/q.obj" --res 16; says "encoder"
[ -e "$T/q.obj" ] && bad "a failed predict left an output" || ok

# svr predict IMAGE.png: a picture of one's own (here a rendering), greyscale, fitted to the
# views' size; damaged files and --view refused (skipped where sdc was built without libpng)
expect 0 "$SDC" render "$T/ball.obj" -o "$T/ball.png" --size 96x80
expect 0 "$SDC" svr predict "$T/ball.png" "$T/full.sdcenc" "$T/dec.sdcdin" -o "$T/pic.npy" --res 16 --size 32
if grep -q "without libpng" "$T/err"; then
    echo "test_svr: sdc built without libpng: picture input not tested" >&2
else
    ok
    expect 0 "$SDC" info "$T/pic.npy"; prints "17 x 17 x 17"
    expect 0 "$SDC" svr predict "$T/ball.png" "$T/full.sdcenc" "$T/dec.sdcdin" -o "$T/pic.obj" --res 16 --size 32
    [ -e "$T/pic.obj" ] && ok || bad "no mesh from a picture"
    printf '\211PNG\r\n\032\nnot really' > "$T/bad.png"
    expect 1 "$SDC" svr predict "$T/bad.png" "$T/full.sdcenc" "$T/dec.sdcdin" -o "$T/bad.obj" --res 16; says "PNG"
    [ -e "$T/bad.obj" ] && bad "a damaged picture left an output" || ok
    expect 2 "$SDC" svr predict "$T/ball.png" "$T/full.sdcenc" "$T/dec.sdcdin" -o "$T/x.obj" --res 16 --view 0; says "picture"
    expect 1 "$SDC" svr predict "$T/nothere.png" "$T/full.sdcenc" "$T/dec.sdcdin" -o "$T/x.obj" --res 16; says "nothere.png"
fi

# svr finetune (stage 3): encoder, decoder and SDC network trained together; 4 steps, or 2
# then resumed to 4, give the same three files; the fine-tuned model meshes a prediction
FT="--batch 2 --points 256 --reg-views 1 --res 16 --lr 1e-3 --clamp 0.05"
expect 0 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" "$T/ball.sdcs" \
    "$T/part-7.sdcs" -o "$T/j" --steps 4 $FT --log "$T/j.csv" --threads 1
says "step 4/4"
for x in sdcenc sdcdin sdcnn ckpt; do [ -s "$T/j.$x" ] && ok || bad "no j.$x"; done
head -1 "$T/j.csv" | grep -q "step,l_sdf,l_sdr,l_d,total" && ok || bad "the log's header"
[ -s "$T/j.png" ] && ok || bad "no loss plot beside the log"
cmp -s "$T/j.sdcdin" "$T/dec.sdcdin" && bad "the decoder did not move" || ok
expect 0 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" "$T/ball.sdcs" \
    "$T/part-7.sdcs" -o "$T/k" --steps 2 $FT --threads 2
expect 0 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" "$T/ball.sdcs" \
    "$T/part-7.sdcs" -o "$T/k" --steps 4 $FT --resume --threads 1
for x in sdcenc sdcdin sdcnn; do same "$T/j.$x" "$T/k.$x"; done
expect 0 "$SDC" svr predict "$T/v32.sdcv" "$T/j.sdcenc" "$T/j.sdcdin" --view 0 -o "$T/jp.obj" \
    --res 16 --model "$T/j.sdcnn"
[ -s "$T/jp.obj" ] && ok || bad "no mesh from the fine-tuned networks"
expect 2 "$SDC" svr predict "$T/v32.sdcv" "$T/j.sdcenc" "$T/j.sdcdin" --view 0 -o "$T/jp.npy" \
    --res 16 --model "$T/j.sdcnn"; says "mesh output"
expect 1 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" "$T/ball.sdcs" \
    "$T/part-7.sdcs" -o "$T/k" --steps 6 --batch 3 --points 256 --res 16 --resume
says "another run"
expect 1 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" "$T/ball.sdcs" \
    "$T/part-7.sdcs" -o "$T/m" --steps 2 $FT --mesher "$T/dec.sdcdin"; says "dec.sdcdin"
[ -e "$T/m.sdcnn" ] && bad "a failed finetune left an output" || ok
expect 2 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" -o "$T/m"; says "needed"
expect 2 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" "$T/ball.sdcs" \
    -o "$T/m" --batch 2 --reg-views 3; says "reg-views"
expect 2 "$SDC" svr finetune "$T/v32.sdcv" "$T/full.sdcenc" "$T/dec.sdcdin" "$T/ball.sdcs" \
    -o "$T/m" --res 2; says "res"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
