# Lightning Trainer (schema: duvio.config.TrainerConfig).
defaults:
  - schema
  - _self_
