# python -m jrmot_train.evaluate experiment=<recipe> ckpt_path=PATH
defaults:
  - _self_
  - data: sample_reid
  - model: reid
  - logger: null
  - trainer: default
  - paths: default
  - hydra: default
  - experiment: null

task_name: eval  # an experiment renames it; the folder also carries the job name (evaluate)
tags: [dev]
ckpt_path: ???
seed: 12345  # as train.yaml: the same seed gives the same validation identities
