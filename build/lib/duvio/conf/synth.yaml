# duvio-synth: synthetic harbor dataset in the AQUALOC layout (schema: duvio.config.SynthConfig).
defaults:
  - synth_schema
  - _self_

hydra:
  run:
    dir: outputs/synth/${now:%Y-%m-%d}/${now:%H-%M-%S}
