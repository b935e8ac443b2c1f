# @package _global_
# duvio-train: Optuna (TPE) over the pose network's learning rate, minimising the returned `monitor`
# (val/loss by default; monitor=val/ate_m with callbacks=trajectory). Needs the `launchers` extra.
#   duvio-train -m experiment=quickstart hparams_search=optuna hydra.sweeper.n_trials=20
# The best trial is in <sweep dir>/optimization_results.yaml; each trial is a run dir as in any multirun.
defaults:
  - override /hydra/sweeper: optuna

hydra:
  mode: MULTIRUN
  sweeper:
    direction: minimize
    study_name: pose_lr
    storage: null  # e.g. sqlite:///outputs/optuna.db to share and resume a study
    n_trials: 20
    n_jobs: 1
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: ${seed}
      n_startup_trials: 5
    params:
      optim.lr: tag(log, interval(1e-5, 3e-3))
