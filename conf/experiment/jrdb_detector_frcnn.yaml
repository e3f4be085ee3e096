# @package _global_
# Faster R-CNN on real JRDB panoramas; fine-tune from COCO where the torchvision file is reachable:
#   python -m jrmot_train.train experiment=jrdb_detector_frcnn trainer=gpu paths.jrdb_root=/datasets/jrdb \
#     model.net.weights=torchvision:FasterRCNN_MobileNet_V3_Large_FPN_Weights.COCO_V1
defaults:
  - override /data: jrdb_detection
  - override /model: detector_frcnn
task_name: jrdb_detector_frcnn
tags: [jrdb, detector, frcnn]
seed: 0
optimized_metric: val/AP50
data:
  label_id: 1
  batch_size: 8
  num_workers: 8
model:
  net:
    backbone: mobilenet_v3_large
    min_size: 480
    max_size: 960
  tiling:
    tile_width: 480
    overlap: 160
trainer:
  # the GPU when one is present, else the CPU; devices and precision stay the trainer
  # group's (trainer=gpu: 16-mixed, trainer=ddp: 4 GPUs); trainer.accelerator=cpu forces CPU
  accelerator: auto
  max_epochs: 26
callbacks:
  model_checkpoint:
    monitor: val/AP50
    mode: max
