# @package _global_
# The released U-VIO (experiments/motion_from_images/uvio_motion.ckpt is seed 2 of it): the quickstart
# (gyro derotation included) at 128 x 96 (640 x 512 frames shrink 5x across and 5.3x down, where
# 128 x 64 squeezed rows 8x), trained 8 epochs on the surveys h02/h04/h06 and the 24 randomised-motion
# sequences h11-h34 (generated on first use), with the vision anchor (optim.vision_anchor, since
# 2026-12-25): the fused translation pulled toward the vision-only answer, so the inertial path cannot
# read motion that is not there on an IMU unlike training's (experiments/robust_motion, "the vision
# anchor"). About 35 min on 2 CPU cores with AVX-512 BF16 (bf16-mixed), about an hour in fp32.
defaults:
  - quickstart

data:
  image_size: [128, 96]
  train_sequences: [2, 4, 6, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34]
optim:
  vision_anchor: 1.0
trainer:
  max_epochs: 8
