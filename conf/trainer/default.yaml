_target_: lightning.pytorch.trainer.Trainer
default_root_dir: ${paths.output_dir}
min_epochs: 1
max_epochs: 10
accelerator: cpu
devices: 1
check_val_every_n_epoch: 1
log_every_n_steps: 10
# deterministic: true makes resumed runs reproduce exactly; GPU kernels lose a little speed.
deterministic: false
# checkpoints written to a temporary file in their own folder, fsynced, then renamed over
# (a kill mid-save keeps the previous last.ckpt whole on any filesystem)
plugins:
  - _target_: jrmot_train.callbacks.AtomicCheckpointIO
