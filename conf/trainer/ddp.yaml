# Data-parallel training on all GPUs of a node (Lightning's DDP strategy).
defaults:
  - schema
  - _self_

accelerator: gpu
devices: auto
strategy: ddp
precision: bf16-mixed
