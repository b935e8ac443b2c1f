data:
  root: data/synthetic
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
  synthesize_if_missing: true
  seed: 0
  seq_len: 11
  stride: 2
  time_reversal: 0.5
  appearance: 0.5
  image_size:
  - 128
  - 96
  cache_size:
  - 128
  - 96
  batch_size: 8
  num_workers: 1
scenario:
  train: original
  val: original
  test: original
  severity: null
  seed: 0
model:
  image_size:
  - 128
  - 96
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
trainer:
  max_epochs: 8
  max_steps: -1
  accelerator: auto
  devices: auto
  strategy: auto
  num_nodes: 1
  precision: bf16-mixed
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
seed: 2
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
