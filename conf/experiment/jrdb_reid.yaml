# @package _global_
# Aligned-ReID on JRDB (GPU), paths.jrdb_root = the JRDB download folder (docs/jrdb.md):
#   python -m jrmot_train.train experiment=jrdb_reid trainer=gpu paths.jrdb_root=/datasets/jrdb
defaults:
  - override /data: jrdb_reid
  - override /model: reid_resnet50
task_name: jrdb_reid
tags: [jrdb, reid]
seed: 0
optimized_metric: val/mAP
model:
  net:
    weights: torchvision:ResNet50_Weights.IMAGENET1K_V2
trainer:
  # the GPU when one is present, else the CPU; devices and precision stay the trainer
  # group's (trainer=gpu: 16-mixed, trainer=ddp: 4 GPUs); trainer.accelerator=cpu forces CPU
  accelerator: auto
  max_epochs: 80
  use_distributed_sampler: false
callbacks:
  model_checkpoint:
    monitor: val/mAP
    mode: max
