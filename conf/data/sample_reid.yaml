# Re-id crops from the generated JRDB-format sample set (python -m datamodules.sample.cli).
_target_: datamodules.reid.ReIDDataModule
source:
  _target_: datamodules.reid.JRDBCropSource
  root: ${paths.data_dir}/sample_jrdb
  categories: [pedestrian]
  min_height: 24
  frame_stride: 2
  max_per_identity: 24
  group_frames: 5
  val_fraction: 0.25
  seed: ${seed}
input_hw: [64, 32]  # CPU-sized (sample-set people are 30-100 px tall); JRDB recipes use 256 x 128
p: 8
k: 4
batches_per_epoch: null
val_batch_size: 64
num_workers: 0
seed: ${seed}
augment: true
