# @package _global_
# A vehicle appearance model (the paper's separate car feature) on JRDB-format car labels
# (root: paths.jrdb_train, as every jrdb_* recipe; docs/jrdb.md).
defaults:
  - override /data: jrdb_reid_vehicle
  - override /model: reid_vehicle
task_name: jrdb_reid_vehicle
tags: [jrdb, reid, vehicle]
seed: 0
optimized_metric: val/mAP
trainer:
  # the GPU when one is present, else the CPU; devices and precision stay the trainer
  # group's (trainer=gpu: 16-mixed, trainer=ddp: 4 GPUs); trainer.accelerator=cpu forces CPU
  accelerator: auto
  max_epochs: 60
  use_distributed_sampler: false
callbacks:
  model_checkpoint:
    monitor: val/mAP
    mode: max
