# @package _global_
# U-VIO in minutes on 2 CPU cores: small network, 128 x 64 frames (bf16 autocast where the CPU computes in bf16: trainer.precision=auto), and the rotation
# taken from the gyro wherever the IMU is in (model.gyro_prior without gyro_correction, not in the
# paper: a correction learned against the interpolated reference made the rotation worse). Each
# pair's second frame is turned back by that rotation before the visual encoder (model.derotate, not
# in the paper), so fast turns cannot be read as translation (experiments/robust_motion: h07's
# forward error halved, hovering with turns won).
# Learning motion from the images needs a gentle learning rate (2e-3 left the translation at the
# training mean; 3e-4 learns it), a rotation weight that does not drown the translation (alpha 1),
# windows played backwards half the time, appearance jitter, and modality dropout
# (experiments/motion_from_images). Twelve epochs (about 1,500 steps): at six, whether the network
# learned to see by the end was the seed's luck (experiments/quickstart_vs_baselines).
defaults:
  - override /model: small

model:
  gyro_prior: true
  gyro_correction: false
  derotate: true
  modality_dropout: 0.2

data:
  image_size: [128, 64]
  cache_size: ${data.image_size}
  stride: 2
  batch_size: 8
  num_workers: 1
  time_reversal: 0.5
  appearance: 0.5
optim:
  lr: 3e-4
  alpha: 1.0
  schedule: cosine
trainer:
  max_epochs: 12
  log_every_n_steps: 5
