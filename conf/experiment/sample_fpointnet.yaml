# @package _global_
# F-PointNet on the generated sample set, CPU-sized: python -m jrmot_train.train experiment=sample_fpointnet
defaults:
  - override /data: sample_frustum
  - override /model: fpointnet
task_name: sample_fpointnet
tags: [sample, fpointnet]
seed: 0
optimized_metric: val/ap3d_50
model:
  net:
    width: 0.25  # deviation for CPU: a quarter of F-PointNet's channels (~10x faster)
    num_object_points: 128  # the sample set's frustums hold ~50-300 points
data:
  num_points: 256
trainer:
  max_epochs: 30
callbacks:
  model_checkpoint:
    monitor: val/ap3d_50
    mode: max
