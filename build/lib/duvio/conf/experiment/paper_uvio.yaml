# @package _global_
# The paper's U-VIO: 512 x 256, batch 16, Adam lr 1e-6 (0.9, 0.999), 20 epochs, h02/h04/h06 -> h03/h05 -> h01/h07.
# For AQUALOC add: data=aqualoc data.root=/path/to/Harbor_sites_sequences (one third of each sequence).
defaults:
  - override /model: paper

data:
  image_size: [512, 256]
  batch_size: 16
  train_sequences: [2, 4, 6]
  val_sequences: [3, 5]
  test_sequences: [1, 7]
optim:
  lr: 1e-6
  betas: [0.9, 0.999]
trainer:
  max_epochs: 20
