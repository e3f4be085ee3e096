# Person boxes on the stitched panoramas of the generated sample set (python -m datamodules.sample.cli).
_target_: datamodules.detection.DetectionDataModule
root: ${paths.data_dir}/sample_jrdb
batch_size: 8
num_workers: 0
label_id: 0  # the class id the detector learns for a person (YOLO: 0; R-CNN: 1)
frame_stride: 3  # neighbouring frames at 15 fps are near duplicates
max_train_frames: 0  # 0 = all
max_val_frames: 20
ignore_occlusion: 3  # JRDB "Fully_occluded" labels are ignore regions (2: severely occluded too)
min_height: 8  # labels shorter than this many pixels are ignore regions
seed: ${seed}
tiling: ${model.tiling}
