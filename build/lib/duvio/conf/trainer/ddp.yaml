# All GPUs of a node with Lightning DDP (precision: auto, bf16-mixed where the GPU computes in bf16) (add trainer.num_nodes=N for several nodes).
defaults:
  - schema
  - _self_

accelerator: gpu
devices: auto
strategy: ddp
