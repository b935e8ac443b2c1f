# @package _global_
# The paper's dehazer (duvio-train-dehazer experiment=dehazer_paper): 80 % of the images, 50 epochs, 512 x 256 frames.
data:
  image_size: [512, 256]
  batch_size: 16
train_fraction: 0.8
trainer:
  max_epochs: 50
