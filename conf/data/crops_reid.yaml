# A folder of re-id crops named <person id>_<...>.jpg (Market-1501 style), e.g.
#   data=crops_reid data.source.root=../shared/data/reid_crops
_target_: datamodules.reid.ReIDDataModule
source:
  _target_: datamodules.reid.FolderCropSource
  root: ${paths.data_dir}/reid_crops
  val_fraction: 0.5
  seed: ${seed}
input_hw: [128, 64]
p: 4
k: 2
batches_per_epoch: null
val_batch_size: 64
num_workers: 0
seed: ${seed}
