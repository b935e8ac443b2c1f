# Lightning Trainer on whatever this machine has (schema: duvio.config.TrainerConfig).
defaults:
  - schema
  - _self_
