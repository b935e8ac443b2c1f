hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/dehazing_effect/original
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.sweep.dir=outputs/dehazing_effect/original
    - hydra.mode=MULTIRUN
    task:
    - experiment=quickstart
    - init_from=/work/main/experiments/motion_from_images/uvio_motion.ckpt
    - data.train_sequences=[2,4,6,11,12,13,14,15,16,17,18,19,20,21,22,23,24,25,26,27,28,29,30,31,32,33,34]
    - trainer.max_epochs=1
    - trainer.limit_train_batches=0.2
    - trainer.enable_progress_bar=false
    - scenario.train=original
    - scenario.val=${scenario.train}
    - test_scenarios=[${scenario.train}]
    - dehazer.checkpoint=null,/work/main/outputs/dehazer_no_harm/final_s0/dehazer.pt
    - seed=0,1,2
  job:
    name: train
    chdir: null
    override_dirname: data.train_sequences=[2,4,6,11,12,13,14,15,16,17,18,19,20,21,22,23,24,25,26,27,28,29,30,31,32,33,34],dehazer.checkpoint=null,/work/main/outputs/dehazer_no_harm/final_s0/dehazer.pt,experiment=quickstart,init_from=/work/main/experiments/motion_from_images/uvio_motion.ckpt,scenario.train=original,scenario.val=${scenario.train},seed=0,1,2,test_scenarios=[${scenario.train}],trainer.enable_progress_bar=false,trainer.limit_train_batches=0.2,trainer.max_epochs=1
    id: ???
    num: ???
    config_name: train
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      debug: null
      experiment: quickstart
      callbacks: default
      logger: tensorboard
      trainer: default
      model: small
      scenario: original
      data: synthetic
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
data:
  root: ${oc.env:DUVIO_DATA_DIR,data}/synthetic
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
  cache_dir: ${oc.env:DUVIO_CACHE_DIR,data/cache}
  synthesize_if_missing: true
  seed: 0
  seq_len: 11
  stride: 2
  time_reversal: 0.5
  appearance: 0.5
  image_size:
  - 128
  - 64
  cache_size: ${data.image_size}
  batch_size: 8
  num_workers: 1
scenario:
  train: original
  val: ${scenario.train}
  test: original
  severity: null
  seed: 0
model:
  image_size: ${data.image_size}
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
  max_epochs: 1
  max_steps: -1
  accelerator: auto
  devices: auto
  strategy: auto
  num_nodes: 1
  precision: bf16-mixed
  limit_train_batches: 0.2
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
seed: 0
resume: true
ckpt_path: null
init_from: /work/main/experiments/motion_from_images/uvio_motion.ckpt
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
test_scenarios:
- ${scenario.train}
