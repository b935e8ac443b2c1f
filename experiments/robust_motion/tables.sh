#!/usr/bin/env bash
# Rebuilds results/{forward,window,h95_h99,summary}.md from the committed runs in results/ (criteria.py
# over them, in the order the models were measured; h95_h99.md over the runs that have a second held-out
# sequence per family; summary.md one row per run over all its sequences, forward and causally
# symmetric). A new run: add its name to RUNS, then run this script.
# Usage: experiments/robust_motion/tables.sh [RESULTS_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
results=${1:-$here/results}
[[ -d "$results" ]] || { echo "tables.sh: $results: no such folder" >&2; exit 2; }
trap 'rm -f "$results"/*.md.tmp' EXIT
RUNS="previous_release soft_seed0 derotated_seed0 derotated_seed1 derotated_seed2 derotated_soft_seed0
derotated_soft_seed1 derotated_soft_seed2 robust_concat_seed1 robust_concat_seed2 smooth_families_seed1
imu_errors_seed1 derotated_bf16_seed1 robust_concat_fixed_seed1 robust_concat_fixed_seed2 robust_soft_fixed_seed1
release_anchor_seed1 robust_concat_anchor_seed1 robust_concat_anchor_seed0 robust_concat_anchor_seed2
robust_concat_anchor4_seed0 release_anchor_seed2 release_anchor_seed0 derotated_bf16_seed2 derotated_bf16_seed0"
criteria() {  # PREFIX SUFFIX: criteria.py over every run of RUNS that has PREFIXrunSUFFIX.json
  local files=()
  for run in $RUNS; do
    [[ -f "$results/$1$run$2.json" ]] && files+=("$results/$1$run$2.json")
  done
  (( ${#files[@]} )) || { echo "tables.sh: no $1*$2.json of RUNS in $results" >&2; exit 2; }
  python "$here/criteria.py" "${files[@]}"
}
criteria "" _forward > "$results/forward.md.tmp" && mv "$results/forward.md.tmp" "$results/forward.md"
criteria "" _window > "$results/window.md.tmp" && mv "$results/window.md.tmp" "$results/window.md"
{
  printf 'Forward:\n\n'
  criteria h95_h99_ _forward
  printf '\nCausally symmetric window:\n\n'
  criteria h95_h99_ _window
} > "$results/h95_h99.md.tmp" && mv "$results/h95_h99.md.tmp" "$results/h95_h99.md"
summary() {  # SUFFIX: one row per run of RUNS over its SUFFIX.json files
  local models=()
  for run in $RUNS; do
    local files=""
    for prefix in "" h95_h99_; do
      [[ -f "$results/$prefix$run$1.json" ]] && files+="${files:+,}$results/$prefix$run$1.json"
    done
    [[ -n "$files" ]] && models+=("$run=$files")
  done
  python "$here/criteria.py" --summary "${models[@]}"
}
{
  printf 'Per run over all its sequences (h01, h07-h10, h90-h94 and, where measured, h95-h99), forward:\n\n'
  summary _forward
  printf '\nCausally symmetric window:\n\n'
  summary _window
} > "$results/summary.md.tmp" && mv "$results/summary.md.tmp" "$results/summary.md"
