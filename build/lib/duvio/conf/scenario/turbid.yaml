# Every split sees the 'turbid' scenario (schema: duvio.config.ScenarioConfig).
defaults:
  - schema
  - _self_

train: turbid
val: turbid
test: turbid
