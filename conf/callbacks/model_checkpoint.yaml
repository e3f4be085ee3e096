# best checkpoint by the recipe's validation metric
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "epoch_{epoch:03d}"
  auto_insert_metric_name: false
  monitor: null  # a recipe sets its validation metric, e.g. val/mAP
  mode: max
  save_last: false  # (Lightning 2.6 only refreshes last.ckpt when a top-k one is saved: see below)
  save_top_k: 1
  every_n_epochs: 1
# last.ckpt after every epoch: resume with ckpt_path=.../checkpoints/last.ckpt
last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  every_n_epochs: 1
  enable_version_counter: false
