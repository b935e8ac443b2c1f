# @package _global_
# The dehazer in minutes on 2 CPU cores (duvio-train-dehazer experiment=dehazer_quickstart): MobileNet-v2
# encoder (pick another with dehazer/backbone=NAME), a slim decoder, 128 x 64 frames, bf16 autocast where the CPU computes in bf16 (precision auto),
# a higher learning rate decaying on a cosine, the PSNR (log-MSE) loss beside L1, a light adversarial
# term (0.1: fidelity over plausible texture), clean frames jittered in appearance (gain, gamma,
# offset). Four epochs: the measured recipe of experiments/dehazer_no_harm (about 3.5 min here).
defaults:
  - override /dehazer/backbone: mobilenet_v2

data:
  image_size: [128, 64]
  cache_size: ${data.image_size}
  batch_size: 16
  num_workers: 1
  appearance: 0.5
dehazer:
  decoder_channels: [64, 32, 32, 16, 16]
  disc_width: 32
  lr: 5e-4
  schedule: cosine
  log_mse_weight: 30.0
  adversarial_weight: 0.1
trainer:
  max_epochs: 4
  log_every_n_steps: 5
