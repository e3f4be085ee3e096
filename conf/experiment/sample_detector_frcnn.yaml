# @package _global_
# Faster R-CNN (MobileNetV3-Large 320 FPN) on the generated sample set:
#   python -m jrmot_train.train experiment=sample_detector_frcnn
defaults:
  - override /data: sample_detection
  - override /model: detector_frcnn
task_name: sample_detector_frcnn
tags: [sample, detector, frcnn]
seed: 0
optimized_metric: val/AP50
data:
  label_id: 1  # torchvision: 0 is the background
  batch_size: 4
trainer:
  max_epochs: 3
callbacks:
  model_checkpoint:
    monitor: val/AP50
    mode: max
