#!/usr/bin/env bash
# Zero-shot protocol (issue 24): the clean-trained release (128 x 96) meets turbid water at severities
# 0, 0.5, 0.75 and 1, with nothing in front (U-VIO) and with each dehazer in front (DU-VIO), on h01,
# h07, h08 and h09. One Hydra multirun of duvio-eval, then duvio-report, the ratio table and the same
# beside U-VIO's own read shrunk (shrunk_read.py: the trivial answer a per-frame error rewards).
# Usage: zero_shot.sh SWEEP_DIR DEHAZER_FILE [DEHAZER_FILE ...]
#   (SEVERITIES=0.0,0.5,0.75,1.0; SEQUENCES=1,7,8,9; POSE: another clean-trained pose checkpoint than
#   the release; EXTRA: more duvio-eval overrides, e.g. data.root=...)
set -euo pipefail
here=$(dirname "$0")
sweep=$1; shift
dehazers=""
for file in "$@"; do dehazers="$dehazers,$(realpath "$file")"; done
pose=$(realpath "${POSE:-$here/../motion_from_images/uvio_motion.ckpt}")
# shellcheck disable=SC2086
duvio-eval -m ckpt_path="$pose" "dehazer_checkpoint=null$dehazers" severity="${SEVERITIES:-0.0,0.5,0.75,1.0}" \
    "scenarios=[turbid]" "data.test_sequences=[${SEQUENCES:-1,7,8,9}]" progress=false ${EXTRA:-} hydra.sweep.dir="$sweep"
duvio-report "$sweep"
python "$here/zero_shot.py" "$sweep"
python "$here/shrunk_read.py" "$sweep"
