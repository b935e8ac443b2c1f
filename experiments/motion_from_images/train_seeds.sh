#!/usr/bin/env bash
# The motion-diverse quickstart over several seeds: train on h02/h04/h06 and the mixed randomised
# sequences h11-h22, evaluate on h01/h07 and the held-out randomised sequences h08 (lateral),
# h09 (backwards), h10 (hovering with turns). Usage: train_seeds.sh EPOCHS SEED [SEED ...]
set -euo pipefail
epochs=$1; shift
duvio-synth "sequences=[1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,22]" hydra.run.dir=outputs/motion/synth
for seed in "$@"; do
  run=outputs/motion/seed$seed
  duvio-train experiment=quickstart seed=$seed "data.train_sequences=[2,4,6,11,12,13,14,15,16,17,18,19,20,21,22]" \
      trainer.max_epochs=$epochs trainer.enable_progress_bar=false hydra.run.dir=$run
  duvio-eval ckpt_path=$run/checkpoints/last.ckpt "data.test_sequences=[1,7,8,9,10]" "scenarios=[original,turbid]" \
      progress=false hydra.run.dir=${run}_eval
done
