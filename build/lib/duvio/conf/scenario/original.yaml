# Every split sees the 'original' scenario (schema: duvio.config.ScenarioConfig).
defaults:
  - schema
  - _self_

train: original
val: original
test: original
