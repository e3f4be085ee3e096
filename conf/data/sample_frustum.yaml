# Frustums of the generated JRDB-format sample set (python -m datamodules.sample.cli).
_target_: datamodules.frustum.FrustumDataModule
root: ${paths.data_dir}/sample_jrdb
source: jrdb
class_names: [pedestrian]
train_split: train
val_split: val
size_clusters: null  # null: mean [l, w, h] of the training boxes
num_points: 1024  # F-PointNet v1 (experiment=sample_fpointnet uses 256 on the CPU)
in_channels: 4
min_points: 5
jitter_shift: 0.1  # 2D box jitter at training time, fractions of the box size
jitter_scale: 0.1
frame_stride: 1
max_frames: null
intensity_scale: 0.00392156862745098  # 1/255: JRDB intensities to [0, 1]
batch_size: 32
val_batch_size: 64
num_workers: 0
seed: ${seed}
# training from detections: a folder of <sequence>.json 2D detections in JRDB's stitched label
# schema (tracking.io.jrdb.write_labels_2d); null trains on the labels' (jittered) boxes
train_detections: null
detection_min_iou: 0.5
