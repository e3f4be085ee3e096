# @package _global_
# Aligned-ReID on the generated sample set, CPU-sized: python -m jrmot_train.train experiment=sample_reid
defaults:
  - override /data: sample_reid
  - override /model: reid
task_name: sample_reid
tags: [sample, reid]
seed: 0
optimized_metric: val/mAP
trainer:
  max_epochs: 8
  # the P x K sampler shards batches over ranks itself
  use_distributed_sampler: false
callbacks:
  model_checkpoint:
    monitor: val/mAP
    mode: max
