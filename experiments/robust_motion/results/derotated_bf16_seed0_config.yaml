data:
  root: data/synthetic
  source:
    _target_: duvio.data.aqualoc.AqualocSource
    site: harbor
  site: harbor
  train_sequences:
  - 2
  - 4
  - 6
  - 11
  - 12
  - 13
  - 14
  - 15
  - 16
  - 17
  - 18
  - 19
  - 20
  - 21
  - 22
  - 23
  - 24
  - 25
  - 26
  - 27
  - 28
  - 29
  - 30
  - 31
  - 32
  - 33
  - 34
  val_sequences:
  - 3
  - 5
  test_sequences:
  - 1
  - 7
  fraction: 1.0
  cache_dir: data/cache
  generate: null
  seed: 0
  order_seed: null
  seq_len: 11
  stride: 2
  time_reversal: 0.5
  appearance: 0.5
  imu_augmentation: 0.0
  image_size:
  - 128
  - 96
  cache_size:
  - 128
  - 96
  check_frame_size: true
  batch_size: 8
  num_workers: 1
scenario:
  train: original
  val: original
  test: original
  severity: null
  seed: 0
water:
  altitude_m:
  - 1.5
  - 2.5
  beta:
  - 0.2
  - 0.4
  backscatter_ratio:
  - 1.0
  - 1.6
  veil:
  - 0.5
  - 0.85
  density_contrast: 0.5
  density_drift: 0.01
  forward_scatter:
  - 0.3
  - 0.6
  psf_width:
  - 0.02
  - 0.05
  light:
  - 0.3
  - 0.7
  read_std: 0.01
  shot_std: 0.02
  max_gain: 16.0
  snow_particles: 250
  snow_speed:
  - 0.002
  - 0.02
  snow_spread: 0.3
  snow_brightness:
  - 0.2
  - 0.8
model:
  imu_window: 11
  encoder_channels:
  - 16
  - 32
  - 64
  - 64
  - 128
  - 128
  - 128
  - 128
  - 256
  encoder_dropout:
  - 0.1
  - 0.1
  - 0.1
  - 0.1
  - 0.1
  - 0.1
  - 0.1
  - 0.1
  - 0.2
  visual_dim: 128
  inertial_channels:
  - 32
  - 64
  - 64
  inertial_dim: 64
  lstm_hidden: 256
  lstm_layers: 2
  lstm_dropout: 0.1
  head_hidden: 64
  head_dropout: 0.1
  flownets_checkpoint: null
  gyro_prior: true
  gyro_correction: false
  modality_dropout: 0.2
  fusion: concat
  derotate: true
optim:
  lr: 0.0003
  betas:
  - 0.9
  - 0.999
  weight_decay: 0.0
  alpha: 1.0
  schedule: cosine
  final_lr_ratio: 0.01
  target: per_frame
  vision_anchor: 0.0
trainer:
  max_epochs: 8
  max_steps: -1
  accelerator: auto
  devices: auto
  strategy: auto
  num_nodes: 1
  precision: auto
  limit_train_batches: 1.0
  limit_val_batches: 1.0
  val_check_interval: 1.0
  log_every_n_steps: 5
  gradient_clip_val: null
  detect_anomaly: false
  deterministic: false
  enable_progress_bar: false
  fast_dev_run: false
  overfit_batches: 0.0
dehazer:
  checkpoint: null
  trainable: false
  start: trained
  lr: 1.0e-05
  fidelity_weight: 0.1
  temporal_weight: 100.0
  keep_raw: false
seed: 0
resume: true
ckpt_path: null
init_from: null
require_dehazer: false
logger:
  tensorboard:
    _target_: lightning.pytorch.loggers.TensorBoardLogger
    name: tensorboard
    version: ''
    default_hp_metric: false
callbacks:
  scenario_grid:
    _target_: duvio.training.callbacks.ScenarioGrid
    severity: null
    seed: 0
  lr_monitor:
    _target_: lightning.pytorch.callbacks.LearningRateMonitor
    logging_interval: step
monitor: val/loss
test_scenarios: []
