#!/usr/bin/env bash
# Figures 6-9, CPU-sized: U-VIO and DU-VIO start from uvio_start.ckpt (the first released U-VIO, 128 x 64, clean frames,
# no derotation), are fine-tuned under one scenario for half an epoch of the motion-diverse data, and are evaluated on
# h01 and h07 under that scenario; three seeds each. Then duvio-report and the per-third bar charts.
# Usage: run.sh DEHAZER_FILE [SWEEP_DIR]   (FRACTION=0.5 of an epoch; SCENARIOS=distortion,turbid; SEEDS=0,1,2;
# TRAIN_SEQUENCES=2,4,6,11,...,34; EXTRA: more duvio-train overrides, e.g. data.root=...)
set -euo pipefail
here=$(dirname "$0")
dehazer=$(realpath "$1"); sweep=${2:-outputs/dehazing_effect}
start=$(realpath "$here/uvio_start.ckpt")
# shellcheck disable=SC2086
duvio-train -m experiment=quickstart model.derotate=false init_from="$start" "data.train_sequences=[${TRAIN_SEQUENCES:-2,4,6,$(seq -s, 11 34)}]" \
    trainer.max_epochs=1 trainer.limit_train_batches="${FRACTION:-0.5}" trainer.enable_progress_bar=false \
    scenario.train="${SCENARIOS:-distortion,turbid}" 'scenario.val=${scenario.train}' 'test_scenarios=[${scenario.train}]' \
    dehazer.checkpoint=null,"$dehazer" seed="${SEEDS:-0,1,2}" ${EXTRA:-} hydra.sweep.dir="$sweep"
duvio-report "$sweep"
python "$here/per_third.py" "$sweep"
