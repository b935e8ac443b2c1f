# TensorBoard event files in <run dir>/tensorboard (each logger gets save_dir=<run dir>).
tensorboard:
  _target_: lightning.pytorch.loggers.TensorBoardLogger
  name: tensorboard
  version: ""
