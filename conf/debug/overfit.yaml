# @package _global_
# Overfit a few batches: the loss must go to ~0, or the recipe is broken.
defaults:
  - default
trainer:
  max_epochs: 20
  overfit_batches: 3
