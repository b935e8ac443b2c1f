#!/usr/bin/env bash
# What each term of the turbid water costs the clean-trained release, zero-shot, at one severity: the
# medium alone, then forward scattering, marine snow, low light without noise, and everything (the
# scenario as it is). One duvio-eval per step into SWEEP_DIR/<step>, then duvio-report.
# Usage: turbid_terms.sh SWEEP_DIR   (SEVERITY=1.0; SEQUENCES=1,7,8,9; EXTRA: more duvio-eval overrides)
set -euo pipefail
here=$(dirname "$0")
sweep=$1
release=$(realpath "$here/../motion_from_images/uvio_motion.ckpt")
no_scatter="water.forward_scatter=[0.0,0.0]"; no_snow="water.snow_brightness=[0.0,0.0]"
no_light="water.light=[1.0,1.0] water.max_gain=1.0"; no_noise="water.read_std=0.0 water.shot_std=0.0"
declare -A steps=(
  [1_medium]="$no_scatter $no_snow $no_light $no_noise"
  [2_forward_scatter]="$no_snow $no_light $no_noise"
  [3_marine_snow]="$no_light $no_noise"
  [4_low_light_no_noise]="$no_noise"
  [5_all]=""
)
for step in $(printf '%s\n' "${!steps[@]}" | sort); do
  # shellcheck disable=SC2086
  duvio-eval ckpt_path="$release" "scenarios=[turbid]" severity="${SEVERITY:-1.0}" "data.test_sequences=[${SEQUENCES:-1,7,8,9}]" \
      progress=false ${steps[$step]} ${EXTRA:-} hydra.run.dir="$sweep/$step" > /dev/null
done
duvio-report "$sweep"
