#!/usr/bin/env bash
# U-VIO's translation error against turbidity severity: one duvio-eval per severity, then the table
# and the plot. Usage: severity_sweep.sh CHECKPOINT OUT_DIR
set -euo pipefail
ckpt=$1; out=$2
for s in 0.0 0.25 0.5 0.75 1.0; do
  duvio-eval ckpt_path=$ckpt "data.test_sequences=[1,7,8,9,10]" "scenarios=[turbid]" severity=$s progress=false \
      hydra.run.dir=$out/severity_$s > /dev/null
done
python "$(dirname "$0")/plot_severity.py" "$(dirname "$0")/severity.png" $out/severity_*
