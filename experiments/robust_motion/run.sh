#!/usr/bin/env bash
# Issue 25: experiment=robust_motion over several seeds and both fusions, evaluated forward (as
# duvio-stream runs it) and causally time-symmetric (each window also backwards, one window's latency),
# under original and turbid at severity 1.0, on the surveys h01/h07, h08-h10 and the held-out smooth
# families h90-h94. Usage: run.sh RUNS SEED [SEED ...]; extra training overrides in $TRAIN_OVERRIDES.
# The released checkpoint is evaluated alike (RUNS/release_forward, RUNS/release_window). Then:
#   python experiments/robust_motion/criteria.py RUNS/*_forward
set -euo pipefail
runs=$1; shift
evaluate() {  # CKPT OUT OVERRIDES...: the test sequences of the recipe
  local ckpt=$1 out=$2; shift 2
  duvio-eval ckpt_path="$ckpt" "data.test_sequences=[1,7,8,9,10,90,91,92,93,94]" progress=false hydra.run.dir="$out" "$@"
}
evaluate experiments/motion_from_images/uvio_motion.ckpt $runs/release_forward time_symmetric=off "scenarios=[original,turbid]" severity=1.0
evaluate experiments/motion_from_images/uvio_motion.ckpt $runs/release_window time_symmetric=window "scenarios=[original]"
for seed in "$@"; do
  for fusion in soft concat; do
    run=$runs/${fusion}_seed$seed
    # shellcheck disable=SC2086
    duvio-train experiment=robust_motion model.fusion=$fusion seed=$seed trainer.enable_progress_bar=false \
        hydra.run.dir=$run ${TRAIN_OVERRIDES:-}
    evaluate $run/checkpoints/last.ckpt ${run}_forward time_symmetric=off "scenarios=[original,turbid]" severity=1.0
    evaluate $run/checkpoints/last.ckpt ${run}_window time_symmetric=window "scenarios=[original]"
  done
done
