# @package _global_
# F-PointNet on JRDB (GPU), paths.jrdb_root = the JRDB download folder (docs/jrdb.md):
#   python -m jrmot_train.train experiment=jrdb_fpointnet trainer=gpu paths.jrdb_root=/datasets/jrdb
defaults:
  - override /data: jrdb_frustum
  - override /model: fpointnet
task_name: jrdb_fpointnet
tags: [jrdb, fpointnet]
seed: 0
optimized_metric: val/ap3d_50
trainer:
  # the GPU when one is present, else the CPU; devices and precision stay the trainer
  # group's (trainer=gpu: 16-mixed, trainer=ddp: 4 GPUs); trainer.accelerator=cpu forces CPU
  accelerator: auto
  max_epochs: 100
callbacks:
  model_checkpoint:
    monitor: val/ap3d_50
    mode: max
