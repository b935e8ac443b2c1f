# TensorBoard event files in <run dir>/tensorboard (each logger gets save_dir=<run dir>).
tensorboard:
  _target_: lightning.pytorch.loggers.TensorBoardLogger
  name: tensorboard
  version: ""
  default_hp_metric: false  # duvio writes the HParams tab itself (duvio.training.hparams)
