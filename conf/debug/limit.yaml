# @package _global_
# A small fraction of every epoch, a few epochs.
defaults:
  - default
trainer:
  max_epochs: 3
  limit_train_batches: 0.1
  limit_val_batches: 0.1
