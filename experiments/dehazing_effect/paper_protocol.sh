#!/usr/bin/env bash
# Issue 24's paper protocol: per scenario and severity, every arm trains from the same initial weights (the
# release, experiments/motion_from_images/uvio_motion.ckpt) for one whole epoch with paired seeds, then is
# tested on the test sequences under its training scenario. Arms, one sweep each under SWEEP_DIR:
#   uvio     nothing in front (U-VIO)
#   duvio    DEHAZER_FILE frozen in front (the paper's DU-VIO)
#   both     DEHAZER_FILE frozen, the encoder seeing the raw frame beside the dehazed one (dehazer.keep_raw;
#            it starts as the release and learns how much of the dehazer to read)
#   e2e      DEHAZER_FILE fine-tuned through the pose loss (dehazer.trainable)
#   both_e2e the two together: the raw frame kept beside a dehazer fine-tuned through the pose loss
#   control  DEHAZER_FILE's architecture from its identity start, fine-tuned alike (same capacity)
#   aa       U-VIO again with the seeds offset by 100: the noise floor of a paired comparison (A/A); the run's
#            seed sets the training order, so the A/A also trains on another order than its pair
# then duvio-report per arm and paired.py's table. Run again into the same SWEEP_DIR, it trains only the arms
# not finished with the same overrides (another arm, more seeds, a run stopped part way).
# Usage: paper_protocol.sh DEHAZER_FILE [SWEEP_DIR]
# (SEEDS=0,1,2,3,4; SEVERITIES=0.5,1.0; SCENARIOS=original,turbid; ARMS="uvio duvio both e2e both_e2e control aa", uvio
# always; START: another initial checkpoint than the release; EXTRA: more duvio-train overrides;
# EXTRA=data.order_seed=0 puts every arm on seed 0's order, as the committed seeds 0-3 ran before the run's
# seed set the order; the runs committed before 2026-12-25 started from the release of that week, without
# the vision anchor: START=previous.ckpt EXTRA=optim.vision_anchor=0.0, README "Which release").
set -euo pipefail
here=$(dirname "$0")
dehazer=$(realpath "$1"); sweep=${2:-outputs/paper_protocol}
start=$(realpath "${START:-$here/../motion_from_images/uvio_motion.ckpt}")
seeds=${SEEDS:-0,1,2,3,4}
offset=$(IFS=,; for s in $seeds; do printf '%s,' $((s + 100)); done); offset=${offset%,}
arm() {  # NAME SEEDS [OVERRIDE ...]; an arm that finished before with the same overrides is kept
  local name=$1 arm_seeds=$2; shift 2
  # shellcheck disable=SC2086
  local args=(experiment=motion init_from="$start" trainer.max_epochs=1 trainer.enable_progress_bar=false
      scenario.train="${SCENARIOS:-original,turbid}" 'scenario.val=${scenario.train}' 'test_scenarios=[${scenario.train}]'
      scenario.severity="${SEVERITIES:-0.5,1.0}" seed="$arm_seeds" "$@" ${EXTRA:-} hydra.sweep.dir="$sweep/$name")
  local stamp="$sweep/$name/protocol_args.txt"
  if [[ -f $stamp && $(cat "$stamp") == "${args[*]}" ]]; then echo "$name: kept, finished before with the same overrides ($stamp)"; return; fi
  duvio-train -m "${args[@]}"
  duvio-report "$sweep/$name"
  printf '%s' "${args[*]}" > "$stamp"
}
arms=" ${ARMS:-uvio duvio both e2e both_e2e control aa} "
wanted() { [[ $arms == *" $1 "* ]]; }
arm uvio "$seeds"
if wanted duvio; then arm duvio "$seeds" dehazer.checkpoint="$dehazer"; fi
if wanted both; then arm both "$seeds" dehazer.checkpoint="$dehazer" dehazer.keep_raw=true; fi
if wanted e2e; then arm e2e "$seeds" dehazer.checkpoint="$dehazer" dehazer.trainable=true; fi
if wanted both_e2e; then arm both_e2e "$seeds" dehazer.checkpoint="$dehazer" dehazer.keep_raw=true dehazer.trainable=true; fi
if wanted control; then arm control "$seeds" dehazer.checkpoint="$dehazer" dehazer.trainable=true dehazer.start=identity; fi
if wanted aa; then arm aa "$offset"; fi
python "$here/paired.py" "$sweep"
