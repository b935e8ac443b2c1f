# duvio-eval: a checkpoint over whole test sequences (schema: duvio.config.EvalConfig).
defaults:
  - eval_schema
  - data: synthetic
  - scenario/water@water: harbour
  - _self_

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}
