# @package _global_
# YOLOv3-tiny fine-tuned from COCO on the generated sample set, CPU-sized (the demo's detector):
#   python scripts/fetch_weights.py && python -m jrmot_train.train experiment=sample_detector
defaults:
  - override /data: sample_detection
  - override /model: detector_yolo
task_name: sample_detector
tags: [sample, detector, yolo]
seed: 0
optimized_metric: val/AP50
data:
  label_id: 0
trainer:
  max_epochs: 2  # 2 x 60 steps of 8 tiles: about 2-3 minutes on one CPU core
  check_val_every_n_epoch: 1
callbacks:
  model_checkpoint:
    monitor: val/AP50
    mode: max
