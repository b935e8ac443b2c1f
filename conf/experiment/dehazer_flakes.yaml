# @package _global_
# A marine-snow remover (duvio-train-dehazer experiment=dehazer_flakes zero_shot.checkpoint=POSE.ckpt):
# dehazer_pose_features' data, schedule and choice of epoch (the pose network's zero-shot error on the
# validation sequences), with the flake layer alone as its head (output flakes: x - f) and the snow
# term as its only loss, so it learns where the flakes are and leaves the medium as it is. Measured in
# experiments/dehazing_effect (head_parts.py, zero_shot.sh). The released dehazer
# (experiments/dehazing_effect/dehazer_flakes.pt) is seed 0's epoch-0 checkpoint, the better of its first two epochs.
defaults:
  - dehazer_pose_features

dehazer:
  output: flakes
  snow_weight: 1.0
  l1_weight: 0.0
  log_mse_weight: 0.0
  adversarial_weight: 0.0
  temporal_weight: 0.0
  pose_feature_weight: 0.0
