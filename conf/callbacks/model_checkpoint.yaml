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
# last.ckpt at the end of every training epoch, and only there: resume with
# ckpt_path=.../checkpoints/last.ckpt. Resuming is exact from an epoch end only (docs/training.md):
# mid-epoch, the batch samplers' and workers' RNG positions are not in the checkpoint, so a
# mid-epoch last.ckpt (e.g. saved at a val_check_interval < 1 validation) would resume onto
# other batches. Hence no step- or time-based saves here, and no saves at validation ends.
last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  every_n_epochs: 1
  every_n_train_steps: 0
  train_time_interval: null
  save_on_train_epoch_end: true
  enable_version_counter: false
