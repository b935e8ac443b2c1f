# @package _global_
# U-VIO in minutes on 2 CPU cores: small network, 128 x 64 frames, bf16 autocast, and the rotation
# learned as a correction to the gyro-integrated rotation (model.gyro_prior, not in the paper).
defaults:
  - override /model: small

model:
  gyro_prior: true

data:
  image_size: [128, 64]
  cache_size: ${data.image_size}
  stride: 2
  batch_size: 8
  num_workers: 1
optim:
  lr: 2e-3
  schedule: cosine
trainer:
  max_epochs: 6
  precision: bf16-mixed
  log_every_n_steps: 5
