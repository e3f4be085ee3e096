# @package _global_
# Optuna sweep of the re-id recipe: pip install "jrmot[sweeps]" (hydra-optuna-sweeper; it pins an
# old optuna, so keep it out of the main environment), then
#   python -m jrmot_train.train -m experiment=sample_reid hparams_search=reid_optuna
defaults:
  - override /hydra/sweeper: optuna

optimized_metric: val/mAP

hydra:
  mode: MULTIRUN
  sweeper:
    _target_: hydra_plugins.hydra_optuna_sweeper.optuna_sweeper.OptunaSweeper
    storage: null
    study_name: null
    n_jobs: 1
    direction: maximize
    n_trials: 20
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 1234
      n_startup_trials: 10
    params:
      model.optimizer.lr: interval(0.00005, 0.003)
      model.optimizer.weight_decay: interval(0.0, 0.001)
      model.loss.margin: choice(0.2, 0.3, 0.5)
      model.loss.identity: choice(0.0, 0.5, 1.0)
      data.p: choice(4, 8, 16)
