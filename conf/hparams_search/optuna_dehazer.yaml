# @package _global_
# duvio-train-dehazer: Optuna (TPE) over the dehazer's learning rate, minimising its validation L1.
# Needs the `launchers` extra.
#   duvio-train-dehazer -m experiment=dehazer_quickstart hparams_search=optuna_dehazer hydra.sweeper.n_trials=20
defaults:
  - override /hydra/sweeper: optuna

hydra:
  mode: MULTIRUN
  sweeper:
    direction: minimize
    study_name: dehazer_lr
    storage: null
    n_trials: 20
    n_jobs: 1
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: ${seed}
      n_startup_trials: 5
    params:
      dehazer.lr: tag(log, interval(1e-5, 3e-3))
