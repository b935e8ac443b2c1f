# Weights & Biases (pip install wandb): runs under <run dir>/wandb, synced to your W&B project.
# Offline (no account, no network; `wandb sync <run dir>/wandb/offline-run-*` later): logger.wandb.offline=true
# or WANDB_MODE=offline. Add it beside TensorBoard: logger=many logger@logger.wandb=wandb ... or list it in your own preset.
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: duvio
  name: null  # W&B's own run name unless given
  offline: false
  log_model: false  # checkpoints stay in <run dir>/checkpoints
