#!/bin/sh
# Equal-budget recipe ablation (issue 10): 4,000 steps each, width 32, 1 thread, same data/seed.
set -u
cd "$(dirname "$0")/../.."; mkdir -p runs
S=${SDC:-runs/bin/sdc}
D=data/dataset/manifest.tsv
C=models/train/sdc-default.conf
R=models/train/sdc-residual.conf
run() { name=$1; shift; [ -f runs/abl-$name/model.sdcnn ] && return 0
  $S train --data $D --out runs/abl-$name "$@" --threads 1 --quiet > runs/abl-$name.log 2>&1 ||
  $S train --data $D --out runs/abl-$name "$@" --threads 1 --quiet --resume >> runs/abl-$name.log 2>&1; }
# A: the old recipe (sigmoid head, fixed 1/3-cell noise, lr halved every 4 epochs)
run A --config $C --width 32 --set max_steps=4000
# B: the new noise and schedule, the old head
run B --config $R --width 32 --set max_steps=4000 --set residual=0 --set head_scale=10
# C: the new recipe (residual head)
run C --config $R --width 32 --set max_steps=4000
# The normal weight (issue 10 item 2, and the paper's "without NC" ablation) and the width, on
# A's recipe: alpha_1 = 0 (H), 0.1 (E), 1 (F) in cell units (A: 0.01), and width 64 (G).
run H --config $C --width 32 --set max_steps=4000 --set alpha_normal=0
run E --config $C --width 32 --set max_steps=4000 --set alpha_normal=0.1
run F --config $C --width 32 --set max_steps=4000 --set alpha_normal=1
run G --config $C --width 64 --set max_steps=4000
