# @package _global_
# The released motion recipe (experiment=motion) with one change: each frame pair's second frame is
# turned back by the gyro's rotation before the visual encoder (model.derotate, not in the paper), so
# the images carry only the translation and fast turns cannot be read as it (issue 25: h94, hovering
# with fast turns). Trained like the release; generated data on first use.
defaults:
  - motion

model:
  derotate: true
