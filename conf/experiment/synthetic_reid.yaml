# @package _global_
# The re-id recipe on generated identities (no data files): tests, smoke runs.
defaults:
  - override /data: synthetic_reid
  - override /model: reid
task_name: synthetic_reid
tags: [synthetic, reid]
seed: 0
optimized_metric: val/mAP
model:
  net:
    num_stripes: 4
    local_dim: 32
trainer:
  max_epochs: 2
  use_distributed_sampler: false
  log_every_n_steps: 1
callbacks:
  model_checkpoint:
    monitor: val/mAP
    mode: max
