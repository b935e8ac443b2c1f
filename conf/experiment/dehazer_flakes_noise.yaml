# @package _global_
# A marine-snow remover and denoiser (duvio-train-dehazer experiment=dehazer_flakes_noise zero_shot.checkpoint=POSE.ckpt):
# dehazer_flakes with the snow term's target counting the sensor's noise too (each frame less the same window
# rendered without its snow and without noise), so its one layer learns to take out snow and noise and leaves
# the medium as it is; one epoch (one cosine schedule), so its dehazer.pt is the epoch measured. Measured in
# experiments/dehazing_effect (zero_shot.sh).
defaults:
  - dehazer_flakes

dehazer:
  snow_noise: true
trainer:
  max_epochs: 1
