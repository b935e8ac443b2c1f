# The default callbacks plus whole-sequence validation every epoch (ATE and translation RMSE of the
# validation sequences, LSTM state carried, as duvio-eval scores them): with monitor=val/ate_m the
# checkpoint keeps the lowest trajectory error instead of the lowest window loss.
defaults:
  - default

sequence_validation:
  _target_: duvio.training.callbacks.SequenceValidation
  every_n_epochs: 1
