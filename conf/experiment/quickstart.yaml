# @package _global_
# U-VIO in minutes on 2 CPU cores: small network, 128 x 64 frames, bf16 autocast, and the rotation
# learned as a correction to the gyro-integrated rotation (model.gyro_prior, not in the paper).
# Learning motion from the images needs a gentle learning rate (2e-3 left the translation at the
# training mean; 3e-4 learns it), a rotation weight that does not drown the translation in the
# interpolated reference's rotation noise (alpha 1: with the gyro prior the rotation is mostly the
# gyro's), windows played backwards half the time, and modality dropout (experiments/motion_from_images).
defaults:
  - override /model: small

model:
  gyro_prior: true
  modality_dropout: 0.2

data:
  image_size: [128, 64]
  cache_size: ${data.image_size}
  stride: 2
  batch_size: 8
  num_workers: 1
  time_reversal: 0.5
optim:
  lr: 3e-4
  alpha: 1.0
  schedule: cosine
trainer:
  max_epochs: 6
  precision: bf16-mixed
  log_every_n_steps: 5
