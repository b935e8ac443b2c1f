# Every split sees the 'distortion' scenario (schema: duvio.config.ScenarioConfig).
defaults:
  - schema
  - _self_

train: distortion
val: distortion
test: distortion
