# @package _global_
# F-PointNet on the generated sample set, CPU-sized: python -m jrmot_train.train experiment=sample_fpointnet
defaults:
  - override /data: sample_frustum
  - override /model: fpointnet
task_name: sample_fpointnet
tags: [sample, fpointnet]
seed: 0
optimized_metric: val/ap3d_50
trainer:
  max_epochs: 30
callbacks:
  model_checkpoint:
    monitor: val/ap3d_50
    mode: max
