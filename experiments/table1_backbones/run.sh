#!/usr/bin/env bash
# Table I, CPU-sized: the quickstart dehazer (128 x 64) with each generator backbone, each evaluated
# against identity, CLAHE and dark channel prior under the three scenarios; then duvio-report.
# Usage: run.sh [OUT_DIR]; BACKBONES (default all five, comma-separated); EXTRA: overrides for both
# commands (e.g. data.root=...); TRAIN_EXTRA: for training only (e.g. trainer.max_epochs=1).
set -euo pipefail
out=${1:-outputs/table1_backbones}
# shellcheck disable=SC2086
duvio-train-dehazer -m experiment=dehazer_quickstart dehazer/backbone="${BACKBONES:-densenet121,resnet50,mobilenet_v2,vgg16,vit_b_16}" \
    trainer.enable_progress_bar=false ${EXTRA:-} ${TRAIN_EXTRA:-} hydra.sweep.dir="$out/train"
for run in "$out"/train/[0-9]*_*; do
  # shellcheck disable=SC2086
  duvio-eval-dehazer ckpt_path="$run/dehazer.pt" ${EXTRA:-} hydra.run.dir="$out/$(basename "$run")" > /dev/null
done
duvio-report "$out"
