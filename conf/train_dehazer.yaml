# duvio-train-dehazer: the GAN dehazer (schema: duvio.config.DehazeTrainConfig).
# Table I of the paper: duvio-train-dehazer -m experiment=dehazer_paper dehazer/backbone=densenet121,resnet50,mobilenet_v2,vgg16,vit_b_16
defaults:
  - train_dehazer_schema
  - data: synthetic
  - scenario/water@water: harbour
  - trainer: default
  - logger: tensorboard
  - callbacks: default
  - dehazer/backbone: densenet121
  - _self_
  - experiment: null
  - hparams_search: null
  - debug: null

hydra:
  run:
    dir: outputs/dehazer/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.runtime.choices.dehazer/backbone}
