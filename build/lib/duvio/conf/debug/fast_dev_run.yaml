# @package _global_
# One training and one validation batch, no checkpoints, nothing resumed: does the whole run start?
trainer:
  fast_dev_run: true
resume: false
