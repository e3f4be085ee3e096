# Cached [re-id, F-PointNet] features of the sample set's tracks; needs a bundle holding the
# trained `reid` and `fpointnet` models (python -m jrmot_train.export ...).
_target_: datamodules.fusion_features.FusionDataModule
root: ${paths.data_dir}/sample_jrdb
bundle_dir: ${paths.root_dir}/bundle
cache_dir: ${paths.data_dir}/cache/fusion
crop_encoder: reid  # reid | colour_histogram (a fixed stand-in, no re-id needed)
train_split: train
val_split: val
class_names: [pedestrian]
frame_stride: 2  # 15 fps: neighbouring frames are near-duplicates; halves the re-id crop time
max_frames: null
intensity_scale: 0.00392156862745098
p: 32  # more negatives per batch (and fewer, larger steps): chosen on val, docs/models_3d.md
k: 4
val_batch_size: 256
num_workers: 0
seed: ${seed}
