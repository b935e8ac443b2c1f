#!/usr/bin/env bash
# The released recipe (experiment=motion) over several seeds: train on h02/h04/h06 and the mixed
# randomised sequences h11-h34, evaluate on h01/h07 and the held-out randomised sequences h08 (lateral),
# h09 (backwards), h10 (hovering with turns). Usage: train_seeds.sh EPOCHS SEED [SEED ...]
# Extra Hydra overrides for training go in $TRAIN_OVERRIDES, for evaluation in $EVAL_OVERRIDES (e.g.
# time_symmetric=sequence); runs land in ${RUNS:-outputs/motion}.
set -euo pipefail
epochs=$1; shift
runs=${RUNS:-outputs/motion}
duvio-synth "sequences=[$(seq -s, 1 34)]" hydra.run.dir=$runs/synth
for seed in "$@"; do
  run=$runs/seed$seed
  # shellcheck disable=SC2086
  duvio-train experiment=motion seed=$seed trainer.max_epochs=$epochs trainer.enable_progress_bar=false \
      hydra.run.dir=$run ${TRAIN_OVERRIDES:-}
  # shellcheck disable=SC2086
  duvio-eval ckpt_path=$run/checkpoints/last.ckpt "data.test_sequences=[1,7,8,9,10]" "scenarios=[original,turbid]" \
      progress=false hydra.run.dir=${run}_eval ${EVAL_OVERRIDES:-}
done
