#!/usr/bin/env bash
# One pose checkpoint over issue 25's test sequences (the surveys h01/h07, h08-h10 and the held-out
# smooth families h90-h94): forward (as duvio-stream runs it) under original and turbid at severity
# 1.0 into OUT_forward, causally time-symmetric (each window also backwards, one window's latency)
# into OUT_window. Usage: evaluate.sh CKPT OUT (other sequences: SEQUENCES=95,96,97,98,99, a second
# held-out sequence of each family). Then: python experiments/robust_motion/criteria.py OUT_forward
set -euo pipefail
ckpt=$1 out=$2
evaluate() {  # RUN_DIR OVERRIDES...
  local run=$1; shift
  duvio-eval ckpt_path="$ckpt" "data.test_sequences=[${SEQUENCES:-1,7,8,9,10,90,91,92,93,94}]" progress=false hydra.run.dir="$run" "$@"
}
evaluate "${out}_forward" time_symmetric=off "scenarios=[original,turbid]" severity=1.0
evaluate "${out}_window" time_symmetric=window "scenarios=[original]"
