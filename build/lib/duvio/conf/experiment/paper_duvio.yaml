# @package _global_
# The paper's DU-VIO: U-VIO's settings with a trained dehazer in front: pass dehazer.checkpoint=FILE.
defaults:
  - paper_uvio

require_dehazer: true
