# @package _global_
# A dehazer taught where the marine snow is (duvio-train-dehazer experiment=dehazer_snow
# zero_shot.checkpoint=POSE.ckpt): dehazer_pose_features' recipe with a flake layer in its head
# (output affine_snow), held by the snow term to the snow's share of each training frame (the frame
# less the same window rendered without its snow). At snow_weight 10 the other terms held the shared
# decoder and the layer found 1.5 % of the snow's energy after an epoch; at 100 it learns.
# Measured in experiments/dehazing_effect (flake_layer.py, zero_shot.sh).
defaults:
  - dehazer_pose_features

dehazer:
  output: affine_snow
  snow_weight: 100.0
