# duvio-train: the pose network (schema: duvio.config.TrainConfig).
defaults:
  - train_schema
  - data: synthetic
  - scenario/water@water: harbour
  - scenario: original
  - model: paper
  - trainer: default
  - logger: tensorboard
  - callbacks: default
  - _self_
  - experiment: null
  - hparams_search: null
  - debug: null

hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
