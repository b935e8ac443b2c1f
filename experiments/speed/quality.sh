#!/usr/bin/env bash
# The default path trains to the same quality: the quickstart (U-VIO) in bf16-mixed and in fp32,
# seeds 0-2, then the final validation loss of each run (python experiments/speed/quality.py).
set -euo pipefail
OUT=${OUT:-outputs/precision}
for seed in 0 1 2; do
  for precision in bf16-mixed 32-true; do
    duvio-train experiment=quickstart seed=$seed trainer.precision=$precision logger=csv hydra.run.dir=$OUT/$precision-seed$seed
  done
done
python experiments/speed/quality.py $OUT
