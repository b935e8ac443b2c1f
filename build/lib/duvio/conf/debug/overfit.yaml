# @package _global_
# Fit one training batch over and over: the loss must go towards zero, or the model cannot learn at all.
trainer:
  overfit_batches: 1
  max_epochs: 100
  log_every_n_steps: 1
resume: false
