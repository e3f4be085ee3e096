# @package _global_
# The fusion MLP on cached sample-set features (seconds on a CPU):
# python -m jrmot_train.train experiment=sample_fusion
defaults:
  - override /data: sample_fusion
  - override /model: fusion
task_name: sample_fusion
tags: [sample, fusion]
seed: 0
optimized_metric: val/mAP
trainer:
  max_epochs: 30
  use_distributed_sampler: false  # the P x K identity sampler builds the batches
callbacks:
  model_checkpoint:
    monitor: val/mAP
    mode: max
