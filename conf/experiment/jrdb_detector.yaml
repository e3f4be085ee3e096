# @package _global_
# YOLOv3-tiny fine-tuned from COCO on real JRDB panoramas (3760 x 480; 12 tiles of 480 x 480):
#   python -m jrmot_train.train experiment=jrdb_detector trainer=gpu paths.jrdb_root=/datasets/jrdb
# (paths.jrdb_root: the JRDB download folder; see docs/jrdb.md)
defaults:
  - override /data: jrdb_detection
  - override /model: detector_yolo
task_name: jrdb_detector
tags: [jrdb, detector, yolo]
seed: 0
optimized_metric: val/AP50
data:
  label_id: 0
  batch_size: 32
  num_workers: 8
model:
  net:
    input_size: [416, 416]
    bn_momentum: 0.01
  tiling:
    tile_width: 480
    overlap: 160
trainer:
  # the GPU when one is present, else the CPU; devices and precision stay the trainer
  # group's (trainer=gpu: 16-mixed, trainer=ddp: 4 GPUs); trainer.accelerator=cpu forces CPU
  accelerator: auto
  max_epochs: 30
callbacks:
  model_checkpoint:
    monitor: val/AP50
    mode: max
