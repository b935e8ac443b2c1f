# All GPUs of a node with Lightning DDP and bf16 mixed precision (add trainer.num_nodes=N for several nodes).
defaults:
  - schema
  - _self_

accelerator: gpu
devices: auto
strategy: ddp
precision: bf16-mixed
