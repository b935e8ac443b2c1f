#!/usr/bin/env bash
# What in the turbid water hurts (issue 24): the clean-trained release meets turbid water at one
# severity (1.0 unless SEVERITY says) with one term of the formation model taken out at a time, and with
# only the medium left (attenuation and veil), with nothing in front (U-VIO) and with each dehazer in
# front (DU-VIO), on h01, h07, h08 and h09. One duvio-eval multirun per water, then the table.
# Usage: water_terms.sh OUT_DIR [DEHAZER_FILE ...]
#   (SEVERITY=1.0; SEQUENCES=1,7,8,9; WATERS: some of the six waters below; POSE: another pose checkpoint;
#   EXTRA: more duvio-eval overrides, e.g. data.root=...)
set -euo pipefail
here=$(dirname "$0")
out=$1; shift
dehazers=""
for file in "$@"; do dehazers="$dehazers,$(realpath "$file")"; done
pose=$(realpath "${POSE:-$here/../motion_from_images/uvio_motion.ckpt}")
no_noise="water.read_std=0 water.shot_std=0"
no_snow="water.snow_particles=0"
no_low_light="water.light=[1.0,1.0]"
no_scatter="water.forward_scatter=[0.0,0.0]"
declare -A waters=(
    [all_terms]="" [no_noise]="$no_noise" [no_snow]="$no_snow" [no_low_light]="$no_low_light" [no_scatter]="$no_scatter"
    [medium_only]="$no_noise $no_snow $no_low_light $no_scatter"
)
for water in ${WATERS:-all_terms no_noise no_snow no_low_light no_scatter medium_only}; do
    # shellcheck disable=SC2086
    duvio-eval -m ckpt_path="$pose" "dehazer_checkpoint=null$dehazers" severity="${SEVERITY:-1.0}" "scenarios=[turbid]" \
        "data.test_sequences=[${SEQUENCES:-1,7,8,9}]" progress=false ${waters[$water]} ${EXTRA:-} hydra.sweep.dir="$out/$water"
done
python "$here/water_terms.py" "$out"
