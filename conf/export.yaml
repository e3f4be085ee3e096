# python -m jrmot_train.export ckpt_paths=[a.ckpt,b.ckpt] bundle_dir=bundle
defaults:
  - _self_
  - paths: default
  - hydra: default

task_name: export
ckpt_paths: []
ckpt_path: null  # a single checkpoint (same as ckpt_paths=[PATH])
bundle_dir: bundle  # merged into when it exists
