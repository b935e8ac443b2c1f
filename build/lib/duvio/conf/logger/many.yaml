# TensorBoard and CSV side by side (add your own, e.g. an MLFlowLogger, the same way).
defaults:
  - tensorboard
  - csv
