defaults:
  - model_checkpoint
  - rich_progress_bar
  - learning_rate_monitor
  - run_directory
  - _self_
