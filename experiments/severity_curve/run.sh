#!/usr/bin/env bash
# Turbidity severity 0 -> 1 (the paper lacks it): ATE and translation RMSE of each checkpoint under
# `turbid` at each severity on h01 and h07, then the table and the plot.
# Usage: run.sh OUT_DIR NAME=CHECKPOINT [NAME=CHECKPOINT ...]
# SEVERITIES (default "0.0 0.25 0.5 0.75 1.0"); EXTRA: more duvio-eval overrides (e.g. data.root=...).
set -euo pipefail
out=$1; shift
for severity in ${SEVERITIES:-0.0 0.25 0.5 0.75 1.0}; do
  for entry in "$@"; do
    # shellcheck disable=SC2086
    duvio-eval ckpt_path="${entry#*=}" "scenarios=[turbid]" severity="$severity" progress=false ${EXTRA:-} \
        hydra.run.dir="$out/${entry%%=*}_severity_$severity" > /dev/null
  done
done
python "$(dirname "$0")/curve.py" "$out"
