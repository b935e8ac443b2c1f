# Callbacks of every training run, built with hydra.utils.instantiate; the checkpoint callback is always added.
scenario_grid:
  _target_: duvio.training.callbacks.ScenarioGrid
  severity: null
  seed: 0
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: step
