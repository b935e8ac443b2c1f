# A quarter-width network for CPU runs (quickstart): same layers, fewer channels and units.
defaults:
  - schema
  - _self_

encoder_channels: [16, 32, 64, 64, 128, 128, 128, 128, 256]
encoder_dropout: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.2]
visual_dim: 128
inertial_channels: [32, 64, 64]
inertial_dim: 64
lstm_hidden: 256
head_hidden: 64
lstm_dropout: 0.1
head_dropout: 0.1
