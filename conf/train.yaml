# Training entry point: python -m jrmot_train.train experiment=<recipe> [overrides]
# Order matters: later entries override earlier ones; experiment/ and debug/ come last.
defaults:
  - _self_
  - data: sample_reid
  - model: reid
  - callbacks: default
  - logger: tensorboard
  - trainer: default
  - paths: default
  - hydra: default
  - experiment: null
  - hparams_search: null
  - debug: null

task_name: train  # names the run folder: ${paths.log_dir}/${task_name}/runs/...
tags: [dev]
train: true  # false: skip fit (e.g. only re-validate ckpt_path with test=true)
test: false  # after fit, re-run the validation loop on the best checkpoint
ckpt_path: null  # resume from this checkpoint (global step, optimizer, sampler epoch)
seed: 12345  # null: no seeding
optimized_metric: null  # the metric main() returns to a sweeper, e.g. val/mAP
print_config: true
