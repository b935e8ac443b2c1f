#!/usr/bin/env bash
# Issue 25: experiment=robust_motion over several seeds and both fusions, each evaluated by
# evaluate.sh (forward under original and turbid at 1.0, and causally symmetric). Usage: run.sh RUNS
# SEED [SEED ...]; extra training overrides in $TRAIN_OVERRIDES, another preset in $EXPERIMENT
# (default robust_motion; FUSIONS, default "soft concat"). The released checkpoint is evaluated alike
# (RUNS/release_forward, RUNS/release_window). Then:
#   python experiments/robust_motion/criteria.py RUNS/*_forward
set -euo pipefail
runs=$1; shift
here=$(dirname "$0")
"$here/evaluate.sh" experiments/motion_from_images/uvio_motion.ckpt "$runs/release"
for seed in "$@"; do
  for fusion in ${FUSIONS:-soft concat}; do
    run=$runs/${EXPERIMENT:-robust_motion}_${fusion}_seed$seed
    # shellcheck disable=SC2086
    duvio-train experiment=${EXPERIMENT:-robust_motion} model.fusion=$fusion seed=$seed trainer.enable_progress_bar=false \
        hydra.run.dir=$run ${TRAIN_OVERRIDES:-}
    "$here/evaluate.sh" "$run/checkpoints/last.ckpt" "$run"
  done
done
