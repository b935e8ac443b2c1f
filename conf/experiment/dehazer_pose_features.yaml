# @package _global_
# A dehazer trained for one pose network (duvio-train-dehazer experiment=dehazer_pose_features
# zero_shot.checkpoint=POSE.ckpt): dehazer_odometry's recipe with a quarter of natural crops, plus the
# pose-feature term: what the pose network's frozen visual encoder reads from each dehazed frame pair
# against what it reads from the clean pair. The epoch kept is the one that gives that network the
# lowest zero-shot translation error on the validation sequences. Measured in
# experiments/dehazing_effect (zero_shot.sh).
defaults:
  - dehazer_odometry

natural_share: 0.25
dehazer:
  pose_feature_weight: 10.0
monitor: val/zero_shot_trans_rmse_m
trainer:
  max_epochs: 6
