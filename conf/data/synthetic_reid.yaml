# Generated identities (no files needed): tests and smoke runs of the re-id recipe.
_target_: datamodules.reid.ReIDDataModule
source:
  _target_: datamodules.reid.SyntheticCropSource
  num_identities: 16
  views_per_identity: 6
  val_fraction: 0.25
  seed: ${seed}
input_hw: [64, 32]
p: 4
k: 3
batches_per_epoch: null
val_batch_size: 64
num_workers: 0
seed: ${seed}
