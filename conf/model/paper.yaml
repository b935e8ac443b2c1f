# The paper's network (SPEC §1): FlowNetS to conv6, 512 + 256 features, LSTM 2 x 1024, MLP 128. ~48 M parameters.
defaults:
  - schema
  - _self_

fusion: concat   # the paper's; soft: VS-VIO's learned gate (duvio/models/fusion.py)
derotate: false  # the paper's; true: frames turned back by the gyro before the encoder (duvio/models/derotation.py)
