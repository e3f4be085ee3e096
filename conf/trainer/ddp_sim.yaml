# DDP simulated on the CPU: two processes on gloo (what the slow framework test runs).
defaults:
  - default
strategy: ddp
accelerator: cpu
devices: 2
num_nodes: 1
