# @package _global_
# The dehazer in minutes on 2 CPU cores: 128 x 64 frames, bf16 autocast, a few epochs.
data:
  image_size: [128, 64]
  cache_size: [128, 64]
  batch_size: 16
  num_workers: 1
trainer:
  max_epochs: 3
  precision: bf16-mixed
  log_every_n_steps: 5
