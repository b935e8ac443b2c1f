# @package _global_
# Issue 25's recipe: the released motion recipe (experiment=motion, 128 x 96, 8 epochs, as many
# training windows) on motion that varies smoothly, with IMU errors in training and a fusion that can
# choose. Training: the surveys h02/h04/h06, 12 piecewise randomised sequences (h11-h22) and 12 of the
# smooth families (h35-h46: cruise, back and forth, circling, drift, hovering with turns in turn,
# duvio.synth.trajectory.SMOOTH_FAMILIES). Tests: the surveys h01/h07, the held-out characters
# h08-h10 and one held-out sequence of each smooth family, h90-h94, whose random draws no training
# sequence shares. Generated on first use. Gyro derotation comes with experiment=motion since
# 2026-12-18; the measured soft seed 0 predates it (experiments/robust_motion/results/soft_seed0_config.yaml).
# Without the vision anchor that experiment=motion has since 2026-12-25, as this recipe was measured
# (with it, concat fusion: experiments/robust_motion, "the vision anchor").
defaults:
  - motion

data:
  train_sequences: [2, 4, 6, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46]
  test_sequences: [1, 7, 8, 9, 10, 90, 91, 92, 93, 94]
  imu_augmentation: 0.5
model:
  fusion: soft
optim:
  vision_anchor: 0.0
