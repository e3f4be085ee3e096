# @package _global_
# One training and one validation batch, nothing written (python -m jrmot_train.train debug=fast_dev_run)
defaults:
  - default
trainer:
  fast_dev_run: true
