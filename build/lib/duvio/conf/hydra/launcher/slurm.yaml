# SLURM sweeps through submitit (pip install -e '.[launchers]'), one job per run of the sweep:
#   duvio-train -m hydra/launcher=slurm hydra.launcher.partition=gpu experiment=paper_uvio seed=0,1,2
# Keys (hydra_plugins.hydra_submitit_launcher.config.SlurmQueueConf): partition, gpus_per_node,
# tasks_per_node (= trainer.devices with trainer=ddp: Lightning reads SLURM's environment), nodes
# (= trainer.num_nodes), cpus_per_task, mem_gb, timeout_min, account, qos, constraint, array_parallelism.
# Try a sweep on this machine first with hydra/launcher=submitit_local.
defaults:
  - submitit_slurm

partition: null
nodes: 1
gpus_per_node: 1
tasks_per_node: 1
cpus_per_task: 8
mem_gb: 32
timeout_min: 720
