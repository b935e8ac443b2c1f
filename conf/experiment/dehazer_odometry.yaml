# @package _global_
# A dehazer for odometry (duvio-train-dehazer experiment=dehazer_odometry): the quickstart's recipe
# at the released U-VIO's 128 x 96 frames, trained over severities 0 to 1 on frame pairs that share
# one medium (fresh noise), with the temporal term (the dehazed change from frame to frame against
# the clean change) and a head that removes a bounded noise estimate before its gain.
# Validation at severity 0.75. Measured in experiments/dehazing_effect (zero_shot.sh). To keep the
# epoch that helps the release most: zero_shot.checkpoint=experiments/motion_from_images/uvio_motion.ckpt
# monitor=val/zero_shot_trans_rmse_m.
defaults:
  - dehazer_quickstart

data:
  image_size: [128, 96]
severity: 0.75
severity_range: [0.0, 1.0]
dehazer:
  output: affine_residual
  temporal_weight: 100.0
