# Data-parallel on GPUs; multi-node: set num_nodes and launch through Slurm (scripts/slurm/).
defaults:
  - default
strategy: ddp
accelerator: gpu
devices: 4
num_nodes: 1
sync_batchnorm: true
precision: 16-mixed
