#!/usr/bin/env bash
# Trains one quickstart dehazer and evaluates it at its training size and at twice it.
# Usage: run.sh NAME [HYDRA_OVERRIDE ...]; runs land in ${RUNS:-outputs/dehazer_no_harm}/NAME{,_eval,_eval2x}.
set -euo pipefail
name=$1; shift
runs=${RUNS:-outputs/dehazer_no_harm}
duvio-train-dehazer experiment=dehazer_quickstart trainer.enable_progress_bar=false hydra.run.dir=$runs/$name "$@"
duvio-eval-dehazer ckpt_path=$runs/$name/dehazer.pt hydra.run.dir=$runs/${name}_eval
duvio-eval-dehazer ckpt_path=$runs/$name/dehazer.pt image_size=[256,128] hydra.run.dir=$runs/${name}_eval2x
