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
  stride: 1
  time_reversal: 0.0
  appearance: 0.5
  imu_augmentation: 0.0
  image_size:
  - 128
  - 96
  cache_size:
  - 128
  - 96
  check_frame_size: true
  batch_size: 16
  num_workers: 1
trainer:
  max_epochs: 6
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
  backbone:
    name: mobilenet_v2
    pretrained: false
    weights_path: null
  decoder_channels:
  - 64
  - 32
  - 32
  - 16
  - 16
  output: flakes
  previous_frame: false
  conditional: true
  disc_width: 32
  adversarial_weight: 0.0
  l1_weight: 0.0
  log_mse_weight: 0.0
  perceptual_weight: 0.0
  perceptual_weights_path: null
  temporal_weight: 0.0
  pose_feature_weight: 0.0
  pose_read_weight: 0.0
  pose_both_ways: false
  snow_weight: 1.0
  snow_noise: false
  lr: 0.0005
  betas:
  - 0.5
  - 0.999
  schedule: cosine
  final_lr_ratio: 0.01
scenarios:
- original
- distortion
- turbid
severity: 0.75
severity_range:
- 0.0
- 1.0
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
natural_share: 0.25
train_fraction: 0.8
gap_frames: 10
seed: 2
resume: true
zero_shot:
  checkpoint: experiments/motion_from_images/uvio_motion.ckpt
  scenario: turbid
  severities: null
monitor: val/zero_shot_trans_rmse_m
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
