# duvio-eval-dehazer: a dehazer and the classical baselines (schema: duvio.config.DehazeEvalConfig).
defaults:
  - eval_dehazer_schema
  - data: synthetic
  - scenario/water@water: harbour
  - _self_

hydra:
  run:
    dir: outputs/eval_dehazer/${now:%Y-%m-%d}/${now:%H-%M-%S}
