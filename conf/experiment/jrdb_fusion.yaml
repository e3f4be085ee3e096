# @package _global_
# The fusion MLP on cached JRDB features (cache under paths.cache_dir; docs/jrdb.md):
#   python -m jrmot_train.train experiment=jrdb_fusion paths.jrdb_root=/datasets/jrdb
defaults:
  - override /data: jrdb_fusion
  - override /model: fusion
task_name: jrdb_fusion
tags: [jrdb, fusion]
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
