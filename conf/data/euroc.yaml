# A EuRoC ASL recording (EuRoC, TUM-VI's EuRoC export, your own, or duvio-data degrade --format euroc):
# pass data.root=/path/with/mav0 (one recording, sequence 1) or a folder of such recordings (numbered
# 1, 2, ... in name order), and pick the split with data.train_sequences=[..] etc.
# Nothing is generated (schema: duvio.config.DataConfig; reader: duvio.data.euroc.EurocSource).
defaults:
  - schema
  - _self_

root: ???
source:
  _target_: duvio.data.euroc.EurocSource
generate: false
