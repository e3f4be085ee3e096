# @package _global_
# F-PointNet on KITTI object frames (GPU): python -m jrmot_train.train experiment=kitti_fpointnet trainer=gpu
defaults:
  - override /data: kitti_frustum
  - override /model: fpointnet
task_name: kitti_fpointnet
tags: [kitti, fpointnet]
seed: 0
optimized_metric: val/ap3d_50
trainer:
  max_epochs: 200  # F-PointNet v1
callbacks:
  model_checkpoint:
    monitor: val/ap3d_50
    mode: max
